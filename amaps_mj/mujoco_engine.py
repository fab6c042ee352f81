"""The MuJoCo engine: the AMAPS model of :mod:`amaps_mj.model_builder`, stepped by MuJoCo.

:class:`AmapsPhysics` is a thin named wrapper around one ``MjModel``/``MjData`` pair, in
the style of dm_control's ``mujoco/engine.py``: the bus quaternion, body rates, slug angle
and rate, the dissipated energy, the angular momentum and the kinetic energy are
properties; no index arithmetic outside this class (the layout comes from
:func:`amaps_mj.model_builder.state_layout`). :func:`simulate` is the ``simulate
--engine mujoco`` run; :func:`free_vs_ball` reports the free-flight effect.

Models
------
``full``: the bus on a ball joint at the ring centre (the world origin). It obeys the
analytic ``full`` fidelity exactly (spec 3). ``free``: the bus on a free joint.

Initial state (spec 4, the analytic engine's)
---------------------------------------------
From :func:`analytic.discrete_model.initial_state` (``full`` fidelity) of the *effective*
configuration: the configuration with A, B, C replaced by the moments of the compiled bus
about the ring centre (equal to the configuration's in ``--inertia paper``; the
geometry's in ``--inertia geometry``, so that H = C w0 holds with the C that is simulated).
Bus quaternion and slug angle from the state, bus rates and alpha-dot from
:func:`analytic.discrete_model.body_rates`. So H = C w0 along world Z, body z tilted
theta0 from H, slug at alpha0 at rest relative to the ring.

``free``: the system mass centre G is put at the world origin and at rest (bus origin at
-R rho, bus origin velocity -R u, with rho, u below). With ``free_initial="momentum"``
(default) the bus rates are solved from L_G(0) = h(0), so the angular momentum about G
(the conserved one in free flight) is the analytic H = C w0 along world Z; with
``"rates"`` the bus rates are the ball model's and L_G(0) differs from h(0) by
M rho x (w x rho) (about M|rho|^2 / C, 3e-3 in case K).

Columns (the keys of :func:`analytic.integrate.sample_columns`, SI)
------------------------------------------------------------------
Computed from MuJoCo's state (qpos, qvel, act) with the spec's formulas:

    w = qvel[bus rates],  alpha, alpha-dot = hinge qpos, qvel,  e_diss = act[energy]
    h_P = [(B+Ix) wx - Pxy wy, (C+Iy) wy - Pxy wx, A wz + Iz (wz + alpha-dot)]   (body)
    T_P = [(B+Ix) wx^2 + (C+Iy) wy^2 + A wz^2 + Iz (wz + alpha-dot)^2]/2 - Pxy wx wy

``full``: h = h_P, T = T_P (momentum about the fixed pivot). ``free``: the conserved
momentum about the system mass centre and the total kinetic energy,

    rho = (m_s c(alpha) + m_bus c_bus) / M       G relative to the bus origin P (body)
    u   = w x rho + (m_s / M) dc/dalpha alpha-dot   velocity of G relative to P (body)
    h   = L_G = h_P - M rho x u
    T   = T_P + M v_P . u + M |v_P|^2 / 2        (v_P the bus origin velocity, body axes)

with c(alpha) = r_c (cos(alpha + beta/2), sin(alpha + beta/2), 0) the slug centroid.

Beside them, MuJoCo's own diagnostics (``mj_*`` columns), from a scratch MjData set to the
sample's state, after ``mj_forward`` and ``mj_subtreeVel``: ``mj_h*`` the angular
momentum in body axes (ball: ``subtree_angmom`` + r_com x (M v_com), about the pivot;
free: ``subtree_angmom``, about G), ``mj_T_J`` the energy flag's kinetic energy. Free
adds ``com_*_m`` (MuJoCo's system mass centre) and ``bus_*_m`` (the bus origin), world.

The time step
-------------
Rate bound. The kinetic energy never grows (dissipation only), and T >= lambda |qdot|^2/2
with lambda the smallest eigenvalue of the joint-space inertia (bus rates and alpha-dot).
That matrix is the locked inertia's x-y block (>= C, the slug adds a positive
semi-definite part) beside the z block [[A + Iz, Iz], [Iz, Iz]], so

    Omega = sqrt(2 T0 / lambda),   lambda = min(C, ((A + 2 Iz) - sqrt(A^2 + 4 Iz^2)) / 2)

bounds sqrt(|w|^2 + alpha-dot^2) for the whole run (free: lambda minus M rho_max^2, the
largest reduction of the inertia about G). Omega is proportional to w0 (T0 ~ C w0^2/2):
1.71 w0 for R = 4.35 ft, beta = 5 (D, E, I, J, K), 3.58 w0 for R = 3.26 ft (A, F, G, H),
8.04 w0 for the small slugs of B and C (the bound is loose there: it lets all the energy
go into the slug).

Limit (refused with :class:`MujocoEngineError`): Omega dt <= DT_LIMIT_RAD[integrator].

* RK4, 1 rad. Its stability interval on the imaginary axis is |lambda dt| < 2 sqrt 2 =
  2.83 and no mode of the model is faster than Omega: 1 rad keeps a factor 2.8 (6.3 steps
  per revolution at Omega). Measured on case K over 600 s: the energy balance errs by
  4.4e-7 per revolution (2 pi / Omega) at Omega dt = 0.8 and 1.3e-5 at 1.6, fifth order.
* Euler, implicitfast, implicit (first order), 0.01 rad. Measured on case K over 600 s:
  the energy balance errs by 3e-4 per revolution at 0.01 and 1.7e-3 at 0.03, and Euler
  diverges (NaN) at 0.1; implicit stays bounded but is 2 % off at 0.01 to 0.1 (it damps
  the gyroscopic terms). A larger step gives answers wrong in the first digit.

Default: Omega dt = DT_DEFAULT_RAD[integrator] (RK4 0.01 rad: energy balance ~1e-13 over
600 s of case K; first order 1e-3 rad: about 2e-5 per revolution in case K, the price of
a first-order method at an affordable step), then shortened so that an integer number of
steps fits in the sampling interval (the samples fall on the analytic engine's time
grid). Case K with the default sampling: 5.82 ms.

The dissipated energy is MuJoCo's activation state (:func:`amaps_mj.damping.add_energy_state`,
added to the builder's spec here), so the energy balance T0 - T = E has the integrator's
order.

Run loop
--------
``mj_step(m, d, nstep=k)`` with k = round(sample_dt / dt) steps per sample runs in
MuJoCo's C loop; after each call the state (time, qpos, qvel, act) is captured with
``mj_getState``. Every ``chunk_s`` of motion the captured rows become columns (numpy,
vectorized; MuJoCo's diagnostics need one mj_forward + mj_subtreeVel per sample on a
scratch MjData) and go to ``on_chunk``. t_s is the step count times dt (MuJoCo's
``data.time`` is the same sum, with rounding). The run ends at the first step at or after
t_end_s. Cost per sample about 6 us beside the steps (7 us per RK4 step for case K):
+3 % over bare mj_step at the default step (benchmarks/bench_mujoco.py).
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import mujoco
import numpy as np

from amaps_mj import damping
from amaps_mj import model_builder as mb
from analytic import diagnostics, discrete_model
from analytic.config import AmapsConfig
from analytic.discrete_model import P_A, P_B, P_BETA, P_C, P_SCALE
from analytic.errors import AmapsError

__all__ = [
    "DT_DEFAULT_RAD",
    "DT_LIMIT_RAD",
    "INTEGRATORS",
    "MODELS",
    "AmapsPhysics",
    "MujocoEngineError",
    "MujocoRun",
    "free_vs_ball",
    "simulate",
]

INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")
MODELS = {"full": "ball", "free": "free"}
"""simulate's model name -> the builder's joint."""

_MJ_INTEGRATOR = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}

DT_LIMIT_RAD = {"RK4": 1.0, "Euler": 0.01, "implicit": 0.01, "implicitfast": 0.01}
"""Largest accepted Omega dt, rad (module docstring: stability for RK4, accuracy for the
first-order integrators)."""

DT_DEFAULT_RAD = {"RK4": 0.01, "Euler": 1e-3, "implicit": 1e-3, "implicitfast": 1e-3}
"""Default Omega dt, rad (module docstring)."""

DEFAULT_CHUNK_S = 120.0
"""Seconds of motion per chunk (one on_chunk call, one progress update)."""

FREE_INITIAL = ("momentum", "rates")

_STATE_SIG = (mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS
              | mujoco.mjtState.mjSTATE_QVEL | mujoco.mjtState.mjSTATE_ACT)


class MujocoEngineError(AmapsError):
    """A MuJoCo run that cannot be done as asked (one-line message)."""


# ------------------------------------------------------------------ formulas (numpy)
@dataclass(frozen=True)
class MassProperties:
    """The compiled model's masses and the spec formulas' parameters, SI."""

    params: np.ndarray
    """analytic.discrete_model.params_vector layout, A, B, C of the compiled bus (full)."""
    bus_mass_kg: float
    bus_com_m: np.ndarray
    """Bus mass centre in bus axes (0 up to rounding: the ring centre)."""
    slug_mass_kg: float
    """0 without a slug."""
    total_mass_kg: float
    centroid_offset_m: float
    """r_c = R sin(beta/2)/(beta/2), 0 without a slug."""
    bus_offdiag_rel: float
    """Largest off-diagonal element of the bus inertia about the ring centre over A."""

    @property
    def beta(self) -> float:
        return float(self.params[P_BETA])

    def rho(self, alpha):
        """System mass centre G relative to the bus origin, body axes, (N, 3)."""
        alpha = np.atleast_1d(np.asarray(alpha, float))
        ang = alpha + 0.5 * self.beta
        k = self.slug_mass_kg * self.centroid_offset_m / self.total_mass_kg
        c = self.bus_mass_kg / self.total_mass_kg * self.bus_com_m
        return np.stack([k * np.cos(ang) + c[0], k * np.sin(ang) + c[1],
                         np.zeros_like(ang) + c[2]], axis=-1)

    def rho_dot(self, alpha, alpha_dot):
        """d rho / dt relative to the bus (slug motion only), body axes, (N, 3)."""
        alpha = np.atleast_1d(np.asarray(alpha, float))
        ang = alpha + 0.5 * self.beta
        k = self.slug_mass_kg * self.centroid_offset_m / self.total_mass_kg * alpha_dot
        return np.stack([-k * np.sin(ang), k * np.cos(ang), np.zeros_like(ang)], axis=-1)

    def rho_max_m(self) -> float:
        return (self.slug_mass_kg * self.centroid_offset_m
                + self.bus_mass_kg * float(np.linalg.norm(self.bus_com_m))) / self.total_mass_kg


def pivot_momentum_energy(p: np.ndarray, w: np.ndarray, alpha, alpha_dot):
    """(h_P (N, 3) body axes, T_P (N,)): spec section 3 ``full``, the pivot held fixed."""
    w = np.atleast_2d(w)
    ix, iy, iz, pxy = discrete_model_slug_terms(alpha, p)
    wx, wy, wz = w[:, 0], w[:, 1], w[:, 2]
    jxx, jyy = p[P_B] + ix, p[P_C] + iy
    sz = wz + alpha_dot
    h = np.stack([jxx * wx - pxy * wy, jyy * wy - pxy * wx, p[P_A] * wz + iz * sz], axis=-1)
    t = 0.5 * (jxx * wx * wx + jyy * wy * wy + p[P_A] * wz * wz + iz * sz * sz) - pxy * wx * wy
    return h, t


def discrete_model_slug_terms(alpha, p: np.ndarray):
    """(Ix, Iy, Iz, Pxy) arrays: the analytic model's thin-ring terms (spec 1)."""
    alpha = np.atleast_1d(np.asarray(alpha, float))
    scale, beta = p[P_SCALE], p[P_BETA]
    s2a, s2ab = np.sin(2.0 * alpha), np.sin(2.0 * (alpha + beta))
    ix = scale * (2.0 * beta - s2ab + s2a)
    iy = scale * (2.0 * beta + s2ab - s2a)
    iz = np.full_like(alpha, 4.0 * scale * beta)
    pxy = scale * (np.cos(2.0 * alpha) - np.cos(2.0 * (alpha + beta)))
    return ix, iy, iz, pxy


def free_momentum_energy(mp: MassProperties, w, alpha, alpha_dot, v_p_body):
    """(L_G (N, 3) body axes, total T (N,)) of the free-flying model (module docstring)."""
    h_p, t_p = pivot_momentum_energy(mp.params, w, alpha, alpha_dot)
    rho = mp.rho(alpha)
    u = np.cross(np.atleast_2d(w), rho) + mp.rho_dot(alpha, alpha_dot)
    m = mp.total_mass_kg
    v = np.atleast_2d(v_p_body)
    h = h_p - m * np.cross(rho, u)
    t = t_p + m * np.einsum("ij,ij->i", v, u) + 0.5 * m * np.einsum("ij,ij->i", v, v)
    return h, t


def _rotate_to_body(q: np.ndarray, v_world: np.ndarray) -> np.ndarray:
    """R(q)^T v for quaternions (N, 4) (w, x, y, z, body to world) and vectors (N, 3)."""
    from analytic.quaternion import quat_to_matrix

    return np.einsum("nji,nj->ni", quat_to_matrix(q), v_world)


def _rotate_to_world(q: np.ndarray, v_body: np.ndarray) -> np.ndarray:
    from analytic.quaternion import quat_to_matrix

    return np.einsum("nij,nj->ni", quat_to_matrix(q), v_body)


# ------------------------------------------------------------------------ the wrapper
class AmapsPhysics:
    """One AMAPS MuJoCo model and its data, with named access to the state.

    Args:
        cfg: the configuration (its A, B, C are used in ``inertia="paper"``).
        joint: "ball" or "free" (the builder's joints).
        inertia: "paper" or "geometry".
        slug: False for the rigid bus alone (no hinge, no damping, no energy state).
        integrator: one of :data:`INTEGRATORS`.
        dt_s: the time step, s (None: the default rule, module docstring); refused above
            the limit.
        sample_dt_s: used only by the default rule (an integer number of steps per sample).
        free_initial: "momentum" or "rates" (module docstring); free joint only.
    """

    def __init__(self, cfg: AmapsConfig, joint: str = "ball", inertia: str = "paper",
                 slug: bool = True, integrator: str = "RK4", dt_s: float | None = None,
                 sample_dt_s: float | None = None, free_initial: str = "momentum"):
        if integrator not in INTEGRATORS:
            raise MujocoEngineError(f"unknown integrator {integrator!r}; choose one of "
                                    f"{', '.join(INTEGRATORS)}")
        if free_initial not in FREE_INITIAL:
            raise MujocoEngineError(f"free_initial must be one of {', '.join(FREE_INITIAL)}")
        self.integrator = integrator
        self.joint = joint
        self.inertia = inertia
        self.has_slug = bool(slug)
        self.free_initial = free_initial
        # Gyrostat rotor (issue 7): only when h_r != 0, so the plain model is unchanged.
        self.has_rotor = cfg.rotor_momentum_kg_m2_s != 0.0
        spec = mb.build_spec(cfg, joint=joint, inertia=inertia, slug=slug,
                             rotor=self.has_rotor)
        if slug and not any(a.name == damping.ENERGY_ACTUATOR for a in spec.actuators):
            damping.add_energy_state(spec, joint=mb.SLUG_JOINT)
        spec.option.gravity = [0.0, 0.0, 0.0]
        spec.option.integrator = _MJ_INTEGRATOR[integrator]
        spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        self.layout = mb.state_layout(self.model)
        self._rotor_dof = (int(self.model.joint(mb.ROTOR_JOINT).dofadr[0])
                           if self.has_rotor else None)
        self.rotor_axial_kg_m2 = mb.rotor_inertia(cfg)[1] if self.has_rotor else 0.0
        self._bus = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, mb.BUS_BODY)
        self.cfg_input = cfg
        self.mass = self._mass_properties(cfg)
        p = self.mass.params
        self.cfg = cfg.replace(A_kg_m2=float(p[P_A]), B_kg_m2=float(p[P_B]),
                               C_kg_m2=float(p[P_C]))
        self._act = (int(self.model.actuator_actadr[self.model.actuator(
            damping.ENERGY_ACTUATOR).id]) if slug else None)
        self.set_initial_state()
        self.rate_bound = self._rate_bound()
        self.dt_limit_s = DT_LIMIT_RAD[integrator] / self.rate_bound
        if dt_s is None:
            dt_s = self.default_dt(sample_dt_s)
        dt_s = float(dt_s)
        if not (dt_s > 0.0 and math.isfinite(dt_s)):
            raise MujocoEngineError(f"--dt must be positive, got {dt_s!r} s")
        if dt_s > self.dt_limit_s * (1.0 + 1e-12):
            raise MujocoEngineError(
                f"--dt {dt_s:g} s is too large for this spin: {integrator} needs "
                f"Omega dt <= {DT_LIMIT_RAD[integrator]:g} rad with Omega = "
                f"{self.rate_bound:.4g} rad/s (the largest rate the initial energy allows), "
                f"i.e. dt <= {self.dt_limit_s:.4g} s ("
                + ("RK4 is stable for Omega dt < 2.83; 1 rad keeps a margin of 2.8"
                   if integrator == "RK4" else
                   "a first-order integrator's energy error reaches 1e-3 per revolution "
                   "near 0.03 rad, and Euler diverges at 0.1 rad")
                + "); give a smaller --dt or omit it for the default")
        self.model.opt.timestep = dt_s

    # ----------------------------------------------------------------- construction
    def _mass_properties(self, cfg: AmapsConfig) -> MassProperties:
        m = self.model
        b = self._bus
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, m.body_iquat[b])
        rot = rot.reshape(3, 3)
        c = np.array(m.body_ipos[b], float)
        mass = float(m.body_mass[b])
        i_p = rot @ np.diag(m.body_inertia[b]) @ rot.T + mass * (c @ c * np.eye(3)
                                                                  - np.outer(c, c))
        off = max(abs(i_p[0, 1]), abs(i_p[0, 2]), abs(i_p[1, 2])) / i_p[2, 2]
        p = discrete_model.params_vector(cfg, "full").copy()
        p[P_A], p[P_B], p[P_C] = i_p[2, 2], i_p[0, 0], i_p[1, 1]
        if self.has_rotor:  # the rotor's transverse moments belong to B and C (builder)
            r = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, mb.ROTOR_BODY)
            p[P_B] += float(m.body_inertia[r][0])
            p[P_C] += float(m.body_inertia[r][1])
        if self.has_slug:
            ms = float(m.body_mass[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY,
                                                     mb.SLUG_BODY)])
            rc = cfg.slug_centroid_offset_m
        else:
            ms, rc = 0.0, 0.0
            p[P_SCALE] = 0.0
            p[discrete_model.P_K] = 0.0
        return MassProperties(params=p, bus_mass_kg=mass, bus_com_m=c, slug_mass_kg=ms,
                              total_mass_kg=float(m.body_subtreemass[b]),
                              centroid_offset_m=rc, bus_offdiag_rel=float(off))

    def _rate_bound(self) -> float:
        p = self.mass.params
        a, iz = p[P_A], 4.0 * p[P_SCALE] * p[P_BETA]
        lam = p[P_C]
        if iz > 0.0:
            lam = min(lam, 0.5 * ((a + 2.0 * iz) - math.sqrt(a * a + 4.0 * iz * iz)))
        if self.joint == "free":
            lam -= self.mass.total_mass_kg * self.mass.rho_max_m() ** 2
        return math.sqrt(2.0 * self.kinetic_energy / lam)

    def default_dt(self, sample_dt_s: float | None = None) -> float:
        """The default step, s: Omega dt = DT_DEFAULT_RAD, an integer divisor of sample_dt."""
        dt = DT_DEFAULT_RAD[self.integrator] / self.rate_bound
        if sample_dt_s is not None and sample_dt_s > 0.0:
            dt = sample_dt_s / math.ceil(sample_dt_s / dt * (1.0 - 1e-12))
        return dt

    @contextlib.contextmanager
    def damping(self, native: bool = True) -> Iterator[damping.BlasiusDamping | None]:
        """The Blasius callback for this model (a no-op without a slug)."""
        if not self.has_slug:
            yield None
            return
        with damping.blasius_damping(self.model, self.cfg.blasius_K, dof=mb.SLUG_JOINT,
                                     energy_act=damping.ENERGY_ACTUATOR,
                                     native=native) as handle:
            yield handle

    # ---------------------------------------------------------------- initial state
    def set_initial_state(self, y0: np.ndarray | None = None) -> None:
        """Set time 0 and the analytic engine's initial state (module docstring).

        ``y0``: an analytic ``full`` state (10,) of the effective configuration; default
        :func:`analytic.discrete_model.initial_state`.
        """
        mujoco.mj_resetData(self.model, self.data)
        p = self.mass.params
        y = discrete_model.initial_state(self.cfg, "full") if y0 is None else np.asarray(y0)
        if self.has_slug:
            w, adot = discrete_model.body_rates(y, p)
        else:  # rigid bus: h = diag(B, C, A) w
            w, adot = y[discrete_model.IDX_H] / np.array([p[P_B], p[P_C], p[P_A]]), 0.0
        q = y[discrete_model.IDX_Q] / np.linalg.norm(y[discrete_model.IDX_Q])
        alpha = float(y[discrete_model.IDX_ALPHA]) if self.has_slug else 0.0
        if self.joint == "free":
            mp = self.mass
            rho = mp.rho(alpha)[0]
            rdot = mp.rho_dot(alpha, adot)[0]
            if self.free_initial == "momentum":
                h0 = y[discrete_model.IDX_H]
                h_p0, _ = pivot_momentum_energy(p, np.zeros(3), alpha, adot)
                b = h_p0[0] - mp.total_mass_kg * np.cross(rho, rdot)
                j_p = discrete_model.inertia_matrix(alpha, p)
                j_g = j_p - mp.total_mass_kg * (rho @ rho * np.eye(3) - np.outer(rho, rho))
                w = np.linalg.solve(j_g, h0 - b)
            u = np.cross(w, rho) + rdot
            self.bus_pos = -_rotate_to_world(q[None], rho[None])[0]
            self.bus_vel = -_rotate_to_world(q[None], u[None])[0]
        self.bus_quat = q
        self.bus_omega = w
        if self.has_rotor:  # rotor axial momentum J_r (wz + Omega) = h_r
            self.data.qvel[self._rotor_dof] = (self.cfg.rotor_momentum_kg_m2_s
                                               / self.rotor_axial_kg_m2 - w[2])
        if self.has_slug:
            self.alpha = alpha
            self.alpha_dot = adot
            self.data.act[self._act] = 0.0
        mujoco.mj_forward(self.model, self.data)

    # ------------------------------------------------------------- named state access
    @property
    def dt(self) -> float:
        return float(self.model.opt.timestep)

    @property
    def time(self) -> float:
        return float(self.data.time)

    @property
    def bus_quat(self) -> np.ndarray:
        """Bus attitude quaternion (w, x, y, z), bus to world."""
        return self.data.qpos[self.layout.bus_quat].copy()

    @bus_quat.setter
    def bus_quat(self, q) -> None:
        self.data.qpos[self.layout.bus_quat] = q

    @property
    def bus_omega(self) -> np.ndarray:
        """Bus angular velocity in bus axes, rad/s (the body rates w)."""
        return self.data.qvel[self.layout.bus_omega].copy()

    @bus_omega.setter
    def bus_omega(self, w) -> None:
        self.data.qvel[self.layout.bus_omega] = w

    @property
    def bus_pos(self) -> np.ndarray:
        """Bus origin (the ring centre) in world, m: 0 for the ball joint."""
        if self.layout.bus_pos is None:
            return np.zeros(3)
        return self.data.qpos[self.layout.bus_pos].copy()

    @bus_pos.setter
    def bus_pos(self, x) -> None:
        self.data.qpos[self.layout.bus_pos] = x

    @property
    def bus_vel(self) -> np.ndarray:
        """Velocity of the bus origin in world axes, m/s: 0 for the ball joint."""
        if self.layout.bus_vel is None:
            return np.zeros(3)
        return self.data.qvel[self.layout.bus_vel].copy()

    @bus_vel.setter
    def bus_vel(self, v) -> None:
        self.data.qvel[self.layout.bus_vel] = v

    @property
    def alpha(self) -> float:
        """Slug trailing-edge angle from bus x (the hinge angle), rad."""
        return float(self.data.qpos[self.layout.alpha]) if self.has_slug else 0.0

    @alpha.setter
    def alpha(self, a) -> None:
        self.data.qpos[self.layout.alpha] = a

    @property
    def alpha_dot(self) -> float:
        """Slug rate relative to the ring, rad/s."""
        return float(self.data.qvel[self.layout.alpha_dot]) if self.has_slug else 0.0

    @alpha_dot.setter
    def alpha_dot(self, a) -> None:
        self.data.qvel[self.layout.alpha_dot] = a

    @property
    def energy_dissipated(self) -> float:
        """Dissipated energy E (J): the energy actuator's activation (0 without a slug)."""
        return float(self.data.act[self._act]) if self.has_slug else 0.0

    def _formula(self, q, w, alpha, adot, v_world, rotor_rate=None):
        if self.joint == "free":
            h, t = free_momentum_energy(self.mass, w, alpha, adot,
                                        _rotate_to_body(q, v_world))
        else:
            h, t = pivot_momentum_energy(self.mass.params, w, alpha, adot)
        if self.has_rotor:  # + the rotor's axial momentum; T excludes its axial energy
            h[:, 2] += self.rotor_axial_kg_m2 * (np.atleast_2d(w)[:, 2] + rotor_rate)
        return h, t

    def _rotor_rate(self):
        return float(self.data.qvel[self._rotor_dof]) if self.has_rotor else None

    @property
    def angular_momentum(self) -> np.ndarray:
        """Conserved angular momentum in bus axes, formula (ball: about the pivot; free:
        about the system mass centre), kg m^2/s."""
        h, _ = self._formula(self.bus_quat[None], self.bus_omega[None], self.alpha,
                             self.alpha_dot, self.bus_vel[None], self._rotor_rate())
        return h[0]

    @property
    def kinetic_energy(self) -> float:
        """Kinetic energy T, J, formula (free: including translation)."""
        _, t = self._formula(self.bus_quat[None], self.bus_omega[None], self.alpha,
                             self.alpha_dot, self.bus_vel[None], self._rotor_rate())
        return float(t[0])

    def mujoco_diagnostics(self, data: mujoco.MjData | None = None) -> dict:
        """MuJoCo's own momentum (world and bus axes), kinetic energy and mass centre.

        Runs ``mj_forward`` and ``mj_subtreeVel`` on ``data`` (default: this physics' data;
        harmless: the next step recomputes everything from qpos, qvel, act).
        """
        d = self.data if data is None else data
        m, b = self.model, self._bus
        mujoco.mj_forward(m, d)
        mujoco.mj_subtreeVel(m, d)
        com = d.subtree_com[b].copy()
        l_world = d.subtree_angmom[b].copy()
        if self.joint == "ball":
            l_world += np.cross(com, m.body_subtreemass[b] * d.subtree_linvel[b])
        q = d.qpos[self.layout.bus_quat]
        return {"h_world": l_world, "h_body": _rotate_to_body(q[None], l_world[None])[0],
                "T": float(d.energy[1]), "com": com}

    # ---------------------------------------------------------------------- running
    def state_vector(self) -> np.ndarray:
        """(time, qpos, qvel, act) of the data, as mj_getState writes it."""
        out = np.empty(mujoco.mj_stateSize(self.model, _STATE_SIG))
        mujoco.mj_getState(self.model, self.data, out, _STATE_SIG)
        return out

    def step(self, nstep: int = 1) -> None:
        """nstep steps in MuJoCo's own C loop."""
        mujoco.mj_step(self.model, self.data, nstep=int(nstep))

    def run(self, t_end_s: float, sample_every: int, chunk_s: float = DEFAULT_CHUNK_S,
            on_chunk: Callable[[dict], bool | None] | None = None,
            diagnostics_columns: bool = True) -> SampledRun:
        """Step from the current state (time 0) for t_end_s, sampling every sample_every steps.

        Call inside :meth:`damping`. on_chunk(columns) gets the t = 0 sample first, then
        each chunk; True stops. KeyboardInterrupt stops too, keeping the samples so far.
        """
        m, d = self.model, self.data
        dt = self.dt
        k = max(1, int(sample_every))
        n_steps_total = max(1, math.ceil(t_end_s / dt * (1.0 - 1e-12)))
        per_chunk = max(1, round(chunk_s / (k * dt)))
        size = mujoco.mj_stateSize(m, _STATE_SIG)
        first = self.state_vector()[None]
        blocks = [first]
        blocks_t = [np.zeros(1)]
        cols = [self.columns(blocks_t[0], first, diagnostics_columns)]
        if on_chunk is not None:
            on_chunk(cols[0])
        steps = 0
        interrupted = False
        stop = False
        wall0 = time.perf_counter()
        buf = np.empty((per_chunk, size))
        while steps < n_steps_total and not stop:
            n = 0
            idx = []
            try:
                while n < per_chunk and steps < n_steps_total:
                    s = min(k, n_steps_total - steps)
                    mujoco.mj_step(m, d, nstep=s)
                    steps += s
                    mujoco.mj_getState(m, d, buf[n], _STATE_SIG)
                    idx.append(steps)
                    n += 1
            except KeyboardInterrupt:
                interrupted = True
            if n:
                rows = buf[:n].copy()
                t = np.asarray(idx, float) * dt
                c = self.columns(t, rows, diagnostics_columns)
                blocks.append(rows)
                blocks_t.append(t)
                cols.append(c)
                try:
                    if on_chunk is not None and on_chunk(c):
                        stop = True
                except KeyboardInterrupt:
                    interrupted = True
            if interrupted:
                break
        wall = time.perf_counter() - wall0
        columns = {key: np.concatenate([c[key] for c in cols]) for key in cols[0]}
        return SampledRun(columns=columns, states=np.concatenate(blocks), steps=steps,
                          wall_s=wall, interrupted=interrupted)

    def split_states(self, rows: np.ndarray) -> dict:
        """Named views of (N, state size) rows from mj_getState(_STATE_SIG)."""
        nq, nv = self.model.nq, self.model.nv
        qpos = rows[:, 1:1 + nq]
        qvel = rows[:, 1 + nq:1 + nq + nv]
        act = rows[:, 1 + nq + nv:]
        lay = self.layout
        n = rows.shape[0]
        out = {"time": rows[:, 0], "q": qpos[:, lay.bus_quat], "w": qvel[:, lay.bus_omega],
               "pos": qpos[:, lay.bus_pos] if lay.bus_pos is not None else np.zeros((n, 3)),
               "vel": qvel[:, lay.bus_vel] if lay.bus_vel is not None else np.zeros((n, 3))}
        if self.has_slug:
            out.update(alpha=qpos[:, lay.alpha], alpha_dot=qvel[:, lay.alpha_dot],
                       e_diss=act[:, self._act])
        else:
            out.update(alpha=np.zeros(n), alpha_dot=np.zeros(n), e_diss=np.zeros(n))
        out["rotor_rate"] = qvel[:, self._rotor_dof] if self.has_rotor else None
        return out

    def columns(self, t: np.ndarray, rows: np.ndarray, with_mujoco: bool = True) -> dict:
        """Sample columns (keys of analytic.integrate.sample_columns, plus mj_* and, for
        free, com_*/bus_*) for states ``rows`` at times ``t``."""
        s = self.split_states(rows)
        q, w, alpha, adot = s["q"], s["w"], s["alpha"], s["alpha_dot"]
        h, energy = self._formula(q, w, alpha, adot, s["vel"], s["rotor_rate"])
        cols = {
            "t_s": np.asarray(t, float),
            "theta_rad": diagnostics.nutation_angle(h),
            "T_J": energy,
            "e_diss_J": s["e_diss"].copy(),
            "alpha_rad": alpha.copy(),
            "alpha_dot_rad_s": adot.copy(),
            "wx_rad_s": w[:, 0].copy(), "wy_rad_s": w[:, 1].copy(), "wz_rad_s": w[:, 2].copy(),
            "hx_kg_m2_s": h[:, 0].copy(), "hy_kg_m2_s": h[:, 1].copy(),
            "hz_kg_m2_s": h[:, 2].copy(),
            "h_mag_kg_m2_s": np.linalg.norm(h, axis=1),
            "reynolds": self.cfg.reynolds(adot) if self.has_slug else np.zeros_like(adot),
            "qw": q[:, 0].copy(), "qx": q[:, 1].copy(), "qy": q[:, 2].copy(),
            "qz": q[:, 3].copy(),
        }
        if not with_mujoco:
            return cols
        mj_h, mj_t, com = self._mujoco_columns(rows)
        if self.has_rotor:  # MuJoCo's T includes the rotor's constant axial energy
            mj_t = mj_t - 0.5 * self.rotor_axial_kg_m2 * (w[:, 2] + s["rotor_rate"]) ** 2
        cols.update({"mj_hx_kg_m2_s": mj_h[:, 0], "mj_hy_kg_m2_s": mj_h[:, 1],
                     "mj_hz_kg_m2_s": mj_h[:, 2], "mj_T_J": mj_t})
        if self.joint == "free":
            pos = s["pos"]
            cols.update({"com_x_m": com[:, 0], "com_y_m": com[:, 1], "com_z_m": com[:, 2],
                         "bus_x_m": pos[:, 0].copy(), "bus_y_m": pos[:, 1].copy(),
                         "bus_z_m": pos[:, 2].copy()})
        return cols

    def _mujoco_columns(self, rows: np.ndarray):
        """MuJoCo's own momentum (bus axes), kinetic energy and mass centre per state row.

        The same quantities as :meth:`mujoco_diagnostics`, with the per-sample Python kept
        to the MuJoCo calls and row copies (the rotations are done once, vectorized).
        """
        m, sd, b = self.model, self._scratch, self._bus
        n = rows.shape[0]
        angmom = np.empty((n, 3))
        com = np.empty((n, 3))
        linvel = np.empty((n, 3))
        mj_t = np.empty(n)
        # Views bound once (MjData arrays never move); the loop is MuJoCo calls and copies.
        s_angmom, s_com, s_linvel, s_energy = (sd.subtree_angmom, sd.subtree_com,
                                               sd.subtree_linvel, sd.energy)
        set_state, forward, subtree_vel = mujoco.mj_setState, mujoco.mj_forward, \
            mujoco.mj_subtreeVel
        for i in range(n):
            set_state(m, sd, rows[i], _STATE_SIG)
            forward(m, sd)
            subtree_vel(m, sd)
            angmom[i] = s_angmom[b]
            com[i] = s_com[b]
            linvel[i] = s_linvel[b]
            mj_t[i] = s_energy[1]
        if self.joint == "ball":
            angmom += np.cross(com, float(m.body_subtreemass[b]) * linvel)
        q = rows[:, 1:1 + m.nq][:, self.layout.bus_quat]
        return _rotate_to_body(q, angmom), mj_t, com


@dataclass
class SampledRun:
    """Raw result of :meth:`AmapsPhysics.run`."""

    columns: dict[str, np.ndarray]
    states: np.ndarray
    steps: int
    wall_s: float
    interrupted: bool


# --------------------------------------------------------------------------- simulate
@dataclass
class MujocoRun:
    """A finished MuJoCo run (what ``simulate --engine mujoco`` reports)."""

    cfg: AmapsConfig
    """The effective configuration (A, B, C of the compiled bus)."""
    model: str
    integrator: str
    dt_s: float
    columns: dict[str, np.ndarray]
    steps: int
    wall_s: float
    interrupted: bool = False
    extra_summary: dict = field(default_factory=dict)

    @property
    def t(self) -> np.ndarray:
        return self.columns["t_s"]

    def h_body(self) -> np.ndarray:
        c = self.columns
        return np.column_stack([c["hx_kg_m2_s"], c["hy_kg_m2_s"], c["hz_kg_m2_s"]])

    @property
    def y(self) -> np.ndarray:
        """The samples in the analytic state layout (h, alpha, p_alpha, e_diss, q)."""
        c = self.columns
        iz = self.cfg.slug_Iz_kg_m2
        return np.column_stack([self.h_body(), c["alpha_rad"],
                                iz * (c["wz_rad_s"] + c["alpha_dot_rad_s"]), c["e_diss_J"],
                                c["qw"], c["qx"], c["qy"], c["qz"]])

    def summary(self) -> dict:
        """analytic.diagnostics.summarize of the columns (the analytic engine's keys).

        T_final is the effective configuration's |h|^2 / (2 (A + Iz)); for ``free`` the
        final spin is about the system mass centre, whose inertia is smaller by M |rho|^2
        (7 kg m^2 of 10168 in case K), which the energy_lost_fraction ignores.
        """
        c = self.columns
        return diagnostics.summarize(c["t_s"], self.h_body(), c["T_J"], c["e_diss_J"],
                                     c["alpha_dot_rad_s"], c["reynolds"],
                                     self.cfg.energy_final_J)


def mujoco_side_summary(physics: AmapsPhysics, c: dict) -> dict:
    """MuJoCo-side diagnostics of sampled columns (the extra_summary entries)."""
    h = np.column_stack([c["hx_kg_m2_s"], c["hy_kg_m2_s"], c["hz_kg_m2_s"]])
    out = {"dt_rate_bound_rad_s": physics.rate_bound,
           "dt_times_rate_bound_rad": physics.dt * physics.rate_bound,
           "dt_limit_s": physics.dt_limit_s,
           "dt_rule": (f"Omega dt <= {DT_LIMIT_RAD[physics.integrator]:g} rad "
                       f"(default {DT_DEFAULT_RAD[physics.integrator]:g} rad), Omega = "
                       "sqrt(2 T0 / lambda_min) bounds the body and slug rates"),
           "bus_moments_kg_m2": {"A": physics.cfg.A_kg_m2, "B": physics.cfg.B_kg_m2,
                                 "C": physics.cfg.C_kg_m2},
           "bus_inertia_offdiag_rel": physics.mass.bus_offdiag_rel}
    if "mj_T_J" in c:
        mj_h = np.column_stack([c["mj_hx_kg_m2_s"], c["mj_hy_kg_m2_s"], c["mj_hz_kg_m2_s"]])
        h0 = float(np.linalg.norm(h[0]))
        mj_mag = np.linalg.norm(mj_h, axis=1)
        t0 = float(c["T_J"][0])
        out.update({
            "mj_h_vs_formula_max_rel": float(np.max(np.linalg.norm(mj_h - h, axis=1)) / h0),
            "mj_h_drift_rel": float(np.max(np.abs(mj_mag - mj_mag[0])) / mj_mag[0]),
            "mj_T_vs_formula_max_rel": float(np.max(np.abs(c["mj_T_J"] - c["T_J"])) / t0),
            "mj_energy_balance_rel": float(np.max(np.abs(
                c["mj_T_J"] + c["e_diss_J"] - c["mj_T_J"][0])) / t0),
        })
    if "com_x_m" in c:
        com = np.column_stack([c["com_x_m"], c["com_y_m"], c["com_z_m"]])
        bus = np.column_stack([c["bus_x_m"], c["bus_y_m"], c["bus_z_m"]])
        out.update({"com_excursion_max_m": float(np.max(np.linalg.norm(com, axis=1))),
                    "bus_translation_max_m": float(np.max(np.linalg.norm(bus - bus[0],
                                                                         axis=1))),
                    "bus_offset_max_m": float(np.max(np.linalg.norm(bus, axis=1)))})
    return out


def simulate(cfg: AmapsConfig, model: str = "full", integrator: str = "RK4",
             dt_s: float | None = None, inertia: str = "paper", t_end_s: float = 1800.0,
             sample_dt_s: float | None = None,
             on_chunk: Callable[[dict], bool | None] | None = None,
             chunk_s: float = DEFAULT_CHUNK_S, free_initial: str = "momentum",
             native: bool = True) -> MujocoRun:
    """Run the MuJoCo model ``full`` (ball) or ``free`` from the analytic initial state.

    Samples every round(sample_dt_s / dt) steps (default sample_dt: 1/20 of the spin
    period, as the analytic engine); ``on_chunk(columns)`` as in
    :func:`analytic.integrate.integrate` (True stops; Ctrl-C keeps the samples).
    """
    from analytic.integrate import default_sample_dt

    if model not in MODELS:
        raise MujocoEngineError(f"unknown MuJoCo model {model!r}; choose one of "
                                f"{', '.join(MODELS)}")
    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise MujocoEngineError(f"run length must be positive, got {t_end_s!r} s")
    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else float(sample_dt_s)
    if not sample_dt > 0.0:
        raise MujocoEngineError(f"sample interval must be positive, got {sample_dt!r} s")
    physics = AmapsPhysics(cfg, joint=MODELS[model], inertia=inertia, integrator=integrator,
                           dt_s=dt_s, sample_dt_s=sample_dt, free_initial=free_initial)
    every = max(1, round(sample_dt / physics.dt))
    with physics.damping(native=native):
        raw = physics.run(t_end_s, every, chunk_s=chunk_s, on_chunk=on_chunk)
    extra = mujoco_side_summary(physics, raw.columns)
    extra.update({"sample_dt_effective_s": every * physics.dt,
                  "native_callback": bool(native),
                  "steps_per_wall_s": raw.steps / raw.wall_s if raw.wall_s > 0 else None,
                  "initial_state_mujoco": _initial_note(physics)})
    return MujocoRun(cfg=physics.cfg, model=model, integrator=integrator, dt_s=physics.dt,
                     columns=raw.columns, steps=raw.steps, wall_s=raw.wall_s,
                     interrupted=raw.interrupted, extra_summary=extra)


def _initial_note(physics: AmapsPhysics) -> str:
    base = ("qpos/qvel from analytic.discrete_model.initial_state(full) of the compiled bus "
            "moments: bus quaternion and alpha from the state, ")
    if physics.joint == "ball":
        return base + "bus rates and alpha-dot from body_rates(); bus pinned at the origin"
    how = ("bus rates solved so that the angular momentum about the system mass centre "
           "equals h(0)" if physics.free_initial == "momentum"
           else "bus rates from body_rates() (the ball model's)")
    return base + how + "; system mass centre at rest at the world origin"


# ------------------------------------------------------------------------ free vs ball
def free_vs_ball(cfg: AmapsConfig, t_end_s: float, dt_s: float | None = None,
                 sample_dt_s: float | None = None, integrator: str = "RK4",
                 free_initial: str = "momentum",
                 checkpoints_s: tuple[float, ...] = (60.0, 300.0, 600.0, 900.0)) -> dict:
    """Run ``full`` and ``free`` side by side and report how much they differ.

    Returns maxima of |T_free - T_ball| / T0, |theta_free - theta_ball| (deg) and
    |alpha_free - alpha_ball| (rad) over the whole run and before the earlier of the two
    first separatrix crossings (after it the phases part), the energy lost fraction of
    each at the end, the first separatrix crossing of each, and the free model's
    mass-centre excursion and bus translation. A physical effect the paper ignores:
    reported, not asserted away. Both runs use the same step (the ball model's default
    unless dt_s is given). ``at_checkpoints``: T_free - T_ball (relative to T0) and
    theta_free - theta_ball (deg) at the sample nearest each checkpoint time.

    Conditioning (case K, RK4): the free model's first crossing time is ill-conditioned.
    Step halving leaves theta converged to 5e-10 rad up to 600 s, but the differences grow
    to 2e-3 rad by 900 s, and the crossing time moves between 1069 and 1100 s as dt goes
    from 6.25 to 1.56 ms (the ball model: 1124.04 to 1124.09 s). Compare the checkpoints
    and end statistics, not the free model's crossing time.
    """
    from analytic.integrate import default_sample_dt

    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else sample_dt_s
    ball = simulate(cfg, "full", integrator, dt_s, t_end_s=t_end_s, sample_dt_s=sample_dt)
    free = simulate(cfg, "free", integrator, ball.dt_s if dt_s is None else dt_s,
                    t_end_s=t_end_s, sample_dt_s=sample_dt, free_initial=free_initial)
    cb, cf = ball.columns, free.columns
    n = min(cb["t_s"].size, cf["t_s"].size)
    sb, sf = ball.summary(), free.summary()
    t0 = float(cb["T_J"][0])
    seps = [x for x in (sb["separatrix_time_s"], sf["separatrix_time_s"]) if x is not None]
    t_cut = min(seps) if seps else math.inf
    pre = cb["t_s"][:n] < t_cut

    def diffs(mask):
        return {
            "T_diff_max_rel": float(np.max(np.abs(cf["T_J"][:n][mask] - cb["T_J"][:n][mask]))
                                    / t0),
            "theta_diff_max_deg": float(np.degrees(np.max(np.abs(
                cf["theta_rad"][:n][mask] - cb["theta_rad"][:n][mask])))),
            "alpha_diff_max_rad": float(np.max(np.abs(cf["alpha_rad"][:n][mask]
                                                      - cb["alpha_rad"][:n][mask]))),
        }

    return {
        "t_end_s": float(cb["t_s"][n - 1]),
        "dt_s": ball.dt_s,
        "free_initial": free_initial,
        "T0_ball_J": t0,
        "T0_free_J": float(cf["T_J"][0]),
        "at_checkpoints": {
            f"{tc:g}": {"T_diff_rel": float((cf["T_J"][i] - cb["T_J"][i]) / t0),
                        "theta_diff_deg": float(np.degrees(cf["theta_rad"][i]
                                                           - cb["theta_rad"][i]))}
            for tc in checkpoints_s if tc <= cb["t_s"][n - 1]
            for i in [int(np.argmin(np.abs(cb["t_s"][:n] - tc)))]},
        "whole_run": diffs(np.ones(n, bool)),
        "before_first_crossing": diffs(pre),
        "energy_lost_fraction_ball": sb["energy_lost_fraction"],
        "energy_lost_fraction_free": sf["energy_lost_fraction"],
        "separatrix_time_ball_s": sb["separatrix_time_s"],
        "separatrix_time_free_s": sf["separatrix_time_s"],
        "h_drift_rel_free": sf["h_drift_rel"],
        "energy_balance_rel_free": sf["energy_balance_rel"],
        "com_excursion_max_m": free.extra_summary["com_excursion_max_m"],
        "bus_translation_max_m": free.extra_summary["bus_translation_max_m"],
        "bus_offset_max_m": free.extra_summary["bus_offset_max_m"],
    }

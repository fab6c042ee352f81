"""A thin named wrapper of one AMAPS MuJoCo model and its data (:class:`AmapsPhysics`).

In the style of dm_control's ``mujoco/engine.py``: the bus quaternion, body rates, slug
angle and rate, the dissipated energy, the angular momentum and the kinetic energy are
properties; no index arithmetic outside this class (the layout comes from
:func:`amaps_mj.model_builder.state_layout`). The model is built by
:mod:`amaps_mj.model_builder` or read from a committed ``mjcf/*.xml`` file
(:meth:`AmapsPhysics.from_xml_path`). The run loop is the MuJoCo engine's
(:mod:`amaps_mj.engines.mujoco_c`), the step-size rule :mod:`amaps_mj.step_size`.

Joints
------
``ball``: the bus on a ball joint at the ring centre (the world origin). It obeys the
analytic ``full`` model exactly (docs/model.md). ``free``: the bus on a free joint.

Initial state (the analytic engine's, docs/model.md)
----------------------------------------------------
From :func:`analytic.discrete_model.initial_state` (``full`` fidelity) of the *effective*
configuration: the configuration with A, B, C replaced by the moments of the compiled bus
about the ring centre (equal to the configuration's in ``--inertia paper``; the
geometry's in ``--inertia geometry``, so that H = C w0 holds with the C that is simulated).
Bus quaternion and slug angle from the state, bus rates and alpha-dot from
:func:`analytic.discrete_model.body_rates`. So H = C w0 along world Z, body z tilted
theta0 from H, slug at alpha0 at rest relative to the ring.

``free``: the system mass centre G is put at the world origin and at rest (bus origin at
-R rho, bus origin velocity -R u, with rho, u of :mod:`amaps_mj.free_flight`). With
``free_initial="momentum"`` (default) the bus rates are solved from L_G(0) = h(0), so the
angular momentum about G (the conserved one in free flight) is the analytic H = C w0 along
world Z; with ``"rates"`` the bus rates are the ball model's and L_G(0) differs from h(0)
by M rho x (w x rho) (about M|rho|^2 / C, 3e-3 in case K).

Columns (:data:`analytic.run.COLUMNS`, SI)
------------------------------------------
Computed from MuJoCo's state (qpos, qvel, act) with the analytic model's formulas:
w = qvel[bus rates], alpha, alpha-dot = hinge qpos, qvel, e_diss = act[energy];
``ball``: h, T = :func:`analytic.discrete_model.pivot_momentum_energy` (momentum about the
fixed pivot); ``free``: the momentum about the system mass centre and the total kinetic
energy (:func:`amaps_mj.free_flight.free_momentum_energy`).

Beside them, MuJoCo's own diagnostics (the ``mj_diagnostics`` group of
:data:`analytic.run.OPTIONAL_COLUMNS`), from a scratch MjData set to the sample's state,
after ``mj_forward`` and ``mj_subtreeVel``: ``mj_h*`` the angular momentum in body axes
(ball: ``subtree_angmom`` + r_com x (M v_com), about the pivot; free: ``subtree_angmom``,
about G), ``mj_T_J`` the energy flag's kinetic energy. Free adds the ``free_flight`` group
(``com_*_m``, MuJoCo's system mass centre, and ``bus_*_m``, the bus origin, world).

The dissipated energy is MuJoCo's activation state (:func:`amaps_mj.damping.add_energy_state`,
added to the spec here), so the energy balance T0 - T = E has the integrator's order.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import mujoco
import numpy as np

from amaps_mj import damping, step_size
from amaps_mj import model_builder as mb
from amaps_mj.free_flight import (
    MassProperties,
    free_initial_state,
    free_momentum_energy,
    rotate_to_body,
)
from amaps_mj.step_size import INTEGRATORS
from analytic import diagnostics, discrete_model
from analytic.config import AmapsConfig
from analytic.discrete_model import P_A, P_B, P_BETA, P_C, P_SCALE, pivot_momentum_energy
from analytic.errors import AmapsError

__all__ = ["FREE_INITIAL", "INTEGRATORS", "STATE_SIG", "AmapsPhysics", "MujocoEngineError",
           "make_physics"]

FREE_INITIAL = ("momentum", "rates")

_MJ_INTEGRATOR = {
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}

STATE_SIG = (mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS
             | mujoco.mjtState.mjSTATE_QVEL | mujoco.mjtState.mjSTATE_ACT)
"""The state one sample row holds: (time, qpos, qvel, act), as mj_getState writes it."""


class MujocoEngineError(AmapsError):
    """A MuJoCo run that cannot be done as asked (one-line message)."""


# ------------------------------------------------------------------------ the wrapper
class AmapsPhysics:
    """One AMAPS MuJoCo model and its data, with named access to the state.

    Args:
        cfg: the configuration (its A, B, C are used in ``inertia="paper"``).
        joint: "ball" or "free" (the builder's joints).
        inertia: "paper" or "geometry".
        slug: False for the rigid bus alone (no hinge, no damping, no energy state).
        integrator: one of :data:`amaps_mj.step_size.INTEGRATORS`.
        dt_s: the time step, s (None: the default rule of :mod:`amaps_mj.step_size`);
            refused above the limit.
        sample_dt_s: used only by the default rule (an integer number of steps per sample).
        omega_dt_rad: the default rule's Omega dt instead of DT_DEFAULT_RAD, rad.
        free_initial: "momentum" or "rates" (module docstring); free joint only.
        spec: a ready MjSpec to wrap instead of building one (joint, slug and rotor are
            read from it; see :meth:`from_xml_path`).
    """

    def __init__(self, cfg: AmapsConfig, joint: str = "ball", inertia: str = "paper",
                 slug: bool = True, integrator: str = "RK4", dt_s: float | None = None,
                 sample_dt_s: float | None = None, free_initial: str = "momentum", *,
                 omega_dt_rad: float | None = None, spec: mujoco.MjSpec | None = None):
        if integrator not in INTEGRATORS:
            raise MujocoEngineError(f"unknown integrator {integrator!r}; choose one of "
                                    f"{', '.join(INTEGRATORS)}")
        if free_initial not in FREE_INITIAL:
            raise MujocoEngineError(f"free_initial must be one of {', '.join(FREE_INITIAL)}")
        self.integrator = integrator
        self.free_initial = free_initial
        if spec is None:
            self.joint = joint
            self.inertia = inertia
            self.has_slug = bool(slug)
            # Gyrostat rotor: only when h_r != 0, so the plain model is unchanged.
            self.has_rotor = cfg.rotor_momentum_kg_m2_s != 0.0
            spec = mb.build_spec(cfg, joint=joint, inertia=inertia, slug=slug,
                                 rotor=self.has_rotor)
        else:  # a given spec (from_xml_path): its bodies and joints say what it holds
            names = {b.name for b in spec.bodies}
            bus_joint = next(j for j in spec.joints if j.name == mb.BUS_JOINT)
            self.joint = "free" if bus_joint.type == mujoco.mjtJoint.mjJNT_FREE else "ball"
            self.inertia = inertia
            self.has_slug = mb.SLUG_BODY in names
            self.has_rotor = mb.ROTOR_BODY in names
        slug = self.has_slug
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
        self.dt_limit_s = step_size.dt_limit_s(integrator, self.rate_bound)
        if dt_s is None:
            dt_s = self.default_dt(sample_dt_s, omega_dt_rad)
        dt_s = step_size.check_dt(dt_s, integrator, self.rate_bound)
        self.model.opt.timestep = dt_s

    @classmethod
    def from_xml_path(cls, path, cfg: AmapsConfig, integrator: str = "RK4",
                      dt_s: float | None = None, sample_dt_s: float | None = None,
                      free_initial: str = "momentum") -> AmapsPhysics:
        """Wrap a committed MJCF file (``mjcf/*.xml``, written by ``amaps-mj mjcf``).

        ``cfg`` is the configuration the file was written from (its slug, friction and
        initial state; the bus moments come from the file). The files hold no energy
        state: it is added here, as for a built model, so a run of the file steps the
        same model as a run of :func:`amaps_mj.model_builder.build_spec`.
        """
        from pathlib import Path

        path = Path(path)
        if not path.is_file():
            raise MujocoEngineError(f"no MJCF file {path}")
        try:
            spec = mujoco.MjSpec.from_file(str(path))
        except Exception as exc:
            raise MujocoEngineError(f"cannot read the MJCF file {path}: "
                                    f"{' '.join(str(exc).split())}") from None
        if not any(j.name == mb.BUS_JOINT for j in spec.joints):
            raise MujocoEngineError(f"{path} is not an AMAPS model (no joint "
                                    f"{mb.BUS_JOINT!r})")
        return cls(cfg, inertia="file", integrator=integrator, dt_s=dt_s,
                   sample_dt_s=sample_dt_s, free_initial=free_initial, spec=spec)

    # ----------------------------------------------------------------- construction
    def _bus_inertia(self):
        """(inertia about the ring centre (3, 3), mass centre, mass, largest off-diagonal
        over A) of the compiled bus body, SI."""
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
        return i_p, c, mass, off

    def _mass_properties(self, cfg: AmapsConfig) -> MassProperties:
        m = self.model
        b = self._bus
        i_p, c, mass, off = self._bus_inertia()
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
        """Omega, rad/s (:mod:`amaps_mj.step_size`)."""
        p = self.mass.params
        reduction = (self.mass.total_mass_kg * self.mass.rho_max_m() ** 2
                     if self.joint == "free" else 0.0)
        lam = step_size.lambda_min_kg_m2(p[P_A], p[P_C], 4.0 * p[P_SCALE] * p[P_BETA],
                                         reduction)
        return step_size.rate_bound_rad_s(self.kinetic_energy, lam)

    def step_options(self, omega_dt_rad: float | None) -> dict:
        """The step a run records beside ``dt_s``: the Omega dt this step has, rad
        (``dt * Omega``, after the shortening to a divisor of the sampling interval), when
        the step was asked for as ``omega_dt_rad``; else nothing."""
        return {} if omega_dt_rad is None else {"omega_dt_rad": self.dt * self.rate_bound}

    def default_dt(self, sample_dt_s: float | None = None,
                   omega_dt_rad: float | None = None) -> float:
        """The default step, s: Omega dt = DT_DEFAULT_RAD (or ``omega_dt_rad``), an integer
        divisor of sample_dt (:func:`amaps_mj.step_size.default_dt_s`)."""
        return step_size.default_dt_s(self.integrator, self.rate_bound, sample_dt_s,
                                      omega_dt_rad)

    def damper_entries(self) -> tuple[tuple[float, str, str, float], ...]:
        """(friction coefficient, hinge joint name, energy-state actuator name, crossover
        rate rad/s) of each slug of the model, the configuration's friction law
        (``cfg.friction_law``); empty without a slug. What :meth:`damping` installs, and
        what an engine that steps this model's bodies itself applies."""
        if not self.has_slug:
            return ()
        return ((self.cfg.friction_coefficient, mb.SLUG_JOINT, damping.ENERGY_ACTUATOR,
                 self.cfg.friction_crossover_rate_rad_s),)

    @contextlib.contextmanager
    def damping(self, native: bool = True) -> Iterator[damping.BlasiusDamping | None]:
        """The slug friction callback for this model, the configuration's friction law
        (a no-op without a slug)."""
        if not self.has_slug:
            yield None
            return
        (coeff, joint, act, crossover), = self.damper_entries()
        with damping.blasius_damping(self.model, coeff, dof=joint, energy_act=act,
                                     native=native, friction_law=self.cfg.friction_law,
                                     crossover_rate=crossover) as handle:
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
            h0 = (y[discrete_model.IDX_H] if self.free_initial == "momentum" else None)
            w, self.bus_pos, self.bus_vel = free_initial_state(self.mass, q, w, alpha, adot,
                                                               h0)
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
                                        rotate_to_body(q, v_world))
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
        return {"h_world": l_world, "h_body": rotate_to_body(q[None], l_world[None])[0],
                "T": float(d.energy[1]), "com": com}

    # ---------------------------------------------------------------------- running
    def state_vector(self) -> np.ndarray:
        """(time, qpos, qvel, act) of the data, as mj_getState writes it."""
        out = np.empty(mujoco.mj_stateSize(self.model, STATE_SIG))
        mujoco.mj_getState(self.model, self.data, out, STATE_SIG)
        return out

    def step(self, nstep: int = 1) -> None:
        """nstep steps in MuJoCo's own C loop."""
        mujoco.mj_step(self.model, self.data, nstep=int(nstep))

    def split_states(self, rows: np.ndarray) -> dict:
        """Named views of (N, state size) rows from mj_getState(STATE_SIG)."""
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
            set_state(m, sd, rows[i], STATE_SIG)
            forward(m, sd)
            subtree_vel(m, sd)
            angmom[i] = s_angmom[b]
            com[i] = s_com[b]
            linvel[i] = s_linvel[b]
            mj_t[i] = s_energy[1]
        if self.joint == "ball":
            angmom += np.cross(com, float(m.body_subtreemass[b]) * linvel)
        q = rows[:, 1:1 + m.nq][:, self.layout.bus_quat]
        return rotate_to_body(q, angmom), mj_t, com


def make_physics(cfg: AmapsConfig, **kwargs) -> AmapsPhysics:
    """:class:`AmapsPhysics` for the paper's ring, or for a damper list
    (docs/model.md §15) :class:`amaps_mj.rings_physics.RingsPhysics` (one hinge body per
    damper); the keyword arguments of AmapsPhysics."""
    if cfg.original_geometry:
        return AmapsPhysics(cfg, **kwargs)
    from amaps_mj.rings_physics import RingsPhysics

    return RingsPhysics(cfg, **kwargs)

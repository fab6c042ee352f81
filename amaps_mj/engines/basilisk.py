"""The Basilisk engine: the AMAPS bus and slug as a Basilisk spacecraft (pip package ``bsk``).

Basilisk (the AVS Lab's spacecraft simulation framework) integrates a rigid hub with
state effectors attached. Here the hub is the bus (``spacecraft.Spacecraft``) and the
slug a ``spinningBodyOneDOFStateEffector``: a rigid body on a hinge about the ring axis
(bus z) through the ring centre (the hub origin), whose hinge angle is alpha. The slug
is the thin ring of docs/model.md §2.3: mass m_s, centre of mass at r_c on the arc bisector,
inertia about its own mass centre from :func:`amaps_mj.model_builder.slug_inertial` (the
same numbers as the MuJoCo model's slug body).

Models
------
``free``: the hub flies free, as it always does in Basilisk; bus mass, inertia and
initial state are those of the MuJoCo engine's ``free`` model (the bus mass the
geometry's total, :mod:`amaps_mj.free_flight`): the system mass centre G at the world
origin and at rest, the bus rates solved so that the momentum about G is the analytic
H = C w0 along world Z (docs/model.md §8; :func:`amaps_mj.free_flight.free_initial_state`).

``heavy-hub``: the same with a hub of very large mass (``hub_mass_kg``, default
:data:`DEFAULT_HEAVY_HUB_MASS_KG`). A Basilisk hub cannot be pinned; as its mass M_hub
grows, G moves to the ring centre (|rho| = m_s r_c / M) and the motion converges to the
pinned ``full`` model (the MuJoCo ball joint, the analytic ``full`` model) with an error
proportional to 1 / M_hub (reports/validation/basilisk.md measures it).

``rigid``: the bus alone (no effector): its mass centre is the hub origin, so the
translation decouples and the attitude is the torque-free rigid body's (the MuJoCo rigid
bus, initial rates h(0) / (B, C, A)).

Integration and friction
------------------------
Basilisk's default integrator, classical RK4 (or its explicit Euler, ``integrator``),
with the task step ``dt_s`` (Basilisk keeps time in integer nanoseconds, so the step is a
whole number of ns; the default and the limit are the MuJoCo engine's step rule,
:mod:`amaps_mj.step_size`). Basilisk's adaptive RKF45/RKF78 are not offered: they restart
at every task step, so they act as fixed-step methods of the task's length. Friction
``none``: frictionless. ``blasius``: the hinge torque Q = -K sign(a')|a'|^(7/4) of
:func:`analytic.slug.blasius_law` (docs/model.md §3), computed once per task step from the
hinge rate at the start of the step by a Python Basilisk module (:class:`_HeldTorque`)
and written to the effector's ``motorTorqueInMsg``. Basilisk reads a module's output
once per task step, so the torque is held constant over the step (a zero-order hold):
**the damped motion converges at first order in dt**, not at RK4's fourth (the MuJoCo
engine evaluates the law at every RK4 stage). The energy the held torque removes over a
step is exactly -Q (alpha(t + dt) - alpha(t)) (a constant torque's work), so ``e_diss_J``
sums that and the energy balance T0 - T = E holds to the RK4 error of the held-torque
motion.

Columns (:data:`analytic.run.COLUMNS`)
--------------------------------------
From Basilisk's states (hub MRP sigma_BN, hub rates omega_BN_B, hub position and velocity,
hinge theta and theta-dot), read from its state manager at each sample: w = omega_BN_B,
the quaternion from the MRP (scalar first; its sign kept continuous from sample to
sample, as an integrated quaternion's is), alpha = theta, a' = theta-dot,
h and T the free-flight formulas of :func:`amaps_mj.free_flight.free_momentum_energy`
(momentum about G, total kinetic energy), e_diss the held torque's work. Beside them,
``extra_summary`` compares Basilisk's own momentum about its mass centre and its energy
(``totRotAngMomPntC_N``, ``totRotEnergy``) with the formulas.
"""

from __future__ import annotations

import ctypes
import functools
import math
import time
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from amaps_mj import step_size
from amaps_mj.engines.base import (
    EngineError,
    OnChunk,
    PeerRuns,
    ValidationPlan,
    check_model,
    make_options,
    modules_available,
    package_versions,
)
from amaps_mj.engines.base import option as _option
from analytic.config import AmapsConfig
from analytic.run import Run

DEFAULT_HEAVY_HUB_MASS_KG = 1e12
"""Hub mass of the ``heavy-hub`` model, kg: its distance from the pinned model falls as
1 / mass (reports/validation/basilisk.md): 6.6e-10 rad/s in body rates after 600 s of
case K at 1e12 kg, frictionless, against the MuJoCo ball model at the same step."""

DEFAULT_CHUNK_S = 120.0
"""Seconds of motion per chunk (one on_chunk call)."""

MAX_STEPS = 2 * 10**8
"""The most task steps one run may take (about 2 h of wall time at 35 us a step)."""

FRICTIONS = ("blasius", "none")

MODELS = MappingProxyType({
    "free": "the bus as a free-flying Basilisk hub, the slug a spinning body on the ring "
            "axis (the MuJoCo free model)",
    "heavy-hub": "the same with a hub of very large mass: the pinned full model's limit, "
                 "converging as 1/mass",
    "rigid": "the bus alone, no slug: a torque-free rigid body"})
MODEL_SLUG = {"free": True, "heavy-hub": True, "rigid": False}
"""Model name -> whether it has the slug."""

INTEGRATORS = ("RK4", "Euler")
"""Basilisk's fixed-step integrators offered (``svIntegratorRK4``, ``svIntegratorEuler``),
by the MuJoCo engine's names (their step rules are :mod:`amaps_mj.step_size`'s)."""


class BasiliskEngineError(EngineError):
    """A Basilisk run that cannot be done as asked (one-line message)."""


@dataclass(frozen=True)
class BasiliskOptions:
    integrator: str = _option("RK4", "--integrator", "Basilisk integrator: RK4 (its "
                              "default) or Euler")
    dt_s: float | None = _option(None, "--dt", "task step, s, a whole number of ns "
                                 "(default: the MuJoCo engine's step rule, RK4 Omega dt = "
                                 "0.01 rad, an integer divisor of the sampling interval "
                                 "where one exists)")
    friction: str = _option("blasius", None, "slug friction: blasius (the law held over "
                            "each task step: first order in dt) or none (frictionless)")
    hub_mass_kg: float | None = _option(None, None, "hub mass of the heavy-hub model, kg "
                                        f"(default {DEFAULT_HEAVY_HUB_MASS_KG:g})")


class BasiliskEngine:
    name = "basilisk"
    description = ("the bus as a Basilisk spacecraft hub with the slug a spinning-body "
                   "effector, Basilisk's RK4 (the friction torque held over each task step)")
    models = MODELS
    options = BasiliskOptions
    install_hint = "pip install 'amaps-mj[basilisk]' (the bsk package, 2.12.1 or later)"
    peers = PeerRuns(
        free_model="free", pinned_model="heavy-hub",
        pinned_limit=f"a free hub of {DEFAULT_HEAVY_HUB_MASS_KG:g} kg: the pinned model's "
                     "limit, the gap falling as 1 / mass",
        frictionless={"friction": "none"}, fixed_step={"integrator": "RK4"},
        friction_every_stage=False)
    validation = ValidationPlan(
        integrators=(("RK4", 4), ("Euler", 1)), rigid_model="rigid", damped_model=None,
        energy_balance=False, short_grid=True,
        note="rigid bus only: with friction Basilisk holds the slug torque over each task "
             "step (first order whatever the integrator); that convergence and the "
             "heavy-hub limit are measured in reports/validation/basilisk.md")
    """What ``amaps-mj validate`` runs here: the rigid bus ``rigid`` with RK4 (order 4) and
    Euler (1) through the ``integrator`` option and the step ``dt_s``, on the quick grid
    (Basilisk costs about 3 times MuJoCo C a step). The damped check is left out: the held
    torque makes every integrator first order in the damped run, so the order thresholds
    of the per-stage engines do not apply (its own report measures it)."""

    def available(self) -> bool:
        return modules_available("Basilisk")

    def optional_columns(self, model: str) -> tuple[str, ...]:
        return ()

    def versions(self) -> dict[str, str]:
        return package_versions("bsk", "numpy")

    def run(self, cfg: AmapsConfig, model: str, *, t_end_s: float,
            sample_dt_s: float | None = None, on_chunk: OnChunk | None = None,
            keep: bool = True, **options) -> Run:
        check_model(self, model)
        o = make_options(self, **options)
        return simulate(cfg, model, integrator=o.integrator, dt_s=o.dt_s, friction=o.friction,
                        hub_mass_kg=o.hub_mass_kg, t_end_s=t_end_s, sample_dt_s=sample_dt_s,
                        on_chunk=on_chunk, keep=keep)


ENGINE = BasiliskEngine()


# ------------------------------------------------------------------------ the model
def mass_properties(cfg: AmapsConfig, hub_mass_kg: float, slug: bool = True):
    """The :class:`amaps_mj.free_flight.MassProperties` of the bus (paper inertia, mass
    ``hub_mass_kg``, mass centre at the ring centre) and the slug (``slug=False``: none,
    as :class:`amaps_mj.physics.AmapsPhysics` has it for the rigid bus)."""
    from amaps_mj.free_flight import MassProperties
    from analytic import discrete_model

    p = discrete_model.params_vector(cfg, "full").copy()
    ms, rc = cfg.slug_mass_kg, cfg.slug_centroid_offset_m
    if not slug:
        ms, rc = 0.0, 0.0
        p[discrete_model.P_SCALE] = 0.0
        p[discrete_model.P_K] = 0.0
    return MassProperties(params=p, bus_mass_kg=float(hub_mass_kg), bus_com_m=np.zeros(3),
                          slug_mass_kg=ms, total_mass_kg=float(hub_mass_kg) + ms,
                          centroid_offset_m=rc, bus_offdiag_rel=0.0)


def initial_state(cfg: AmapsConfig, mp) -> dict:
    """The MuJoCo ``free`` model's initial state (:mod:`amaps_mj.physics`): bus quaternion
    (w, x, y, z), rates (rad/s), slug angle and rate, bus origin position and velocity
    (world, m and m/s), from :func:`analytic.discrete_model.initial_state` (full); without
    a slug, the MuJoCo rigid bus's (rates h(0) / (B, C, A))."""
    from amaps_mj.free_flight import free_initial_state
    from analytic import discrete_model

    y = discrete_model.initial_state(cfg, "full")
    q = y[discrete_model.IDX_Q] / np.linalg.norm(y[discrete_model.IDX_Q])
    p = mp.params
    if mp.slug_mass_kg == 0.0:  # the rigid bus: h = diag(B, C, A) w, at rest at the origin
        w = y[discrete_model.IDX_H] / np.array([p[discrete_model.P_B], p[discrete_model.P_C],
                                                p[discrete_model.P_A]])
        return {"q": q, "w": w, "alpha": 0.0, "alpha_dot": 0.0, "pos": np.zeros(3),
                "vel": np.zeros(3)}
    w, adot = discrete_model.body_rates(y, p)
    alpha = float(y[discrete_model.IDX_ALPHA])
    w, pos, vel = free_initial_state(mp, q, w, alpha, adot, y[discrete_model.IDX_H])
    return {"q": q, "w": w, "alpha": alpha, "alpha_dot": float(adot), "pos": pos, "vel": vel}


def quat_to_mrp(q: np.ndarray) -> np.ndarray:
    """MRP sigma = (x, y, z) / (1 + w) of a unit quaternion (w, x, y, z), the short set."""
    q = np.asarray(q, float)
    if q[0] < 0.0:
        q = -q
    return q[1:] / (1.0 + q[0])


def mrp_to_quat(s: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4) (w, x, y, z) of MRPs (N, 3): ((1 - |s|^2), 2 s) / (1 + |s|^2)."""
    s = np.atleast_2d(s)
    s2 = np.einsum("ij,ij->i", s, s)[:, None]
    return np.hstack([1.0 - s2, 2.0 * s]) / (1.0 + s2)


def slug_inertia_about_centroid(cfg: AmapsConfig) -> tuple[np.ndarray, np.ndarray]:
    """(inertia about the slug's mass centre (3, 3) kg m^2, the mass centre (3,) m), in the
    slug frame (the bus frame turned by alpha about z): the MuJoCo slug body's explicit
    inertial (:func:`amaps_mj.model_builder.slug_inertial`) rotated by beta/2 about z."""
    from amaps_mj.model_builder import slug_inertial

    si = slug_inertial(cfg)
    half = 0.5 * cfg.slug_angle_rad
    c, s = math.cos(half), math.sin(half)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return rot @ np.diag(si.diaginertia_kg_m2) @ rot.T, np.array(si.ipos_m)


def _column(v) -> list[list[float]]:
    return [[float(x)] for x in v]


# ----------------------------------------------------------------- the torque module
@functools.cache
def compiled_law(name: str):
    """The friction law's kernel (:data:`analytic.slug.FRICTION_LAWS`) compiled by numba
    (about 1 us a call from Python instead of 7 for the numpy scalar form; the same
    operations: the kernels are written for numba)."""
    import numba

    from analytic import slug

    return numba.njit(slug.friction_law(name).law)


def _held_torque_class():
    """:class:`_HeldTorque`, defined once Basilisk is imported (its base class is
    Basilisk's)."""
    from Basilisk.architecture import messaging, sysModel

    class _HeldTorque(sysModel.SysModel):
        """Writes the friction torque on the hinge once per task step (a zero-order hold).

        Runs first in the task: at the call at t_k the state is still the one at
        t_{k-1}, so the torque Q(a'(t_{k-1})) written here is applied over
        [t_{k-1}, t_k]. It also sums the work of the torque it held over the step before:
        E += -Q (alpha(t_{k-1}) - alpha(t_{k-2})).
        """

        def __init__(self, law, k, theta_state, theta_dot_state):
            super().__init__()
            self.ModelTag = "amaps_held_friction"
            self.law, self.k = law, float(k)
            self.theta_state, self.theta_dot_state = theta_state, theta_dot_state
            self.torqueOutMsg = messaging.ArrayMotorTorqueMsg()
            # Written once (so that readers see it as written); then the torque goes
            # straight into the payload's memory, which the effector copies at each of its
            # updates: 0.1 us instead of ~30 us for a payload list and a write per step.
            self.torqueOutMsg.write(messaging.ArrayMotorTorqueMsgPayload())
            n = self.torqueOutMsg.getPayloadSize() // ctypes.sizeof(ctypes.c_double)
            self._torque = np.ctypeslib.as_array((ctypes.c_double * n).from_address(
                int(self.torqueOutMsg.getPayloadAddress())))
            self.q_held = 0.0
            self.theta_held = None
            self.work = 0.0

        def Reset(self, CurrentSimNanos):
            self.q_held, self.theta_held, self.work = 0.0, None, 0.0
            self._torque[0] = 0.0

        def UpdateState(self, CurrentSimNanos):
            theta = self.theta_state.getState()[0][0]
            if self.theta_held is not None:
                self.work -= self.q_held * (theta - self.theta_held)
            q, _ = self.law(self.theta_dot_state.getState()[0][0], self.k)
            self.q_held, self.theta_held = float(q), theta
            self._torque[0] = self.q_held

        def dissipated(self, theta_now: float) -> float:
            """E at the current state: the work summed so far plus that of the torque held
            over the step just taken, J."""
            if self.theta_held is None:
                return 0.0
            return self.work - self.q_held * (theta_now - self.theta_held)

    return _HeldTorque


class BasiliskModel:
    """One Basilisk simulation of the AMAPS bus and slug, ready to step (module docstring).

    ``hub_mass_kg`` the bus mass (the free model's: the geometry's total), ``dt_ns`` the
    task step in ns, ``friction`` one of :data:`FRICTIONS`.
    """

    def __init__(self, cfg: AmapsConfig, hub_mass_kg: float, dt_ns: int, friction: str,
                 slug: bool = True, integrator: str = "RK4"):
        from Basilisk.simulation import spacecraft, spinningBodyOneDOFStateEffector, svIntegrators
        from Basilisk.utilities import SimulationBaseClass

        from analytic.discrete_model import P_A, P_B, P_C

        self.cfg, self.dt_ns, self.friction = cfg, int(dt_ns), friction
        self.has_slug = bool(slug)
        self.mass = mass_properties(cfg, hub_mass_kg, slug)
        p = self.mass.params
        x0 = initial_state(cfg, self.mass)
        self.initial = x0
        sim = SimulationBaseClass.SimBaseClass()
        sim.SetProgressBar(False)
        proc = sim.CreateNewProcess("amaps")
        proc.addTask(sim.CreateNewTask("dynamics", self.dt_ns))

        sc = spacecraft.Spacecraft()
        sc.ModelTag = "bus"
        sc.hub.mHub = float(hub_mass_kg)
        sc.hub.r_BcB_B = _column(np.zeros(3))
        sc.hub.IHubPntBc_B = np.diag([p[P_B], p[P_C], p[P_A]]).tolist()  # B x, C y, A z
        # r_CN, v_CN: the system mass centre (Basilisk puts the hub origin at -R rho).
        sc.hub.r_CN_NInit = _column(np.zeros(3))
        sc.hub.v_CN_NInit = _column(np.zeros(3))
        sc.hub.sigma_BNInit = _column(quat_to_mrp(x0["q"]))
        sc.hub.omega_BN_BInit = _column(x0["w"])
        if integrator == "Euler":
            self._integrator = svIntegrators.svIntegratorEuler(sc)
            sc.setIntegrator(self._integrator)
        self.sim, self.sc = sim, sc
        sim.AddModelToTask("dynamics", sc, 100)
        self.torque = None
        self.steps = 0
        self._q_last = None
        if not self.has_slug:
            sim.InitializeSimulation()
            self._hub_states()
            sim.ConfigureStopTime(0)
            sim.ExecuteSimulation()
            return

        sb = spinningBodyOneDOFStateEffector.SpinningBodyOneDOFStateEffector()
        sb.ModelTag = "slug"
        i_c, r_c = slug_inertia_about_centroid(cfg)
        sb.mass = cfg.slug_mass_kg
        sb.IPntSc_S = i_c.tolist()
        sb.r_ScS_S = _column(r_c)
        sb.r_SB_B = _column(np.zeros(3))  # the hinge at the ring centre, the hub origin
        sb.sHat_S = _column([0.0, 0.0, 1.0])
        sb.dcm_S0B = np.eye(3).tolist()  # S = B turned by theta = alpha about z
        sb.thetaInit = x0["alpha"]
        sb.thetaDotInit = x0["alpha_dot"]
        sb.k = 0.0
        sb.c = 0.0
        sc.addStateEffector(sb)

        # Priorities: the torque module (300), then the effector (200: reads it), then
        # the hub (100: integrates the step with it).
        sim.AddModelToTask("dynamics", sb, 200)
        self.sb = sb
        sim.InitializeSimulation()
        dm = self._hub_states()
        self._theta = dm.getStateObject(sb.nameOfThetaState)
        self._theta_dot = dm.getStateObject(sb.nameOfThetaDotState)
        if friction == "blasius":
            held = _held_torque_class()
            self.torque = held(compiled_law(cfg.friction_law), cfg.friction_coefficient,
                               self._theta, self._theta_dot)
            sb.motorTorqueInMsg.subscribeTo(self.torque.torqueOutMsg)
            sim.AddModelToTask("dynamics", self.torque, 300)
            self.torque.Reset(0)
        # The task's first call (t = 0) integrates nothing and writes the first torque.
        sim.ConfigureStopTime(0)
        sim.ExecuteSimulation()

    def _hub_states(self):
        dm = self.sc.dynManager
        self._sigma = dm.getStateObject("hubSigma")
        self._omega = dm.getStateObject("hubOmega")
        self._pos = dm.getStateObject("hubPosition")
        self._vel = dm.getStateObject("hubVelocity")
        return dm

    def advance(self, steps: int) -> None:
        """Run ``steps`` more task steps."""
        self.steps += int(steps)
        self.sim.ConfigureStopTime(self.steps * self.dt_ns)
        self.sim.ExecuteSimulation()

    def state_row(self) -> np.ndarray:
        """(sigma_BN 3, omega_BN_B 3, r_BN_N 3, v_BN_N 3, theta, theta-dot, E, Basilisk's
        momentum about its mass centre in world axes 3, its rotational energy) now."""
        if self.has_slug:
            theta, theta_dot = self._theta.getState()[0][0], self._theta_dot.getState()[0][0]
        else:
            theta, theta_dot = 0.0, 0.0
        e = self.torque.dissipated(theta) if self.torque is not None else 0.0
        sc = self.sc
        return np.array([*(r[0] for r in self._sigma.getState()),
                         *(r[0] for r in self._omega.getState()),
                         *(r[0] for r in self._pos.getState()),
                         *(r[0] for r in self._vel.getState()),
                         theta, theta_dot, e,
                         *(r[0] for r in sc.totRotAngMomPntC_N), sc.totRotEnergy])

    def columns(self, t: np.ndarray, rows: np.ndarray) -> tuple[dict, dict]:
        """(the contract's columns, Basilisk's own h (body axes) and T) of state rows."""
        from amaps_mj.free_flight import free_momentum_energy, rotate_to_body
        from analytic import diagnostics

        q = self._continuous(mrp_to_quat(rows[:, 0:3]))
        w, vel = rows[:, 3:6], rows[:, 9:12]
        alpha, adot, e = rows[:, 12], rows[:, 13], rows[:, 14]
        h, energy = free_momentum_energy(self.mass, w, alpha, adot, rotate_to_body(q, vel))
        cols = {
            "t_s": np.asarray(t, float),
            "theta_rad": diagnostics.nutation_angle(h),
            "T_J": energy,
            "e_diss_J": e.copy(),
            "alpha_rad": alpha.copy(),
            "alpha_dot_rad_s": adot.copy(),
            "wx_rad_s": w[:, 0].copy(), "wy_rad_s": w[:, 1].copy(), "wz_rad_s": w[:, 2].copy(),
            "hx_kg_m2_s": h[:, 0].copy(), "hy_kg_m2_s": h[:, 1].copy(),
            "hz_kg_m2_s": h[:, 2].copy(),
            "h_mag_kg_m2_s": np.linalg.norm(h, axis=1),
            "reynolds": self.cfg.reynolds(adot),
            "qw": q[:, 0].copy(), "qx": q[:, 1].copy(), "qy": q[:, 2].copy(),
            "qz": q[:, 3].copy(),
        }
        own = {"h": rotate_to_body(q, rows[:, 15:18]), "T": rows[:, 18].copy(),
               "h_formula": h, "T_formula": energy}
        return cols, own

    def _continuous(self, r: np.ndarray) -> np.ndarray:
        """Quaternions (N, 4) from the MRPs' short set (w >= 0), their signs chosen so that
        each has a positive dot product with the one before (across blocks too)."""
        if self._q_last is None:
            self._q_last = (r[0].copy(), 1.0)
        raw_last, sign_last = self._q_last
        prev = np.vstack([raw_last[None], r[:-1]])
        signs = sign_last * np.cumprod(np.where(np.einsum("ij,ij->i", r, prev) < 0.0,
                                                -1.0, 1.0))
        self._q_last = (r[-1].copy(), float(signs[-1]))
        return r * signs[:, None]


# -------------------------------------------------------------------------- simulate
def _rate_bound(cfg: AmapsConfig, mp, x0: dict) -> tuple[float, float]:
    """(Omega rad/s, T0 J) of the step-size rule (:mod:`amaps_mj.step_size`; free: the
    inertia about G reduced by M rho_max^2, as for the MuJoCo free model)."""
    from amaps_mj.free_flight import free_momentum_energy, rotate_to_body
    from analytic.discrete_model import P_A, P_BETA, P_C, P_SCALE

    p = mp.params
    _, t0 = free_momentum_energy(mp, x0["w"][None], x0["alpha"], x0["alpha_dot"],
                                 rotate_to_body(x0["q"][None], x0["vel"][None]))
    lam = step_size.lambda_min_kg_m2(p[P_A], p[P_C], 4.0 * p[P_SCALE] * p[P_BETA],
                                     mp.total_mass_kg * mp.rho_max_m() ** 2)
    return step_size.rate_bound_rad_s(float(t0[0]), lam), float(t0[0])


def step_grid(dt_s: float | None, sample_dt_s: float, rate_bound: float,
              integrator: str = "RK4") -> tuple[int, int]:
    """(task step in ns, steps per sample).

    ``dt_s`` given: it must be a whole number of ns and within the integrator's limit of
    :mod:`amaps_mj.step_size`; the samples fall every round(sample_dt / dt) steps.
    Default: the MuJoCo rule's step (RK4 Omega dt = 0.01 rad, Euler 1e-3 rad),
    lengthened in steps per sample until the step divides the sampling interval in whole
    ns (the samples then fall exactly on the sampling grid), else the nearest ns.
    """
    sample_ns = round(sample_dt_s * 1e9)
    if sample_ns < 1:
        raise BasiliskEngineError(f"sample interval must be at least 1 ns, got "
                                  f"{sample_dt_s!r} s")
    if dt_s is not None:
        step_size.check_dt(dt_s, integrator, rate_bound)
        dt_ns = round(dt_s * 1e9)
        if dt_ns < 1 or abs(dt_s * 1e9 - dt_ns) > 1e-3:
            raise BasiliskEngineError(f"--dt {dt_s!r} s is not a whole number of ns "
                                      "(Basilisk keeps time in integer nanoseconds)")
        return dt_ns, max(1, round(sample_ns / dt_ns))
    rule_s = step_size.default_dt_s(integrator, rate_bound)
    k0 = max(1, math.ceil(sample_ns / (rule_s * 1e9) * (1.0 - 1e-12)))
    for k in range(k0, 2 * k0 + 1):
        if sample_ns % k == 0:
            return sample_ns // k, k
    return max(1, round(sample_ns / k0)), k0


def simulate(cfg: AmapsConfig, model: str = "free", *, integrator: str = "RK4",
             dt_s: float | None = None,
             friction: str = "blasius", hub_mass_kg: float | None = None,
             t_end_s: float = 1800.0, sample_dt_s: float | None = None,
             on_chunk: OnChunk | None = None, keep: bool = True,
             chunk_s: float = DEFAULT_CHUNK_S) -> Run:
    """Run the Basilisk model ``free``, ``heavy-hub`` or ``rigid`` (module docstring) for
    t_end_s (``friction`` does not apply to ``rigid``, which has no slug).

    Samples every round(sample_dt / dt) task steps (default sample_dt: 1/20 of the spin
    period, as the other engines); ``on_chunk(columns)`` gets the t = 0 sample, then each
    chunk of ``chunk_s`` seconds (True stops; Ctrl-C keeps the samples so far). The run
    ends at the first step at or after t_end_s. A non-finite state stops it with one
    :class:`BasiliskEngineError` line. ``keep=False``: the Run holds the last block, the
    summary streamed over all (:class:`analytic.streaming.StreamingSummary`).
    """
    from amaps_mj import geometry
    from amaps_mj.engines.mujoco_c import SampleBlocks
    from analytic.integrate import default_sample_dt
    from analytic.streaming import StreamingSummary

    if model not in MODELS:
        raise BasiliskEngineError(f"unknown Basilisk model {model!r}; choose one of "
                                  f"{', '.join(MODELS)}")
    if integrator not in INTEGRATORS:
        raise BasiliskEngineError(f"unknown Basilisk integrator {integrator!r}; choose one "
                                  f"of {', '.join(INTEGRATORS)}")
    if friction not in FRICTIONS:
        raise BasiliskEngineError(f"friction must be one of {', '.join(FRICTIONS)}, got "
                                  f"{friction!r}")
    if not cfg.original_geometry:
        raise BasiliskEngineError("the basilisk engine runs the paper's one ring only (no "
                                  "damper list, docs/model.md §15); use --engine mujoco")
    slug = MODEL_SLUG[model]
    if friction == "blasius" and slug and cfg.friction_law != "blasius":
        raise BasiliskEngineError(
            f"the configuration's friction law is {cfg.friction_law!r}; the basilisk "
            "engine holds the Blasius law (friction=blasius) or none")
    if model != "heavy-hub":
        if hub_mass_kg is not None:
            raise BasiliskEngineError(f"hub_mass_kg applies to the heavy-hub model only (the "
                                      f"{model} model's bus mass is the geometry's)")
        hub = geometry.default_geometry().total_mass_kg
    else:
        hub = DEFAULT_HEAVY_HUB_MASS_KG if hub_mass_kg is None else float(hub_mass_kg)
        if not (hub > 0.0 and math.isfinite(hub)):
            raise BasiliskEngineError(f"hub_mass_kg must be positive, got {hub_mass_kg!r}")
    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise BasiliskEngineError(f"run length must be positive, got {t_end_s!r} s")
    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else float(sample_dt_s)
    if not (sample_dt > 0.0 and math.isfinite(sample_dt)):
        raise BasiliskEngineError(f"sample interval must be positive, got {sample_dt!r} s")
    mp = mass_properties(cfg, hub, slug)
    omega, t0 = _rate_bound(cfg, mp, initial_state(cfg, mp))
    dt_ns, every = step_grid(dt_s, sample_dt, omega, integrator)
    dt = dt_ns * 1e-9
    n_total = max(1, math.ceil(t_end_s / dt * (1.0 - 1e-12)))
    if n_total > MAX_STEPS:
        raise BasiliskEngineError(
            f"the run would take {n_total:.3g} Basilisk steps ({t_end_s:.3g} s at dt = "
            f"{dt:.3g} s); at most {MAX_STEPS:.0e}: shorten the run or lengthen the step")

    friction = friction if slug else "none"
    bm = BasiliskModel(cfg, hub, dt_ns, friction, slug=slug, integrator=integrator)
    streams = () if keep else (StreamingSummary(cfg.energy_final_J),)
    blocks = SampleBlocks(keep, streams, on_chunk)
    own: list[dict] = []
    row0 = bm.state_row()[None]
    cols0, own0 = bm.columns(np.zeros(1), row0)
    own.append(_own_errors(own0))
    blocks.add_first(row0, cols0)
    per_chunk = max(1, round(chunk_s / (every * dt)))
    steps, t_prev, interrupted, stop = 0, 0.0, False, False
    wall0 = time.perf_counter()
    while steps < n_total and not stop:
        rows, idx = [], []
        try:
            while len(rows) < per_chunk and steps < n_total:
                s = min(every, n_total - steps)
                bm.advance(s)
                steps += s
                rows.append(bm.state_row())
                idx.append(steps)
        except KeyboardInterrupt:
            interrupted = True
        if rows:
            r = np.array(rows)
            t = np.asarray(idx, float) * dt
            finite = np.isfinite(r).all(axis=1)
            if not finite.all():
                i = int(np.argmin(finite))
                t_a = t_prev if i == 0 else float(t[i - 1])
                raise BasiliskEngineError(
                    f"the Basilisk run failed between t = {t_a:.6g} s and {t[i]:.6g} s: "
                    f"the state became non-finite ({integrator} at dt = {dt:.4g} s, Omega dt = "
                    f"{dt * omega:.3g} rad)")
            t_prev = float(t[-1])
            cols, own_b = bm.columns(t, r)
            own.append(_own_errors(own_b))
            stop = blocks.add(r, cols)
        if interrupted or blocks.interrupted:
            break
    wall = time.perf_counter() - wall0
    extra = {"integrator": integrator, "dt_s": dt, "dt_ns": dt_ns,
             "sample_dt_effective_s": every * dt,
             "dt_rate_bound_rad_s": omega, "dt_times_rate_bound_rad": dt * omega,
             "hub_mass_kg": hub, "friction": friction,
             "friction_hold": ("zero-order hold over each task step (first order in dt)"
                               if friction == "blasius" else None),
             "steps_per_wall_s": steps / wall if wall > 0 else None,
             "bsk_h_vs_formula_max_rel": max(o["h"] for o in own) / cfg.h_mag,
             "bsk_T_vs_formula_max_rel": max(o["T"] for o in own) / t0,
             "initial_state": "the MuJoCo free model's (amaps_mj.free_flight."
                              "free_initial_state): G at rest at the origin, L_G(0) = h(0)"}
    return Run(engine=ENGINE.name, model=model, cfg=cfg,
               columns=blocks.columns(), steps=steps, wall_s=wall,
               interrupted=interrupted or blocks.interrupted,
               options={"integrator": integrator, "dt_s": dt, "friction": friction,
                        "hub_mass_kg": hub},
               extra_summary=extra, kept=keep,
               streamed_summary=None if keep else streams[0].result())


def _own_errors(own: dict) -> dict:
    """Largest |Basilisk's h - formula h| (kg m^2/s) and |T - formula T| (J) of a block."""
    return {"h": float(np.max(np.linalg.norm(own["h"] - own["h_formula"], axis=1))),
            "T": float(np.max(np.abs(own["T"] - own["T_formula"])))}

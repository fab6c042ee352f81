"""The Drake engine: the AMAPS bus and slug as a Drake MultibodyPlant (pip package ``drake``).

Drake (Toyota Research Institute's robotics toolbox) holds the assembly as a continuous
``MultibodyPlant`` (``time_step=0``, gravity off): the bus a rigid body with the paper's
inertia diag(B, C, A) about its mass centre at the ring centre (the body origin), the slug
a rigid body on a ``RevoluteJoint`` about bus z through the ring centre, the joint angle
alpha. The slug is the thin ring of docs/model.md §2.3: mass m_s, centre of mass at r_c on
the arc bisector, inertia about its own mass centre from
:func:`amaps_mj.model_builder.slug_inertial` (the numbers of the MuJoCo model's slug body,
through :func:`amaps_mj.engines.basilisk.slug_inertia_about_centroid`). ``Finalize()`` puts
the bus, which no joint attaches to the world, on a ``QuaternionFloatingJoint``
(positions: the unit quaternion (w, x, y, z) and the origin in world; velocities: the
angular velocity and the origin's velocity, both in world axes).

Models
------
``free``: the bus flies free; bus mass, inertia and initial state are those of the MuJoCo
engine's ``free`` model (bus mass the geometry's total, :mod:`amaps_mj.free_flight`): the
system mass centre G at the world origin and at rest, the bus rates solved so that the
momentum about G is the analytic H = C w0 along world Z (docs/model.md §8).

``heavy-hub``: the same with a bus of very large mass (``hub_mass_kg``, default
:data:`DEFAULT_HEAVY_HUB_MASS_KG` = 1e18 kg): as the mass M grows, G moves to the ring
centre (|rho| = m_s r_c / M) and the motion converges to the pinned ``full`` model as
1 / M. At 1e18 kg the distance is below float64 rounding: the accelerations at random
states agree with the MuJoCo ball-joint model to 6e-15 relative, as the ``free`` model's
agree with MuJoCo's free model (tests/test_drake_engine.py). This is the engine's
singularity-free form of the pinned bus (a quaternion floating joint); ``amaps-mj
validate`` holds it against the analytic ``full`` model.

``rigid``: the bus alone (no slug): its mass centre is the body origin, so the translation
decouples and the attitude is the torque-free rigid body's (initial rates h(0) / (B, C, A)).

``full`` (the bus on a ball joint at the ring centre) is refused: Drake's only ball joint,
``BallRpyJoint``, uses roll-pitch-yaw angles, singular when bus x meets world z, which the
motion reaches past a separatrix crossing; Drake has no quaternion ball joint, and its
continuous plant takes no constraint that would pin a floating body. ``heavy-hub`` stands
for it.

Friction and the energy state
-----------------------------
``friction="law"``: the configuration's friction law Q(a') (:data:`analytic.slug.FRICTION_LAWS`,
docs/model.md §3; Blasius Q = -K sign(a')|a'|^(7/4)) as a Drake ``LeafSystem``
(:class:`SlugFriction` in :func:`_friction_system`) that reads the plant's state and writes the
generalized force vector (zero but for the hinge) into the plant's applied-generalized-force
input port. The dissipated energy E is that system's continuous state, dE/dt = P = -Q a',
so every integrator integrates it with the motion. The law is evaluated once per derivative
evaluation of the diagram, i.e. at every integrator stage (4 per RK4 step, 3 per
runge_kutta3 step, 7 per runge_kutta5 step: ``extra_summary["friction_calls"]`` counts
them). ``friction="none"``: frictionless (the system is still in the diagram, its torque 0).

Integrators
-----------
``RK4``: classic fixed-step fourth-order Runge-Kutta, written here (Drake has none) over
the diagram's time derivatives (:meth:`DrakeModel.derivatives`); the quaternion is
integrated as a 4-vector and normalized after each step. The state is written only
through the context's mutable accessor (``SetContinuousState``): Drake clears its cached
kinematics and derivatives only on such a write, and a write through a kept reference to
the state vector gives the old derivatives with no error (:meth:`DrakeModel.set_state`).

Drake's own integrators by their names (``pydrake.systems.analysis.GetIntegrationSchemes``):
:data:`DRAKE_INTEGRATORS`, run by Drake's ``Simulator`` with ``dt_s`` the fixed step, or,
with ``accuracy`` given, error-controlled at that target accuracy with the largest step
capped at ``dt_s``. The cap is needed: Drake's error estimate misjudges the Blasius
torque near a' = 0, where the law is only C^1. Measured on 600 s of case K (free, the
MuJoCo engine at RK4 5 ms losing 338.5968338 J): runge_kutta5 at accuracy 1e-12 with the
cap at 0.5 s (Omega dt 0.86) took 24073 steps and lost 4.4e-5 J too much; capped at 5 ms,
7.4e-9 J (120561 steps; the fixed 5 ms step: 7.4e-9 J too).

The step rule is the MuJoCo engine's (:mod:`amaps_mj.step_size`): the RK4 rule
(Omega dt <= 1 rad, default 0.01 rad) for RK4 and Drake's higher-order methods, the Euler
rule (<= 0.01 rad, default 1e-3 rad) for the first-order ones.

Columns (:data:`analytic.run.COLUMNS`)
--------------------------------------
From the plant's state at each sample: w = R^T w_world (body rates), q the floating joint's
quaternion, alpha and a' the hinge's, E the friction system's state, h and T the
free-flight formulas of :func:`amaps_mj.free_flight.free_momentum_energy` (momentum about
G, total kinetic energy). ``extra_summary`` adds Drake's own kinetic energy
(``MultibodyPlant.CalcKineticEnergy``) against the formula.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from amaps_mj import step_size
from amaps_mj.engines.base import (
    Band,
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

DEFAULT_HEAVY_HUB_MASS_KG = 1e18
"""Bus mass of the ``heavy-hub`` model, kg. Measured (accelerations at 100 random states
of case K against the MuJoCo ball-joint model, largest relative difference): 1.3e-4 at
1e6 kg, 1.3e-10 at 1e12, 1.3e-13 at 1e15 (the 1 / mass distance), 5.7e-15 from 1e17 to
1e24 (float64 rounding, the free model's own agreement with MuJoCo): 1e18 is a decade
into the rounding range."""

DEFAULT_CHUNK_S = 120.0
"""Seconds of motion per chunk (one on_chunk call)."""

MAX_STEPS = 2 * 10**7
"""The most integrator steps one run may take (about 2 h of wall time at 0.4 ms an RK4
step; 32 h of case K motion at its default step)."""

FRICTIONS = ("law", "none")

MODELS = MappingProxyType({
    "free": "the bus on a floating joint, the slug on a revolute joint about bus z (the "
            "MuJoCo free model)",
    "heavy-hub": "the same with a bus of 1e18 kg: the pinned full model to float64 "
                 "rounding (its 1/mass limit)",
    "rigid": "the bus alone on a floating joint, no slug: a torque-free rigid body"})
MODEL_SLUG = {"free": True, "heavy-hub": True, "rigid": False}
"""Model name -> whether it has the slug."""

OWN_INTEGRATORS = ("RK4",)
"""Integrators written here over Drake's time derivatives."""
DRAKE_INTEGRATORS = ("runge_kutta2", "runge_kutta3", "runge_kutta5", "bogacki_shampine3",
                     "radau1", "radau3", "explicit_euler", "semi_explicit_euler",
                     "implicit_euler", "velocity_implicit_euler")
"""Drake's integrators offered, by the names of ``ResetIntegratorFromFlags`` (all of
``GetIntegrationSchemes`` but ``cenic``, which is for contact in discrete-contact plants)."""
INTEGRATORS = OWN_INTEGRATORS + DRAKE_INTEGRATORS
FIXED_STEP_ONLY = ("runge_kutta2", "explicit_euler", "semi_explicit_euler")
"""Drake integrators without an error estimate (``accuracy`` does not apply)."""
FIRST_ORDER = ("explicit_euler", "semi_explicit_euler", "implicit_euler",
               "velocity_implicit_euler", "radau1")
"""Integrators of first order: the Euler step rule applies (:mod:`amaps_mj.step_size`)."""

INVARIANT_BAND_REASON = (
    "Drake's floating joint carries the angular velocity in world axes, so |h| is not a "
    "quadratic function of the integrated state (the reason of validate's band for the "
    "body-rate engines) and the damped |h| drift loses order where RK4 steps straddle a "
    "slug reversal (the law is only C^1 there), as T does: measured 3.46, 3.36, 3.75 "
    "from dt = 0.1 to 0.0125 s on the damped model (frictionless 4.9, 4.5; the rigid bus "
    "and the energy balance 4.9 to 5.1); 3.0 still requires near fourth order.")
"""The reason for the engine's own band of ``rk4_order_invariant`` (3.0 .. 5.5)."""


class DrakeEngineError(EngineError):
    """A Drake run that cannot be done as asked (one-line message)."""


@dataclass(frozen=True)
class DrakeOptions:
    integrator: str = _option("RK4", "--integrator", "RK4 (classic, over Drake's time "
                              "derivatives) or one of Drake's: " + ", ".join(DRAKE_INTEGRATORS))
    dt_s: float | None = _option(None, "--dt", "time step, s; with accuracy, the largest "
                                 "step (default: the MuJoCo engine's step rule, an integer "
                                 "divisor of the sampling interval)")
    accuracy: float | None = _option(None, None, "Drake's target accuracy for its "
                                     "error-controlled integrators, steps capped at dt_s "
                                     "(default: none, fixed steps)")
    friction: str = _option("law", None, "slug friction: law (the configuration's "
                            "friction law at every stage) or none (frictionless)")
    hub_mass_kg: float | None = _option(None, None, "bus mass of the heavy-hub model, kg "
                                        f"(default {DEFAULT_HEAVY_HUB_MASS_KG:g})")


class DrakeEngine:
    name = "drake"
    description = ("the bus on a floating joint and the slug on a revolute joint of a Drake "
                   "MultibodyPlant, the friction law a LeafSystem evaluated at every stage; "
                   "classic RK4 over its derivatives or Drake's integrators")
    models = MODELS
    refused_models = MappingProxyType({
        "full": "Drake's only ball joint, BallRpyJoint, is singular when bus x meets world "
                "z, past a separatrix crossing; heavy-hub is the pinned model on a "
                "quaternion floating joint, to float64 rounding"})
    """Models :func:`amaps_mj.engines.base.check_model` refuses with their reason."""
    options = DrakeOptions
    install_hint = ("pip install 'amaps-mj[drake]' (drake 1.51.1 or later; about 220 MB "
                    "with Mosek)")
    peers = PeerRuns(free_model="free", pinned_model="heavy-hub",
                     pinned_limit="a floating bus of 1e18 kg: the pinned model's limit, the "
                                  "gap falling as 1 / mass",
                     frictionless={"friction": "none"}, fixed_step={"integrator": "RK4"})
    """The cross-engine table's runs: free flight, the heavy hub for the pinned bus, the
    classic RK4 over Drake's derivatives."""
    validation = ValidationPlan(
        integrators=(("RK4", 4), ("semi_explicit_euler", 1)), rigid_model="rigid",
        damped_model="heavy-hub", energy_balance=True, cost_factor=15.0,
        thresholds=(("rk4_order_invariant", Band((3.0, 5.5), INVARIANT_BAND_REASON)),),
        note="damped check on the heavy-hub model (bus mass 1e18 kg on a quaternion "
             "floating joint: the pinned model to float64 rounding; Drake has no "
             "quaternion ball joint); explicit_euler left out (damped apparent orders "
             "0.86 to 0.87 at dt 1 and 0.5 ms: a second-order term of the opposite sign, "
             "not asymptotic at affordable steps), and the orders 2, 3 and 5 of Drake's "
             "other integrators have no band in validate")
    """What ``amaps-mj validate`` runs here: the rigid bus ``rigid`` against the exact
    solution and the ``heavy-hub`` model against the analytic ``full`` model, with RK4
    (order 4, written here) and Drake's semi_explicit_euler (1: velocities first, then
    positions with the new velocities, MuJoCo's Euler; the damped errors equal the C
    engine's Euler's to 3 digits) through the ``integrator`` option and the step ``dt_s``,
    on validate's grid (a Drake step from Python costs 10 to 50 times a MuJoCo C step:
    the scheduling weight ``cost_factor``)."""

    def available(self) -> bool:
        return modules_available("pydrake")

    def optional_columns(self, model: str) -> tuple[str, ...]:
        return ()

    def versions(self) -> dict[str, str]:
        return package_versions("drake", "numpy")

    def run(self, cfg: AmapsConfig, model: str, *, t_end_s: float,
            sample_dt_s: float | None = None, on_chunk: OnChunk | None = None,
            keep: bool = True, **options) -> Run:
        check_model(self, model)
        o = make_options(self, **options)
        return simulate(cfg, model, integrator=o.integrator, dt_s=o.dt_s,
                        accuracy=o.accuracy, friction=o.friction, hub_mass_kg=o.hub_mass_kg,
                        t_end_s=t_end_s, sample_dt_s=sample_dt_s, on_chunk=on_chunk,
                        keep=keep)


ENGINE = DrakeEngine()


# ------------------------------------------------------------------ the friction system
def _friction_system(law, k: float, crossover: float, nx: int, nq: int, nv: int, iv: int):
    """The slug friction as a Drake LeafSystem (module docstring): input the plant state
    (nx = nq + nv), output the generalized forces (nv; Q at the hinge's velocity index
    ``iv``), one continuous state E with dE/dt = -Q a' (J)."""
    from pydrake.systems.framework import BasicVector, LeafSystem

    class SlugFriction(LeafSystem):
        """Q = law(a', k, a_c) on the hinge, E' = -Q a'; ``calls`` counts evaluations."""

        def __init__(self):
            super().__init__()
            self.calls = 0
            self._state_in = self.DeclareVectorInputPort("plant_state", BasicVector(nx))
            self._force_out = self.DeclareVectorOutputPort(
                "generalized_force", BasicVector(nv), self._calc_force,
                prerequisites_of_calc={self.input_port_ticket(self._state_in.get_index())})
            self.DeclareContinuousState(1)

        def _calc_force(self, context, output):
            adot = float(self._state_in.Eval(context)[nq + iv])
            q, _ = law(adot, k, crossover)
            self.calls += 1
            f = np.zeros(nv)
            f[iv] = q
            output.SetFromVector(f)

        def DoCalcTimeDerivatives(self, context, derivatives):
            adot = float(self._state_in.Eval(context)[nq + iv])
            q = float(self._force_out.Eval(context)[iv])  # cached: no second law call
            derivatives.get_mutable_vector().SetAtIndex(0, -q * adot)

    return SlugFriction()


def _no_friction(adot, k, crossover):
    return 0.0, 0.0


# ------------------------------------------------------------------------ the model
class DrakeModel:
    """One Drake diagram of the AMAPS bus (and slug), its context and state (module
    docstring). ``hub_mass_kg`` the bus mass, ``friction`` one of :data:`FRICTIONS`."""

    def __init__(self, cfg: AmapsConfig, hub_mass_kg: float, friction: str = "law",
                 slug: bool = True):
        from pydrake.multibody.plant import MultibodyPlant
        from pydrake.multibody.tree import RevoluteJoint, RotationalInertia, SpatialInertia
        from pydrake.systems.framework import DiagramBuilder

        from amaps_mj.engines.basilisk import (
            initial_state,
            mass_properties,
            slug_inertia_about_centroid,
        )
        from analytic.discrete_model import P_A, P_B, P_C

        self.cfg, self.has_slug, self.friction = cfg, bool(slug), friction
        self.mass = mass_properties(cfg, hub_mass_kg, slug)
        p = self.mass.params
        self.initial = initial_state(cfg, self.mass)
        builder = DiagramBuilder()
        plant = builder.AddSystem(MultibodyPlant(0.0))
        plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
        bus = plant.AddRigidBody("bus", SpatialInertia.MakeFromCentralInertia(
            float(hub_mass_kg), np.zeros(3),
            RotationalInertia(float(p[P_B]), float(p[P_C]), float(p[P_A]))))
        self.hinge = None
        if self.has_slug:
            i_c, r_c = slug_inertia_about_centroid(cfg)
            slug_body = plant.AddRigidBody("slug", SpatialInertia.MakeFromCentralInertia(
                cfg.slug_mass_kg, r_c, RotationalInertia(
                    i_c[0, 0], i_c[1, 1], i_c[2, 2], i_c[0, 1], i_c[0, 2], i_c[1, 2])))
            self.hinge = plant.AddJoint(RevoluteJoint(
                "slug_hinge", bus.body_frame(), slug_body.body_frame(), [0.0, 0.0, 1.0],
                damping=0.0))
        plant.Finalize()
        self.plant, self.bus = plant, bus
        nq, nv = plant.num_positions(), plant.num_velocities()
        self.nq, self.nv = nq, nv
        self.iq_bus = bus.floating_positions_start()
        self.iv_bus = bus.floating_velocities_start_in_v()
        self.iq_hinge = self.hinge.position_start() if self.has_slug else None
        self.iv_hinge = self.hinge.velocity_start() if self.has_slug else None
        law = cfg.friction.law if friction == "law" and self.has_slug else _no_friction
        self.torque = builder.AddSystem(_friction_system(
            law, cfg.friction_coefficient, cfg.friction_crossover_rate_rad_s, nq + nv, nq,
            nv, self.iv_hinge if self.has_slug else 0))
        builder.Connect(plant.get_state_output_port(), self.torque.get_input_port(0))
        builder.Connect(self.torque.get_output_port(0),
                        plant.get_applied_generalized_force_input_port())
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyContextFromRoot(self.context)
        self.torque_context = self.torque.GetMyContextFromRoot(self.context)
        self._derivs = self.diagram.AllocateTimeDerivatives()
        x0 = self.initial
        self.set_physical_state(x0["q"], x0["w"], x0["pos"], x0["vel"], x0["alpha"],
                                x0["alpha_dot"], 0.0)
        # The diagram's continuous state is its subsystems' in the order they were added:
        # the plant's (q, v), then E. Checked, since the RK4 here normalizes the
        # quaternion in place.
        x = self.state()
        if not (x.size == nq + nv + 1 and np.array_equal(
                x[:nq + nv], plant.GetPositionsAndVelocities(self.plant_context))):
            raise DrakeEngineError("Drake's diagram state is not the plant's followed by "
                                   "the energy state; this drake release is not supported")
        self._iq = slice(self.iq_bus, self.iq_bus + 4)

    # -------------------------------------------------------------- state and derivatives
    def set_physical_state(self, q, w, pos, vel, alpha: float = 0.0, alpha_dot: float = 0.0,
                           e_diss: float = 0.0) -> None:
        """Set the state from the bus quaternion (w, x, y, z), its body rates w (rad/s),
        origin position and velocity (world, m and m/s), the hinge angle and rate and E (J),
        through the plant's and the context's setters."""
        from pydrake.common.eigen_geometry import Quaternion
        from pydrake.math import RigidTransform

        q = np.asarray(q, float) / np.linalg.norm(q)
        self.plant.SetFreeBodyPose(self.plant_context, self.bus,
                                   RigidTransform(Quaternion(q), np.asarray(pos, float)))
        v = np.zeros(self.nv)
        v[self.iv_bus:self.iv_bus + 3] = _quat_matrix(q) @ np.asarray(w, float)
        v[self.iv_bus + 3:self.iv_bus + 6] = vel
        if self.has_slug:
            self.hinge.set_angle(self.plant_context, float(alpha))
            v[self.iv_hinge] = alpha_dot
        self.plant.SetVelocities(self.plant_context, v)
        self.torque_context.SetContinuousState(np.array([float(e_diss)]))

    def accelerations(self) -> dict:
        """The plant's accelerations at the current state: ``w_dot`` the bus angular
        acceleration in body axes (rad/s^2; d(R^T w_world)/dt = R^T d(w_world)/dt), ``a``
        the bus origin's acceleration (world, m/s^2), ``alpha_ddot`` (rad/s^2), ``e_dot``
        the dissipation rate (W)."""
        vd = self.plant.EvalTimeDerivatives(self.plant_context).CopyToVector()[self.nq:]
        e_dot = self.torque.EvalTimeDerivatives(self.torque_context).CopyToVector()[0]
        q = self.plant.GetPositions(self.plant_context)[self.iq_bus:self.iq_bus + 4]
        return {"w_dot": _quat_matrix(q).T @ vd[self.iv_bus:self.iv_bus + 3],
                "a": vd[self.iv_bus + 3:self.iv_bus + 6].copy(),
                "alpha_ddot": float(vd[self.iv_hinge]) if self.has_slug else 0.0,
                "e_dot": float(e_dot)}

    def state(self) -> np.ndarray:
        """The diagram's continuous state vector (a copy)."""
        return self.context.get_continuous_state_vector().CopyToVector()

    def set_state(self, x: np.ndarray, t: float | None = None) -> None:
        """Write the continuous state (and time) through the context's mutable accessors,
        which clear Drake's caches (module docstring)."""
        if t is not None:
            self.context.SetTime(float(t))
        self.context.SetContinuousState(x)

    def derivatives(self) -> np.ndarray:
        """dx/dt of the diagram at its current state (one friction law call)."""
        self.diagram.CalcTimeDerivatives(self.context, self._derivs)
        return self._derivs.CopyToVector()

    def rk4_step(self, t: float, dt: float) -> None:
        """One classic RK4 step from (t, the current state), the quaternion normalized."""
        x = self.state()
        k1 = self.derivatives()
        self.set_state(x + 0.5 * dt * k1, t + 0.5 * dt)
        k2 = self.derivatives()
        self.set_state(x + 0.5 * dt * k2)
        k3 = self.derivatives()
        self.set_state(x + dt * k3, t + dt)
        k4 = self.derivatives()
        x = x + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)
        x[self._iq] /= np.linalg.norm(x[self._iq])
        self.set_state(x)

    def state_row(self) -> np.ndarray:
        """(q 4, w body 3, origin position world 3, velocity world 3, alpha, a', E,
        Drake's kinetic energy) now."""
        qv = self.plant.GetPositionsAndVelocities(self.plant_context)
        nq = self.nq
        q = qv[self.iq_bus:self.iq_bus + 4]
        pos = qv[self.iq_bus + 4:self.iq_bus + 7]
        w_world = qv[nq + self.iv_bus:nq + self.iv_bus + 3]
        vel = qv[nq + self.iv_bus + 3:nq + self.iv_bus + 6]
        w = _quat_matrix(q).T @ w_world
        if self.has_slug:
            alpha, adot = qv[self.iq_hinge], qv[nq + self.iv_hinge]
        else:
            alpha, adot = 0.0, 0.0
        e = float(self.torque_context.get_continuous_state_vector()[0])
        return np.array([*q, *w, *pos, *vel, alpha, adot, e,
                         self.plant.CalcKineticEnergy(self.plant_context)])

    def columns(self, t: np.ndarray, rows: np.ndarray) -> tuple[dict, float]:
        """(the contract's columns, largest |Drake's T - formula T|, J) of state rows."""
        from amaps_mj.free_flight import free_momentum_energy, rotate_to_body
        from analytic import diagnostics

        q = rows[:, 0:4] / np.linalg.norm(rows[:, 0:4], axis=1)[:, None]
        w, vel = rows[:, 4:7], rows[:, 10:13]
        alpha, adot, e = rows[:, 13], rows[:, 14], rows[:, 15]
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
        return cols, float(np.max(np.abs(rows[:, 16] - energy)))


def _quat_matrix(q) -> np.ndarray:
    """The rotation matrix (body to world) of a quaternion (w, x, y, z)."""
    from analytic.quaternion import quat_to_matrix

    q = np.asarray(q, float)
    return quat_to_matrix((q / np.linalg.norm(q))[None])[0]


# ------------------------------------------------------------------------ the stepper
class _OwnRK4:
    """Fixed-step classic RK4 (:meth:`DrakeModel.rk4_step`)."""

    def __init__(self, dm: DrakeModel, dt: float):
        self.dm, self.dt, self.steps = dm, dt, 0

    def advance(self, n: int) -> None:
        for _ in range(n):
            self.dm.rk4_step(self.steps * self.dt, self.dt)
            self.steps += 1

    def derivative_evaluations(self) -> int:
        return 4 * self.steps

    def largest_step_s(self) -> float:
        return self.dt


class _DrakeSimulator:
    """One of Drake's integrators in its Simulator: fixed steps of dt, or error-controlled
    at ``accuracy`` with the largest step dt (module docstring)."""

    def __init__(self, dm: DrakeModel, scheme: str, dt: float, accuracy: float | None):
        from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

        self.dm, self.dt = dm, dt
        sim = Simulator(dm.diagram, dm.context)
        integ = ResetIntegratorFromFlags(sim, scheme, dt)
        if accuracy is None:
            integ.set_fixed_step_mode(True)
        else:
            integ.set_fixed_step_mode(False)
            integ.set_target_accuracy(float(accuracy))
        integ.set_maximum_step_size(dt)
        sim.Initialize()
        self.sim, self.integ = sim, integ
        self.target_steps = 0

    @property
    def steps(self) -> int:
        return int(self.integ.get_num_steps_taken())

    def advance(self, n: int) -> None:
        t0 = self.target_steps * self.dt
        self.target_steps += n
        try:
            self.sim.AdvanceTo(self.target_steps * self.dt)
        except RuntimeError as exc:  # Drake's integrator gave up: one line, the interval
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else repr(exc)
            raise DrakeEngineError(
                f"Drake's integrator failed between t = {t0:g} and "
                f"{self.target_steps * self.dt:g} s: {first}") from None

    def derivative_evaluations(self) -> int:
        return int(self.integ.get_num_derivative_evaluations())

    def largest_step_s(self) -> float:
        return float(self.integ.get_largest_step_size_taken())


# -------------------------------------------------------------------------- simulate
def _check_inputs(cfg, model, integrator, friction, accuracy, hub_mass_kg, t_end_s) -> None:
    if model not in MODELS:
        raise DrakeEngineError(f"unknown Drake model {model!r}; choose one of "
                               f"{', '.join(MODELS)}")
    if integrator not in INTEGRATORS:
        raise DrakeEngineError(f"unknown Drake integrator {integrator!r}; choose one of "
                               f"{', '.join(INTEGRATORS)}")
    if friction not in FRICTIONS:
        raise DrakeEngineError(f"friction must be one of {', '.join(FRICTIONS)}, got "
                               f"{friction!r}")
    if not cfg.original_geometry:
        raise DrakeEngineError("the drake engine runs the paper's one ring only (no damper "
                               "list, docs/model.md §15); use --engine mujoco")
    if cfg.rotor_momentum_kg_m2_s != 0.0:
        raise DrakeEngineError("the drake engine has no gyrostat rotor; use --engine mujoco")
    if accuracy is not None:
        if integrator in OWN_INTEGRATORS + FIXED_STEP_ONLY:
            raise DrakeEngineError(f"-O accuracy does not apply to {integrator}, which has "
                                   "no error estimate (fixed steps only)")
        if not (0.0 < accuracy < 1.0):
            raise DrakeEngineError(f"-O accuracy must lie in (0, 1), got {accuracy!r}")
    if model != "heavy-hub" and hub_mass_kg is not None:
        raise DrakeEngineError(f"hub_mass_kg applies to the heavy-hub model only (the "
                               f"{model} model's bus mass is the geometry's)")
    if hub_mass_kg is not None and not (hub_mass_kg > 0.0 and math.isfinite(hub_mass_kg)):
        raise DrakeEngineError(f"hub_mass_kg must be positive, got {hub_mass_kg!r}")
    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise DrakeEngineError(f"run length must be positive, got {t_end_s!r} s")


def step_rule(integrator: str) -> str:
    """The :mod:`amaps_mj.step_size` rule of an integrator (module docstring)."""
    return "Euler" if integrator in FIRST_ORDER else "RK4"


def simulate(cfg: AmapsConfig, model: str = "free", *, integrator: str = "RK4",
             dt_s: float | None = None, accuracy: float | None = None,
             friction: str = "law", hub_mass_kg: float | None = None,
             t_end_s: float = 1800.0, sample_dt_s: float | None = None,
             on_chunk: OnChunk | None = None, keep: bool = True,
             chunk_s: float = DEFAULT_CHUNK_S) -> Run:
    """Run the Drake model ``free``, ``heavy-hub`` or ``rigid`` (module docstring) for
    t_end_s (``friction`` does not apply to ``rigid``, which has no slug).

    Samples every round(sample_dt / dt) steps (default sample_dt: 1/20 of the spin period,
    as the other engines); ``on_chunk(columns)`` gets the t = 0 sample, then each chunk of
    ``chunk_s`` seconds (True stops; Ctrl-C keeps the samples so far). The run ends at the
    first step at or after t_end_s. A non-finite state stops it with one
    :class:`DrakeEngineError` line. ``keep=False``: the Run holds the last block, the
    summary streamed over all (:class:`analytic.streaming.StreamingSummary`).
    """
    from amaps_mj import geometry
    from amaps_mj.engines.basilisk import _rate_bound
    from amaps_mj.engines.mujoco_c import SampleBlocks
    from analytic.integrate import default_sample_dt
    from analytic.streaming import StreamingSummary

    _check_inputs(cfg, model, integrator, friction, accuracy, hub_mass_kg, t_end_s)
    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else float(sample_dt_s)
    if not (sample_dt > 0.0 and math.isfinite(sample_dt)):
        raise DrakeEngineError(f"sample interval must be positive, got {sample_dt!r} s")
    slug = MODEL_SLUG[model]
    hub = (geometry.default_geometry().total_mass_kg if model != "heavy-hub" else
           DEFAULT_HEAVY_HUB_MASS_KG if hub_mass_kg is None else float(hub_mass_kg))
    friction = friction if slug else "none"
    dm = DrakeModel(cfg, hub, friction, slug=slug)
    omega, t0 = _rate_bound(cfg, dm.mass, dm.initial)
    rule = step_rule(integrator)
    if dt_s is None:
        dt = step_size.default_dt_s(rule, omega, sample_dt)
    else:
        dt = step_size.check_dt(float(dt_s), rule, omega)
    every = max(1, round(sample_dt / dt))
    n_total = max(1, math.ceil(t_end_s / dt * (1.0 - 1e-12)))
    if n_total > MAX_STEPS:
        raise DrakeEngineError(
            f"the run would take {n_total:.3g} Drake steps ({t_end_s:.3g} s at dt = "
            f"{dt:.3g} s); at most {MAX_STEPS:.0e}: shorten the run or lengthen the step")
    stepper = (_OwnRK4(dm, dt) if integrator in OWN_INTEGRATORS
               else _DrakeSimulator(dm, integrator, dt, accuracy))

    streams = () if keep else (StreamingSummary(cfg.energy_final_J),)
    blocks = SampleBlocks(keep, streams, on_chunk)
    row0 = dm.state_row()[None]
    cols0, own_t = dm.columns(np.zeros(1), row0)
    blocks.add_first(row0, cols0)
    per_chunk = max(1, round(chunk_s / (every * dt)))
    done, t_prev, interrupted, stop = 0, 0.0, False, False
    wall0 = time.perf_counter()
    while done < n_total and not stop:
        rows, idx = [], []
        try:
            while len(rows) < per_chunk and done < n_total:
                s = min(every, n_total - done)
                stepper.advance(s)
                done += s
                rows.append(dm.state_row())
                idx.append(done)
        except KeyboardInterrupt:
            interrupted = True
        if rows:
            r = np.array(rows)
            t = np.asarray(idx, float) * dt
            finite = np.isfinite(r).all(axis=1)
            if not finite.all():
                i = int(np.argmin(finite))
                t_a = t_prev if i == 0 else float(t[i - 1])
                raise DrakeEngineError(
                    f"the Drake run failed between t = {t_a:.6g} s and {t[i]:.6g} s: the "
                    f"state became non-finite ({integrator} at dt = {dt:.4g} s, Omega dt = "
                    f"{dt * omega:.3g} rad)")
            t_prev = float(t[-1])
            cols, own_b = dm.columns(t, r)
            own_t = max(own_t, own_b)
            stop = blocks.add(r, cols)
        if interrupted or blocks.interrupted:
            break
    wall = time.perf_counter() - wall0
    steps = stepper.steps
    extra = {"integrator": integrator, "dt_s": dt, "accuracy": accuracy,
             "step_mode": ("fixed" if accuracy is None else
                           f"error-controlled at accuracy {accuracy:g}, steps capped at dt"),
             "sample_dt_effective_s": every * dt,
             "dt_rate_bound_rad_s": omega, "dt_times_rate_bound_rad": dt * omega,
             "hub_mass_kg": hub, "friction": friction,
             "friction_law": cfg.friction_law if friction == "law" else None,
             "friction_calls": dm.torque.calls,
             "derivative_evaluations": stepper.derivative_evaluations(),
             "largest_step_s": stepper.largest_step_s(),
             "steps_per_wall_s": steps / wall if wall > 0 else None,
             "drake_T_vs_formula_max_rel": own_t / t0,
             "initial_state": "the MuJoCo free model's (amaps_mj.free_flight."
                              "free_initial_state): G at rest at the origin, L_G(0) = h(0)"}
    return Run(engine=ENGINE.name, model=model, cfg=cfg,
               columns=blocks.columns(), steps=steps, wall_s=wall,
               interrupted=interrupted or blocks.interrupted,
               options={"integrator": integrator, "dt_s": dt, "accuracy": accuracy,
                        "friction": friction, "hub_mass_kg": hub},
               extra_summary=extra, kept=keep,
               streamed_summary=None if keep else streams[0].result())




"""The Pinocchio engine: the MuJoCo engine's bodies and joints as a Pinocchio model, its
forward dynamics (``pinocchio.aba``) integrated here (pip package ``pin``).

Pinocchio (LAAS-CNRS's rigid-body dynamics library) computes accelerations and has no
integrator. This engine builds a Pinocchio model from the compiled MuJoCo model of the
MuJoCo engine (:func:`amaps_mj.physics.make_physics`, the model of
:mod:`amaps_mj.model_builder`): the same bodies, masses, mass centres, inertias, joint
frames and axes, read from ``MjModel`` (nothing re-derived), with Pinocchio's joints
(MuJoCo free -> ``JointModelFreeFlyer``, ball -> ``JointModelSpherical``, hinge ->
``JointModelRevoluteUnaligned`` about the same axis). The dynamics are Pinocchio's
articulated-body algorithm; only the parameters are shared.

Models (the MuJoCo engine's names)
----------------------------------
``full``: the bus pinned at the ring centre on a spherical joint, the slug on a revolute
joint about bus z at the ring centre (the analytic ``full`` model; a damper list, docs/model.md
§15, gives one revolute joint per ring). ``free``: the bus on a free-flyer, the system
mass centre at rest at the origin (the MuJoCo ``free`` model's initial state). ``rigid``:
the bus alone on a spherical joint (a torque-free rigid body). The initial state, the step
rule and the formula columns (h, T) are the MuJoCo engine's (:class:`amaps_mj.physics.
AmapsPhysics` sets and computes them from the state this engine integrates).

State and equations
-------------------
y = (q, v, E): q the MuJoCo qpos layout (bus quaternion (w, x, y, z) body to world as a
4-vector, bus position for ``free``, hinge angles), v Pinocchio's velocity (bus rates w in
bus axes; for ``free`` first the bus origin's velocity in bus axes, R^T v_world), E the
energy each slug's friction has dissipated, J. Then

    q_quat' = q_quat (x) (0, w) / 2,   p' = R(q) v_lin,   alpha_k' = alpha_dot_k,
    v' = aba(q, v, tau),   tau_k = Q_k(alpha_dot_k),   E_k' = P_k(alpha_dot_k) = -Q_k alpha_dot_k

with (Q, P) the configuration's friction law (:data:`analytic.slug.FRICTION_LAWS`:
Blasius Q = -K sign(a')|a'|^(7/4), or laminar-turbulent) evaluated at **every derivative
evaluation** (each RK4 stage, each DOP853 stage), and R(q) of the normalized quaternion
(Pinocchio gets the normalized one). Integrating the quaternion as a 4-vector keeps RK4
fourth order in attitude (measured against the exact rigid body by ``amaps-mj validate``
and tests/test_pinocchio_engine.py); stepping each RK4 stage on the rotation group with
the exponential map (``pinocchio.integrate``) and no correction term is second order in
attitude (the same test measures it: 2.0, the rates staying fourth order).

Integrators
-----------
``RK4``: classical fixed-step RK4 of y, the quaternions normalized after each step, at the
MuJoCo engine's step (``dt_s`` or ``omega_dt_rad``; default the step-size rule of
:mod:`amaps_mj.step_size`, an integer divisor of the sampling interval), samples every
round(sample_dt / dt) steps and the run ending at the first step at or after t_end_s:
MuJoCo's RK4 step semantics.
``DOP853``: scipy's error-controlled Dormand-Prince 8(5,3) (``rtol``; absolute tolerance
rtol times each component's scale), sampled by its dense output on the analytic engine's
sample times (:class:`analytic.streaming.SampleGrid`), with no restart between samples.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from amaps_mj.engines.base import (
    AdaptiveIntegrator,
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

MODELS = MappingProxyType({
    "full": "bus pinned at the ring centre (spherical joint), slug on a revolute joint (the "
            "analytic full model; one revolute per ring of a damper list)",
    "free": "bus on a free-flyer (free flight about the system mass centre)",
    "rigid": "bus alone on a spherical joint, no slug (torque-free rigid body)"})
MODEL_JOINTS = {"full": "ball", "free": "free", "rigid": "ball"}
"""Model name -> the MuJoCo engine's bus joint (the model read into Pinocchio)."""
MODEL_SLUG = {"full": True, "free": True, "rigid": False}

INTEGRATORS = ("RK4", "DOP853")
FRICTIONS = ("config", "none")
DEFAULT_RTOL = 1e-12
"""DOP853's default relative tolerance (the analytic engine's default)."""
RTOL_RANGE = (100.0 * 2.0 ** -52, 1e-3)
"""DOP853's accepted rtol: scipy raises a smaller one to 100 eps (2.2e-14) with a warning,
so it is refused here instead; above 1e-3 the samples are not worth the name."""
DEFAULT_CHUNK_S = 120.0
"""Seconds of motion per chunk (one on_chunk call)."""
MAX_STEPS = 10**8
"""The most RK4 steps one run may take (about 1.5 h of CPU time at ~53 us a step: four
``aba`` calls and the Python around them)."""


class PinocchioEngineError(EngineError):
    """A Pinocchio run that cannot be done as asked (one-line message)."""


@dataclass(frozen=True)
class PinocchioOptions:
    integrator: str = _option("RK4", "--integrator", "RK4 (fixed step, MuJoCo's step "
                              "semantics) or DOP853 (scipy, error-controlled)")
    dt_s: float | None = _option(None, "--dt", "RK4 step, s (default: the MuJoCo engine's "
                                 "step rule, an integer divisor of the sampling interval)")
    omega_dt_rad: float | None = _option(
        None, "--omega-dt", "RK4 step as Omega dt, rad (Omega the rate bound), shortened to "
        "an integer divisor of the sampling interval; instead of --dt")
    rtol: float | None = _option(None, "--rtol", "DOP853 relative tolerance (default "
                                 f"{DEFAULT_RTOL:g}; absolute tolerance rtol times each "
                                 "state component's scale)")
    friction: str = _option("config", None, "slug friction: config (the configuration's "
                            "friction law, at every derivative evaluation) or none")
    inertia: str = _option("paper", "--inertia", "bus inertia: paper (A, B, C set) or "
                           "geometry (the C engine's option, the same compiled bus)")


class PinocchioEngine:
    name = "pinocchio"
    description = ("the MuJoCo model's bodies as a Pinocchio model, its articulated-body "
                   "forward dynamics integrated by a quaternion RK4 or scipy's DOP853")
    models = MODELS
    options = PinocchioOptions
    install_hint = "pip install 'amaps-mj[pinocchio]' (the pin package, 4.1.0 or later)"
    adaptive = AdaptiveIntegrator("rtol", (("integrator", "DOP853"),))
    """scipy's DOP853, selected by ``integrator``, with the tolerance ``rtol``."""
    peers = PeerRuns(free_model="free", pinned_model="full", frictionless={"friction": "none"},
                     fixed_step={"integrator": "RK4"})
    validation = ValidationPlan(
        integrators=(("RK4", 4),), short_grid=True, cost_factor=6.0,
        note="RK4 only: DOP853 is error-controlled (no step grid); its agreement is tested "
             "in tests/test_pinocchio_engine.py")
    """What ``amaps-mj validate`` runs here: the quaternion RK4 (order 4) through the
    ``integrator`` option and the step ``dt_s``, on the rigid bus ``rigid`` (against the
    exact solution) and the damped ``full`` model (against the analytic engine), with the
    energy balance, on the quick grid (Python around ``aba``: about 6 times the C engine's
    CPU time a step, measured on case K at 5 ms)."""

    def available(self) -> bool:
        return modules_available("pinocchio")

    def optional_columns(self, model: str) -> tuple[str, ...]:
        return ()

    def versions(self) -> dict[str, str]:
        return package_versions("pin", "numpy", "scipy")

    def run(self, cfg: AmapsConfig, model: str, *, t_end_s: float,
            sample_dt_s: float | None = None, on_chunk: OnChunk | None = None,
            keep: bool = True, **options) -> Run:
        check_model(self, model)
        o = make_options(self, **options)
        return simulate(cfg, model, integrator=o.integrator, dt_s=o.dt_s,
                        omega_dt_rad=o.omega_dt_rad, rtol=o.rtol,
                        friction=o.friction, inertia=o.inertia, t_end_s=t_end_s,
                        sample_dt_s=sample_dt_s, on_chunk=on_chunk, keep=keep)


ENGINE = PinocchioEngine()


# ------------------------------------------------------------------------ the model
def _quat_matrix(q: np.ndarray) -> np.ndarray:
    """R(q) (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


class PinocchioModel:
    """The Pinocchio model of a compiled MuJoCo AMAPS model and the right-hand side of
    y = (qpos, v, E) (module docstring).

    Args:
        physics: an :class:`amaps_mj.physics.AmapsPhysics` (or its damper-list form): its
            ``model`` is read, its initial state and formulas are used.
        friction: "config" (the configuration's law on each of ``physics.damper_entries()``)
            or "none".
    """

    def __init__(self, physics, friction: str = "config"):
        import mujoco
        import pinocchio as pin

        from analytic import slug

        self.pin = pin
        mj = physics.model
        self.physics = physics
        model = pin.Model()
        model.gravity = pin.Motion.Zero()
        joint_of_body = {0: 0}
        self.quats: list[tuple[int, int]] = []
        """(qpos address of a quaternion, dof address of its body rates)."""
        self.free: list[tuple[int, int, int]] = []
        """(qpos address of the position, dof address of the linear velocity, qpos address
        of the quaternion) of each free joint."""
        self.hinges: list[tuple[int, int]] = []
        """(qpos address, dof address) of each hinge."""
        perm = np.arange(mj.nq)
        for b in range(1, mj.nbody):
            if mj.body_jntnum[b] != 1:
                raise PinocchioEngineError(
                    f"body {mj.body(b).name!r} has {mj.body_jntnum[b]} joints; the pinocchio "
                    "engine reads bodies of one joint each (the AMAPS models)")
            j = int(mj.body_jntadr[b])
            if np.any(mj.jnt_pos[j] != 0.0) or mj.dof_armature[mj.jnt_dofadr[j]] != 0.0 \
                    or mj.dof_damping[mj.jnt_dofadr[j]] != 0.0 or mj.jnt_stiffness[j] != 0.0:
                raise PinocchioEngineError(f"joint {mj.joint(j).name!r} is off its body's "
                                           "origin or has armature, damping or stiffness")
            kind = int(mj.jnt_type[j])
            qa, da = int(mj.jnt_qposadr[j]), int(mj.jnt_dofadr[j])
            if kind == mujoco.mjtJoint.mjJNT_FREE:
                jm = pin.JointModelFreeFlyer()
                self.free.append((qa, da, qa + 3))
                self.quats.append((qa + 3, da + 3))
                perm[qa + 3:qa + 7] = [qa + 4, qa + 5, qa + 6, qa + 3]  # wxyz -> xyzw
            elif kind == mujoco.mjtJoint.mjJNT_BALL:
                jm = pin.JointModelSpherical()
                self.quats.append((qa, da))
                perm[qa:qa + 4] = [qa + 1, qa + 2, qa + 3, qa]
            elif kind == mujoco.mjtJoint.mjJNT_HINGE:
                jm = pin.JointModelRevoluteUnaligned(np.array(mj.jnt_axis[j], float))
                self.hinges.append((qa, da))
            else:
                raise PinocchioEngineError(f"joint {mj.joint(j).name!r}: a slide joint is "
                                           "not an AMAPS joint")
            rot = np.empty(9)
            mujoco.mju_quat2Mat(rot, mj.body_quat[b])
            placement = pin.SE3(rot.reshape(3, 3), np.array(mj.body_pos[b], float))
            jid = model.addJoint(joint_of_body[int(mj.body_parentid[b])], jm, placement,
                                 mj.joint(j).name)
            if model.idx_qs[jid] != qa or model.idx_vs[jid] != da:
                raise PinocchioEngineError("the Pinocchio joint order differs from MuJoCo's")
            mujoco.mju_quat2Mat(rot, mj.body_iquat[b])
            r = rot.reshape(3, 3)
            inertia = pin.Inertia(float(mj.body_mass[b]), np.array(mj.body_ipos[b], float),
                                  r @ np.diag(mj.body_inertia[b]) @ r.T)
            model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
            joint_of_body[b] = jid
        self.model, self.data = model, model.createData()
        self.nq, self.nv = int(mj.nq), int(mj.nv)
        self.perm = perm
        entries = physics.damper_entries() if friction == "config" else ()
        self.damper_acts = np.array([int(mj.actuator_actadr[mj.actuator(e[2]).id])
                                     for e in entries], int)
        """Index in MuJoCo's ``act`` of each damper's dissipated energy."""
        self.dampers = [(int(mj.joint(joint).dofadr[0]), float(k), float(c))
                        for k, joint, _, c in entries]
        """(dof address, coefficient, crossover rate rad/s) of each damped hinge."""
        self.callback_law = slug.friction_law(physics.cfg.friction_law).callback_law
        """The law's scalar kernel (the MuJoCo callback's form: for Blasius the square-root
        form of :func:`analytic.slug.blasius_law_roots`, a few ulp from the pow form)."""
        self.nd = len(entries)
        self.na = int(mj.na)
        self.evaluations = 0
        """Derivative (and friction-torque) evaluations so far."""

    # ------------------------------------------------------------------ conversions
    def normalized(self, qpos: np.ndarray) -> np.ndarray:
        """qpos with each quaternion normalized (a copy)."""
        q = np.array(qpos, float)
        for a, _ in self.quats:
            q[a:a + 4] /= math.sqrt(q[a] ** 2 + q[a + 1] ** 2 + q[a + 2] ** 2 + q[a + 3] ** 2)
        return q

    def pin_q(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration (quaternions x, y, z, w) of a normalized MuJoCo qpos."""
        return qpos[self.perm]

    def to_state(self, row: np.ndarray) -> np.ndarray:
        """y (module docstring) of a MuJoCo state row (time, qpos, qvel, act)."""
        nq, nv = self.nq, self.nv
        qpos, qvel = row[1:1 + nq], np.array(row[1 + nq:1 + nq + nv], float)
        act = row[1 + nq + nv:]
        for _, lv, qa in self.free:
            qvel[lv:lv + 3] = _quat_matrix(self.normalized(qpos)[qa:qa + 4]).T @ qvel[lv:lv + 3]
        return np.concatenate([qpos, qvel, act[self.damper_acts]])

    def to_rows(self, t: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """MuJoCo state rows (time, qpos (quaternions normalized), qvel (free: the world
        velocity), act (the dampers' E)) of states ys (N, len(y)) at times t."""
        nq, nv = self.nq, self.nv
        rows = np.zeros((len(t), 1 + nq + nv + self.na))
        rows[:, 0] = t
        for i, y in enumerate(ys):
            qpos = self.normalized(y[:nq])
            v = np.array(y[nq:nq + nv])
            for _, lv, qa in self.free:
                v[lv:lv + 3] = _quat_matrix(qpos[qa:qa + 4]) @ v[lv:lv + 3]
            rows[i, 1:1 + nq] = qpos
            rows[i, 1 + nq:1 + nq + nv] = v
            rows[i, 1 + nq + nv + self.damper_acts] = y[nq + nv:]
        return rows

    # ---------------------------------------------------------------- the dynamics
    def torques(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(tau (nv,) N m: each slug's friction torque on its hinge, P (nd,) W)."""
        tau, power = np.zeros(self.nv), np.zeros(self.nd)
        for i, (dof, k, crossover) in enumerate(self.dampers):
            tau[dof], power[i] = self.callback_law(float(v[dof]), k, crossover)
        return tau, power

    def accelerations(self, qpos: np.ndarray, v: np.ndarray,
                      tau: np.ndarray | None = None) -> np.ndarray:
        """Pinocchio's dv/dt (aba) at a MuJoCo qpos and a Pinocchio velocity, torques
        ``tau`` (default none)."""
        tau = np.zeros(self.nv) if tau is None else tau
        return self.pin.aba(self.model, self.data, self.pin_q(self.normalized(qpos)), v, tau)

    def mujoco_qacc(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """The accelerations in MuJoCo's convention (``qacc``: the free joint's linear part
        the world acceleration of the bus origin) at a MuJoCo (qpos, qvel), the friction
        torques on: Pinocchio's d(R^T v_world)/dt = R^T a_world - w x v_lin turned back."""
        qn = self.normalized(qpos)
        v = np.array(qvel, float)
        rots = {}
        for _, lv, qa in self.free:
            rots[lv] = _quat_matrix(qn[qa:qa + 4])
            v[lv:lv + 3] = rots[lv].T @ v[lv:lv + 3]
        a = np.array(self.accelerations(qpos, v, self.torques(v)[0]))
        for _, lv, _ in self.free:
            a[lv:lv + 3] = rots[lv] @ (a[lv:lv + 3] + np.cross(v[lv + 3:lv + 6], v[lv:lv + 3]))
        return a

    def derivative(self, y: np.ndarray) -> np.ndarray:
        """dy/dt (module docstring). Scalar arithmetic on Python floats around one ``aba``
        call (numpy scalars cost several times more at this size)."""
        self.evaluations += 1
        nq, nv = self.nq, self.nv
        yl = y.tolist()
        qn = yl[:nq]
        for a, _ in self.quats:
            s = 1.0 / math.sqrt(qn[a] ** 2 + qn[a + 1] ** 2 + qn[a + 2] ** 2 + qn[a + 3] ** 2)
            qn[a:a + 4] = [qn[a] * s, qn[a + 1] * s, qn[a + 2] * s, qn[a + 3] * s]
        tau = [0.0] * nv
        power = []
        for dof, k, crossover in self.dampers:
            q, p = self.callback_law(yl[nq + dof], k, crossover)
            tau[dof] = q
            power.append(p)
        acc = self.pin.aba(self.model, self.data, np.array([qn[i] for i in self.perm]),
                           y[nq:nq + nv], np.array(tau))
        dq = [0.0] * nq
        for a, d in self.quats:
            q0, q1, q2, q3 = yl[a:a + 4]
            w1, w2, w3 = yl[nq + d:nq + d + 3]
            dq[a:a + 4] = [0.5 * (-q1 * w1 - q2 * w2 - q3 * w3),
                           0.5 * (q0 * w1 + q2 * w3 - q3 * w2),
                           0.5 * (q0 * w2 - q1 * w3 + q3 * w1),
                           0.5 * (q0 * w3 + q1 * w2 - q2 * w1)]
        for p, lv, qa in self.free:
            w, x, yq, z = qn[qa:qa + 4]
            u1, u2, u3 = yl[nq + lv:nq + lv + 3]
            dq[p:p + 3] = [
                (1 - 2 * (yq * yq + z * z)) * u1 + 2 * (x * yq - w * z) * u2
                + 2 * (x * z + w * yq) * u3,
                2 * (x * yq + w * z) * u1 + (1 - 2 * (x * x + z * z)) * u2
                + 2 * (yq * z - w * x) * u3,
                2 * (x * z - w * yq) * u1 + 2 * (yq * z + w * x) * u2
                + (1 - 2 * (x * x + yq * yq)) * u3]
        for a, d in self.hinges:
            dq[a] = yl[nq + d]
        return np.concatenate((dq, acc, power))

    def kinetic_energy(self, y: np.ndarray) -> float:
        """Pinocchio's kinetic energy of state y, J (``computeKineticEnergy``)."""
        nq, nv = self.nq, self.nv
        q = self.pin_q(self.normalized(y[:nq]))
        return float(self.pin.computeKineticEnergy(self.model, self.data, q, y[nq:nq + nv]))

    def rk4_step(self, y: np.ndarray, dt: float) -> np.ndarray:
        """One classical RK4 step of y, the quaternions normalized after it."""
        f = self.derivative
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y = y + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        for a, _ in self.quats:
            y[a:a + 4] /= math.sqrt(y[a] ** 2 + y[a + 1] ** 2 + y[a + 2] ** 2 + y[a + 3] ** 2)
        return y

    def scales(self, rate_rad_s: float, energy_j: float) -> np.ndarray:
        """Each component's scale for DOP853's absolute tolerance: 1 for quaternions and
        angles, the largest mass-centre offset (m, 1 m if none) for positions, the rate
        bound for rates (times the offset for velocities), T0 for E."""
        length = self.physics.mass.rho_max_m() or 1.0
        s = np.ones(self.nq + self.nv + self.nd)
        s[self.nq:self.nq + self.nv] = rate_rad_s
        for p, lv, _ in self.free:
            s[p:p + 3] = length
            s[self.nq + lv:self.nq + lv + 3] = rate_rad_s * length
        s[self.nq + self.nv:] = energy_j
        return s


# -------------------------------------------------------------------------- simulate
def _check(cfg: AmapsConfig, model: str, integrator: str, dt_s, omega_dt_rad, rtol,
           friction: str, inertia: str, t_end_s: float, sample_dt_s) -> float:
    """The arguments' domains (one line each); returns the sampling interval, s."""
    from analytic.integrate import default_sample_dt

    if model not in MODELS:
        raise PinocchioEngineError(f"unknown Pinocchio model {model!r}; choose one of "
                                   f"{', '.join(MODELS)}")
    if integrator not in INTEGRATORS:
        raise PinocchioEngineError(f"unknown Pinocchio integrator {integrator!r}; choose one "
                                   f"of {', '.join(INTEGRATORS)}")
    if friction not in FRICTIONS:
        raise PinocchioEngineError(f"friction must be one of {', '.join(FRICTIONS)}, got "
                                   f"{friction!r}")
    if dt_s is not None and omega_dt_rad is not None:
        raise PinocchioEngineError("give the step as --dt or as --omega-dt, not both")
    if integrator == "RK4" and rtol is not None:
        raise PinocchioEngineError("--rtol applies to the DOP853 integrator (RK4 takes --dt)")
    if integrator == "DOP853":
        if dt_s is not None or omega_dt_rad is not None:
            raise PinocchioEngineError("--dt and --omega-dt apply to the RK4 integrator "
                                       "(DOP853 takes --rtol)")
        r = DEFAULT_RTOL if rtol is None else rtol
        if not (math.isfinite(r) and RTOL_RANGE[0] <= r <= RTOL_RANGE[1]):
            raise PinocchioEngineError(f"--rtol must lie in [{RTOL_RANGE[0]:.3g}, "
                                       f"{RTOL_RANGE[1]:g}], got {rtol!r}")
    if inertia not in ("paper", "geometry"):
        raise PinocchioEngineError(f"--inertia must be paper or geometry, got {inertia!r}")
    if not cfg.original_geometry and model != "full":
        raise PinocchioEngineError(f"a damper list (docs/model.md §15) is built on the pinned "
                                   f"bus only: use --model full, not {model!r}")
    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise PinocchioEngineError(f"run length must be positive, got {t_end_s!r} s")
    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else float(sample_dt_s)
    if not (sample_dt > 0.0 and math.isfinite(sample_dt)):
        raise PinocchioEngineError(f"sample interval must be positive, got {sample_dt_s!r} s")
    return sample_dt


def simulate(cfg: AmapsConfig, model: str = "full", *, integrator: str = "RK4",
             dt_s: float | None = None, omega_dt_rad: float | None = None,
             rtol: float | None = None, friction: str = "config",
             inertia: str = "paper", t_end_s: float = 1800.0, sample_dt_s: float | None = None,
             on_chunk: OnChunk | None = None, keep: bool = True,
             chunk_s: float = DEFAULT_CHUNK_S) -> Run:
    """Run the Pinocchio model ``full``, ``free`` or ``rigid`` (module docstring) for
    t_end_s (``friction`` does not apply to ``rigid``, which has no slug).

    ``on_chunk(columns)`` gets the t = 0 sample, then each chunk of ``chunk_s`` seconds
    (True stops; Ctrl-C keeps the samples so far). A non-finite state stops the run with one
    :class:`PinocchioEngineError` line. ``keep=False``: the Run holds the last block, the
    summary streamed over all (:class:`analytic.streaming.StreamingSummary`).
    """
    from amaps_mj.engines.mujoco_c import SampleBlocks
    from amaps_mj.physics import make_physics
    from analytic.streaming import StreamingSummary

    sample_dt = _check(cfg, model, integrator, dt_s, omega_dt_rad, rtol, friction, inertia,
                       t_end_s, sample_dt_s)
    physics = make_physics(cfg, joint=MODEL_JOINTS[model], slug=MODEL_SLUG[model],
                           inertia=inertia, integrator="RK4",
                           dt_s=dt_s if integrator == "RK4" else None, sample_dt_s=sample_dt,
                           omega_dt_rad=omega_dt_rad if integrator == "RK4" else None)
    pm = PinocchioModel(physics, friction if MODEL_SLUG[model] else "none")
    y0 = pm.to_state(physics.state_vector())
    t0_j = physics.kinetic_energy
    streams = () if keep else (StreamingSummary(physics.cfg.energy_final_J),)
    blocks = SampleBlocks(keep, streams, on_chunk)
    own_t = []

    def emit_first():
        rows = pm.to_rows(np.zeros(1), y0[None])
        cols = physics.columns(np.zeros(1), rows, with_mujoco=False)
        own_t.append(_own_energy_error(pm, y0[None], cols))
        blocks.add_first(rows, cols)

    def emit(t: np.ndarray, ys: np.ndarray, t_prev: float) -> bool:
        finite = np.isfinite(ys).all(axis=1)
        if not finite.all():
            i = int(np.argmin(finite))
            t_a = t_prev if i == 0 else float(t[i - 1])
            raise PinocchioEngineError(
                f"the Pinocchio run failed between t = {t_a:.6g} s and {t[i]:.6g} s: the "
                f"state became non-finite ({integrator}; a too large step or tolerance is "
                "the usual cause)")
        rows = pm.to_rows(t, ys)
        cols = physics.columns(t, rows, with_mujoco=False)
        own_t.append(_own_energy_error(pm, ys, cols))
        return blocks.add(rows, cols)

    emit_first()
    wall0 = time.perf_counter()
    if integrator == "RK4":
        steps, interrupted, extra = _run_rk4(pm, physics, y0, t_end_s, sample_dt, chunk_s,
                                             emit)
    else:
        r = DEFAULT_RTOL if rtol is None else float(rtol)
        steps, interrupted, extra = _run_dop853(pm, physics, y0, t_end_s, sample_dt, chunk_s,
                                                r, t0_j, emit)
    wall = time.perf_counter() - wall0
    interrupted = interrupted or blocks.interrupted
    extra.update({
        "integrator": integrator, "friction": friction if MODEL_SLUG[model] else "none",
        "friction_law": physics.cfg.friction_law if pm.nd else None,
        "derivative_evaluations": pm.evaluations,
        "torque_evaluations": pm.evaluations if pm.nd else 0,
        "dt_rate_bound_rad_s": physics.rate_bound,
        "steps_per_wall_s": steps / wall if wall > 0 else None,
        "pin_T_vs_formula_max_rel": (max(own_t) / t0_j if own_t and own_t[0] is not None
                                     else None),
        "initial_state": "the MuJoCo engine's (amaps_mj.physics.AmapsPhysics."
                         "set_initial_state)"})
    options = {"integrator": integrator, "friction": extra["friction"], "inertia": inertia}
    if integrator == "RK4":
        options["dt_s"] = extra["dt_s"]
    else:
        options["rtol"] = extra["rtol"]
    return Run(engine=ENGINE.name, model=model, cfg=physics.cfg, columns=blocks.columns(),
               steps=steps, wall_s=wall, interrupted=interrupted, options=options,
               extra_summary=extra, kept=keep,
               streamed_summary=None if keep else streams[0].result())


def _own_energy_error(pm: PinocchioModel, ys: np.ndarray, cols: dict) -> float | None:
    """Largest |Pinocchio's kinetic energy - the T_J formula| of a block, J (None for a
    model with a gyrostat rotor, whose T_J leaves out the rotor's axial energy)."""
    if pm.physics.has_rotor:
        return None
    return float(max(abs(pm.kinetic_energy(y) - t) for y, t in zip(ys, cols["T_J"],
                                                                    strict=True)))


def _run_rk4(pm, physics, y0, t_end_s, sample_dt, chunk_s, emit):
    """The fixed-step loop: (steps, interrupted, extra summary entries)."""
    from amaps_mj import step_size

    dt = physics.dt
    every = max(1, round(sample_dt / dt))
    n_total = max(1, math.ceil(t_end_s / dt * (1.0 - 1e-12)))
    if n_total > MAX_STEPS:
        raise PinocchioEngineError(
            f"the run would take {n_total:.3g} RK4 steps ({t_end_s:.3g} s at dt = {dt:.3g} "
            f"s); at most {MAX_STEPS:.0e}: shorten the run or lengthen the step")
    per_chunk = max(1, round(chunk_s / (every * dt)))
    y, steps, t_prev, interrupted, stop = y0.copy(), 0, 0.0, False, False
    while steps < n_total and not stop:
        ys, idx = [], []
        try:
            while len(ys) < per_chunk and steps < n_total:
                for _ in range(min(every, n_total - steps)):
                    y = pm.rk4_step(y, dt)
                    steps += 1
                ys.append(y.copy())
                idx.append(steps)
        except KeyboardInterrupt:
            interrupted = True
        if ys:
            t = np.asarray(idx, float) * dt
            stop = emit(t, np.array(ys), t_prev)
            t_prev = float(t[-1])
        if interrupted:
            break
    return steps, interrupted, {
        "dt_s": dt, "sample_dt_effective_s": every * dt,
        "dt_times_rate_bound_rad": dt * physics.rate_bound,
        "dt_rule": step_size.rule_text("RK4")}


def _run_dop853(pm, physics, y0, t_end_s, sample_dt, chunk_s, rtol, t0_j, emit):
    """scipy's DOP853 sampled by its dense output: (steps, interrupted, extra entries)."""
    from scipy.integrate import DOP853

    from analytic.streaming import SampleGrid

    grid = SampleGrid(t_end_s, sample_dt)
    atol = rtol * pm.scales(physics.rate_bound, t0_j)
    solver = DOP853(lambda t, y: pm.derivative(y), 0.0, y0, t_end_s, rtol=rtol, atol=atol)
    per_chunk = max(1, round(chunk_s / sample_dt))
    i_next, t_prev, steps, interrupted, stop = 1, 0.0, 0, False, False
    ts, ys = [], []
    try:
        while i_next < grid.n and not stop:
            msg = solver.step()
            if solver.status == "failed":
                raise PinocchioEngineError(f"DOP853 failed at t = {solver.t:.6g} s: {msg}")
            steps += 1
            n_le = grid.count_le(solver.t) if solver.status == "running" else grid.n
            if n_le > i_next:
                t = grid.times(i_next, n_le)
                ys.extend(solver.dense_output()(t).T)
                ts.extend(t)
                i_next = n_le
            if len(ts) >= per_chunk or (i_next >= grid.n and ts):
                stop = emit(np.array(ts), np.array(ys), t_prev)
                t_prev = ts[-1]
                ts, ys = [], []
    except KeyboardInterrupt:
        interrupted = True
        if ts:
            emit(np.array(ts), np.array(ys), t_prev)
    return steps, interrupted, {"rtol": rtol, "sample_dt_effective_s": sample_dt}

"""The Warp engine: the MuJoCo engine's model (:class:`amaps_mj.physics.AmapsPhysics`),
stepped by MuJoCo Warp (MuJoCo in NVIDIA Warp), float32, on a CUDA GPU when one is
present and on the CPU otherwise.

Same models (``full``: ball joint, ``free``: free joint), inertias (paper, geometry), step
rule (:mod:`amaps_mj.step_size`, same default) and columns as the C engine
(:mod:`amaps_mj.engines.mujoco_c`): the Warp states (float32) become the C engine's
state rows (time, qpos, qvel, act, in float64) and :meth:`AmapsPhysics.columns` computes
the columns from them (its ``mj_*`` diagnostics are then the C library's, evaluated in
float64 on Warp's float32 states). The row time is the step count times dt in float64
(Warp's own ``data.time`` is a float32 sum, 2 ms off after 6 h).

Precision: float32, as MuJoCo Warp has it (no float64 build). What float32 costs on
this problem (energy balance, |h| drift, nutation angle against the analytic model, as
functions of run length and step) is measured by ``python -m amaps_mj.reports.warp_float32``
into reports/validation/warp.md; ``amaps-mj validate`` holds Warp against the exact and
analytic references on a grid of its own with float32 error floors
(:data:`VALIDATION_GRID`, :data:`VALIDATION_FLOORS`, ``WarpEngine.validation``).
Integrators: RK4 and Euler (MuJoCo Warp's own ``rungekutta4`` and ``euler``); implicit and
implicitfast are refused (not validated here against the C engine; on this model
implicitfast equals Euler, :mod:`amaps_mj.step_size`).

Model on the device: ``mujoco_warp.put_model`` of a copy of the C model with the energy
flag cleared (Warp would compute MuJoCo's energies at every stage; the columns compute
them from the state) and contacts and constraints disabled (the model has neither: no
geom collides, no equality or limit), and ``put_data(..., njmax=0, nconmax=0)``: no
constraint rows. Both leave the dynamics as they are (the same state to the last bit
after 100 steps, measured) and cost 1/2.3 of a step with the default buffers, where every
stage runs the constraint solver (measured by the study, reports/validation/warp.md). Euler's
implicit joint damping is disabled too (``mjDSBL_EULERDAMP``): the model has no joint
damping (the C engine's ``mj_Euler`` skips that solve when all damping is zero), and
MuJoCo Warp 4.0.0's Euler always does it, from ``efc.Ma``, which is left unset when
constraints are disabled: the step then comes out wrong (measured: no slug motion at
all, the energy lost 0 where C loses 9.4e-4 J in 0.5 s; tests/test_warp_engine.py).

The slug friction, stage by stage
---------------------------------
``Model.callback.passive`` is called by MuJoCo Warp at the end of its ``passive`` stage,
inside every forward evaluation: once per Euler step, at each of the four stages of an
RK4 step (tests/test_warp_engine.py counts the calls). It launches one kernel,
:func:`_kernels` ``passive``, that does what the C engine's callback
(:mod:`amaps_mj.damping`) does: Q = -K sign(a')|a'|^(7/4) (N m) added to
``qfrc_passive[slug dof]`` and P = K|a'|^(11/4) (W) written into the ``ctrl`` of the
energy actuator, whose activation E obeys dE/dt = ctrl (``fwd_actuation`` runs after
``passive``), so the dissipated energy E (J) is integrated by Warp's integrator at its
own order, as in the C engine and MJX. The law itself is written once, as the Warp
function ``blasius_law`` in :func:`_kernels`: the arithmetic of the C callback's kernel
:func:`analytic.slug.blasius_law_roots` (|a'|^(3/4) = sqrt(|a'|) sqrt(sqrt(|a'|))) in
float32; tests/test_warp_engine.py holds it bitwise against that arithmetic in float32
and to float32 rounding against :func:`analytic.slug.blasius_law`. Blasius is the only
law offered (another friction law is refused).

Run loop
--------
A step is ``mujoco_warp.step`` (a Python function that launches about 220 kernels); on a
CUDA device one step is captured as a CUDA graph and replayed. The kernels are compiled
once per machine (Warp's kernel cache; 133 s with an empty cache on a loaded 2-core CPU),
loaded in 1.4 s by a later process: a first step, the state then put back, timed as
``compile_s``. The state is read back every sample (k = round(sample_dt / dt)
steps); every ``chunk_s`` of motion the rows become columns and go to ``on_chunk`` (True
stops; Ctrl-C keeps the samples so far), as in the C engine. A non-finite value stops
the run with one :class:`WarpEngineError`. On the CPU a step costs milliseconds (the
launches, not the arithmetic): the GPU is what MuJoCo Warp is for.

Batches: :meth:`WarpEngine.run_batch` steps several initial states of one model in the
``nworld`` worlds of one MuJoCo Warp data (:mod:`amaps_mj.engines.warp_batch`: one dt
and one K per world, the passive kernel one thread per world), each run stopping at its
own ``on_chunk``; the ambiguity sweeps use it.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import io
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from amaps_mj.engines.base import (
    EngineError,
    PeerRuns,
    Threshold,
    ValidationPlan,
    check_model,
    make_options,
    modules_available,
    package_versions,
)
from amaps_mj.engines.base import option as _option
from amaps_mj.engines.mujoco_c import (
    MODEL_JOINTS,
    MODEL_SLUG,
    MujocoEngine,
    MujocoOptions,
    SampleBlocks,
    check_finite_rows,
    check_friction,
    mujoco_side_summary,
    physics_entries,
)
from amaps_mj.mujoco_side_stream import MujocoSideStream
from analytic.config import AmapsConfig
from analytic.run import Run
from analytic.streaming import StreamingSummary

INTEGRATORS = ("RK4", "Euler")
"""The MuJoCo integrators this engine offers (module docstring)."""

LAWS = ("blasius",)
"""The friction laws (:data:`analytic.slug.FRICTION_LAWS`) with a Warp kernel."""

DEVICES = ("auto", "cpu", "cuda")
"""``device`` option: auto (Warp's preferred device: the first CUDA GPU, else the CPU)."""

DEFAULT_CHUNK_S = 120.0
"""Seconds of motion per chunk (one on_chunk call), as in the C engine."""

PRECISION = "float32"

VALIDATION_GRID = {
    "rigid_periods": {4: 20, 1: 10},
    "rigid_steps": {4: (1.0, 0.5), 1: (8e-3, 4e-3)},
    "damped_window_s": {4: 300.0, 1: 60.0},
    "damped_steps": {4: (0.4, 0.2, 0.1), 1: (4e-3, 2e-3)},
}
"""``amaps-mj validate``'s steps (s) and windows on this engine: RK4 on validate's shared
windows (20 nutation periods, 300 s), Euler on shorter ones (10 periods, 60 s). Chosen so
that each step pair whose order is measured has errors at least 10 times the float32
floor (:data:`VALIDATION_FLOORS`): RK4 at coarse rigid steps (1.0 and 0.5 s, Omega dt 1.0
and 0.5 rad, the step limit and half of it; the C engine measures orders 3.9 in w and
attitude there, 4.0 at finer steps), Euler at Omega dt 0.008 and 0.004 rad, where its
errors are 1e-5 to 1e-2 and first order (C on these windows: 1.0 to 1.13; over 20 periods
the 8/4 ms pair reads 1.28 in |h|). Float32 rounding grows with the number of steps
(attitude 1.3e-3 rad after 90000 rigid Euler steps against 6e-5 after 45000), which
bounds Euler's steps from below and its windows from above. The damped RK4 steps 0.4,
0.2 and 0.1 s show the floor (T and theta stop converging below 0.4 s). The same grid
in quick and full mode; its cost is measured in reports/validation/README.md (wall s of
each run)."""

VALIDATION_FLOORS = (
    ("rigid/RK4/w", 6e-07), ("rigid/RK4/attitude", 2e-05), ("rigid/RK4/T_drift", 3e-06),
    ("rigid/RK4/h_drift", 2e-06), ("rigid/Euler/w", 2e-07), ("rigid/Euler/attitude", 4e-05),
    ("rigid/Euler/T_drift", 2e-06), ("rigid/Euler/h_drift", 3e-06),
    ("damped/RK4/T", 5e-06), ("damped/RK4/theta", 3e-05), ("damped/RK4/alpha", 5e-05),
    ("damped/RK4/w", 2e-05), ("damped/RK4/attitude", 2e-04), ("damped/RK4/h_drift", 3e-06),
    ("damped/RK4/energy_balance", 5e-06), ("damped/Euler/T", 2e-05),
    ("damped/Euler/theta", 4e-06), ("damped/Euler/alpha", 4e-05), ("damped/Euler/w", 5e-06),
    ("damped/Euler/attitude", 2e-04), ("damped/Euler/h_drift", 8e-06),
    ("damped/Euler/energy_balance", 2e-05),
)
"""The float32 floor of each error of each check and integrator on :data:`VALIDATION_GRID`
(``kind/integrator/error``: relative, attitude in rad): twice the largest |Warp error - C
engine error| at the same step (at least float32's eps), rounded up to one digit, as
measured and printed by benchmarks/bench_warp_floors.py
(benchmarks/results/warp_floors.md; Warp on the CPU gives the same bits run after run).
They grow with the number of steps and are largest in the attitude (2e-4 rad over 1500
damped RK4 steps and over 30000 damped Euler steps) and the damped state, smallest in the
rigid rates (eps): one float64-style constant would either hide Warp's RK4 orders or let
rounding into them. 10 times the floor (validate's floor_factor) lies below the errors of
every step pair whose order validate measures: rigid RK4 w and attitude at 1.0/0.5 s
(3.9), rigid Euler (1.07 to 1.18; its T drift lies at the floor) and damped Euler (1.0)
in every error; RK4's damped errors reach the floor at 0.2 s."""


class WarpEngineError(EngineError):
    """A Warp run that cannot be done as asked, or that went wrong (one line)."""


@dataclass(frozen=True)
class WarpOptions(MujocoOptions):
    """The C engine's options (step, inertia), the integrators offered, the device."""

    integrator: str = _option("RK4", "--integrator", "MuJoCo integrator: RK4 or Euler "
                              "(implicit and implicitfast are not offered by warp)")
    device: str = _option("auto", None, "Warp device: auto (the first CUDA GPU, else the "
                          "CPU), cpu or cuda")


class WarpEngine(MujocoEngine):
    """The C engine's model, models and options, stepped by MuJoCo Warp (:func:`simulate`)."""

    name = "warp"
    description = ("the MuJoCo engine's model stepped by MuJoCo Warp, float32, on a CUDA "
                   "GPU or the CPU, the slug friction at every integrator stage")
    options = WarpOptions
    peers = PeerRuns(free_model="free", pinned_model="full", frictionless={"friction": "none"},
                     fixed_step={"integrator": "RK4"}, precision="float32")
    validation = ValidationPlan(
        integrators=(("RK4", 4), ("Euler", 1)),
        full_grid=VALIDATION_GRID, quick_grid=VALIDATION_GRID,
        rounding_floor=Threshold(
            max(v for _, v in VALIDATION_FLOORS),
            "float32 (eps 1.2e-7) rounding accumulated over the grid's 181 to 30000 steps: "
            "each error has its own floor (below), twice the largest |Warp error - C "
            "engine error| at the same integrator and step on this grid (the C engine "
            "runs the same method in float64, so the difference is Warp's float32 part; "
            "measured by benchmarks/bench_warp_floors.py); this value, their largest, is "
            "the floor of any error without its own."),
        error_floors=VALIDATION_FLOORS,
        thresholds=(
            ("damped_T_agreement", Threshold(
                1e-5, "float32: |T - T_analytic| / T0 at RK4 dt 0.1 s (3000 steps) "
                      "measured 2.3e-6, the C engine 1.9e-8 at the same step, so the rest "
                      "is float32 rounding (20 eps; sqrt(3000) eps = 6.5e-6; "
                      "reports/validation/warp.md: 9.7e-7 to 5.2e-6 in energy balance over "
                      "573 to 17190 steps); 1e-5 is 4 times the measured value. A float64 "
                      "engine keeps 1e-6.")),
            ("damped_energy_balance", Threshold(
                1e-5, "float32: max |T + E - T0| / T0 at RK4 dt 0.1 s measured 2.3e-6 (C "
                      "3.9e-9 at the same step), 4 times below; it stands in for RK4's "
                      "energy-balance order, which float32 leaves unmeasurable here "
                      "(reasons as damped_T_agreement)."))),
        cost_factor=400.0,
        note="Float32: RK4 and Euler on the engine's own grid and windows, with float32 "
             "error floors measured per error (benchmarks/bench_warp_floors.py); an order is "
             "measured only on a step pair whose finer error is 10 times above its floor "
             "(RK4 at the coarse rigid steps 1.0 and 0.5 s, Euler at Omega dt 0.008 and "
             "0.004 rad, where its errors are 1e-4 to 1e-2). RK4's damped orders are not "
             "assessed: its errors reach the float32 floor at dt 0.2 s and RK4's limit "
             "(Omega dt <= 1 rad) leaves no coarser step pair, so T and the energy balance "
             "are bounded there instead; the same grid in quick and full mode")
    """What ``amaps-mj validate`` runs here: RK4 (order 4) and Euler (1) on
    :data:`VALIDATION_GRID` with the float32 floors :data:`VALIDATION_FLOORS` and two
    float32 thresholds (each with its reason); a float64 engine's thresholds are not
    changed."""
    install_hint = "pip install 'amaps-mj[warp]' (mujoco-warp and warp-lang)"

    def available(self) -> bool:
        return modules_available("warp", "mujoco_warp", "mujoco")

    def versions(self) -> dict[str, str]:
        return package_versions("mujoco-warp", "warp-lang", "mujoco", "numpy")

    def run(self, cfg: AmapsConfig, model: str, *, t_end_s: float,
            sample_dt_s: float | None = None, on_chunk=None, keep: bool = True,
            **options) -> Run:
        check_model(self, model)
        o = make_options(self, **options)
        check_friction(self, o)
        return simulate(cfg, model, o.integrator, o.dt_s, o.inertia, t_end_s=t_end_s,
                        sample_dt_s=sample_dt_s, on_chunk=on_chunk,
                        omega_dt_rad=o.omega_dt_rad, keep=keep, device=o.device,
                        damped=o.friction == "config")

    def simulate_fn(self):
        return simulate

    def run_batch(self, cfgs, model: str, *, t_end_s: float,
                  sample_dt_s: float | None = None, on_chunk=None, on_end=None,
                  width: int | None = None, **options):
        """Runs of one model from several initial states in the worlds of one MuJoCo
        Warp data (:func:`amaps_mj.engines.warp_batch.run_batch`; the batch path of
        :mod:`amaps_mj.engines.base`)."""
        from amaps_mj.engines import warp_batch

        check_model(self, model)
        o = make_options(self, **options)
        check_friction(self, o, batch=True)
        return warp_batch.run_batch(cfgs, model, o.integrator, o.dt_s, o.inertia,
                                    t_end_s=t_end_s, sample_dt_s=sample_dt_s,
                                    on_chunk=on_chunk, on_end=on_end, width=width,
                                    omega_dt_rad=o.omega_dt_rad, device=o.device)


ENGINE = WarpEngine()


# ------------------------------------------------------------------------ Warp, kernels
@functools.cache
def _warp():
    """(warp, mujoco_warp), initialized with its log quiet (``simulate --json`` writes
    JSON to stdout; Warp reports its devices and module loads there)."""
    with contextlib.redirect_stdout(io.StringIO()):
        import warp as wp

        wp.config.log_level = wp.LOG_ERROR
        wp.init()
        import mujoco_warp as mjw
    return wp, mjw


@functools.cache
def _kernels():
    """The Warp function ``blasius_law`` (the law, in one place) and the two kernels that
    call it: ``passive`` (the passive-force callback's) and ``law`` (an array of rates to
    (Q, P), for tests)."""
    wp, _ = _warp()

    @wp.func
    def blasius_law(alpha_dot: float, k: float):
        # analytic.slug.blasius_law_roots in float32: |a'|^(3/4) = sqrt|a'| sqrt(sqrt|a'|),
        # q = K (|a'| |a'|^(3/4)); Q = -sign(a') q (N m), P = q |a'| (W).
        a = wp.abs(alpha_dot)
        r = wp.sqrt(a)
        q = k * (a * (r * wp.sqrt(r)))
        if alpha_dot < 0.0:
            return q, q * a
        return -q, q * a

    @wp.kernel
    def passive(qvel: wp.array2d(dtype=float), k: wp.array(dtype=float), dof: int,
                ctrl_id: int, qfrc_passive: wp.array2d(dtype=float),
                ctrl: wp.array2d(dtype=float)):
        w = wp.tid()
        q, p = blasius_law(qvel[w, dof], k[w])
        qfrc_passive[w, dof] = qfrc_passive[w, dof] + q
        ctrl[w, ctrl_id] = p

    @wp.kernel
    def law(rates: wp.array(dtype=float), k: float, q_out: wp.array(dtype=float),
            p_out: wp.array(dtype=float)):
        i = wp.tid()
        q, p = blasius_law(rates[i], k)
        q_out[i] = q
        p_out[i] = p

    return {"passive": passive, "law": law}


def blasius_law_warp(alpha_dot_rad_s, k: float) -> tuple[np.ndarray, np.ndarray]:
    """(Q, P) of the Warp function ``blasius_law`` (float32) for an array of rates, rad/s,
    on the CPU: Q = -K sign(a')|a'|^(7/4) (N m), P = K|a'|^(11/4) (W)."""
    wp, _ = _warp()
    rates = np.asarray(alpha_dot_rad_s, dtype=np.float32).ravel()
    with wp.ScopedDevice("cpu"):
        r = wp.array(rates, dtype=float)
        q = wp.zeros(rates.size, dtype=float)
        p = wp.zeros(rates.size, dtype=float)
        wp.launch(_kernels()["law"], dim=rates.size, inputs=[r, float(k)], outputs=[q, p])
        return q.numpy(), p.numpy()


def _device(wp, name: str):
    """The Warp device for the ``device`` option (refused in one line if absent)."""
    if name not in DEVICES:
        raise WarpEngineError(f"-O device={name} is not a Warp device option; choose one "
                              f"of {', '.join(DEVICES)}")
    if name == "auto":
        return wp.get_preferred_device()
    if name == "cuda" and not wp.is_cuda_available():
        raise WarpEngineError("-O device=cuda: Warp finds no CUDA device here (no GPU or no "
                              "driver); use -O device=cpu or auto")
    return wp.get_device(name)


# -------------------------------------------------------------------------- simulate
@dataclass
class WarpModel:
    """The C engine's physics and its MuJoCo Warp twin, ready to step."""

    physics: object
    """The :class:`amaps_mj.physics.AmapsPhysics` (the C model: columns, step rule)."""
    mw: object
    """The mujoco_warp Model (energy flag cleared, contacts and constraints disabled)."""
    dw: object
    """The mujoco_warp Data at the initial state (njmax = nconmax = 0)."""
    device: object
    k: float
    """The friction coefficient, 0 for an undamped run."""
    passive_calls: list
    """[number of passive-callback calls so far] (the callback counts them)."""


def prepare(cfg: AmapsConfig, model: str = "full", integrator: str = "RK4",
            dt_s: float | None = None, inertia: str = "paper",
            sample_dt_s: float | None = None, omega_dt_rad: float | None = None,
            damped: bool = True, device: str = "auto",
            constraint_buffers: bool = False) -> WarpModel:
    """The C engine's :class:`AmapsPhysics` and its MuJoCo Warp model and data at the
    initial state. ``damped=False``: no slug friction (K = 0), for comparisons.
    ``constraint_buffers=True``: the model as it is (contacts, constraints and energy
    enabled) with Warp's default constraint buffers, to measure what they cost."""
    physics = make_physics(cfg, model, integrator, dt_s, inertia, sample_dt_s, omega_dt_rad)
    return put_physics(physics, damped, device, constraint_buffers)


def make_physics(cfg: AmapsConfig, model: str = "full", integrator: str = "RK4",
                 dt_s: float | None = None, inertia: str = "paper",
                 sample_dt_s: float | None = None, omega_dt_rad: float | None = None):
    """The C engine's :class:`AmapsPhysics` of a Warp run (its model, step and initial
    state), what the warp engine cannot run refused in one line."""
    from amaps_mj.physics import AmapsPhysics

    if model not in MODEL_JOINTS:
        raise WarpEngineError(f"unknown Warp model {model!r}; choose one of "
                              f"{', '.join(MODEL_JOINTS)}")
    if integrator not in INTEGRATORS:
        raise WarpEngineError(f"--integrator {integrator} is not offered by the warp engine "
                              f"(not validated against the C engine); choose RK4 or Euler, "
                              f"or --engine mujoco")
    if not cfg.original_geometry:
        raise WarpEngineError("the warp engine runs the paper's one ring only (no damper "
                              "list, docs/model.md §15); use --engine mujoco")
    if cfg.friction_law not in LAWS:
        raise WarpEngineError(f"the warp engine has a Warp kernel for the Blasius law only, "
                              f"not {cfg.friction_law!r}; use --engine mujoco")
    if dt_s is not None and omega_dt_rad is not None:
        raise WarpEngineError("give the step as --dt or as --omega-dt, not both")
    physics = AmapsPhysics(cfg, joint=MODEL_JOINTS[model], inertia=inertia,
                           slug=MODEL_SLUG[model], integrator=integrator, dt_s=dt_s,
                           sample_dt_s=sample_dt_s, omega_dt_rad=omega_dt_rad)
    if physics.has_rotor:
        raise WarpEngineError("the warp engine does not run the gyrostat rotor; use "
                              "--engine mujoco")
    return physics


def put_physics(physics, damped: bool = True, device: str = "auto",
                constraint_buffers: bool = False, nworld: int = 1) -> WarpModel:
    """The MuJoCo Warp model and data of ``physics`` (:func:`make_physics`), ``nworld``
    worlds each at its initial state, the Blasius kernel as the passive callback (one
    thread per world, each world's Q and P from its own slug rate); :func:`prepare`."""
    import mujoco

    from amaps_mj import damping

    wp, mjw = _warp()
    dev = _device(wp, device)
    m = physics.model
    m2 = copy.deepcopy(m)
    if not constraint_buffers:
        m2.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
        m2.opt.disableflags |= (int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
                                | int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
                                | int(mujoco.mjtDisableBit.mjDSBL_EULERDAMP))
    buffers = {} if constraint_buffers else {"njmax": 0, "nconmax": 0}
    k = float(physics.cfg.blasius_K) if damped and physics.has_slug else 0.0
    calls = [0]
    with wp.ScopedDevice(dev), contextlib.redirect_stdout(io.StringIO()):
        mw = mjw.put_model(m2)
        dw = mjw.put_data(m2, physics.data, nworld=nworld, **buffers)
        if physics.has_slug:  # a model without the slug has no friction and no E
            dof = int(physics.layout.alpha_dot)
            ctrl_id = int(m.actuator(damping.ENERGY_ACTUATOR).id)
            k_arr = wp.full(dw.nworld, k, dtype=float)
            kernel = _kernels()["passive"]

            def passive(mw_, dw_):
                calls[0] += 1
                wp.launch(kernel, dim=dw_.nworld, inputs=[dw_.qvel, k_arr, dof, ctrl_id],
                          outputs=[dw_.qfrc_passive, dw_.ctrl])

            mw.callback.passive = passive
    return WarpModel(physics=physics, mw=mw, dw=dw, device=dev, k=k, passive_calls=calls)


def _stepper(p: WarpModel) -> tuple[Callable[[], None], float]:
    """(one step of ``p.dw``, compile_s). The kernels are compiled (or loaded from the
    cache) by a first step, after which the state (time, qpos, qvel, act, ctrl,
    qacc_warmstart) is put back; on a CUDA device one step is then captured as a graph
    and replayed."""
    wp, mjw = _warp()
    names = ("time", "qpos", "qvel", "act", "ctrl", "qacc_warmstart")
    with wp.ScopedDevice(p.device), contextlib.redirect_stdout(io.StringIO()):
        t0 = time.perf_counter()
        saved = {n: wp.clone(getattr(p.dw, n)) for n in names}
        n0 = p.passive_calls[0]
        mjw.step(p.mw, p.dw)
        wp.synchronize_device(p.device)
        compile_s = time.perf_counter() - t0
        for n in names:
            wp.copy(getattr(p.dw, n), saved[n])
        p.passive_calls[0] = n0
    if not p.device.is_cuda:
        return (lambda: mjw.step(p.mw, p.dw)), compile_s
    with wp.ScopedDevice(p.device), wp.ScopedCapture(p.device) as capture:
        mjw.step(p.mw, p.dw)
    graph = capture.graph
    return (lambda: wp.capture_launch(graph)), compile_s


def run_loop(p: WarpModel, t_end_s: float, sample_every: int,
             chunk_s: float = DEFAULT_CHUNK_S,
             on_chunk: Callable[[dict], bool | None] | None = None,
             keep: bool = True, streams: tuple = (),
             sample_dt_s: float | None = None) -> dict:
    """Step ``p`` from its initial state (time 0) for t_end_s, sampling every
    ``sample_every`` steps (module docstring), the last sample at t_end_s after one
    shorter step, the times those of the grid of ``sample_dt_s`` when the step divides it
    (:mod:`amaps_mj.engines.step_schedule`, as the C engine). Returns columns, states (the
    C engine's state rows, float64), steps, wall_s, compile_s, interrupted.

    As the C engine's run loop: each of ``streams`` (the streaming summaries) is fed every
    block just before on_chunk gets it; ``keep=False`` keeps only the last block."""
    from amaps_mj.engines.step_schedule import StepSchedule

    wp, _ = _warp()
    physics = p.physics
    dt = physics.dt
    k_every = max(1, int(sample_every))
    sched = StepSchedule(t_end_s, dt, k_every, sample_dt_s)
    per_chunk = max(1, round(chunk_s / (k_every * dt)))
    step, compile_s = _stepper(p)

    first = physics.state_vector()[None]
    blocks = SampleBlocks(keep, streams, on_chunk)
    blocks.add_first(first, physics.columns(np.zeros(1), first))
    d = p.dw
    j = 0  # samples taken after t = 0
    t_prev = 0.0
    interrupted = stop = False
    wall0 = time.perf_counter()
    while j < sched.n and not stop:
        rows = []
        j0 = j
        try:
            with wp.ScopedDevice(p.device):
                while len(rows) < per_chunk and j < sched.n:
                    for _ in range(sched.full_steps(j + 1)):
                        step()
                    short = sched.short_step_s(j + 1)
                    if short:
                        _short_step(p, step, short)
                    j += 1
                    rows.append(np.concatenate([[0.0], d.qpos.numpy()[0], d.qvel.numpy()[0],
                                                d.act.numpy()[0]]))
                    if not np.isfinite(rows[-1]).all():
                        break
        except KeyboardInterrupt:
            interrupted = True
        if rows:
            rows = np.asarray(rows, dtype=np.float64)
            t = sched.times(j0 + 1, j0 + 1 + len(rows))
            rows[:, 0] = t
            _check_finite(physics, t, rows, t_prev)
            t_prev = float(t[-1])
            stop = blocks.add(rows, physics.columns(t, rows))
        if interrupted or blocks.interrupted:
            break
    wall = time.perf_counter() - wall0
    return {"columns": blocks.columns(), "states": blocks.state_rows(),
            "steps": sched.steps_before(j) if j else 0,
            "wall_s": wall, "compile_s": compile_s,
            "interrupted": interrupted or blocks.interrupted}


def _short_step(p: WarpModel, step: Callable[[], None], step_s: float) -> None:
    """One step of ``step_s`` (< dt): the run's last, to end at the requested time. The
    model's timestep array is overwritten in place (a captured CUDA graph reads it from
    the device) and put back after the step."""
    wp, _ = _warp()
    ts = p.mw.opt.timestep
    saved = wp.clone(ts)
    try:
        ts.fill_(step_s)
        step()
    finally:
        wp.copy(ts, saved)


def _check_finite(physics, t: np.ndarray, rows: np.ndarray, t_prev: float) -> None:
    """One :class:`WarpEngineError` naming the sample interval of the first non-finite row
    (:func:`amaps_mj.engines.mujoco_c.check_finite_rows`)."""
    check_finite_rows(physics, t, rows, t_prev, WarpEngineError, "Warp")


def simulate(cfg: AmapsConfig, model: str = "full", integrator: str = "RK4",
             dt_s: float | None = None, inertia: str = "paper", t_end_s: float = 1800.0,
             sample_dt_s: float | None = None,
             on_chunk: Callable[[dict], bool | None] | None = None,
             chunk_s: float = DEFAULT_CHUNK_S, omega_dt_rad: float | None = None,
             damped: bool = True, keep: bool = True, device: str = "auto",
             constraint_buffers: bool = False) -> Run:
    """Run the MuJoCo Warp model ``full`` (ball) or ``free`` from the analytic initial
    state, sampled as the C engine's :func:`amaps_mj.engines.mujoco_c.simulate` samples.
    ``device``: :data:`DEVICES`; ``constraint_buffers``: :func:`prepare`."""
    from analytic.integrate import default_sample_dt

    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise WarpEngineError(f"run length must be positive, got {t_end_s!r} s")
    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else float(sample_dt_s)
    if not sample_dt > 0.0:
        raise WarpEngineError(f"sample interval must be positive, got {sample_dt!r} s")
    p = prepare(cfg, model, integrator, dt_s, inertia, sample_dt, omega_dt_rad, damped,
                device, constraint_buffers)
    physics = p.physics
    every = max(1, round(sample_dt / physics.dt))
    streams = () if keep else (StreamingSummary(physics.cfg.energy_final_J),
                               MujocoSideStream(physics_entries(physics)))
    raw = run_loop(p, t_end_s, every, chunk_s=chunk_s, on_chunk=on_chunk, keep=keep,
                   streams=streams, sample_dt_s=sample_dt)
    extra = mujoco_side_summary(physics, raw["columns"]) if keep else streams[1].result()
    extra.update({"dt": physics.dt,
                  "sample_dt_effective_s": every * physics.dt,
                  "precision": PRECISION,
                  "device": str(p.device),
                  "damped": bool(damped),
                  "compile_s": raw["compile_s"],
                  "steps_per_wall_s": (raw["steps"] / raw["wall_s"] if raw["wall_s"] > 0
                                       else None),
                  "passive_calls_per_step": (p.passive_calls[0] / raw["steps"]
                                             if raw["steps"] else None),
                  "friction": "evaluated at every integrator stage (Model.callback.passive: "
                              "Q into qfrc_passive, P into the energy actuator's ctrl)"})
    return Run(engine=ENGINE.name, model=model, cfg=physics.cfg, columns=raw["columns"],
               steps=raw["steps"], wall_s=raw["wall_s"], interrupted=raw["interrupted"],
               options={"integrator": integrator, "dt_s": physics.dt, "inertia": inertia,
                        "device": str(p.device), **physics.step_options(omega_dt_rad)},
               extra_summary=extra, kept=keep,
               streamed_summary=None if keep else streams[0].result())

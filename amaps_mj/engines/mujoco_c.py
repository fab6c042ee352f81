"""The MuJoCo engine: the AMAPS model of :mod:`amaps_mj.model_builder`, stepped by MuJoCo's C
library (:class:`amaps_mj.physics.AmapsPhysics` wraps the model; the step-size rule is
:mod:`amaps_mj.step_size`).

Models: ``full``, the bus on a ball joint at the ring centre (obeys the analytic ``full``
model exactly); ``free``, the bus on a free joint (the momentum about the system mass
centre is the conserved one); ``rigid``, the bus alone on a ball joint (no slug, no
damping, no energy state: a torque-free rigid body, which ``amaps-mj validate`` holds
against the exact solution, docs/model.md §12).

Run loop
--------
``mj_step(m, d, nstep=k)`` with k = round(sample_dt / dt) steps per sample runs in
MuJoCo's C loop; after each call the state (time, qpos, qvel, act) is captured with
``mj_getState``. Every ``chunk_s`` of motion the captured rows become columns (numpy,
vectorized; MuJoCo's diagnostics need one mj_forward + mj_subtreeVel per sample on a
scratch MjData) and go to ``on_chunk``. The samples fall on the analytic engine's grid
(t_s is that grid's time, k * sample_dt; MuJoCo's ``data.time``, the sum of the steps,
equals it to rounding), the last at t_end_s after one shorter step
(:mod:`amaps_mj.engines.step_schedule`). Cost per sample about 6 us beside the steps
(7 us per RK4 step for case K):
+3 % over bare mj_step at the default step (benchmarks/bench_mujoco.py).

After each chunk the loop checks MuJoCo's warnings (``data.warning[i].number``: a
non-finite position, velocity or acceleration, on which MuJoCo resets the state and goes
on from time 0) and that every captured value is finite; on either it stops with one
:class:`MujocoEngineError` naming what went wrong and the sample interval it went wrong
in, instead of streaming NaNs or a silently restarted run.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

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
from analytic.streaming import StreamingSummary

if TYPE_CHECKING:
    from amaps_mj.physics import AmapsPhysics

MODEL_JOINTS = {"full": "ball", "free": "free", "rigid": "ball"}
"""The engine's model name -> the builder's joint."""
MODEL_SLUG = {"full": True, "free": True, "rigid": False}
"""The engine's model name -> whether the model has the slug (the builder's ``slug``)."""

MAX_STEPS = 10**9
"""The most MuJoCo steps one run may take: about 2 h of wall time at 7 us a step (RK4,
case K); the default step of case K makes that 67 days of motion."""

DEFAULT_CHUNK_S = 120.0
"""Seconds of motion per chunk (one on_chunk call, one progress update, one check)."""
MAX_CHUNK_STEPS = 10**6
"""The most steps of one chunk (about 7 s of wall time at 7 us a step): the bound on the
time an interrupt waits, however short the step (a chunk of 120 s at the default step of
case K is 2e4 steps)."""
MAX_STEPS_PER_SAMPLE = 10**6
"""The most steps between two samples: a held interrupt is acted on after a whole sample
(:mod:`amaps_mj.interrupts`), so this bounds its wait as MAX_CHUNK_STEPS bounds a chunk's."""

_WARNING_TEXT = {
    "mjWARN_INERTIA": "a body inertia is not physical",
    "mjWARN_CONTACTFULL": "the contact buffer is full",
    "mjWARN_CNSTRFULL": "the constraint buffer is full",
    "mjWARN_BADQPOS": "the position became non-finite or huge",
    "mjWARN_BADQVEL": "the velocity became non-finite or huge",
    "mjWARN_BADQACC": "the acceleration became non-finite or huge",
    "mjWARN_BADCTRL": "a control became non-finite or huge",
}


@dataclass(frozen=True)
class MujocoOptions:
    integrator: str = _option("RK4", "--integrator",
                              "MuJoCo integrator: RK4, Euler, implicit, implicitfast")
    dt_s: float | None = _option(None, "--dt", "time step, s (default: the step-size rule, "
                                 "an integer divisor of the sampling interval)")
    omega_dt_rad: float | None = _option(
        None, "--omega-dt", "time step as Omega dt, rad (Omega the rate bound; at most the "
        "integrator's limit, RK4 1 rad), shortened to an integer divisor of the sampling "
        "interval (the run records the Omega dt used); instead of --dt")
    inertia: str = _option("paper", "--inertia",
                           "bus inertia: paper (A, B, C set) or geometry")
    friction: str = _option("config", None, "slug friction: config (the configuration's "
                            "friction law, at every integrator stage) or none (frictionless)")


FRICTIONS = ("config", "none")
"""The values of the ``friction`` option (the Pinocchio engine's names)."""


def check_friction(engine, o, batch: bool = False) -> None:
    """Refuse a ``friction`` value the engine does not have (a batch path runs damped
    only), in one line."""
    if o.friction not in FRICTIONS:
        raise EngineError(f"-O friction of the {engine.name} engine must be one of "
                          f"{', '.join(FRICTIONS)}, got {o.friction!r}")
    if batch and o.friction != "config":
        raise EngineError(f"the {engine.name} engine's batch path runs with the "
                          "configuration's friction only; run friction=none one at a time")


class MujocoEngine:
    name = "mujoco"
    description = "the model built as MJCF, stepped by MuJoCo's C library (mj_step)"
    models = MappingProxyType({
        "full": "bus on a ball joint at the ring centre (the analytic full model)",
        "free": "bus on a free joint (free flight about the system mass centre)",
        "rigid": "bus alone on a ball joint, no slug (torque-free rigid body)"})
    options = MujocoOptions
    validation = ValidationPlan(
        integrators=(("RK4", 4), ("Euler", 1), ("implicit", 1), ("implicitfast", 1)))
    install_hint = "pip install 'mujoco>=4.0.0,<5'"
    peers = PeerRuns(free_model="free", pinned_model="full", frictionless={"friction": "none"},
                     fixed_step={"integrator": "RK4"})
    """Free and pinned (ball) models; ``friction=none`` leaves the slug frictionless;
    MuJoCo's RK4 at ``dt_s``. MJX inherits this."""
    spread_options = ({"integrator": "RK4", "omega_dt_rad": 0.1},
                      {"integrator": "RK4", "omega_dt_rad": 0.05})
    """Option sets whose runs bracket the integration error (amaps_mj/reports/spreads.py):
    RK4 at the reports' step, Omega dt = 0.1 rad (amaps_mj/reports/reproduce.py), and
    half of it."""

    def available(self) -> bool:
        return modules_available("mujoco")

    def optional_columns(self, model: str) -> tuple[str, ...]:
        return ("mj_diagnostics", "free_flight") if model == "free" else ("mj_diagnostics",)

    def versions(self) -> dict[str, str]:
        return package_versions("mujoco", "numpy", "numba")

    def run(self, cfg: AmapsConfig, model: str, *, t_end_s: float,
            sample_dt_s: float | None = None, on_chunk: OnChunk | None = None,
            keep: bool = True, **options) -> Run:
        check_model(self, model)
        o = make_options(self, **options)
        check_friction(self, o)
        return self.simulate_fn()(cfg, model, o.integrator, o.dt_s, o.inertia,
                                  t_end_s=t_end_s, sample_dt_s=sample_dt_s,
                                  on_chunk=on_chunk, omega_dt_rad=o.omega_dt_rad, keep=keep,
                                  damped=o.friction == "config")

    def simulate_fn(self):
        """The run function of this implementation of the MuJoCo model (:func:`simulate`);
        another implementation of the same model (MJX) subclasses and replaces it."""
        return simulate


ENGINE = MujocoEngine()


# -------------------------------------------------------------------------- run loop
@dataclass
class SampledRun:
    """Raw result of :func:`run_loop`."""

    columns: dict[str, np.ndarray]
    states: np.ndarray
    steps: int
    wall_s: float
    interrupted: bool


def warning_counts(d) -> list[int]:
    """MuJoCo's warning counters of an MjData (data.warning[i].number), in mjtWarning order."""
    return [int(d.warning[i].number) for i in range(len(d.warning))]


def check_chunk(physics, before: list[int], t: np.ndarray, rows: np.ndarray,
                t_prev: float) -> None:
    """Raise :class:`MujocoEngineError` when MuJoCo warned during the chunk or a captured
    value is not finite (module docstring). ``t`` the sample times (s) of ``rows``,
    ``t_prev`` the time of the sample before them."""
    import mujoco

    from amaps_mj.physics import MujocoEngineError

    after = warning_counts(physics.data)
    finite = np.isfinite(rows).all(axis=1)
    # After a bad state MuJoCo resets the data (time back to 0) and carries on.
    restarted = rows[:, 0] < t - 0.5 * physics.dt
    bad = ~finite | restarted
    warned = [i for i, (a, b) in enumerate(zip(before, after, strict=True)) if b > a]
    if not warned and not bad.any():
        return
    # The first bad sample bounds the time; a reset in the chunk's first step leaves none.
    i = int(np.argmax(bad)) if bad.any() else len(t) - 1
    t_a = t_prev if (i == 0 or not bad.any()) else float(t[i - 1])
    names = [mujoco.mjtWarning(k).name for k in warned]
    what = "; ".join(f"{_WARNING_TEXT.get(n, n)} ({n}, {after[k] - before[k]} times)"
                     for n, k in zip(names, warned, strict=True))
    if not what:
        what = "the state became non-finite"
    raise MujocoEngineError(
        f"the MuJoCo run failed between t = {t_a:.6g} s and {float(t[i]):.6g} s: {what}; "
        f"{physics.integrator} at dt = {physics.dt:.4g} s (Omega dt = "
        f"{physics.dt * physics.rate_bound:.3g} rad; a too large step is the usual cause)")


def check_finite_rows(physics, t: np.ndarray, rows: np.ndarray, t_prev: float,
                      error: type[Exception], run_name: str) -> None:
    """Raise one ``error`` naming the sample interval of the first non-finite state row
    (``t`` their times, s; ``t_prev`` the time of the sample before them): the check of
    the engines that step the C engine's model elsewhere (MJX, Warp), which have no
    MuJoCo warnings to read."""
    finite = np.isfinite(rows).all(axis=1)
    if finite.all():
        return
    i = int(np.argmin(finite))
    t_a = t_prev if i == 0 else float(t[i - 1])
    raise error(
        f"the {run_name} run failed between t = {t_a:.6g} s and {float(t[i]):.6g} s: the "
        f"state became non-finite; {physics.integrator} at dt = {physics.dt:.4g} s (Omega "
        f"dt = {physics.dt * physics.rate_bound:.3g} rad; a too large step is the usual "
        "cause)")


class SampleBlocks:
    """The sampled blocks of a run loop (this engine's and MJX's): each block is fed to the
    ``streams`` (the streaming summaries), then to ``on_chunk`` (True stops); all blocks
    are kept (``keep``) or only the last one (memory bounded for any run length)."""

    def __init__(self, keep: bool, streams: tuple,
                 on_chunk: Callable[[dict], bool | None] | None):
        self.keep, self.streams, self.on_chunk = keep, streams, on_chunk
        self.states: list[np.ndarray] = []
        self.cols: list[dict] = []
        self.interrupted = False

    def add_first(self, rows: np.ndarray, cols: dict) -> None:
        """The t = 0 sample (an interrupt in on_chunk here propagates: nothing is run)."""
        self.states.append(rows)
        self.cols.append(cols)
        self._emit(cols)

    def add(self, rows: np.ndarray, cols: dict) -> bool:
        """One block of state rows and its columns; True: stop (on_chunk asked, or it was
        interrupted, which sets ``interrupted``)."""
        if not self.keep:
            self.states.clear()
            self.cols.clear()
        self.states.append(rows)
        self.cols.append(cols)
        try:
            return self._emit(cols)
        except KeyboardInterrupt:
            self.interrupted = True
            return True

    def _emit(self, cols: dict) -> bool:
        for st in self.streams:
            st.update(cols)
        return bool(self.on_chunk(cols)) if self.on_chunk is not None else False

    def columns(self) -> dict[str, np.ndarray]:
        return {key: np.concatenate([c[key] for c in self.cols]) for key in self.cols[0]}

    def state_rows(self) -> np.ndarray:
        return np.concatenate(self.states)


def run_loop(physics, t_end_s: float, sample_every: int, chunk_s: float = DEFAULT_CHUNK_S,
             on_chunk: Callable[[dict], bool | None] | None = None,
             diagnostics_columns: bool = True, keep: bool = True,
             streams: tuple = (), sample_dt_s: float | None = None) -> SampledRun:
    """Step ``physics`` (an :class:`amaps_mj.physics.AmapsPhysics`) from its current state
    (time 0) for t_end_s, sampling every sample_every steps (module docstring), the last
    sample at t_end_s after one shorter step (:mod:`amaps_mj.engines.step_schedule`;
    ``sample_dt_s``: the interval asked for, whose grid the sample times are when the
    step divides it).

    Call inside ``physics.damping()``. on_chunk(columns) gets the t = 0 sample first, then
    each chunk; True stops. KeyboardInterrupt stops too, keeping the samples so far.
    Each of ``streams`` (objects with ``update(columns)``: the streaming summaries) is fed
    every block just before on_chunk gets it. ``keep=False`` keeps only the last block
    (columns and states of it; memory bounded for any run length).
    """
    import mujoco

    from amaps_mj.engines.step_schedule import StepSchedule
    from amaps_mj.physics import STATE_SIG

    m, d = physics.model, physics.data
    dt = physics.dt
    k = max(1, int(sample_every))
    sched = StepSchedule(t_end_s, dt, k, sample_dt_s)
    # A chunk is also at most MAX_CHUNK_STEPS steps: the wall time between two interrupt
    # checks stays bounded whatever the step (the trajectory does not depend on it).
    per_chunk = max(1, min(round(chunk_s / (k * dt)), MAX_CHUNK_STEPS // k))
    size = mujoco.mj_stateSize(m, STATE_SIG)
    first = physics.state_vector()[None]
    blocks = SampleBlocks(keep, streams, on_chunk)
    blocks.add_first(first, physics.columns(np.zeros(1), first, diagnostics_columns))
    t_prev = 0.0
    j = 0  # samples taken after t = 0
    interrupted = False
    stop = False
    wall0 = time.perf_counter()
    buf = np.empty((per_chunk, size))
    while j < sched.n and not stop:
        n = 0
        j0 = j
        before = warning_counts(d)
        try:
            while n < per_chunk and j < sched.n:
                full = sched.full_steps(j + 1)
                # In pieces of at most MAX_CHUNK_STEPS, so that Python (and its signal
                # handlers: a second Ctrl-C stops at once) runs at least that often.
                for piece in range(0, full, MAX_CHUNK_STEPS):
                    mujoco.mj_step(m, d, nstep=min(MAX_CHUNK_STEPS, full - piece))
                short = sched.short_step_s(j + 1)
                if short:
                    _short_step(m, d, short, dt)
                j += 1
                mujoco.mj_getState(m, d, buf[n], STATE_SIG)
                n += 1
        except KeyboardInterrupt:
            interrupted = True
        if n:
            rows = buf[:n].copy()
            t = sched.times(j0 + 1, j + 1)
            check_chunk(physics, before, t, rows, t_prev)
            t_prev = float(t[-1])
            stop = blocks.add(rows, physics.columns(t, rows, diagnostics_columns))
        if interrupted or blocks.interrupted:
            break
    wall = time.perf_counter() - wall0
    return SampledRun(columns=blocks.columns(), states=blocks.state_rows(),
                      steps=sched.steps_before(j) if j else 0,
                      wall_s=wall, interrupted=interrupted or blocks.interrupted)


def _short_step(m, d, step_s: float, dt_s: float) -> None:
    """One MuJoCo step of ``step_s`` (< dt), the model's step put back after it (also when
    interrupted): the run's last, to end at the requested time."""
    import mujoco

    m.opt.timestep = step_s
    try:
        mujoco.mj_step(m, d)
    finally:
        m.opt.timestep = dt_s


# -------------------------------------------------------------------------- simulate
def physics_entries(physics: AmapsPhysics) -> dict:
    """The MuJoCo-side summary entries that depend on the physics only."""
    return {"dt_rate_bound_rad_s": physics.rate_bound,
            "dt_times_rate_bound_rad": physics.dt * physics.rate_bound,
            "dt_limit_s": physics.dt_limit_s,
            "dt_rule": step_size.rule_text(physics.integrator),
            "bus_moments_kg_m2": {"A": physics.cfg.A_kg_m2, "B": physics.cfg.B_kg_m2,
                                  "C": physics.cfg.C_kg_m2},
            "bus_inertia_offdiag_rel": physics.mass.bus_offdiag_rel}


def mujoco_side_summary(physics: AmapsPhysics, c: dict) -> dict:
    """MuJoCo-side diagnostics of sampled columns (the extra_summary entries)."""
    h = np.column_stack([c["hx_kg_m2_s"], c["hy_kg_m2_s"], c["hz_kg_m2_s"]])
    out = physics_entries(physics)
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
             native: bool = True, omega_dt_rad: float | None = None,
             keep: bool = True, damped: bool = True) -> Run:
    """Run the MuJoCo model ``full`` (ball) or ``free`` from the analytic initial state.

    Samples every round(sample_dt_s / dt) steps (default sample_dt: 1/20 of the spin
    period, as the analytic engine); ``on_chunk(columns)`` as in
    :func:`analytic.integrate.integrate` (True stops; Ctrl-C keeps the samples).
    ``omega_dt_rad``: the step as Omega dt (:func:`amaps_mj.step_size.default_dt_s`),
    instead of ``dt_s``. A run that goes wrong (MuJoCo warns, or a value is not finite)
    stops with one :class:`MujocoEngineError` (module docstring). ``keep=False`` keeps
    no trajectory: the summary and the MuJoCo-side entries are computed as the run
    streams (:class:`analytic.streaming.StreamingSummary`,
    :class:`amaps_mj.mujoco_side_stream.MujocoSideStream`, fed exactly the blocks given
    to on_chunk) and the Run holds the last block only (``Run.kept`` False).
    ``damped=False``: no slug friction (no callback installed; E stays 0).
    """
    import contextlib

    from amaps_mj.mujoco_side_stream import MujocoSideStream
    from amaps_mj.physics import MujocoEngineError, make_physics
    from analytic.integrate import default_sample_dt

    if model not in MODEL_JOINTS:
        raise MujocoEngineError(f"unknown MuJoCo model {model!r}; choose one of "
                                f"{', '.join(MODEL_JOINTS)}")
    if dt_s is not None and omega_dt_rad is not None:
        raise MujocoEngineError("give the step as --dt or as --omega-dt, not both")
    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise MujocoEngineError(f"run length must be positive, got {t_end_s!r} s")
    sample_dt = default_sample_dt(cfg) if sample_dt_s is None else float(sample_dt_s)
    if not sample_dt > 0.0:
        raise MujocoEngineError(f"sample interval must be positive, got {sample_dt!r} s")
    physics = make_physics(cfg, joint=MODEL_JOINTS[model], inertia=inertia,
                           slug=MODEL_SLUG[model], integrator=integrator, dt_s=dt_s,
                           sample_dt_s=sample_dt, free_initial=free_initial,
                           omega_dt_rad=omega_dt_rad)
    n_steps = t_end_s / physics.dt
    if n_steps > MAX_STEPS:
        raise MujocoEngineError(
            f"the run would take {n_steps:.3g} MuJoCo steps ({t_end_s:.3g} s at dt = "
            f"{physics.dt:.3g} s); at most {MAX_STEPS:.0e} (about 2 h of wall time): "
            "shorten the run or lengthen the step")
    every = max(1, round(sample_dt / physics.dt))
    if every > MAX_STEPS_PER_SAMPLE:
        # A held interrupt is acted on after a whole sample (amaps_mj.interrupts): more
        # steps than a chunk between two samples would make it wait longer than the bound.
        raise MujocoEngineError(
            f"{every:.3g} MuJoCo steps between two samples ({sample_dt:.3g} s at dt = "
            f"{physics.dt:.3g} s); at most {MAX_STEPS_PER_SAMPLE:.0e}, so that an interrupt is "
            "acted on within about 10 s: sample more often or lengthen the step")
    streams = () if keep else (StreamingSummary(physics.cfg.energy_final_J),
                               MujocoSideStream(physics_entries(physics)))
    with physics.damping(native=native) if damped else contextlib.nullcontext():
        raw = run_loop(physics, t_end_s, every, chunk_s=chunk_s, on_chunk=on_chunk,
                       keep=keep, streams=streams, sample_dt_s=sample_dt)
    extra = mujoco_side_summary(physics, raw.columns) if keep else streams[1].result()
    extra.update({"dt": physics.dt,  # the step under its first simulate --json name
                  "sample_dt_effective_s": every * physics.dt,
                  "native_callback": bool(native), "damped": bool(damped),
                  "steps_per_wall_s": raw.steps / raw.wall_s if raw.wall_s > 0 else None,
                  "initial_state_mujoco": _initial_note(physics)})
    return Run(engine=ENGINE.name, model=model, cfg=physics.cfg, columns=raw.columns,
               steps=raw.steps, wall_s=raw.wall_s, interrupted=raw.interrupted,
               options={"integrator": integrator, "dt_s": physics.dt, "inertia": inertia,
                        **physics.step_options(omega_dt_rad)},
               extra_summary=extra, kept=keep,
               streamed_summary=None if keep else streams[0].result())


def _initial_note(physics: AmapsPhysics) -> str:
    base = ("qpos/qvel from analytic.discrete_model.initial_state(full) of the compiled bus "
            "moments: bus quaternion and alpha from the state, ")
    if physics.joint == "ball":
        return base + "bus rates and alpha-dot from body_rates(); bus pinned at the origin"
    how = ("bus rates solved so that the angular momentum about the system mass centre "
           "equals h(0)" if physics.free_initial == "momentum"
           else "bus rates from body_rates() (the ball model's)")
    return base + how + "; system mass centre at rest at the world origin"



"""The engine-independent half of a batch path (:func:`amaps_mj.engines.base.batch_path`):
N runs of one model from several initial states, ``width`` at a time in the slots of a
batched state, each run sampled, chunked and stopped as its single run would be.

An engine's batch module (:mod:`amaps_mj.engines.mjx_batch`, :mod:`amaps_mj.engines.warp_batch`)
gives :func:`run_slots` two things: ``prepare(cfg)`` (the single run's preparation of a
configuration: an object with ``.physics``, the :class:`amaps_mj.physics.AmapsPhysics`
that gives its step, initial state and columns) and ``make_stepper(slots)`` (the batched
state of those slots, a :class:`SlotStepper`). Everything else is here: the refusal of a
batch whose configurations differ in more than the initial state, each run's schedule of
steps per sample (the single run's), the hand-over of whole chunks to ``on_chunk``, the
end of a run (its decision or its end time) and the refill of its slot by the next run.

Slots: one call of the stepper's ``block`` advances every slot by ``block_samples``
samples (a slot's counts past its run's end are zero: masked). The host splits each
slot's rows into the single run's chunks (``chunk_s`` of motion), turns a whole chunk
into columns (without the ``mj_*`` diagnostics, which cost one ``mj_forward`` per sample
on the host) and hands it to ``on_chunk(i, columns)``; True (the run's sense is decided)
or the end of the run ends the run, ``on_end(i, result)`` gets its result, and the next
configuration takes the slot (the stepper's ``put``). So every run stops at its own
decision and the batch shape never changes.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from analytic.config import AmapsConfig

INITIAL_STATE_FIELDS = ("theta0_rad", "tilt_direction_rad", "alpha0_rad", "alpha_dot0_rad_s")
"""The configuration fields that set the initial state only (docs/model.md §6: nutation
angle, tilt direction, slug angle and rate); every other field builds the model."""


def check_same_model(cfgs: list[AmapsConfig], error: type[Exception], label: str) -> None:
    """Refuse, in one ``error`` line, configurations that differ in more than the initial
    state (``label``: the batch's name in the message, e.g. "an MJX batch")."""
    base = cfgs[0]
    for i, c in enumerate(cfgs[1:], start=1):
        same = c.replace(**{f: getattr(base, f) for f in INITIAL_STATE_FIELDS})
        if same != base:
            diff = [f.name for f in dataclasses.fields(base) if f.compare
                    and getattr(same, f.name) != getattr(base, f.name)]
            raise error(
                f"{label} runs one model from several initial states; configuration "
                f"{i} differs from configuration 0 in {', '.join(diff)} (only "
                f"{', '.join(INITIAL_STATE_FIELDS)} may differ)")


def check_batch(cfgs: Iterable[AmapsConfig], t_end_s: float, sample_dt_s: float | None,
                width: int | None, default_width: int, error: type[Exception],
                label: str) -> tuple[list[AmapsConfig], float, int]:
    """The checks of a batch's arguments, before any model is built or step taken, each
    refused in one ``error`` line. Returns (configurations, sample interval s (None: the
    first configuration's default, :func:`analytic.integrate.default_sample_dt`), slots:
    ``width`` (None: ``default_width``) capped at the number of runs)."""
    from analytic.integrate import default_sample_dt

    cfgs = list(cfgs)
    if not cfgs:
        raise error(f"{label} needs at least one configuration")
    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise error(f"run length must be positive, got {t_end_s!r} s")
    if width is not None and (isinstance(width, bool) or not isinstance(width, int)
                              or width < 1):
        raise error(f"the batch width must be a positive integer, got {width!r}")
    check_same_model(cfgs, error, label)
    sdt = default_sample_dt(cfgs[0]) if sample_dt_s is None else float(sample_dt_s)
    if not sdt > 0.0:
        raise error(f"sample interval must be positive, got {sdt!r} s")
    return cfgs, sdt, min(len(cfgs), default_width if width is None else width)


@dataclass
class Slot:
    """One run in a slot: its preparation, schedule and the samples of its current chunk."""

    i: int
    p: object
    """What the engine's ``prepare(cfg)`` returned (``.physics``: its AmapsPhysics)."""
    counts: np.ndarray
    """Steps per sample (the single run's schedule, :func:`schedule`)."""
    per_chunk: int
    sched: object = None
    """The single run's :class:`amaps_mj.engines.step_schedule.StepSchedule` (sample times,
    the short last step)."""
    done: int = 0
    """Samples stepped."""
    fed: int = 0
    """Samples handed to on_chunk."""
    wall_s: float = 0.0
    stopped: bool = False
    """on_chunk ended the run."""
    pending: list = dataclasses.field(default_factory=list)

    def __post_init__(self):
        self.ends = np.cumsum(self.counts)

    @property
    def over(self) -> bool:
        return self.stopped or self.fed >= len(self.counts)


@dataclass
class BatchResult:
    """What a batch path's ``run_batch`` returns."""

    runs: list[dict]
    """Per run (in order of i): i, steps, t_end_s, stopped, wall_s, dt_s."""
    width: int
    """Slots used (the batched axis)."""
    compile_s: float = 0.0
    """The stepper's first call (the compile, when not cached), s."""
    wall_s: float = 0.0
    """Wall time of the stepping (compile excluded), s."""
    cpu_s: float = 0.0
    """Process CPU time of the stepping (compile excluded; it may use several cores), s."""

    @property
    def steps(self) -> int:
        return sum(r["steps"] for r in self.runs)


class SlotStepper(Protocol):
    """The batched state of ``width`` slots (an engine's half of :func:`run_slots`)."""

    compile_s: float
    """Time of the first call (compile or cache load), s, spent before the stepping."""

    def block(self, counts: np.ndarray) -> np.ndarray:
        """Advance slot j by counts[j, s] steps for sample s (counts: (width,
        block_samples)); return the state rows after each sample, (width,
        block_samples, state size) float64 (the C engine's rows; column 0 unused)."""
        ...

    def short_step(self, steps_s: np.ndarray) -> np.ndarray:
        """One step of steps_s[j] seconds for each slot j with steps_s[j] > 0 (the run's
        short last step to t_end; the others stand still); return the state rows after
        it, (width, state size) float64."""
        ...

    def put(self, j: int, p) -> None:
        """Write run ``p``'s initial state (and its step) into slot j."""
        ...


def schedule(t_end_s: float, dt: float, every: int, chunk_s: float,
             sample_dt_s: float | None = None):
    """The single run's schedule (its run loop, :mod:`amaps_mj.engines.step_schedule`):
    whole steps per sample (``every`` each, the last the whole steps left), the schedule
    itself (sample times, the short last step to t_end) and its samples per chunk."""
    from amaps_mj.engines.step_schedule import StepSchedule

    sched = StepSchedule(t_end_s, dt, every, sample_dt_s)
    return sched.counts(), sched, max(1, round(chunk_s / (every * dt)))


def run_slots(cfgs: list[AmapsConfig], prepare: Callable[[AmapsConfig], object],
              make_stepper: Callable[[list[Slot]], SlotStepper], *, t_end_s: float,
              sample_dt_s: float, width: int, chunk_s: float, block_samples: int,
              check_finite: Callable[[object, np.ndarray, np.ndarray, float], None],
              on_chunk: Callable[[int, dict], bool | None] | None = None,
              on_end: Callable[[int, dict], None] | None = None) -> BatchResult:
    """Run configurations 0..N-1 of ``cfgs`` (checked by :func:`check_batch`) for t_end_s
    each, ``width`` at a time (module docstring).

    ``on_chunk(i, columns)`` gets run i's t = 0 sample, then each chunk; True ends run i.
    ``on_end(i, result)`` is called as each run ends, result = {"i", "steps",
    "t_end_s" (the time of its last sample handed to on_chunk), "stopped" (on_chunk
    ended it), "wall_s" (its share of the batch's wall time: each call's wall divided
    among the runs it advanced; the compile not counted), "dt_s"}. ``check_finite(physics,
    t, rows, t_prev)`` raises the engine's one-line error on a non-finite chunk. Returns
    a :class:`BatchResult` (the results in order of i)."""

    def start(i: int) -> Slot:
        p = prepare(cfgs[i])
        every = max(1, round(sample_dt_s / p.physics.dt))
        counts, sched, per_chunk = schedule(t_end_s, p.physics.dt, every, chunk_s,
                                            sample_dt_s)
        s = Slot(i=i, p=p, counts=counts, per_chunk=per_chunk, sched=sched)
        first = p.physics.state_vector()[None]
        if on_chunk is not None:
            s.stopped = bool(on_chunk(i, p.physics.columns(np.zeros(1), first, False)))
        return s

    results: dict[int, dict] = {}
    out = BatchResult(runs=[], width=0)

    def end(s: Slot) -> None:
        ph = s.p.physics
        res = {"i": s.i, "steps": int(s.sched.steps_before(s.fed)) if s.fed else 0,
               "t_end_s": float(s.sched.times(s.fed, s.fed + 1)[0]),
               "stopped": s.stopped, "wall_s": s.wall_s, "dt_s": ph.dt}
        results[s.i] = res
        if on_end is not None:
            on_end(s.i, res)

    todo = iter(range(len(cfgs)))

    def next_run() -> Slot | None:
        """The next run that needs stepping (runs ended at t = 0 end here)."""
        for i in todo:
            s = start(i)
            if not s.over:
                return s
            end(s)
        return None

    slots: list[Slot | None] = []
    while len(slots) < width and (s := next_run()) is not None:
        slots.append(s)
    if not slots:
        out.runs = [results[i] for i in range(len(cfgs))]
        return out
    nw = len(slots)
    stepper = make_stepper(slots)
    out.compile_s = stepper.compile_s
    out.width = nw
    run_wall0, run_cpu0 = time.perf_counter(), time.process_time()
    while True:
        live = [j for j, s in enumerate(slots) if s is not None]
        if not live:
            break
        counts = np.zeros((nw, block_samples), dtype=np.int64)
        for j in live:
            c = slots[j].counts[slots[j].done:slots[j].done + block_samples]
            counts[j, :len(c)] = c
        wall0 = time.perf_counter()
        rows = stepper.block(counts)
        # The short last step to t_end of the runs whose last sample was in this block:
        # one more call, its row replacing that sample's.
        short = np.zeros(nw)
        for j in live:
            sj = slots[j]
            if sj.done + block_samples >= len(sj.counts) and sj.sched.last_step_s:
                short[j] = sj.sched.last_step_s
        if short.any():
            rows = np.array(rows)  # writable (a device array's view may not be)
            end_rows = stepper.short_step(short)
            for j in np.nonzero(short)[0]:
                rows[j, len(slots[j].counts) - slots[j].done - 1] = end_rows[j]
        share = (time.perf_counter() - wall0) / len(live)
        for j in live:
            s = slots[j]
            s.wall_s += share
            n = min(block_samples, len(s.counts) - s.done)
            s.pending.append(rows[j, :n])
            s.done += n
            _feed(s, on_chunk, check_finite)
            if not s.over:
                continue
            end(s)
            slots[j] = s1 = next_run()
            if s1 is not None:
                stepper.put(j, s1.p)
    out.wall_s = time.perf_counter() - run_wall0
    out.cpu_s = time.process_time() - run_cpu0
    out.runs = [results[i] for i in range(len(cfgs))]
    return out


def _feed(s: Slot, on_chunk, check_finite) -> None:
    """Hand slot s's whole chunks (and the last, partial one at the run's end) to
    on_chunk, as the single run's loop does; sets ``s.stopped`` when on_chunk ends it."""
    ph = s.p.physics
    n_samples = len(s.counts)
    while not s.over:
        have = sum(len(r) for r in s.pending)
        if have == 0 or (have < s.per_chunk and s.fed + have < n_samples):
            return
        rows = np.concatenate(s.pending)
        take = min(s.per_chunk, have)
        chunk = rows[:take]
        s.pending = [rows[take:]] if have > take else []
        t = s.sched.times(s.fed + 1, s.fed + 1 + take)
        check_finite(ph, t, chunk, float(s.sched.times(s.fed, s.fed + 1)[0]))
        s.fed += take
        if on_chunk is not None:
            s.stopped = bool(on_chunk(s.i, ph.columns(t, chunk, False)))

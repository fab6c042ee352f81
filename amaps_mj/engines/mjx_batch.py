"""Batches of MJX runs: N initial conditions of one model stepped together by ``jax.vmap``.

The runs of a batch differ only in their initial state (:data:`INITIAL_STATE_FIELDS`);
a batch whose configurations differ in anything else (moments, slug, fluid, spin rate,
rotor, friction law: what builds the model) is refused in one line. Each run is the run
:func:`amaps_mj.engines.mjx.simulate` does for its configuration: the same
:func:`amaps_mj.engines.mjx.prepare` (its own physics, step and initial data), the same
step (:func:`amaps_mj.engines.mjx._rk4` or ``mjx.euler``, the Blasius law at every
stage), the same samples and chunks, so the same ``on_chunk`` calls.

Slots
-----
The batch has ``width`` slots (the vmapped axis). A slot holds one run: its MJX data,
its step dt (the step rule of :mod:`amaps_mj.step_size` gives each initial state its
own step; dt is an argument of the vmapped function, replacing ``m.opt.timestep``
lane by lane) and its schedule of steps per sample. One call of the compiled function
advances every slot by BLOCK_SAMPLES samples (a slot's run past its end gets zero-step
samples: masked). The host splits each slot's rows into the single run's chunks
(``chunk_s`` of motion), turns a whole chunk into columns and hands it to
``on_chunk(i, columns)``; True (the run's sense is decided) or the end of the run (the
time cap) ends the run, ``on_end(i, result)`` gets its result, and the next
configuration takes the slot (its data written into the batch by one small jitted
update). So every run stops at its own decision, the batch shape never changes, and
there is one compile per process, integrator, model structure and width (the step, K
and the states are arguments).

Waste: the rest of the block in which a run ends (at most BLOCK_SAMPLES samples per
run), the samples of a slot whose step is finer than the batch's coarsest (a vmapped
loop runs its longest lane: 133 to 135 steps per sample in case K, 1 %), and the empty
slots once no run is left to fill them: a vmapped step costs the same for an empty
slot, so the batch runs at full cost until its longest run ends. Runs to a decision
differ in length (7 to 30 min of motion in case K), so a sweep gains from a width well
below its number of runs (the slots stay full until the last ``width`` runs).

Memory: per slot the samples of the chunk in progress (the state rows of at most one
chunk) and nothing after it; no trajectory is kept (``on_chunk`` sees each chunk once).

Columns: ``on_chunk`` gets :meth:`amaps_mj.physics.AmapsPhysics.columns` of the chunk
without the ``mj_*`` diagnostics (which cost one ``mj_forward`` per sample on the host);
every other column is the single run's.

Rounding: a vmapped step is the same arithmetic as the single step, but XLA may fuse
and order a batched operation differently, so a run of a batch equals the single run
to float64 rounding, not bitwise (tests/test_mjx_batch.py states the bound).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from amaps_mj.engines import mjx
from amaps_mj.engines.mjx import MjxEngineError
from analytic.config import AmapsConfig

INITIAL_STATE_FIELDS = ("theta0_rad", "tilt_direction_rad", "alpha0_rad", "alpha_dot0_rad_s")
"""The configuration fields that set the initial state only (docs/model.md §6: nutation
angle, tilt direction, slug angle and rate); every other field builds the model."""

BLOCK_SAMPLES = 16
"""Samples per slot per call of the compiled function (the host's turn: chunks,
decisions, refills). 16 samples of case K are about 2100 RK4 steps."""

DEFAULT_WIDTH = 64
"""Slots of a batch when not given (capped at the number of runs). On this 2-core CPU
the CPU time per simulated second of a run falls 5-fold from 1 slot to 64 and no
further at 256 (benchmarks/results/mjx.md); fewer slots also waste less at a sweep's
end (module docstring)."""


def check_same_model(cfgs: list[AmapsConfig]) -> None:
    """Refuse, in one line, configurations that differ in more than the initial state."""
    base = cfgs[0]
    for i, c in enumerate(cfgs[1:], start=1):
        same = c.replace(**{f: getattr(base, f) for f in INITIAL_STATE_FIELDS})
        if same != base:
            diff = [f.name for f in dataclasses.fields(base) if f.compare
                    and getattr(same, f.name) != getattr(base, f.name)]
            raise MjxEngineError(
                f"an MJX batch runs one model from several initial states; configuration "
                f"{i} differs from configuration 0 in {', '.join(diff)} (only "
                f"{', '.join(INITIAL_STATE_FIELDS)} may differ)")


@functools.cache
def _batch_fns(integrator: str, dof: int, ctrl: int, law_name: str):
    """(block, set_slot), jitted: ``block(m, d, dt, K, counts)`` advances every slot of
    the batched data ``d`` by its counts (width, BLOCK_SAMPLES) of steps per sample at
    its step ``dt`` (width,) and returns (d, rows (width, BLOCK_SAMPLES, state size));
    ``set_slot(d, d1, j)`` writes the unbatched data ``d1`` into slot j."""
    jax, _, _ = mjx._jax()
    step = mjx.step_fn(integrator, dof, ctrl, law_name)

    def lane(m, d, dt, k, counts):
        m = m.replace(opt=m.opt.replace(timestep=dt))

        def sample(d, n):
            d = jax.lax.fori_loop(0, n, lambda _, dd: step(m, dd, k), d)
            return d, mjx.state_row(d)

        return jax.lax.scan(sample, d, counts)

    def set_slot(d, d1, j):
        return jax.tree_util.tree_map(lambda a, b: a.at[j].set(b), d, d1)

    return (jax.jit(jax.vmap(lane, in_axes=(None, 0, 0, None, 0))),
            jax.jit(set_slot, donate_argnums=0))


@dataclass
class _Slot:
    """One run in a slot: its physics, schedule and the samples of its current chunk."""

    i: int
    p: mjx.MjxModel
    counts: np.ndarray
    """Steps per sample (the single run's schedule, :func:`_schedule`)."""
    per_chunk: int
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
    """What :func:`run_batch` returns."""

    runs: list[dict]
    """Per run (in order of i): i, steps, t_end_s, stopped, wall_s, dt_s."""
    width: int
    """Slots used (the vmapped axis)."""
    compile_s: float = 0.0
    """The first call of the compiled function (the compile, when not cached), s."""
    wall_s: float = 0.0
    """Wall time of the stepping (compile excluded), s."""
    cpu_s: float = 0.0
    """Process CPU time of the stepping (compile excluded; XLA may use several cores), s."""

    @property
    def steps(self) -> int:
        return sum(r["steps"] for r in self.runs)


def _schedule(t_end_s: float, dt: float, every: int, chunk_s: float):
    """The single run's steps per sample (mjx.run_loop): ``every`` each, the last what is
    left to reach t_end_s; and its samples per chunk."""
    n_steps_total = max(1, math.ceil(t_end_s / dt * (1.0 - 1e-12)))
    n_samples = math.ceil(n_steps_total / every)
    counts = np.full(n_samples, every, dtype=np.int64)
    counts[-1] = n_steps_total - every * (n_samples - 1)
    return counts, max(1, round(chunk_s / (every * dt)))


def run_batch(cfgs: Iterable[AmapsConfig], model: str = "full", integrator: str = "RK4",
              dt_s: float | None = None, inertia: str = "paper", *, t_end_s: float,
              sample_dt_s: float | None = None,
              on_chunk: Callable[[int, dict], bool | None] | None = None,
              on_end: Callable[[int, dict], None] | None = None,
              width: int | None = None, chunk_s: float = mjx.DEFAULT_CHUNK_S,
              omega_dt_rad: float | None = None) -> BatchResult:
    """Run configurations 0..N-1 of ``cfgs`` (one model, several initial states) for
    t_end_s each, ``width`` at a time (module docstring).

    ``on_chunk(i, columns)`` gets run i's t = 0 sample, then each chunk; True ends run i.
    ``on_end(i, result)`` is called as each run ends, result = {"i", "steps",
    "t_end_s" (the time of its last sample handed to on_chunk), "stopped" (on_chunk
    ended it), "wall_s" (its share of the batch's wall time: each call's wall divided
    among the runs it advanced; the compile not counted), "dt_s"}. Returns a
    :class:`BatchResult` (the results in order of i).
    ``sample_dt_s`` None: each run's default (:func:`analytic.integrate.default_sample_dt`).
    """
    from analytic.integrate import default_sample_dt

    cfgs = list(cfgs)
    if not cfgs:
        raise MjxEngineError("an MJX batch needs at least one configuration")
    if not (t_end_s > 0.0 and math.isfinite(t_end_s)):
        raise MjxEngineError(f"run length must be positive, got {t_end_s!r} s")
    if width is not None and (isinstance(width, bool) or not isinstance(width, int)
                              or width < 1):
        raise MjxEngineError(f"the batch width must be a positive integer, got {width!r}")
    check_same_model(cfgs)
    sdt = default_sample_dt(cfgs[0]) if sample_dt_s is None else float(sample_dt_s)
    if not sdt > 0.0:
        raise MjxEngineError(f"sample interval must be positive, got {sdt!r} s")
    nw = min(len(cfgs), DEFAULT_WIDTH if width is None else width)

    def start(i: int) -> _Slot:
        p = mjx.prepare(cfgs[i], model, integrator, dt_s, inertia, sdt, omega_dt_rad)
        every = max(1, round(sdt / p.physics.dt))
        counts, per_chunk = _schedule(t_end_s, p.physics.dt, every, chunk_s)
        s = _Slot(i=i, p=p, counts=counts, per_chunk=per_chunk)
        first = p.physics.state_vector()[None]
        if on_chunk is not None:
            s.stopped = bool(on_chunk(i, p.physics.columns(np.zeros(1), first, False)))
        return s

    results: dict[int, dict] = {}
    out = BatchResult(runs=[], width=0)

    def end(s: _Slot) -> None:
        ph = s.p.physics
        last = s.ends[s.fed - 1] if s.fed else 0
        res = {"i": s.i, "steps": int(last), "t_end_s": float(last * ph.dt),
               "stopped": s.stopped, "wall_s": s.wall_s, "dt_s": ph.dt}
        results[s.i] = res
        if on_end is not None:
            on_end(s.i, res)

    todo = iter(range(len(cfgs)))

    def next_run() -> _Slot | None:
        """The next run that needs stepping (runs ended at t = 0 end here)."""
        for i in todo:
            s = start(i)
            if not s.over:
                return s
            end(s)
        return None

    jax, jnp, _ = mjx._jax()
    from amaps_mj import damping

    slots: list[_Slot | None] = []
    while len(slots) < nw and (s := next_run()) is not None:
        slots.append(s)
    if not slots:
        out.runs = [results[i] for i in range(len(cfgs))]
        return out
    nw = len(slots)
    p0 = slots[0].p
    phys0 = p0.physics
    ctrl = int(phys0.model.actuator(damping.ENERGY_ACTUATOR).id)
    block, set_slot = _batch_fns(integrator, int(phys0.layout.alpha_dot), ctrl,
                                 phys0.cfg.friction_law)
    kk = jnp.asarray([p0.k, p0.crossover_rate], dtype=jnp.float64)  # (K, a_c), shared
    d = jax.tree_util.tree_map(lambda *a: jnp.stack(a), *[s.p.dx for s in slots])
    dts = np.array([s.p.physics.dt for s in slots])
    wall0 = time.perf_counter()  # the compile: a call that steps nothing (as mjx.run_loop)
    jax.block_until_ready(block(p0.mx, d, jnp.asarray(dts), kk,
                                jnp.zeros((nw, BLOCK_SAMPLES), dtype=jnp.int64)))
    out.compile_s = time.perf_counter() - wall0
    out.width = nw
    run_wall0, run_cpu0 = time.perf_counter(), time.process_time()
    while True:
        live = [j for j, s in enumerate(slots) if s is not None]
        if not live:
            break
        counts = np.zeros((nw, BLOCK_SAMPLES), dtype=np.int64)
        for j in live:
            c = slots[j].counts[slots[j].done:slots[j].done + BLOCK_SAMPLES]
            counts[j, :len(c)] = c
        wall0 = time.perf_counter()
        d, rows = block(p0.mx, d, jnp.asarray(dts), kk, jnp.asarray(counts))
        rows = np.asarray(rows)
        share = (time.perf_counter() - wall0) / len(live)
        for j in live:
            s = slots[j]
            s.wall_s += share
            n = min(BLOCK_SAMPLES, len(s.counts) - s.done)
            s.pending.append(rows[j, :n])
            s.done += n
            _feed(s, on_chunk)
            if not s.over:
                continue
            end(s)
            slots[j] = s1 = next_run()
            if s1 is not None:
                d = set_slot(d, s1.p.dx, j)
                dts[j] = s1.p.physics.dt
    out.wall_s = time.perf_counter() - run_wall0
    out.cpu_s = time.process_time() - run_cpu0
    out.runs = [results[i] for i in range(len(cfgs))]
    return out


def _feed(s: _Slot, on_chunk) -> None:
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
        t = s.ends[s.fed:s.fed + take] * ph.dt
        mjx._check_finite(ph, t, chunk, float(s.ends[s.fed - 1] * ph.dt) if s.fed else 0.0)
        s.fed += take
        if on_chunk is not None:
            s.stopped = bool(on_chunk(s.i, ph.columns(t, chunk, False)))

"""Batches of MJX runs: N initial conditions of one model stepped together by ``jax.vmap``.

The runs of a batch differ only in their initial state
(:data:`amaps_mj.engines.batch_slots.INITIAL_STATE_FIELDS`);
a batch whose configurations differ in anything else (moments, slug, fluid, spin rate,
rotor, friction law: what builds the model) is refused in one line. Each run is the run
:func:`amaps_mj.engines.mjx.simulate` does for its configuration: the same
:func:`amaps_mj.engines.mjx.prepare` (its own physics, step and initial data), the same
step (:func:`amaps_mj.engines.mjx._rk4` or ``mjx.euler``, the Blasius law at every
stage), the same samples and chunks, so the same ``on_chunk`` calls.

Slots
-----
The slots, schedules, chunks, decisions and refills are the engine-independent
:func:`amaps_mj.engines.batch_slots.run_slots`; this module is the MJX half (the vmapped
step). The batch has ``width`` slots (the vmapped axis). A slot holds one run: its MJX
data, its step dt (the step rule of :mod:`amaps_mj.step_size` gives each initial state
its own step; dt is an argument of the vmapped function, replacing ``m.opt.timestep``
lane by lane) and its schedule of steps per sample. One call of the compiled function
advances every slot by BLOCK_SAMPLES samples (a slot's run past its end gets zero-step
samples: masked). The host splits each slot's rows into the single run's chunks
(``chunk_s`` of motion), turns a whole chunk into columns and hands it to ``on_chunk(i,
columns)``; True (the run's sense is decided) or the end of the run (the time cap) ends
the run, ``on_end(i, result)`` gets its result, and the next configuration takes the
slot (its data written into the batch by one small jitted update). So every run stops at
its own decision, the batch shape never changes, and there is one compile per process,
integrator, model structure and width (the step, K and the states are arguments).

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

import functools
import time
from collections.abc import Callable, Iterable

import numpy as np

from amaps_mj.engines import mjx
from amaps_mj.engines.batch_slots import (
    BatchResult,
    Slot,
    check_batch,
    run_slots,
)
from amaps_mj.engines.mjx import MjxEngineError
from analytic.config import AmapsConfig

BLOCK_SAMPLES = 16
"""Samples per slot per call of the compiled function (the host's turn: chunks,
decisions, refills). 16 samples of case K are about 2100 RK4 steps."""

DEFAULT_WIDTH = 64
"""Slots of a batch when not given (capped at the number of runs). On this 2-core CPU
the CPU time per simulated second of a run falls 4-fold from 1 slot to 64 and 2.5-fold
more at 256 (benchmarks/results/mjx.md; an earlier run under other load saw no gain
past 64); fewer slots waste less at a sweep's end (module docstring)."""

LABEL = "an MJX batch"
"""The batch's name in its refusals."""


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


class _Stepper:
    """The vmapped MJX data of the slots (:class:`amaps_mj.engines.batch_slots.SlotStepper`):
    one call of the jitted block per turn, each slot at its own step dt; (K, a_c) shared."""

    def __init__(self, slots: list[Slot], integrator: str):
        from amaps_mj import damping

        jax, jnp, _ = mjx._jax()
        self._jax, self._jnp = jax, jnp
        p0 = slots[0].p
        phys0 = p0.physics
        ctrl = int(phys0.model.actuator(damping.ENERGY_ACTUATOR).id)
        self._block, self._set_slot = _batch_fns(integrator, int(phys0.layout.alpha_dot),
                                                 ctrl, phys0.cfg.friction_law)
        self._mx = p0.mx
        self._kk = jnp.asarray([p0.k, p0.crossover_rate], dtype=jnp.float64)
        self._d = jax.tree_util.tree_map(lambda *a: jnp.stack(a), *[s.p.dx for s in slots])
        self._dts = np.array([s.p.physics.dt for s in slots])
        nw = len(slots)
        wall0 = time.perf_counter()  # the compile: a call that steps nothing (mjx.run_loop)
        jax.block_until_ready(self._block(self._mx, self._d, jnp.asarray(self._dts),
                                          self._kk, jnp.zeros((nw, BLOCK_SAMPLES),
                                                              dtype=jnp.int64)))
        self.compile_s = time.perf_counter() - wall0

    def block(self, counts: np.ndarray) -> np.ndarray:
        jnp = self._jnp
        self._d, rows = self._block(self._mx, self._d, jnp.asarray(self._dts), self._kk,
                                    jnp.asarray(counts))
        return np.asarray(rows)

    def short_step(self, steps_s: np.ndarray) -> np.ndarray:
        jnp = self._jnp
        counts = np.zeros((len(steps_s), BLOCK_SAMPLES), dtype=np.int64)
        counts[:, 0] = steps_s > 0
        dts = np.where(steps_s > 0, steps_s, self._dts)
        self._d, rows = self._block(self._mx, self._d, jnp.asarray(dts), self._kk,
                                    jnp.asarray(counts))
        return np.asarray(rows)[:, 0]

    def put(self, j: int, p) -> None:
        self._d = self._set_slot(self._d, p.dx, j)
        self._dts[j] = p.physics.dt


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
    cfgs, sdt, nw = check_batch(cfgs, t_end_s, sample_dt_s, width, DEFAULT_WIDTH,
                                MjxEngineError, LABEL)
    return run_slots(
        cfgs, lambda c: mjx.prepare(c, model, integrator, dt_s, inertia, sdt, omega_dt_rad),
        lambda slots: _Stepper(slots, integrator), t_end_s=t_end_s, sample_dt_s=sdt,
        width=nw, chunk_s=chunk_s, block_samples=BLOCK_SAMPLES,
        check_finite=mjx._check_finite, on_chunk=on_chunk, on_end=on_end)

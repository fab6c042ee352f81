"""Batches of Warp runs: N initial conditions of one model in the ``nworld`` worlds of one
MuJoCo Warp data, every world advanced by the same kernel launches.

The runs of a batch differ only in their initial state
(:data:`amaps_mj.engines.batch_slots.INITIAL_STATE_FIELDS`); a batch whose configurations
differ in anything else is refused in one line. Each run is the run
:func:`amaps_mj.engines.warp.simulate` does for its configuration: the same physics
(:func:`amaps_mj.engines.warp.make_physics`: its own step and initial state), the same
MuJoCo Warp step (``mujoco_warp.step``, RK4 or Euler, the Blasius kernel as the passive
callback at every stage), the same samples and chunks, so the same ``on_chunk`` calls.
The slots, schedules, chunks, decisions and refills are the engine-independent
:func:`amaps_mj.engines.batch_slots.run_slots`; this module is the Warp half.

Worlds
------
One MuJoCo Warp model and data of ``width`` worlds (``put_data(..., nworld=width)``) is
built once per batch from the first run's physics; each slot is a world. A world's step
is its run's: ``Model.opt.timestep`` is an array of one dt per world (MuJoCo Warp reads
``timestep[world]``), the friction coefficient K is an array of one per world, and the
passive kernel runs one thread per world, writing that world's Q into its
``qfrc_passive`` and its P into its energy actuator's ``ctrl``, so each world integrates
its own dissipated energy E. A slot is refilled by writing its world's rows of time,
qpos, qvel, act, ctrl and qacc_warmstart (what the single run's first-step compile
puts back) and its dt.

A step advances every world. Within a sample the runs' steps per sample differ (the
step rule gives each initial state its own dt: 133 to 135 steps per sample in case K,
and a run's last sample is shorter): at a step that some live world must not take, the
worlds' time, qpos, qvel and act are copied before the step and the worlds that were to
stand still are put back by one kernel after it (a world past its run's end, or an empty
slot, steps freely: its rows are not read). So a run's world takes exactly its single
run's steps, and each world's arithmetic is the single run's (the kernels are per world:
no sum runs across worlds), so a run of a batch equals its single run bitwise
(tests/test_warp_batch.py).

Cost: a CPU step costs the ~220 kernel launches of ``mujoco_warp.step``, hardly more for
256 worlds than for one, so the cost per simulated second of a run falls with the width:
on this 2-core CPU 0.78 s for 1 world, 1.5e-2 s for 64, 5.0e-3 s for 256 (C: 1.7e-3,
benchmarks/results/mjx.md). On a CUDA device one step is a captured graph, as in the
single run.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from amaps_mj.engines import warp
from amaps_mj.engines.batch_slots import BatchResult, Slot, check_batch, run_slots
from amaps_mj.engines.warp import WarpEngineError
from analytic.config import AmapsConfig

BLOCK_SAMPLES = 16
"""Samples per slot per host turn (chunks, decisions, refills)."""

DEFAULT_WIDTH = 256
"""Worlds of a batch when not given (capped at the number of runs). On this 2-core CPU
a step of 256 worlds costs 1.6 times a step of one (the launches, not the arithmetic:
4.6 ms against 256 x 29 us, benchmarks/results/mjx.md), so wide batches are what pays;
a sweep's end wastes at most the steps of the last runs' worlds."""

LABEL = "a Warp batch"
"""The batch's name in its refusals."""

STATE_FIELDS = ("time", "qpos", "qvel", "act", "ctrl", "qacc_warmstart")
"""The Data fields a refill writes (the single run's initial state; ``_stepper``)."""


@dataclass
class _Run:
    """A run of the batch before it has a world: its physics (step, initial state)."""

    physics: object


@functools.cache
def _restore_kernel():
    """The Warp kernel that puts back, world by world where ``move[w]`` is 0, the time,
    qpos, qvel and act copied before a step (module docstring)."""
    wp, _ = warp._warp()

    @wp.kernel
    def restore(move: wp.array(dtype=int), time0: wp.array(dtype=float),
                qpos0: wp.array2d(dtype=float), qvel0: wp.array2d(dtype=float),
                act0: wp.array2d(dtype=float), time: wp.array(dtype=float),
                qpos: wp.array2d(dtype=float), qvel: wp.array2d(dtype=float),
                act: wp.array2d(dtype=float)):
        w = wp.tid()
        if move[w] != 0:
            return
        time[w] = time0[w]
        for i in range(qpos.shape[1]):
            qpos[w, i] = qpos0[w, i]
        for i in range(qvel.shape[1]):
            qvel[w, i] = qvel0[w, i]
        for i in range(act.shape[1]):
            act[w, i] = act0[w, i]

    return restore


class _Stepper:
    """The ``width`` worlds of the slots (:class:`amaps_mj.engines.batch_slots.SlotStepper`):
    one MuJoCo Warp model and data, one dt and one K per world (module docstring)."""

    SAVED = ("time", "qpos", "qvel", "act")

    def __init__(self, slots: list[Slot], device: str):
        wp, _ = warp._warp()
        self._wp = wp
        nw = len(slots)
        self.p = p = warp.put_physics(slots[0].p.physics, damped=True, device=device,
                                      nworld=nw)
        self._dts = np.array([s.p.physics.dt for s in slots])
        with wp.ScopedDevice(p.device):
            p.mw.opt.timestep = wp.array(self._dts, dtype=float)
            self._saved = {n: wp.empty_like(getattr(p.dw, n)) for n in self.SAVED}
            self._move = wp.zeros(nw, dtype=int)
        for j, s in enumerate(slots):
            self.put(j, s.p)
        self._restore = _restore_kernel()
        self._step, self.compile_s = warp._stepper(p)  # the compile (or cache load)

    def put(self, j: int, run: _Run) -> None:
        ph, d = run.physics, self.p.dw
        for n in STATE_FIELDS:
            arr = getattr(d, n)
            a = arr.numpy().copy()
            a[j] = getattr(ph.data, n)
            arr.assign(a)
        self._dts[j] = ph.dt
        self.p.mw.opt.timestep.assign(self._dts)

    def short_step(self, steps_s: np.ndarray) -> np.ndarray:
        wp, d = self._wp, self.p.dw
        move = steps_s > 0
        with wp.ScopedDevice(self.p.device):
            self.p.mw.opt.timestep.assign(np.where(move, steps_s, self._dts))
            try:
                if move.all():
                    self._step()
                else:
                    self._step_some(move)
            finally:
                self.p.mw.opt.timestep.assign(self._dts)
            rows = np.zeros((len(steps_s), self.p.physics.state_vector().size))
            rows[:, 1:] = np.concatenate([d.qpos.numpy(), d.qvel.numpy(), d.act.numpy()],
                                         axis=1)
        return rows

    def _step_some(self, move: np.ndarray) -> None:
        """One step of the worlds where ``move`` is True; the others stand still."""
        wp, d = self._wp, self.p.dw
        self._move.assign(move.astype(np.int32))
        for n in self.SAVED:
            wp.copy(self._saved[n], getattr(d, n))
        self._step()
        wp.launch(self._restore, dim=d.nworld,
                  inputs=[self._move, *(self._saved[n] for n in self.SAVED)],
                  outputs=[getattr(d, n) for n in self.SAVED])

    def block(self, counts: np.ndarray) -> np.ndarray:
        wp, d = self._wp, self.p.dw
        ph = self.p.physics
        nw, n_samples = counts.shape
        rows = np.zeros((nw, n_samples, ph.state_vector().size))
        with wp.ScopedDevice(self.p.device):
            for s in range(n_samples):
                c = counts[:, s]
                n_max = int(c.max())
                if n_max == 0:  # every world past its run's last sample
                    break
                for k in range(n_max):
                    # Worlds that took their steps stand still, and so do worlds past
                    # their run's last sample (count 0): a run's short last step to t_end
                    # (short_step) starts from its last sample's state.
                    stand = c <= k
                    if stand.any():
                        self._step_some(~stand)
                    else:
                        self._step()
                rows[:, s, 1:] = np.concatenate([d.qpos.numpy(), d.qvel.numpy(),
                                                 d.act.numpy()], axis=1)
        return rows


def run_batch(cfgs: Iterable[AmapsConfig], model: str = "full", integrator: str = "RK4",
              dt_s: float | None = None, inertia: str = "paper", *, t_end_s: float,
              sample_dt_s: float | None = None,
              on_chunk: Callable[[int, dict], bool | None] | None = None,
              on_end: Callable[[int, dict], None] | None = None,
              width: int | None = None, chunk_s: float = warp.DEFAULT_CHUNK_S,
              omega_dt_rad: float | None = None, device: str = "auto") -> BatchResult:
    """Run configurations 0..N-1 of ``cfgs`` (one model, several initial states) for
    t_end_s each, ``width`` worlds at a time (module docstring), with the contract of
    :func:`amaps_mj.engines.batch_slots.run_slots`: ``on_chunk(i, columns)`` gets run
    i's t = 0 sample, then each chunk (True ends run i), ``on_end(i, result)`` each
    run's result as it ends. ``sample_dt_s`` None: the first run's default
    (:func:`analytic.integrate.default_sample_dt`). ``device``: as the single run's."""
    cfgs, sdt, nw = check_batch(cfgs, t_end_s, sample_dt_s, width, DEFAULT_WIDTH,
                                WarpEngineError, LABEL)
    return run_slots(
        cfgs, lambda c: _Run(warp.make_physics(c, model, integrator, dt_s, inertia, sdt,
                                               omega_dt_rad)),
        lambda slots: _Stepper(slots, device), t_end_s=t_end_s, sample_dt_s=sdt,
        width=nw, chunk_s=chunk_s, block_samples=BLOCK_SAMPLES,
        check_finite=warp._check_finite, on_chunk=on_chunk, on_end=on_end)

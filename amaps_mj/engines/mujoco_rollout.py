"""Many runs of the MuJoCo C engine in one process, on MuJoCo's rollout threads.

``mujoco.rollout.Rollout(nthread=n)`` steps a batch of (model, initial state) pairs on n
C threads of MuJoCo's own thread pool: no Python and no GIL while stepping, one MjData
per thread. The slug friction is the native Blasius callback (:mod:`amaps_mj.damping`):
``mjcb_passive`` is process-global and looks each model up in a registry that is safe to
read from any thread while others register (the damping module's "Registry"), so every
run keeps its own K and energy state. Rollout has no early stop, so the runs go in chunks
of steps: each chunk is one rollout call over the runs still going; after it, each run's
samples (every k-th step, as :func:`amaps_mj.engines.mujoco_c.run_loop` takes them) are
turned into columns and given to that run's ``on_chunk`` (numpy), and a run whose
on_chunk returns True leaves the batch; a waiting run takes its place.

The same run gives bitwise the same samples as the C engine's run loop: the same model,
step, initial state (each run's :class:`amaps_mj.physics.AmapsPhysics`), the same steps
(``mj_step``; rollout restarts each chunk from the full physics state, and this model has
no constraint whose solver warmstart would be lost), the same chunk boundaries
(``DEFAULT_CHUNK_S``), so the same decisions; tests/test_sweep_paths.py checks this
against the run loop and a sweep against the process pool's records.

The Python between chunks (columns, decisions, starting runs) runs on the calling thread
while the C threads wait: 5 % of the path's CPU on 128 runs of case K to their decision
(the main thread's ``time.thread_time`` against the process's), so 2 threads keep about
95 % of 2 cores busy.

The columns here are the analytic formulas only (no MuJoCo diagnostics, which need a
scratch mj_forward per sample: the sweep's decision reads t, hy, hz). Each chunk is
checked like the run loop's (:func:`amaps_mj.engines.mujoco_c.check_chunk`: MuJoCo's
warnings on the thread data, finite values, no reset).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from amaps_mj.engines.mujoco_c import DEFAULT_CHUNK_S, MODEL_JOINTS, warning_counts
from amaps_mj.engines.step_schedule import StepSchedule

ACTIVE_MAX = 64
"""Runs stepped at once: enough to keep the threads busy and the per-call overhead
small (runs that vary the initial state only share one model, see :class:`_Models`)."""


@dataclass
class BatchRun:
    """One run of a batch: its physics, sampling, progress and callback."""

    key: object
    physics: object
    every: int
    n_total: int
    per_chunk_steps: int
    on_chunk: Callable[[dict], bool | None]
    state: np.ndarray
    sig_size: int
    sched: object = None
    """The run's :class:`amaps_mj.engines.step_schedule.StepSchedule` (the single run's)."""
    steps: int = 0
    short_pending: bool = False
    """The whole steps are done and the short last step to t_end is still to take."""
    held: tuple | None = None
    """(t, rows) of the last chunk, held until the short step adds the end sample (so the
    chunk is the single run's)."""


INITIAL_FIELDS = ("theta0_rad", "tilt_direction_rad", "alpha0_rad", "alpha_dot0_rad_s")
"""The configuration fields that set the initial state only (the model does not read
them): runs that differ in these alone share one compiled model."""


class _Models:
    """One :class:`~amaps_mj.physics.AmapsPhysics` (model + damping registration) per
    model configuration and step, and each run's initial state set on it.

    Building a physics costs about 18 ms (the MJCF with its tube meshes, the compile): a
    sweep that varies the initial state only builds one. Each run's step is the one its
    own physics would get (the rule reads the run's kinetic energy through the rate
    bound), so a run whose step differs gets a physics of its own."""

    def __init__(self, model: str, sample_dt: float, options, stack: contextlib.ExitStack):
        self.model, self.sample_dt, self.o, self.stack = model, sample_dt, options, stack
        self.by_key: dict = {}

    def _build(self, cfg, dt_s):
        from amaps_mj.engines.base import EngineError
        from amaps_mj.physics import AmapsPhysics

        if not cfg.original_geometry:
            raise EngineError("the rollout threads path runs the paper's one ring; run a "
                              "configuration with a damper list without --threads")
        o = self.o
        ph = AmapsPhysics(cfg, joint=MODEL_JOINTS[self.model], inertia=o.inertia,
                          integrator=o.integrator, dt_s=dt_s, sample_dt_s=self.sample_dt,
                          omega_dt_rad=None if dt_s is not None else o.omega_dt_rad)
        self.stack.enter_context(ph.damping())
        return ph

    def physics_for(self, cfg):
        """The shared physics set to ``cfg``'s initial state, and that state (FULLPHYSICS)."""
        import mujoco

        from amaps_mj import step_size
        from analytic import discrete_model

        key = cfg.replace(**dict.fromkeys(INITIAL_FIELDS, 0.0))
        group = self.by_key.get(key)
        if group is None:
            ph = self._build(cfg, self.o.dt_s)
            group = self.by_key[key] = {ph.dt: ph}
        ph = next(iter(group.values()))
        p = ph.mass.params
        eff = cfg.replace(A_kg_m2=float(p[discrete_model.P_A]),
                          B_kg_m2=float(p[discrete_model.P_B]),
                          C_kg_m2=float(p[discrete_model.P_C]))
        ph.set_initial_state(discrete_model.initial_state(eff, "full"))
        omega = ph._rate_bound()
        dt = (step_size.check_dt(self.o.dt_s, ph.integrator, omega) if self.o.dt_s is not None
              else step_size.default_dt_s(ph.integrator, omega, self.sample_dt,
                                          self.o.omega_dt_rad))
        if dt not in group:
            group[dt] = self._build(cfg, dt)
        ph = group[dt]
        ph.set_initial_state(discrete_model.initial_state(eff, "full"))
        st = np.empty(mujoco.mj_stateSize(ph.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(ph.model, ph.data, st, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        return ph, st


def run_batch(jobs: Iterable[tuple[object, object, Callable[[dict], bool | None]]],
              model: str, *, t_end_s: float, sample_dt_s: float, nthread: int,
              options=None, chunk_s: float = DEFAULT_CHUNK_S,
              on_done: Callable[[object, int], None] | None = None) -> None:
    """Run every ``(key, cfg, on_chunk)`` of ``jobs`` for t_end_s (or until its on_chunk
    returns True) on ``nthread`` rollout threads; ``on_done(key, steps)`` as each ends.

    ``options``: the C engine's :class:`~amaps_mj.engines.mujoco_c.MujocoOptions` (step,
    integrator, inertia). on_chunk gets the t = 0 sample first, then each chunk, as in the
    run loop (module docstring).
    """
    import mujoco
    from mujoco import rollout

    from amaps_mj.engines.base import make_options
    from amaps_mj.engines.mujoco_c import ENGINE, check_chunk
    from amaps_mj.physics import STATE_SIG

    o = options if options is not None else make_options(ENGINE)
    pending = iter(jobs)
    active: list[BatchRun] = []
    datas: list = []
    stack = contextlib.ExitStack()
    models = _Models(model, sample_dt_s, o, stack)

    def start() -> bool:
        job = next(pending, None)
        if job is None:
            return False
        key, cfg, on_chunk = job
        ph, st = models.physics_for(cfg)
        every = max(1, round(sample_dt_s / ph.dt))
        per_chunk = max(1, round(chunk_s / (every * ph.dt)))
        sched = StepSchedule(t_end_s, ph.dt, every, sample_dt_s)
        r = BatchRun(key, ph, every, sched.total_full_steps,
                     per_chunk * every, on_chunk, st,
                     mujoco.mj_stateSize(ph.model, STATE_SIG), sched)
        if r.on_chunk(ph.columns(np.zeros(1), st[None, :r.sig_size], with_mujoco=False)):
            finish(r)
            return True
        active.append(r)
        return True

    def finish(r: BatchRun) -> None:
        if on_done is not None:
            on_done(r.key, r.steps)

    try:
        with rollout.Rollout(nthread=nthread) as pool:
            while True:
                while len(active) < ACTIVE_MAX and start():
                    pass
                if not active:
                    break
                if not datas:
                    datas = [mujoco.MjData(active[0].physics.model)
                             for _ in range(max(1, nthread))]
                # One call per group of runs with the same number of steps to take.
                groups: dict[int, list[BatchRun]] = {}
                for r in active:
                    if not r.short_pending:
                        groups.setdefault(min(r.per_chunk_steps, r.n_total - r.steps),
                                          []).append(r)
                done: list[BatchRun] = []
                for nstep, runs in groups.items():
                    before = _warnings(datas)
                    out = np.empty((len(runs), nstep, runs[0].state.size))
                    pool.rollout([r.physics.model for r in runs], datas,
                                 np.stack([r.state for r in runs]), nstep=nstep, state=out)
                    after = _warnings(datas)
                    for j, r in enumerate(runs):
                        ph, sc = r.physics, r.sched
                        # The samples of the single run's loop: every grid time, and the
                        # end after its whole steps when no short step follows.
                        g = r.steps + np.arange(1, nstep + 1)
                        on = (g % r.every == 0) & (g <= sc.every * (sc.grid.n_grid - 1))
                        at_end = r.steps + nstep == r.n_total
                        if at_end and sc.grid.appended and not sc.last_step_s:
                            on[-1] = True
                        idx = np.nonzero(on)[0] + 1
                        rows = out[j, idx - 1, :r.sig_size]  # STATE_SIG leads FULLPHYSICS
                        j0 = r.steps // r.every  # samples before this call
                        t = sc.times(j0 + 1, j0 + 1 + idx.size)
                        t_prev = float(sc.times(j0, j0 + 1)[0])
                        r.steps += nstep
                        r.state = out[j, -1].copy()
                        stop = False
                        if idx.size:
                            check_chunk(_Probe(ph, after), before, t, rows, t_prev)
                        if r.steps >= r.n_total and sc.last_step_s:
                            r.short_pending, r.held = True, (t, rows)
                            continue
                        if idx.size:
                            stop = r.on_chunk(ph.columns(t, rows, with_mujoco=False))
                        if stop or r.steps >= r.n_total:
                            done.append(r)
                # The short last step to t_end, one call per model (its length the same
                # for the runs that share a model: the same dt and t_end).
                shorts: dict[int, list[BatchRun]] = {}
                for r in active:
                    if r.short_pending and r not in done:
                        shorts.setdefault(id(r.physics.model), []).append(r)
                for runs in shorts.values():
                    m, sc = runs[0].physics.model, runs[0].sched
                    before = _warnings(datas)
                    out = np.empty((len(runs), 1, runs[0].state.size))
                    m.opt.timestep = sc.last_step_s
                    try:
                        pool.rollout([m] * len(runs), datas,
                                     np.stack([r.state for r in runs]), nstep=1, state=out)
                    finally:
                        m.opt.timestep = sc.dt_s
                    after = _warnings(datas)
                    for j, r in enumerate(runs):
                        ph = r.physics
                        rows = out[j, :, :r.sig_size]
                        t = sc.times(sc.n, sc.n + 1)
                        check_chunk(_Probe(ph, after), before, t, rows,
                                    float(sc.times(sc.n - 1, sc.n)[0]))
                        r.steps += 1
                        r.state = out[j, -1].copy()
                        r.short_pending = False
                        t0, rows0 = r.held
                        r.on_chunk(ph.columns(np.concatenate([t0, t]),
                                              np.concatenate([rows0, rows]),
                                              with_mujoco=False))
                        done.append(r)
                for r in done:
                    active.remove(r)
                    finish(r)
    finally:
        stack.close()


def _warnings(datas) -> list[int]:
    """MuJoCo's warning counters summed over the thread datas."""
    counts = [warning_counts(d) for d in datas]
    return [sum(c[i] for c in counts) for i in range(len(counts[0]))]


@dataclass
class _Count:
    number: int


class _Probe:
    """What check_chunk reads of a physics: its data's warnings (here the thread datas'
    summed counters: a warning in a call is charged to every run of it), dt, integrator
    and rate bound."""

    def __init__(self, physics, counts: list[int]):
        self.data = type("Warnings", (), {"warning": [_Count(c) for c in counts]})()
        self.dt = physics.dt
        self.integrator, self.rate_bound = physics.integrator, physics.rate_bound

"""A MuJoCo sweep in this process on MuJoCo's rollout threads (no worker processes).

The runs of :func:`amaps_mj.ambiguity.runner.run_one` for the C engine, stepped by
:func:`amaps_mj.engines.mujoco_rollout.run_batch` (C threads, the native friction
callback, no GIL) in chunks; after each chunk every run's samples go to its own
:class:`analytic.diagnostics.SenseDecider` and a decided run stops. Same model, step,
initial state, chunking and decision as the process pool's runs, so the same records
(``wall_s`` aside: here the wall time from a run's start to its end, while the others
step beside it).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from amaps_mj.ambiguity.runner import engine_options, record
from amaps_mj.ambiguity.spec import SweepSpec, sample_dt_s
from analytic.diagnostics import SenseDecider
from analytic.errors import AmapsError


def check_threads(spec: SweepSpec) -> None:
    """Refuse a spec the rollout path cannot run (one line)."""
    if spec.engine != "mujoco":
        raise AmapsError(f"--threads runs MuJoCo sweeps only (MuJoCo's rollout threads); "
                         f"the {spec.engine} engine runs on --workers processes")


def run_threads(spec: SweepSpec, indices: list[int], nthread: int,
                take: Callable[[list[dict]], None]) -> None:
    """Runs ``indices`` of ``spec`` on ``nthread`` rollout threads; ``take([record])`` as
    each run ends (in the order they end)."""
    from amaps_mj.engines import get_engine, make_options
    from amaps_mj.engines.mujoco_rollout import run_batch

    check_threads(spec)
    engine = get_engine(spec.engine)
    options = make_options(engine, **engine_options(spec))
    state: dict[int, tuple[SenseDecider, float]] = {}

    def jobs():
        for i in indices:
            decider = SenseDecider(spec.decide_cycles)
            state[i] = (decider, time.perf_counter())
            yield i, spec.run_config(i), decider.update

    def done(i, _steps):
        decider, wall0 = state.pop(i)
        take([record(spec, i, decider, time.perf_counter() - wall0)])

    run_batch(jobs(), spec.model, t_end_s=spec.cap_s, sample_dt_s=sample_dt_s(spec.cfg),
              nthread=nthread, options=options, on_done=done)

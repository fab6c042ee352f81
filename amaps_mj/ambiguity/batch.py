"""A sweep's runs as batches, on an engine that offers a batch path (MJX, Warp).

:func:`run_as_batches` gives the records :func:`amaps_mj.ambiguity.runner.run_one` gives,
one per run, each as its run ends: the engine's ``run_batch``
(:func:`amaps_mj.engines.base.batch_path`) steps ``width`` runs together, each run has
its own :class:`analytic.diagnostics.SenseDecider` as its ``on_chunk`` and stops at its
own decision or at the cap, as a single run does. :func:`amaps_mj.ambiguity.scheduling.run_sweep`
takes this path whenever the engine has one (no Dask scheduler given); the process pool
stays the path of the engines without one.

A record's ``wall_s`` is the run's share of the batch's wall time (each call of the
batched step divided among the runs it advanced; the compile not counted), so the sum
over a sweep's records is its stepping time, as for the pool's runs.

Benchmarks call :func:`run_as_batches` directly, e.g. 256 runs as MJX batches::

    spec = SweepSpec(cfg=case_config("K"), engine="mjx", vary=parse_vary("tilt-direction"))
    records = run_as_batches(spec, range(256), width=256)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from amaps_mj.ambiguity.runner import engine_options, record
from amaps_mj.ambiguity.spec import SweepSpec, sample_dt_s
from analytic.diagnostics import SenseDecider
from analytic.errors import AmapsError


def has_batch_path(spec: SweepSpec) -> bool:
    """True when the sweep's engine offers a batch path."""
    from amaps_mj.engines import get_engine
    from amaps_mj.engines.base import batch_path

    return batch_path(get_engine(spec.engine)) is not None


def run_as_batches(spec: SweepSpec, indices: Iterable[int], width: int | None = None,
                   take: Callable[[list[dict]], None] | None = None,
                   info: dict | None = None) -> list[dict]:
    """Runs ``indices`` of ``spec`` as batches of ``width`` (None: the engine's default);
    returns their records in the order they ended, each also given to ``take([record])``
    as it ends (the store of :func:`run_sweep`). ``info`` (a dict) receives the batch's
    width, compile_s, wall_s and steps."""
    from amaps_mj.engines import get_engine
    from amaps_mj.engines.base import batch_path

    engine = get_engine(spec.engine)
    run_batch = batch_path(engine)
    if run_batch is None:
        raise AmapsError(f"the {spec.engine} engine has no batch path")
    indices = list(indices)
    records: list[dict] = []
    if not indices:
        return records
    cfgs = [spec.run_config(i) for i in indices]
    deciders: dict[int, SenseDecider] = {}  # the runs in the batch's slots only

    def on_chunk(k: int, cols: dict) -> bool:
        if k not in deciders:
            deciders[k] = SenseDecider(spec.decide_cycles)
        return deciders[k].update(cols)

    def on_end(k: int, res: dict) -> None:
        decider = deciders.pop(k, None) or SenseDecider(spec.decide_cycles)
        rec = record(spec, indices[k], decider, res["wall_s"])
        records.append(rec)
        if take is not None:
            take([rec])

    out = run_batch(cfgs, spec.model, t_end_s=spec.cap_s, sample_dt_s=sample_dt_s(cfgs[0]),
                    on_chunk=on_chunk, on_end=on_end, width=width, **engine_options(spec))
    if info is not None:
        info.update({"width": out.width, "compile_s": out.compile_s, "wall_s": out.wall_s,
                     "steps": out.steps})
    return records

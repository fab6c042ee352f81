"""One run of a sweep: its engine, its decision, its record.

:func:`run_engine` is the one place where a sweep dispatches on its engine (the other
engine-specific lines of the ambiguity code, :func:`check_engine_options`,
:func:`default_step_s` and :func:`prepare_workers`, sit beside it).
"""

from __future__ import annotations

import time
from collections.abc import Callable

from amaps_mj.ambiguity.spec import ANALYTIC_CHUNK_S, INERTIAS, SweepSpec, sample_dt_s
from analytic import domain
from analytic.config import AmapsConfig
from analytic.diagnostics import SenseDecider
from analytic.errors import AmapsError


def engine_options(spec: SweepSpec) -> dict:
    """The sweep's options that its engine has (the engine options dataclass's fields)."""
    import dataclasses

    from amaps_mj.engines import get_engine

    names = {f.name for f in dataclasses.fields(get_engine(spec.engine).options)}
    opts = {k: getattr(spec, k) for k in ("rtol", "integrator", "dt_s", "inertia")
            if k in names}
    if sweep_step_applies(spec) and "omega_dt_rad" in names:
        from amaps_mj import step_size

        opts["omega_dt_rad"] = step_size.sweep_omega_dt_rad(spec.integrator, spec.cap_s)
    if "chunk_s" in names:  # the analytic engine restarts DOP853 at chunk boundaries
        opts["chunk_s"] = ANALYTIC_CHUNK_S
    return opts


def sweep_step_applies(spec: SweepSpec) -> bool:
    """True when the sweep's MuJoCo step is the sweep step rule (no --dt given)."""
    return spec.engine != "analytic" and spec.dt_s is None and spec.step_rule == "sweep"


def run_engine(spec: SweepSpec, cfg: AmapsConfig, sample_dt: float,
               on_chunk: Callable[[dict], bool | None]):
    """Run ``cfg`` on the sweep's engine (from the registry) to the cap (``on_chunk``
    returning True stops it). Returns the engine's :class:`analytic.run.Run` (its
    ``interrupted`` flag is read by :func:`run_one`)."""
    from amaps_mj.engines import get_engine

    return get_engine(spec.engine).run(cfg, spec.model, t_end_s=spec.cap_s,
                                       sample_dt_s=sample_dt, on_chunk=on_chunk,
                                       **engine_options(spec))


def check_engine_options(spec: SweepSpec) -> None:
    """The engine's options, checked before any run or file (one line each)."""
    if spec.engine == "analytic":
        # The domain of analytic.integrate.integrate, checked here before any file.
        domain.check("rtol", spec.rtol, "rtol (--rtol)", AmapsError)
        return
    from amaps_mj import mujoco_engine
    from amaps_mj.engines import get_engine
    from amaps_mj.engines.mujoco_c import MAX_STEPS

    engine = get_engine(spec.engine)  # an engine not installed: its install hint, now
    integrators = getattr(engine, "integrators", mujoco_engine.INTEGRATORS)
    if spec.integrator not in integrators:
        what = ("is not offered by" if spec.integrator in mujoco_engine.INTEGRATORS
                else "is an unknown integrator for")
        raise AmapsError(f"--integrator {spec.integrator!r} {what} the {spec.engine} "
                         f"engine; choose one of {', '.join(integrators)}")
    if spec.inertia not in INERTIAS:
        raise AmapsError(f"--inertia must be one of {', '.join(INERTIAS)}, got "
                         f"{spec.inertia!r}")
    if spec.dt_s is not None:
        domain.check("dt_s", spec.dt_s, "dt_s (--dt)", AmapsError)
        steps = spec.cap_s / spec.dt_s
        if steps > MAX_STEPS:
            raise AmapsError(f"each run would take up to {steps:.3g} MuJoCo steps (cap "
                             f"{spec.cap_s:.3g} s at dt = {spec.dt_s:.3g} s); at most "
                             f"{MAX_STEPS:.0e}: lengthen --dt or shorten "
                             "--cap-minutes")
    if spec.dt_s is not None:  # the step limit of the first run's spin (built, not run)
        from amaps_mj.physics import make_physics

        cfg = spec.run_config(0)
        make_physics(cfg, joint=mujoco_engine.MODELS[spec.model], inertia=spec.inertia,
                     integrator=spec.integrator, dt_s=spec.dt_s, sample_dt_s=sample_dt_s(cfg))


def default_step_s(cfg: AmapsConfig, spec: SweepSpec | None = None) -> float:
    """MuJoCo's step for the sweep's sampling of ``cfg``, s (made explicit so that a
    comparison can halve it): the sweep step rule of ``spec`` (its integrator and cap)
    when it applies, else the engine's default."""
    from amaps_mj import step_size
    from amaps_mj.physics import make_physics

    integrator = "RK4" if spec is None else spec.integrator
    rad = (step_size.sweep_omega_dt_rad(integrator, spec.cap_s)
           if spec is not None and sweep_step_applies(spec) else None)
    return make_physics(cfg, integrator=integrator, sample_dt_s=sample_dt_s(cfg),
                        omega_dt_rad=rad).dt


def prepare_workers(spec: SweepSpec) -> None:
    """Work done once in the parent before forking workers (they inherit it)."""
    if spec.engine == "analytic":
        from analytic import discrete_model, multi_ring

        if spec.cfg.original_geometry:
            discrete_model.compiled()  # compile once; forked workers inherit it
        else:
            multi_ring.compiled()


def run_one(spec: SweepSpec, i: int) -> dict:
    """Run i of the sweep to a decision or the cap; one JSON-ready record.

    An engine stopped by an interrupt returns what it has; that run is not finished, so
    it raises KeyboardInterrupt instead of recording a false "undecided"."""
    cfg = spec.run_config(i)
    decider = SenseDecider(spec.decide_cycles)
    wall0 = time.perf_counter()
    run = run_engine(spec, cfg, sample_dt_s(cfg), decider.update)
    if getattr(run, "interrupted", False):
        raise KeyboardInterrupt(f"run {i} interrupted")
    return record(spec, i, decider, time.perf_counter() - wall0)


def record(spec: SweepSpec, i: int, decider: SenseDecider, wall_s: float) -> dict:
    """The JSON-ready record of run i from its decider (every sweep path writes this)."""
    return {"i": i, "params": spec.params(i), "sense": decider.sense,
            "t_sep_s": decider.t_sep, "t_decided_s": decider.t_decided,
            "t_run_s": decider.t_last, "hz_recrossings": decider.hz_crossings_after_sep,
            "wall_s": wall_s}


def run_block(spec: SweepSpec, indices: list[int]) -> list[dict]:
    """Several runs in one task (cuts the per-task overhead of pools and clusters)."""
    return [run_one(spec, i) for i in indices]

"""One simulation run end to end: an engine from the registry, the samples streamed to a
file, the early stop on the cycle-mean nutation, the summary (what ``amaps-mj simulate``
prints) and an optional Rerun recording.
"""

from __future__ import annotations

import json
import math
import platform
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from amaps_mj.engines import check_model, get_engine, make_options
from analytic.config import AmapsConfig
from analytic.errors import AmapsError


@dataclass(frozen=True)
class SimulationOptions:
    """What to run and where to write it (SI, except ``minutes``: the command's unit)."""

    engine: str = "analytic"
    model: str = "full"
    minutes: float = 30.0
    """Minutes of motion (the cap when ``until_nutation_deg`` is given)."""
    sample_dt_s: float | None = None
    """Sampling interval, s (None: 1/20 of the initial spin period)."""
    until_nutation_deg: float | None = None
    """Stop when the cycle-mean nutation falls below this angle, deg."""
    out: Path | None = None
    """Time-series file (.parquet or .csv); None: :func:`default_out`."""
    rrd: Path | None = None
    """Also write a Rerun recording to this file."""
    force: bool = False
    """Replace existing ``out``/``rrd`` files (refused otherwise, checked again under the
    file's lock when it is first written)."""
    engine_options: Mapping[str, Any] = field(default_factory=dict)
    """The engine options given (by field name: rtol; integrator, dt_s, inertia, ...);
    None values mean the default. An option of another engine is refused."""


def default_out(engine: str, model: str, cfg: AmapsConfig) -> Path:
    """out/simulate_<engine>_<model>_<name>.parquet, the name made a safe file name
    (``K-custom`` for a configuration that differs from its Table 1 case)."""
    from amaps_mj.output import run_name

    return Path("out") / f"simulate_{engine}_{model}_{run_name(cfg)}.parquet"


def _check_output_fits(engine, model: str, t_end_s: float, sample_dt_s: float,
                       out: Path) -> None:
    """Refuse (one line) a run whose time-series file would not fit on the disk: its size
    bounded by :func:`amaps_mj.output_size.estimated_output_bytes` of the sample count of
    :class:`analytic.streaming.SampleGrid` (the analytic grid; MuJoCo samples at the same
    interval) and the engine's columns."""
    from amaps_mj.output_size import check_disk_space, estimated_output_bytes
    from analytic.run import expected_columns
    from analytic.streaming import SampleGrid

    n_samples = SampleGrid(t_end_s, sample_dt_s).n
    n_columns = len(expected_columns(engine.optional_columns(model)))
    check_disk_space(out, estimated_output_bytes(n_samples, n_columns, str(out)))


def run_simulation(cfg: AmapsConfig, opts: SimulationOptions,
                   progress: Callable[[float], None] | None = None,
                   notify: Callable[[str], None] | None = None) -> dict:
    """Run one simulation, stream its samples to the output file and return the summary.

    ``progress(t_s)`` is called after each chunk with the seconds of motion done. Bad
    options (run length, engine, model, an option the engine does not have) are refused
    in one line before the output file is opened, and so is every output path
    (:func:`amaps_mj.output.prepare_outputs`); ``notify(line)`` hears which existing
    files ``force`` replaces.
    """
    from amaps_mj.output import SERIES_SUFFIXES, SeriesWriter, atomic_path, prepare_outputs
    from amaps_mj.versions import versions
    from analytic import integrate
    from analytic.diagnostics import CycleMeanMonitor

    minutes = opts.minutes
    if not (minutes > 0 and math.isfinite(minutes)):
        raise AmapsError(f"--minutes must be positive, got {minutes!r}")
    engine = get_engine(opts.engine)
    check_model(engine, opts.model)
    given = {k: v for k, v in opts.engine_options.items() if v is not None}
    make_options(engine, **given)  # refuse a foreign option before any file is written
    t_end = 60.0 * minutes
    sample_dt = integrate.default_sample_dt(cfg) if opts.sample_dt_s is None \
        else opts.sample_dt_s
    threshold = (None if opts.until_nutation_deg is None
                 else math.radians(opts.until_nutation_deg))
    spin_period = 2.0 * math.pi / cfg.spin_rate_rad_s
    # Keep far more than one nutation cycle of samples (cycles last a few spin periods).
    monitor = CycleMeanMonitor(keep_s=200.0 * spin_period)
    # Every output path is checked before the first step; nothing is created here.
    plan = prepare_outputs({"--out": opts.out or default_out(engine.name, opts.model, cfg),
                            "--rrd": opts.rrd},
                           force=opts.force, suffixes={"--out": SERIES_SUFFIXES})
    for note in plan.notes():
        if notify is not None:
            notify(note)
    out_path = plan.paths["--out"]
    _check_output_fits(engine, opts.model, t_end, sample_dt, out_path)
    meta = {"engine": engine.name, "model": opts.model, "case": cfg.name,
            "config_toml": cfg.to_toml(), "method": engine.description,
            "versions": json.dumps(versions(), sort_keys=True), "sample_dt_s": repr(sample_dt),
            **{k: str(v) for k, v in given.items()}}

    stopped_early = {"flag": False}
    with SeriesWriter(out_path, metadata=meta, overwrite=opts.force) as writer:

        def on_chunk(cols) -> bool:
            writer.write(cols)
            if progress is not None:
                progress(float(cols["t_s"][-1]))
            if threshold is not None:
                mean = monitor.update(cols["t_s"], cols["theta_rad"])
                if mean is not None and mean < threshold:
                    stopped_early["flag"] = True
                    return True
            return False

        wall0 = time.perf_counter()
        # Bounded memory unless the Rerun recording needs the whole run.
        run = engine.run(cfg, opts.model, t_end_s=t_end, sample_dt_s=sample_dt,
                         on_chunk=on_chunk, keep=opts.rrd is not None, **given)
        wall = time.perf_counter() - wall0
        # The options the run used (defaults resolved: the MuJoCo step, the tolerance).
        writer.update_metadata({**{k: repr(v) if isinstance(v, float) else str(v)
                                   for k, v in run.options.items()},
                                "steps": run.steps, "interrupted": run.interrupted})
    summary = run.summary()
    summary["samples"] = writer.rows  # what the file holds
    result = {
        "engine": engine.name,
        "model": opts.model,
        "case": cfg.name,
        "minutes": minutes,
        "minutes_run": summary["t_end_s"] / 60.0,
        "theta0_deg": math.degrees(cfg.theta0_rad),
        "tilt_direction_deg": math.degrees(cfg.tilt_direction_rad),
        "initial_state": ("H = C w0 along inertial Z, body z tilted theta0 from H "
                          f"(tilt direction {math.degrees(cfg.tilt_direction_rad):g} deg), "
                          f"slug at alpha0 = {cfg.alpha0_rad:g} rad, "
                          f"alpha-dot0 = {cfg.alpha_dot0_rad_s:g} rad/s"),
        **run.options,
        "steps": run.steps,
        **run.extra_summary,
        **summary,
        "stopped_at_nutation": stopped_early["flag"],
        "interrupted": run.interrupted,
        "out": str(out_path),
        "sample_dt_s": sample_dt,
        "wall_s": wall,
        "python": platform.python_version(),
        "versions": engine.versions(),
    }
    if opts.rrd is not None:
        from amaps_mj import rerun_log

        with atomic_path(opts.rrd, overwrite=opts.force) as tmp:
            rerun_log.write_recording(run, tmp, result)
        result["rrd"] = str(opts.rrd)
    return result

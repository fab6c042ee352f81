"""One simulation run end to end: an engine from the registry, the samples streamed to a
file, the early stop on the cycle-mean of nu (docs/model.md §9.2), the summary (what
``amaps-mj simulate`` prints) and an optional Rerun recording.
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
    """Stop when the cycle-mean of nu falls below this angle, deg: after the first
    separatrix crossing, nu = min(theta, 180 deg - theta), the angle of body z to the end
    it is on (:class:`analytic.diagnostics.NuMonitor`, docs/model.md §9.2); nu is at most
    90 deg, so a threshold above 90 deg stops at the first cycle after the crossing."""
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
    config_path: Path | None = None
    """The TOML file the configuration came from (reported as ``config``), if any."""


MAX_SAMPLES = 10**9
"""The most samples one run may write: 10^9 rows of the analytic engine's 18 float64
columns are 144 GB of Parquet (a sample every 1/20 spin period of case K is 3.2 a second:
10^9 samples are 10 years of motion)."""

def _positive(name: str, value: float, unit: str) -> float:
    from analytic.domain import is_number

    if not (is_number(value) and math.isfinite(value) and value > 0):
        raise AmapsError(f"{name} must be positive and finite, got {value!r}{unit}")
    return float(value)


def check_run_length(t_end_s: float, sample_dt_s: float) -> int:
    """The number of samples of a run of t_end_s sampled every sample_dt_s, refused in one
    line when the interval exceeds the run or the count exceeds :data:`MAX_SAMPLES`."""
    if sample_dt_s > t_end_s:
        raise AmapsError(f"--sample-dt {sample_dt_s:g} s is longer than the run "
                         f"({t_end_s:g} s = --minutes {t_end_s / 60:g}); give at most the "
                         "run length")
    n = math.floor(t_end_s / sample_dt_s) + 1
    if n > MAX_SAMPLES:
        raise AmapsError(f"the run would write {n:.3g} samples ({t_end_s:.3g} s sampled every "
                         f"{sample_dt_s:.3g} s); at most {MAX_SAMPLES:.0e}: shorten --minutes "
                         "or raise --sample-dt")
    return n


def default_out(engine: str, model: str, cfg: AmapsConfig) -> Path:
    """out/simulate_<engine>_<model>_<name>.parquet, the name made a safe file name
    (``K-custom`` for a configuration that differs from its Table 1 case)."""
    from amaps_mj.output import run_name

    return Path("out") / f"simulate_{engine}_{model}_{run_name(cfg)}.parquet"


def _check_output_fits(engine, model: str, t_end_s: float, sample_dt_s: float,
                       out: Path, rrd: Path | None = None) -> None:
    """Refuse (one line) a run whose outputs would not fit on the disk: the time-series
    file bounded by :func:`amaps_mj.output_size.estimated_output_bytes` of the sample
    count of :class:`analytic.streaming.SampleGrid` (the analytic grid; MuJoCo samples at
    the same interval) and the engine's columns, and the ``.rrd`` recording by
    :func:`amaps_mj.output_size.estimated_recording_bytes`; together where they share a
    file system."""
    from amaps_mj.output_size import (
        check_disk_space_all,
        estimated_output_bytes,
        estimated_recording_bytes,
    )
    from analytic.run import expected_columns
    from analytic.streaming import SampleGrid

    n_samples = SampleGrid(t_end_s, sample_dt_s).n
    n_columns = len(expected_columns(engine.optional_columns(model)))
    sizes = {out: estimated_output_bytes(n_samples, n_columns, str(out))}
    if rrd is not None:
        sizes[Path(rrd)] = estimated_recording_bytes(n_samples)
    check_disk_space_all(sizes)


def run_simulation(cfg: AmapsConfig, opts: SimulationOptions,
                   progress: Callable[[float], None] | None = None,
                   notify: Callable[[str], None] | None = None) -> dict:
    """Run one simulation, stream its samples to the output file and return the summary.

    ``progress(t_s)`` is called after each chunk with the seconds of motion done. Bad
    options (run length, engine, model, an option the engine does not have) are refused
    in one line before the output file is opened, and so is every output path
    (:func:`amaps_mj.output.prepare_outputs`); ``notify(line)`` hears which existing
    files ``force`` replaces. Limits: finite positive --minutes and --sample-dt, the
    interval at most the run, at most :data:`MAX_SAMPLES` samples and an output that fits
    on its disk (:func:`amaps_mj.output_size.check_disk_space`), --until-nutation in (0, 180) deg.

    Interrupts: SIGINT or SIGTERM after the first sample ends the run after the block
    being written (:class:`amaps_mj.interrupts.HeldInterrupts`); the summary, with
    ``interrupted`` True, counts exactly the samples in the file. One during start-up
    raises KeyboardInterrupt with nothing written; a second one while the first is
    held raises KeyboardInterrupt at once (the file keeps its whole blocks, no summary).
    A configuration named after a Table 1 case that differs from it is reported as
    ``K-custom`` (:func:`analytic.config.case_label`), ``derived_from`` K.
    """
    from amaps_mj.interrupts import HeldInterrupts
    from amaps_mj.output import SERIES_SUFFIXES, prepare_outputs
    from amaps_mj.versions import versions
    from analytic import domain, integrate
    from analytic.config import case_label
    from analytic.diagnostics import NuMonitor

    if not isinstance(cfg, AmapsConfig):
        raise AmapsError(f"cfg must be an AmapsConfig (analytic.case_config, load_toml), got "
                         f"{type(cfg).__name__} {cfg!r}")
    if not isinstance(opts, SimulationOptions):
        raise AmapsError(f"opts must be a SimulationOptions, got {type(opts).__name__}")
    minutes = _positive("minutes (--minutes)", opts.minutes, "")
    engine = get_engine(opts.engine)
    check_model(engine, opts.model)
    given = {k: v for k, v in opts.engine_options.items() if v is not None}
    make_options(engine, **given)  # refuse a foreign option before any file is written
    t_end = 60.0 * minutes
    sample_dt = integrate.default_sample_dt(cfg) if opts.sample_dt_s is None \
        else domain.check("sample_dt_s", _positive("sample_dt_s (--sample-dt)",
                                                    opts.sample_dt_s, " s"),
                          "sample_dt_s (--sample-dt)", AmapsError)
    threshold = None
    if opts.until_nutation_deg is not None:
        deg = opts.until_nutation_deg
        if not (domain.is_number(deg) and math.isfinite(deg) and 0.0 < deg < 180.0):
            raise AmapsError("until_nutation_deg (--until-nutation) must lie in (0, 180) "
                             f"deg, got {deg!r}")
        threshold = math.radians(deg)
    if opts.sample_dt_s is None and sample_dt > t_end:
        raise AmapsError(f"minutes (--minutes) {minutes:g} is shorter than the default "
                         f"sampling interval {sample_dt:.6g} s (1/20 of the spin period); "
                         "give a longer run or a shorter --sample-dt")
    check_run_length(t_end, sample_dt)
    domain.check_run_length(t_end, cfg.spin_rate_rad_s, "minutes (--minutes) x 60",
                            AmapsError)
    spin_period = 2.0 * math.pi / cfg.spin_rate_rad_s
    # Keep far more than one nutation cycle of samples (cycles last a few spin periods).
    monitor = NuMonitor(keep_s=200.0 * spin_period)
    # Every output path is checked before the first step; nothing is created here.
    plan = prepare_outputs({"--out": opts.out or default_out(engine.name, opts.model, cfg),
                            "--rrd": opts.rrd},
                           force=opts.force, suffixes={"--out": SERIES_SUFFIXES,
                                                       "--rrd": (".rrd",)})
    out_path = plan.paths["--out"]
    _check_output_fits(engine, opts.model, t_end, sample_dt, out_path, plan.paths.get("--rrd"))
    for note in plan.notes():
        if notify is not None:
            notify(note)
    case = case_label(cfg)
    meta = {"engine": engine.name, "model": opts.model, "case": case,
            "config_toml": cfg.to_toml(), "method": engine.description,
            "versions": json.dumps(versions(), sort_keys=True), "sample_dt_s": repr(sample_dt),
            **{k: str(v) for k, v in given.items()}}

    with HeldInterrupts() as signals:  # held until the files are written (on_chunk)
        return _run_and_write(cfg, opts, engine, given, case, t_end, sample_dt, threshold,
                              monitor, out_path, meta, signals, progress)


def _run_and_write(cfg, opts, engine, given, case, t_end, sample_dt, threshold, monitor,
                   out_path, meta, signals, progress) -> dict:
    """The run itself, under :class:`amaps_mj.interrupts.HeldInterrupts` (see
    :func:`run_simulation`)."""
    from amaps_mj.interrupts import InterruptedAgain
    from amaps_mj.output import SeriesWriter, whole_file
    from analytic.config import derived_from

    minutes = opts.minutes
    stopped_early = {"flag": False}
    with SeriesWriter(out_path, metadata=meta, overwrite=opts.force) as writer:

        def on_chunk(cols) -> bool:
            # From the first sample on, SIGINT/SIGTERM are held and looked at only here,
            # after a whole block is written: the run (and so the summary) then ends on
            # exactly the blocks the file holds. Before it (imports, compile) a signal
            # stops at once, with nothing written.
            signals.hold()
            writer.write(cols)
            if progress is not None:
                progress(float(cols["t_s"][-1]))
            if signals.signum is not None:
                return True
            if threshold is not None:
                mean = monitor.update(cols["t_s"], cols["theta_rad"], cols["hy_kg_m2_s"])
                if mean is not None and mean < threshold:
                    stopped_early["flag"] = True
                    return True
            return False

        wall0 = time.perf_counter()
        try:
            # Bounded memory unless the Rerun recording needs the whole run.
            run = engine.run(cfg, opts.model, t_end_s=t_end, sample_dt_s=sample_dt,
                             on_chunk=on_chunk, keep=opts.rrd is not None, **given)
        except KeyboardInterrupt as exc:
            if writer.rows or str(exc):
                raise
            raise KeyboardInterrupt("interrupted during start-up (before the first sample); "
                                    "nothing written") from None
        except InterruptedAgain:
            raise KeyboardInterrupt(
                f"interrupted twice: stopped at once, {writer.rows} samples in {out_path} "
                "(no summary)") from None
        wall = time.perf_counter() - wall0
        interrupted = run.interrupted or signals.signum is not None
        # The options the run used (defaults resolved: the MuJoCo step, the tolerance).
        writer.update_metadata({**{k: repr(v) if isinstance(v, float) else str(v)
                                   for k, v in run.options.items()},
                                "steps": run.steps, "interrupted": interrupted})
    summary = run.summary()
    summary["samples"] = writer.rows  # what the file holds
    result = {
        "engine": engine.name,
        "model": opts.model,
        "case": case,
        "derived_from": derived_from(cfg) if case != cfg.name.strip() else None,
        "config": None if opts.config_path is None else str(opts.config_path),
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
        "interrupted": interrupted,
        "out": str(out_path),
        "sample_dt_s": sample_dt,
        "wall_s": wall,
        "python": platform.python_version(),
        "versions": engine.versions(),
    }
    if opts.rrd is not None:
        from amaps_mj import rerun_log

        with whole_file(opts.rrd, overwrite=opts.force) as tmp:
            rerun_log.write_recording(run, tmp, result)
        result["rrd"] = str(opts.rrd)
    return result

"""``amaps-mj simulate``: one run of the analytic or the MuJoCo engine.

Prints a summary (or one JSON object with ``--json``) and streams the sampled
time series to a Parquet (or CSV) file.
"""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import (
    CaseOption,
    ConfigOption,
    JsonOption,
    emit_json,
    err_console,
    out_console,
    resolve_config,
)
from analytic.errors import AmapsError

ENGINES = ("analytic", "mujoco")
ANALYTIC_MODELS = ("paper", "full")
MUJOCO_MODELS = ("full", "free")
INTEGRATORS = ("RK4", "Euler", "implicit", "implicitfast")


def _default_out(engine: str, model: str, cfg) -> Path:
    from amaps_mj.output import run_name

    return Path("out") / f"simulate_{engine}_{model}_{run_name(cfg)}.parquet"


def run_simulation(cfg, engine: str, model: str, minutes: float, sample_dt_s: float | None,
                   rtol: float, integrator: str, dt_s: float | None, inertia: str,
                   until_nutation_deg: float | None, out: Path | None, progress: bool,
                   console, rrd: Path | None = None, force: bool = True) -> dict:
    """Run one simulation, stream its samples to ``out`` and return the summary dict.

    ``force=False``: refuse to replace an existing ``out`` or ``rrd`` (checked again
    under the file's lock, when the file is first written)."""
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    from amaps_mj.output import SeriesWriter, atomic_path
    from amaps_mj.versions import versions
    from analytic import integrate
    from analytic.diagnostics import CycleMeanMonitor

    if not (minutes > 0 and math.isfinite(minutes)):
        raise AmapsError(f"--minutes must be positive, got {minutes!r}")
    if engine not in ENGINES:
        raise AmapsError(f"unknown engine {engine!r}; choose {' or '.join(ENGINES)}")
    models = ANALYTIC_MODELS if engine == "analytic" else MUJOCO_MODELS
    if model not in models:
        raise AmapsError(f"--model {model!r} is not a model of the {engine} engine; choose "
                         f"one of {', '.join(models)}")
    t_end = 60.0 * minutes
    sample_dt = integrate.default_sample_dt(cfg) if sample_dt_s is None else sample_dt_s
    threshold = None if until_nutation_deg is None else math.radians(until_nutation_deg)
    spin_period = 2.0 * math.pi / cfg.spin_rate_rad_s
    # Keep far more than one nutation cycle of samples (cycles last a few spin periods).
    monitor = CycleMeanMonitor(keep_s=200.0 * spin_period)
    meta = {"engine": engine, "model": model, "case": cfg.name, "config_toml": cfg.to_toml(),
            "versions": json.dumps(versions(), sort_keys=True), "sample_dt_s": repr(sample_dt),
            **({"integrator": "DOP853 (CyRK)", "rtol": repr(rtol)} if engine == "analytic"
               else {"integrator": integrator, "inertia": inertia,
                     "dt_s": "default" if dt_s is None else repr(float(dt_s))})}
    out_path = out or _default_out(engine, model, cfg)

    stopped_early = {"flag": False}
    with SeriesWriter(out_path, metadata=meta, overwrite=force) as writer, Progress(
        TextColumn("[bold]{task.description}"), BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f} s of motion"), TimeElapsedColumn(),
        console=console, disable=not progress, transient=True,
    ) as bar:
        task = bar.add_task(f"{engine} {model} case {cfg.name}", total=t_end)

        def on_chunk(cols) -> bool:
            writer.write(cols)
            bar.update(task, completed=float(cols["t_s"][-1]))
            if threshold is not None:
                mean = monitor.update(cols["t_s"], cols["theta_rad"])
                if mean is not None and mean < threshold:
                    stopped_early["flag"] = True
                    return True
            return False

        wall0 = time.perf_counter()
        if engine == "analytic":
            run = integrate.integrate(cfg, model, t_end_s=t_end, sample_dt_s=sample_dt,
                                      rtol=rtol, on_chunk=on_chunk)
            extra = {"rtol": rtol, "steps": run.steps}
        else:
            try:
                from amaps_mj import mujoco_engine
            except ImportError:
                raise AmapsError("the MuJoCo engine is not available in this build") from None
            run = mujoco_engine.simulate(cfg, model=model, integrator=integrator, dt_s=dt_s,
                                         inertia=inertia, t_end_s=t_end,
                                         sample_dt_s=sample_dt, on_chunk=on_chunk)
            extra = {"integrator": run.integrator, "dt": run.dt_s, "steps": run.steps,
                     "inertia": inertia, **run.extra_summary}
            writer.update_metadata({"dt_s": repr(float(run.dt_s))})
        wall = time.perf_counter() - wall0
        writer.update_metadata({"steps": run.steps, "interrupted": run.interrupted})
    summary = run.summary()
    summary["samples"] = writer.rows  # what the file holds
    result = {
        "engine": engine,
        "model": model,
        "case": cfg.name,
        "minutes": minutes,
        "minutes_run": summary["t_end_s"] / 60.0,
        "theta0_deg": math.degrees(cfg.theta0_rad),
        "tilt_direction_deg": math.degrees(cfg.tilt_direction_rad),
        "initial_state": ("H = C w0 along inertial Z, body z tilted theta0 from H "
                          f"(tilt direction {math.degrees(cfg.tilt_direction_rad):g} deg), "
                          f"slug at alpha0 = {cfg.alpha0_rad:g} rad, "
                          f"alpha-dot0 = {cfg.alpha_dot0_rad_s:g} rad/s"),
        **extra,
        **summary,
        "stopped_at_nutation": stopped_early["flag"],
        "interrupted": run.interrupted,
        "out": str(out_path),
        "sample_dt_s": sample_dt,
        "wall_s": wall,
        "python": platform.python_version(),
    }
    if rrd is not None:
        from amaps_mj import rerun_log

        with atomic_path(rrd, overwrite=force) as tmp:
            rerun_log.write_recording(run, tmp, result)
        result["rrd"] = str(rrd)
    return result


def print_summary(res: dict, console) -> None:
    """The human-readable summary of one run."""
    sep = res["separatrix_time_s"]
    lines = [
        f"{res['engine']} engine, model {res['model']}, case {res['case']}: "
        f"{res['minutes_run']:.2f} min of motion in {res['wall_s']:.2f} s wall"
        + (" (interrupted)" if res["interrupted"] else "")
        + (" (stopped: cycle-mean nutation under threshold)" if res["stopped_at_nutation"]
           else ""),
        f"  initial state: {res['initial_state']}, theta0 = {res['theta0_deg']:g} deg",
        f"  energy drop (T0-T)/T0 = {100 * res['energy_drop_fraction']:.2f} %, "
        f"of the energy to be lost (T0-T)/(T0-Tf) = {100 * res['energy_lost_fraction']:.2f} %",
        f"  theta at end = {res['theta_end_deg']:.2f} deg"
        + (f", last cycle mean = {res['theta_mean_end_deg']:.2f} deg"
           if res["theta_mean_end_deg"] is not None else ""),
        "  first separatrix crossing: "
        + (f"{sep:.1f} s ({sep / 60:.2f} min)" if sep is not None else "not reached")
        + f"; final sense: {res['final_sense'] or 'undecided'}",
        f"  conservation: |h| drift {res['h_drift_rel']:.2e}, energy balance "
        f"{res['energy_balance_rel']:.2e} (relative)",
        f"  Reynolds number {res['reynolds_min']:.3g} .. {res['reynolds_max']:.3g}; time below "
        f"2000: {res['blasius_band_time_s']['below_s']:.0f} s, above 1e5: "
        f"{res['blasius_band_time_s']['above_s']:.0f} s (Blasius holds between)",
        f"  samples ({res['samples']}) written to {res['out']}",
    ]
    if "rrd" in res:
        lines.append(f"  Rerun recording written to {res['rrd']} (replay: amaps-mj replay FILE)")
    for ln in lines:
        console.print(ln, markup=False)


def register(app: typer.Typer) -> None:
    @app.command("simulate")
    def simulate_command(
        engine: Annotated[str, typer.Option(help="analytic or mujoco.")] = "analytic",
        model: Annotated[str, typer.Option(
            help="analytic: paper (Pxy neglected) or full (rigid slug); mujoco: full "
                 "(ball joint) or free (free flight).")] = "full",
        case: CaseOption = None,
        config: ConfigOption = None,
        minutes: Annotated[float, typer.Option(help="Minutes of motion (the cap when "
                                                    "--until-nutation is given).")] = 30.0,
        theta0: Annotated[float | None, typer.Option(
            "--theta0", help="Initial tilt of body z from H, deg (default 89).",
            show_default=False)] = None,
        rtol: Annotated[float, typer.Option(help="Relative tolerance (analytic engine).")] = 1e-12,
        integrator: Annotated[str, typer.Option(
            help="MuJoCo integrator: RK4, Euler, implicit, implicitfast.")] = "RK4",
        dt: Annotated[float | None, typer.Option(
            "--dt", help="MuJoCo time step, s (default: see the MuJoCo engine).",
            show_default=False)] = None,
        inertia: Annotated[str, typer.Option(
            help="MuJoCo bus inertia: paper (A, B, C set) or geometry.")] = "paper",
        sample_dt: Annotated[float | None, typer.Option(
            "--sample-dt", help="Sampling interval, s (default 1/20 of the spin period).",
            show_default=False)] = None,
        until_nutation: Annotated[float | None, typer.Option(
            "--until-nutation", help="Stop when the cycle-mean nutation falls below DEG.",
            show_default=False)] = None,
        out: Annotated[Path | None, typer.Option(
            help="Time-series file (.parquet or .csv); default out/simulate_<engine>_"
                 "<model>_<case>.parquet.", show_default=False)] = None,
        rrd: Annotated[Path | None, typer.Option(
            help="Also write a Rerun recording to this .rrd file.", show_default=False)] = None,
        progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
        force: Annotated[bool, typer.Option(
            "--force", help="Replace existing --out/--rrd files (refused otherwise).")] = False,
        as_json: JsonOption = False,
    ):
        """Integrate one AMAPS run and report energy, nutation, separatrix and conservation."""
        cfg = resolve_config(case, config, theta0, default_case=None)
        console = out_console(as_json)
        from amaps_mj.output import SERIES_SUFFIXES, prepare_outputs

        # Every output path is checked before the first step; nothing is created here.
        plan = prepare_outputs({"--out": out or _default_out(engine, model, cfg), "--rrd": rrd},
                               force=force, suffixes={"--out": SERIES_SUFFIXES})
        for note in plan.notes():
            err_console.print(f"amaps-mj: {note}", markup=False)
        out = plan.paths["--out"]
        res = run_simulation(cfg, engine, model, minutes, sample_dt, rtol, integrator, dt,
                             inertia, until_nutation, out, progress, console, rrd=rrd,
                             force=force)
        if as_json:
            emit_json(res)
        else:
            print_summary(res, console)

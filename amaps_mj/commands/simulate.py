"""``amaps-mj simulate``: one run of any registered engine (``amaps-mj engines``).

Prints a summary (or one JSON object with ``--json``) and streams the sampled
time series to a Parquet (or CSV) file; the run itself is
:func:`amaps_mj.simulation.run_simulation`.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import (
    CaseOption,
    ConfigOption,
    JsonOption,
    complete_engine,
    complete_model,
    default_model,
    emit_json,
    engines_help,
    err_console,
    models_help,
    out_console,
    resolve_config,
)
from analytic.errors import AmapsError


def print_summary(res: dict, console) -> None:
    """The human-readable summary of one run."""
    sep = res["separatrix_time_s"]
    lines = [
        f"{res['engine']} engine, model {res['model']}, {case_text(res)}: "
        f"{res['minutes_run']:.2f} min of motion in {res['wall_s']:.2f} s wall"
        + (" (interrupted)" if res["interrupted"] else "")
        + (" (stopped: cycle-mean nutation under threshold)" if res["stopped_at_nutation"]
           else ""),
        f"  initial state: {res['initial_state']}, theta0 = {res['theta0_deg']:g} deg",
        f"  energy drop (T0-T)/T0 = {100 * res['energy_drop_fraction']:.2f} %, "
        "of the energy to be lost (T0-T)/(T0-Tf) = "
        + (f"{100 * res['energy_lost_fraction']:.2f} %" if res["energy_lost_fraction"]
           is not None else "not determined (T0 = Tf: nothing to lose)"),
        f"  final nutation nu (body z to {res['nu_sense']}"
        + ("" if res["final_sense"] else ", the side of hz at the end: sense undecided")
        + f") at end = {res['nu_end_deg']:.2f} deg"
        + (f", last cycle mean = {res['nu_mean_end_deg']:.2f} deg"
           if res["nu_mean_end_deg"] is not None else "")
        + f" (theta at end {res['theta_end_deg']:.2f} deg)",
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


def case_text(res: dict) -> str:
    """"case K", or what a configuration derived from a case is (and its file)."""
    text = f"case {res['case']}"
    if res.get("derived_from"):
        text += f" (a custom configuration derived from case {res['derived_from']})"
    if res.get("config"):
        text += f" from {res['config']}"
    return text


def interrupt_line(res: dict) -> str:
    """The stderr line of an interrupted run: where it stopped and what the file holds."""
    return (f"amaps-mj: interrupted at t = {res['t_end_s']:.6g} s, {res['samples']} samples "
            f"in {res['out']}")


def register(app: typer.Typer) -> None:
    @app.command("simulate")
    def simulate_command(
        engine: Annotated[str, typer.Option(
            help=engines_help(), autocompletion=complete_engine)] = "analytic",
        model: Annotated[str | None, typer.Option(
            help=models_help(), show_default=False, autocompletion=complete_model)] = None,
        case: CaseOption = None,
        config: ConfigOption = None,
        minutes: Annotated[float, typer.Option(help="Minutes of motion (the cap when "
                                                    "--until-nutation is given).")] = 30.0,
        theta0: Annotated[float | None, typer.Option(
            "--theta0", help="Initial tilt of body z from H, deg (default 89).",
            show_default=False)] = None,
        rtol: Annotated[float | None, typer.Option(
            help="Relative tolerance (analytic engine; default 1e-12).",
            show_default=False)] = None,
        integrator: Annotated[str | None, typer.Option(
            help="MuJoCo integrator: RK4 (default), Euler, implicit, implicitfast.",
            show_default=False)] = None,
        dt: Annotated[float | None, typer.Option(
            "--dt", help="MuJoCo time step, s (default: the step-size rule).",
            show_default=False)] = None,
        omega_dt: Annotated[float | None, typer.Option(
            "--omega-dt", help="MuJoCo time step as Omega dt, rad (instead of --dt).",
            show_default=False)] = None,
        inertia: Annotated[str | None, typer.Option(
            help="MuJoCo bus inertia: paper (A, B, C set; default) or geometry.",
            show_default=False)] = None,
        sample_dt: Annotated[float | None, typer.Option(
            "--sample-dt", help="Sampling interval, s (default 1/20 of the spin period).",
            show_default=False)] = None,
        until_nutation: Annotated[float | None, typer.Option(
            "--until-nutation", help="Stop when, after the first separatrix crossing, the "
            "cycle-mean of nu (the angle of body z to the end of H it is on, docs/model.md "
            "§9.2) falls below DEG.",
            show_default=False)] = None,
        out: Annotated[Path | None, typer.Option(
            help="Time-series file (.parquet or .csv); default out/simulate_<engine>_"
                 "<model>_<case>.parquet.", show_default=False)] = None,
        rrd: Annotated[Path | None, typer.Option(
            help="Also write a Rerun recording to this .rrd file.", show_default=False)] = None,
        engine_option: Annotated[list[str] | None, typer.Option(
            "--engine-option", "-O", help="An engine option as NAME=VALUE (the names: "
            "amaps-mj engines); repeatable.", show_default=False)] = None,
        progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
        force: Annotated[bool, typer.Option(
            "--force", help="Replace existing --out/--rrd files (refused otherwise).")] = False,
        as_json: JsonOption = False,
    ):
        """Integrate one AMAPS run and report energy, nutation, separatrix and conservation.

        An option of another engine (--rtol with mujoco, --dt with analytic) is refused.
        Ctrl-C (or SIGTERM) stops after the block being written: the summary of what the
        file holds, a stderr line saying where it stopped, exit status 130."""
        from amaps_mj.simulation import SimulationOptions

        cfg = resolve_config(case, config, theta0, default_case=None)
        console = out_console(as_json)
        opts = SimulationOptions(
            engine=engine, model=model or default_model(engine) or "full", minutes=minutes,
            sample_dt_s=sample_dt, until_nutation_deg=until_nutation, out=out, rrd=rrd, force=force,
            config_path=config,
            engine_options=merge_engine_options(
                {"rtol": rtol, "integrator": integrator, "dt_s": dt,
                 "omega_dt_rad": omega_dt, "inertia": inertia},
                parse_engine_options(engine_option or [])))
        res = run_with_progress(cfg, opts, console, progress)
        if as_json:
            emit_json(res)
        else:
            print_summary(res, console)
        if res["interrupted"]:  # SIGINT/SIGTERM: the summary of what the file holds
            print(interrupt_line(res), file=sys.stderr)
            raise typer.Exit(130)


def parse_engine_options(items: list[str]) -> dict[str, str]:
    """NAME=VALUE items of -O as a dict (values stay text; the engine converts them)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise AmapsError(f"-O takes NAME=VALUE, got {item!r}")
        if name.strip() in out:
            raise AmapsError(f"-O {name.strip()} is given twice; give each option once")
        out[name.strip()] = value.strip()
    return out


FLAGS = {"rtol": "--rtol", "integrator": "--integrator", "dt_s": "--dt",
         "omega_dt_rad": "--omega-dt", "inertia": "--inertia"}
"""The engine options that have a flag of their own in ``simulate``."""


def merge_engine_options(flags: dict, given: dict) -> dict:
    """The options of the flags (None: not given) and of -O, refused in one line when
    both name the same option (neither silently wins)."""
    both = [k for k, v in flags.items() if v is not None and k in given]
    if both:
        k = both[0]
        raise AmapsError(f"{FLAGS.get(k, k)} and -O {k}= both set {k}; give it once")
    return {**flags, **given}


def run_with_progress(cfg, opts, console, progress: bool = True) -> dict:
    """:func:`amaps_mj.simulation.run_simulation` under a rich progress bar."""
    from amaps_mj.progress import progress_bar
    from amaps_mj.simulation import run_simulation

    with progress_bar(console, "{task.completed:.0f}/{task.total:.0f} s of motion",
                      enabled=progress) as bar:
        task = bar.add_task(f"{opts.engine} {opts.model} case {cfg.name}",
                            total=60.0 * opts.minutes)
        return run_simulation(
            cfg, opts, progress=lambda t: bar.update(task, completed=t),
            notify=lambda line: err_console.print(f"amaps-mj: {line}", markup=False))

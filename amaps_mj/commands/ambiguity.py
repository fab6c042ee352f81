"""``amaps-mj ambiguity``, ``ambiguity-map``, ``ambiguity-compare``, ``ambiguity-report``.

Monte Carlo statistics of the final spin sense (see :mod:`amaps_mj.ambiguity` for the
decision rule, the time cap, the seeding and the resume rule).
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import (
    CaseOption,
    ConfigOption,
    JsonOption,
    emit_json,
    out_console,
    resolve_config,
)
from analytic.errors import AmapsError

EngineOpt = Annotated[str, typer.Option(
    help="analytic, mujoco, mjx or warp (mjx and warp run the sweep as batches, "
         "--batch-width runs stepped together in this process).")]
ModelOpt = Annotated[str, typer.Option(
    help="analytic: full or paper; mujoco, mjx, warp: full (ball joint) or free.")]
BatchWidthOpt = Annotated[int | None, typer.Option(
    "--batch-width", help="Runs stepped together on an engine with a batch path (mjx: "
                          "default 64; warp: default 256; at most N).", show_default=False)]
SeedOpt = Annotated[int, typer.Option(help="Seed of the initial-condition draws.")]
WorkersOpt = Annotated[int | None, typer.Option(
    help="Local worker processes (default: all cores).", show_default=False)]
SchedulerOpt = Annotated[str | None, typer.Option(
    help="Address of a running Dask distributed scheduler (tcp://HOST:PORT) to run on "
         "instead of local processes.", show_default=False)]
RotorOpt = Annotated[float, typer.Option(
    "--rotor-fraction", help="Gyrostat rotor momentum h_r as a fraction of |H| "
                             "(analytic: added to hz; MuJoCo: a rotor hinge body).")]
CapOpt = Annotated[float, typer.Option(
    "--cap-minutes", help="Time cap, minutes of motion (undecided after it).")]
CyclesOpt = Annotated[int, typer.Option(
    "--decide-cycles", help="Nutation cycles on one side that decide the sense.")]
RtolOpt = Annotated[float, typer.Option(help="Relative tolerance (analytic engine).")]
DtOpt = Annotated[float | None, typer.Option(
    "--dt", help="MuJoCo time step, s (default: the --step-rule).", show_default=False)]
StepRuleOpt = Annotated[str, typer.Option(
    help="MuJoCo step without --dt: sweep (the largest step within the energy and |h| "
         "bounds over the cap, amaps_mj.step_size) or default (the engine's, Omega dt "
         "0.01 rad).")]
IntegratorOpt = Annotated[str, typer.Option(help="MuJoCo integrator.")]
OutOpt = Annotated[Path | None, typer.Option(
    help="Directory for the streamed results (one JSON line per run; resumes).",
    show_default=False)]


def summary_lines(res: dict) -> list[str]:
    lo, hi = res["ci95"]
    t = res["t_sep_s"]
    lines = [
        f"{res['n']} runs ({res['resumed_runs']} resumed from the results file) in "
        f"{res['wall_s']:.1f} s wall on {res['workers']}",
        f"  +z {res['plus_z']}, -z {res['minus_z']}, undecided {res['undecided']} "
        f"({100 * (res['undecided_fraction'] or 0):.1f} %)",
        f"  P(+z) = {res['p_plus']:.4f}, 95 % Wilson interval [{lo:.4f}, {hi:.4f}] "
        "(undecided counted as not +z)",
    ]
    if t:
        lines.append(f"  first separatrix crossing: median {t['median'] / 60:.1f} min, 5-95 % "
                     f"{t['p5'] / 60:.1f}..{t['p95'] / 60:.1f} min, range "
                     f"{t['min'] / 60:.1f}..{t['max'] / 60:.1f} min")
    if res["t_decided_s"]:
        lines.append(f"  decided by {res['t_decided_s']['max'] / 60:.1f} min at the latest")
    if res["results_file"]:
        lines.append(f"  runs streamed to {res['results_file']}")
    return lines


def register(app: typer.Typer) -> None:
    @app.command("ambiguity")
    def ambiguity_command(
        case: CaseOption = None,
        config: ConfigOption = None,
        engine: EngineOpt = "analytic",
        model: ModelOpt = "full",
        n: Annotated[int, typer.Option("--n", help="Number of runs.")] = 100,
        seed: SeedOpt = 0,
        vary: Annotated[str, typer.Option(
            help="Comma-separated parameters to draw uniformly: tilt-direction (0:360 deg), "
                 "theta0 (80:89.5 deg), alpha0 (0:360 deg), alpha-dot0 (-0.05:0.05 rad/s); "
                 "NAME=LO:HI sets a range.")] = "tilt-direction",
        workers: WorkersOpt = None,
        scheduler: SchedulerOpt = None,
        rotor_fraction: RotorOpt = 0.0,
        cap_minutes: CapOpt = 300.0,
        decide_cycles: CyclesOpt = 10,
        rtol: RtolOpt = 1e-10,
        integrator: IntegratorOpt = "RK4",
        dt: DtOpt = None,
        step_rule: StepRuleOpt = "sweep",
        threads: Annotated[bool, typer.Option(
            "--threads", help="MuJoCo: run on --workers of MuJoCo's rollout threads in this "
                              "process instead of worker processes.")] = False,
        out: OutOpt = None,
        progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
        as_json: JsonOption = False,
        batch_width: BatchWidthOpt = None,
    ):
        """Monte Carlo of the final spin sense: P(+z) with a 95 % Wilson interval."""
        from amaps_mj import ambiguity as amb

        cfg = resolve_config(case, config, default_case=None)
        spec = amb.SweepSpec(cfg=cfg, engine=engine, model=model,
                             vary=amb.parse_vary(vary) if vary else (), seed=seed,
                             rotor_fraction=rotor_fraction,
                             cap_s=amb.cap_s_from_minutes(cap_minutes),
                             decide_cycles=decide_cycles, rtol=rtol, integrator=integrator,
                             dt_s=dt, step_rule=step_rule)
        console = out_console(as_json)
        run = amb.Execution(workers=workers, scheduler=scheduler, out_dir=out,
                            console=console, progress=progress, threads=threads,
                            batch_width=batch_width)
        with _interrupt_exit(as_json):
            res = amb.sweep_with_progress(spec, n, run, f"{engine} case {cfg.name}")
        res.pop("records")
        _notes(res)
        if as_json:
            emit_json(res)
        else:
            for ln in summary_lines(res):
                console.print(ln, markup=False)

    @app.command("ambiguity-map")
    def ambiguity_map_command(
        case: CaseOption = None,
        config: ConfigOption = None,
        engine: EngineOpt = "analytic",
        model: ModelOpt = "full",
        x: Annotated[str, typer.Option(help="Parameter on the x axis.")] = "tilt-direction",
        y: Annotated[str, typer.Option(help="Parameter on the y axis.")] = "theta0",
        nx: Annotated[int, typer.Option(help="Grid points along x.")] = 72,
        ny: Annotated[int, typer.Option(help="Grid points along y.")] = 40,
        x_range: Annotated[str | None, typer.Option(
            help="LOW:HIGH on x (default: the parameter's --vary range).",
            show_default=False)] = None,
        y_range: Annotated[str | None, typer.Option(
            help="LOW:HIGH on y.", show_default=False)] = None,
        rotor_fraction: RotorOpt = 0.0,
        cap_minutes: CapOpt = 300.0,
        decide_cycles: CyclesOpt = 10,
        workers: WorkersOpt = None,
        scheduler: SchedulerOpt = None,
        out: Annotated[Path, typer.Option(help="Directory for the PNG and the runs.")] =
        Path("out/ambiguity"),
        as_json: JsonOption = False,
    ):
        """The final sense over a plane of two initial-condition parameters (PNG map)."""
        from amaps_mj import ambiguity as amb

        cfg = resolve_config(case, config, default_case=None)
        opts = amb.MapOptions(x=x, y=y, nx=nx, ny=ny, x_range=_range(x_range),
                              y_range=_range(y_range), engine=engine, model=model,
                              rotor_fraction=rotor_fraction,
                              cap_s=amb.cap_s_from_minutes(cap_minutes),
                              decide_cycles=decide_cycles)
        run = amb.Execution(workers=workers, scheduler=scheduler, out_dir=out,
                            console=out_console(as_json))
        with _interrupt_exit(as_json):
            res = amb.make_map(cfg, opts, run)
        _notes(res)
        if as_json:
            emit_json(res)
        else:
            out_console(False).print(f"map of {res['n']} runs written to {res['png']}",
                                     markup=False)

    @app.command("ambiguity-compare")
    def ambiguity_compare_command(
        case: CaseOption = None,
        config: ConfigOption = None,
        n: Annotated[int, typer.Option("--n", help="Number of initial conditions.")] = 50,
        seed: SeedOpt = 0,
        vary: Annotated[str, typer.Option(help="As for `ambiguity`.")] = "tilt-direction",
        cap_minutes: CapOpt = 300.0,
        rtol: RtolOpt = 1e-10,
        rtol2: Annotated[float, typer.Option(help="Second tolerance (sensitivity).")] = 1e-11,
        dt: DtOpt = None,
        dt_factor: Annotated[float, typer.Option(
            help="Second MuJoCo step = factor x the first (sensitivity).")] = 0.5,
        skip_mujoco: Annotated[bool, typer.Option(help="Analytic sensitivity only.")] = False,
        workers: WorkersOpt = None,
        scheduler: SchedulerOpt = None,
        out: OutOpt = None,
        as_json: JsonOption = False,
    ):
        """Analytic vs MuJoCo on the same initial conditions, and step/tolerance sensitivity."""
        from amaps_mj import ambiguity as amb

        cfg = resolve_config(case, config, default_case=None)
        opts = amb.CompareOptions(n=n, seed=seed, vary=vary,
                                  cap_s=amb.cap_s_from_minutes(cap_minutes), rtol=rtol,
                                  rtol2=rtol2, dt_s=dt, dt_factor=dt_factor,
                                  with_mujoco=not skip_mujoco)
        run = amb.Execution(workers=workers, scheduler=scheduler, out_dir=out,
                            console=out_console(as_json))
        with _interrupt_exit(as_json):
            res = amb.compare(cfg, opts, run)
        if as_json:
            emit_json(res)
        else:
            for ln in compare_lines(res):
                out_console(False).print(ln, markup=False)

    @app.command("ambiguity-report")
    def ambiguity_report_command(
        out: Annotated[Path, typer.Option(help="Report directory.")] = Path("reports/ambiguity"),
        quick: Annotated[bool, typer.Option(
            help="Small sample sizes (a smoke test of the whole report).")] = False,
        mujoco_n: Annotated[int, typer.Option(help="MuJoCo runs of the comparison.")] = 200,
        mujoco_rotor_n: Annotated[int, typer.Option(
            help="MuJoCo runs with the rotor body.")] = 60,
        workers: WorkersOpt = None,
        scheduler: SchedulerOpt = None,
    ):
        """Run every sweep of the ambiguity study and write README.md, PNGs and JSON."""
        from amaps_mj.ambiguity import report as ambiguity_report

        with _interrupt_exit(False):
            path = ambiguity_report.build(out, quick=quick, mujoco_n=mujoco_n,
                                          workers=workers, scheduler=scheduler,
                                          console=out_console(False),
                                          mujoco_rotor_n=mujoco_rotor_n)
        out_console(False).print(f"report written to {path}", markup=False)


@contextlib.contextmanager
def _interrupt_exit(as_json: bool):
    """SIGINT/SIGTERM during a sweep: one line on stderr (how many runs are kept, where),
    the partial summary with ``"interrupted": true`` under --json, exit status 130. A Dask
    cluster lost mid-sweep: the same, with ``"lost"`` (the reason) and exit status 1."""
    from amaps_mj.ambiguity import SweepInterrupted, SweepLost

    try:
        yield
    except SweepInterrupted as exc:
        if as_json:
            summary = dict(exc.summary)
            summary.pop("records", None)
            emit_json(summary)
        print(f"amaps-mj: {exc}", file=sys.stderr)
        raise typer.Exit(130) from None
    except SweepLost as exc:  # the Dask cluster went away: the runs kept, exit status 1
        if as_json:
            summary = dict(exc.summary)
            summary.pop("records", None)
            emit_json(summary)
        print(f"amaps-mj: error: {exc}", file=sys.stderr)
        raise typer.Exit(1) from None


def _notes(res: dict) -> None:
    for note in res.get("notes", ()):
        print(f"amaps-mj: note: {note}", file=sys.stderr)


def _range(text: str | None):
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise AmapsError(f"a range is LOW:HIGH, got {text!r}") from None
    return lo, hi


def compare_lines(res: dict) -> list[str]:
    a, s = res["analytic"], res["sensitivity_rtol"]
    lines = [f"case {res['case']}, {res['n']} initial conditions",
             f"  analytic P(+z) = {a['p_plus']:.3f} [{a['ci95'][0]:.3f}, {a['ci95'][1]:.3f}]",
             f"  rtol {s['rtol'][0]:g} -> {s['rtol'][1]:g}: the sense changed on "
             f"{s['changed']} of {s['both_decided']} runs"]
    if "engines" in res:
        e, d = res["engines"], res["sensitivity_dt"]
        lines += [f"  MuJoCo P(+z) = {e['mujoco_p_plus']:.3f} [{e['mujoco_ci95'][0]:.3f}, "
                  f"{e['mujoco_ci95'][1]:.3f}] on {e['n']}; intervals overlap: "
                  f"{e['intervals_overlap']}; engines agree on {e['agree']} of "
                  f"{e['both_decided']}",
                  f"  MuJoCo dt {res['mujoco_dt_s'][0]:.3g} -> {res['mujoco_dt_s'][1]:.3g} s: "
                  f"the sense changed on {d['changed']} of {d['both_decided']} runs"]
    return lines

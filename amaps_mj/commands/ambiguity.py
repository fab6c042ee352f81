"""``amaps-mj ambiguity``, ``ambiguity-map``, ``ambiguity-compare``, ``ambiguity-report``.

Monte Carlo statistics of the final spin sense (see :mod:`amaps_mj.ambiguity` for the
decision rule, the time cap, the seeding and the resume rule).
"""

from __future__ import annotations

import math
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

EngineOpt = Annotated[str, typer.Option(help="analytic or mujoco.")]
ModelOpt = Annotated[str, typer.Option(
    help="analytic: full or paper; mujoco: full (ball joint) or free.")]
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
    "--dt", help="MuJoCo time step, s (default: the engine's).", show_default=False)]
IntegratorOpt = Annotated[str, typer.Option(help="MuJoCo integrator.")]
OutOpt = Annotated[Path | None, typer.Option(
    help="Directory for the streamed results (one JSON line per run; resumes).",
    show_default=False)]


def _spec(cfg, engine, model, vary, seed, rotor_fraction, cap_minutes, decide_cycles, rtol,
          integrator, dt, grid=None):
    from amaps_mj import ambiguity as amb

    if not (math.isfinite(cap_minutes) and cap_minutes > 0):
        raise AmapsError(f"--cap-minutes must be positive, got {cap_minutes!r}")
    spec = amb.SweepSpec(cfg=cfg, engine=engine, model=model,
                         vary=amb.parse_vary(vary) if vary else (), seed=seed,
                         rotor_fraction=rotor_fraction, cap_s=60.0 * cap_minutes,
                         decide_cycles=decide_cycles, rtol=rtol, integrator=integrator,
                         dt_s=dt, grid=grid)
    spec.validate()
    return spec


def _progress(console, label: str, enabled: bool):
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    safe = label.replace("{", "(").replace("}", ")").replace("[", "(").replace("]", ")")
    return Progress(TextColumn(f"[bold]{safe}"), BarColumn(), MofNCompleteColumn(),
                    TimeElapsedColumn(), console=console, disable=not enabled,
                    transient=True)


def sweep_with_progress(spec, n, workers, scheduler, out, console, label, progress=True):
    from amaps_mj import ambiguity as amb

    with _progress(console, label, progress) as bar:
        task = bar.add_task(label, total=n)

        def on_record(_r, done, total):
            bar.update(task, completed=done, total=total)

        return amb.run_sweep(spec, n, workers=workers, scheduler=scheduler, out_dir=out,
                             on_record=on_record)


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
        out: OutOpt = None,
        progress: Annotated[bool, typer.Option(help="Show a progress bar.")] = True,
        as_json: JsonOption = False,
    ):
        """Monte Carlo of the final spin sense: P(+z) with a 95 % Wilson interval."""
        if n < 1:
            raise AmapsError(f"--n must be at least 1, got {n}")
        cfg = resolve_config(case, config, default_case=None)
        spec = _spec(cfg, engine, model, vary, seed, rotor_fraction, cap_minutes,
                     decide_cycles, rtol, integrator, dt)
        console = out_console(as_json)
        res = sweep_with_progress(spec, n, workers, scheduler, out, console,
                                  f"{engine} case {cfg.name}", progress)
        res.pop("records")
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
        res = make_map(resolve_config(case, config, default_case=None), engine, model, x, y,
                       nx, ny, rotor_fraction, cap_minutes, decide_cycles, workers, scheduler,
                       out, out_console(as_json), x_range=_range(x_range),
                       y_range=_range(y_range))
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
        if n < 1:
            raise AmapsError(f"--n must be at least 1, got {n}")
        cfg = resolve_config(case, config, default_case=None)
        res = compare(cfg, n, seed, vary, cap_minutes, rtol, rtol2, dt, dt_factor,
                      not skip_mujoco, workers, scheduler, out, out_console(as_json))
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

        path = ambiguity_report.build(out, quick=quick, mujoco_n=mujoco_n, workers=workers,
                                      scheduler=scheduler, console=out_console(False),
                                      mujoco_rotor_n=mujoco_rotor_n)
        out_console(False).print(f"report written to {path}", markup=False)


def _range(text: str | None):
    if text is None:
        return None
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise AmapsError(f"a range is LOW:HIGH, got {text!r}") from None
    return lo, hi


def make_map(cfg, engine, model, x, y, nx, ny, rotor_fraction, cap_minutes, decide_cycles,
             workers, scheduler, out: Path, console, png_name: str | None = None,
             progress: bool = True, x_range: tuple[float, float] | None = None,
             y_range: tuple[float, float] | None = None) -> dict:
    import numpy as np

    from amaps_mj import ambiguity as amb

    names = [v.name for v in amb.parse_vary(f"{x},{y}")]
    if x == y or len(names) != 2:
        raise AmapsError("--x and --y must be two different parameters")
    if nx < 2 or ny < 2:
        raise AmapsError("--nx and --ny must be at least 2")
    axes = []
    for name, k, rng in ((x.lower(), nx, x_range), (y.lower(), ny, y_range)):
        _, lo, hi, unit = amb.VARY_DEFAULTS[name]
        if rng is not None:
            lo, hi = (float(v) for v in rng)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise AmapsError(f"the range of {name} must be LOW < HIGH, got {rng}")
        full_turn = unit == "deg" and hi - lo == 360.0
        vals = np.linspace(lo, hi, k, endpoint=not full_turn)
        axes.append((name, tuple(float(v) for v in vals)))
    grid = tuple(axes)
    spec = _spec(cfg, engine, model, None, 0, rotor_fraction, cap_minutes, decide_cycles,
                 1e-10, "RK4", None, grid=grid)
    n = spec.grid_size()
    res = sweep_with_progress(spec, n, workers, scheduler, out, console,
                              f"map {cfg.name}", progress)
    zoom = "" if x_range is None and y_range is None else "_zoom"
    png = out / (png_name
                 or f"map_{cfg.name}_{engine}_{x}_{y}_rotor{rotor_fraction:g}{zoom}.png")
    title = (f"Final sense, case {cfg.name}, {engine} {model}, h_r/|H| = {rotor_fraction:g}: "
             f"P(+z) = {res['p_plus']:.3f} over {n} grid points")
    amb.plot_map(res["records"], spec, png, title)
    res["neighbour_same_fraction"] = amb.neighbour_same_fraction(res["records"], spec)
    res.pop("records")
    res["png"] = str(png)
    return res


def compare(cfg, n, seed, vary, cap_minutes, rtol, rtol2, dt, dt_factor, with_mujoco,
            workers, scheduler, out, console, mujoco_n: int | None = None) -> dict:
    """Sweeps on the same draws: analytic rtol, rtol2; MuJoCo dt, dt * dt_factor."""
    from amaps_mj import ambiguity as amb

    def sweep(engine, n_runs, **kw):
        spec = _spec(cfg, engine, "full", vary, seed, 0.0, cap_minutes, 10, kw.get("rtol", rtol),
                     "RK4", kw.get("dt"))
        r = sweep_with_progress(spec, n_runs, workers, scheduler, out, console,
                                f"{engine} " + " ".join(f"{k}={v:g}" for k, v in kw.items()))
        return r

    a1 = sweep("analytic", n, rtol=rtol)
    a2 = sweep("analytic", n, rtol=rtol2)
    res = {"n": n, "case": cfg.name,
           "analytic": _strip(a1), "analytic_rtol2": _strip(a2),
           "sensitivity_rtol": {"rtol": [rtol, rtol2], **amb.agreement(a1["records"],
                                                                       a2["records"])}}
    if with_mujoco:
        m_n = mujoco_n or n
        from amaps_mj import mujoco_engine

        dt1 = dt
        if dt1 is None:  # the engine's default step for the sweep's sampling, made explicit
            sample_dt = 2.0 * math.pi / cfg.spin_rate_rad_s / amb.SAMPLES_PER_SPIN
            dt1 = mujoco_engine.AmapsPhysics(cfg, sample_dt_s=sample_dt).dt
        m1 = sweep("mujoco", m_n, dt=dt1)
        m2 = sweep("mujoco", m_n, dt=dt1 * dt_factor)
        a_sub = [r for r in a1["records"] if r["i"] < m_n]
        sa = amb.summarize(a_sub)
        res.update({
            "mujoco": _strip(m1), "mujoco_dt2": _strip(m2),
            "mujoco_dt_s": [dt1, dt1 * dt_factor],
            "sensitivity_dt": amb.agreement(m1["records"], m2["records"]),
            "engines": {"n": m_n, "analytic_ci95": sa["ci95"], "analytic_p_plus": sa["p_plus"],
                        "mujoco_ci95": m1["ci95"], "mujoco_p_plus": m1["p_plus"],
                        "intervals_overlap": amb.intervals_overlap(sa, m1),
                        **amb.agreement(a_sub, m1["records"])},
        })
    return res


def _strip(r: dict) -> dict:
    return {k: v for k, v in r.items() if k not in ("records", "spec")}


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

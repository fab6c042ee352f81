"""``amaps-mj demo``: the main job, end to end in well under a minute.

Runs case K for 30 min of motion with the analytic engine in both fidelities
(paper: Pxy neglected; full: rigid slug) and the ball-jointed MuJoCo model with
the native Blasius callback (RK4), all at their engines' default options (the
registry's), writes a Rerun recording of the last run, prints the runs side by
side and says where the files are.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import console

DEMO_RUNS = (("analytic", "paper"), ("analytic", "full"), ("mujoco", "full"))
"""(engine, model) of the demo, in order; the last one is also recorded for Rerun. Runs of
an engine that is not available are skipped."""
REFERENCE = ("analytic", "full")
"""The run the recorded one is compared with."""


def register(app: typer.Typer) -> None:
    @app.command("demo")
    def demo_command(
        case: Annotated[str, typer.Option(help="Table 1 case.")] = "K",
        minutes: Annotated[float, typer.Option(help="Minutes of motion.")] = 30.0,
        out: Annotated[Path, typer.Option(help="Folder for the output files.")] = Path(
            "out/demo"),
    ):
        """Run one case with every available engine and compare them."""
        from amaps_mj.commands.simulate import run_with_progress
        from amaps_mj.engines import available_engines
        from amaps_mj.simulation import SimulationOptions
        from analytic.config import case_config

        cfg = case_config(case)
        have = available_engines()
        runs = [(e, m) for e, m in DEMO_RUNS if e in have]
        for e, m in DEMO_RUNS:
            if e not in have:
                console.print(f"skipped {e}/{m}: the {e} engine is not available "
                              "(see amaps-mj engines)", markup=False)
        recorded = runs[-1]
        rrd = out / f"{recorded[0]}_{recorded[1]}_{cfg.name}.rrd"
        results = []
        for engine, model in runs:
            opts = SimulationOptions(
                engine=engine, model=model, minutes=minutes,
                out=out / f"{engine}_{model}_{cfg.name}.parquet",
                rrd=rrd if (engine, model) == recorded else None,
                force=True)  # the demo replaces its own files in its folder
            results.append(run_with_progress(cfg, opts, console))
        console.print(f"Case {cfg.name}, theta0 = {math.degrees(cfg.theta0_rad):g} deg, "
                      f"{minutes:g} min of motion:", markup=False)
        header = (f"  {'engine/model':18} {'(T0-T)/T0':>10} {'lost':>8} {'nu end':>10} "
                  f"{'t_sep s':>9} {'sense':>6} {'|h| drift':>10} {'E balance':>10} "
                  f"{'wall s':>7}")
        console.print(header, markup=False)
        for r in results:
            sep = r["separatrix_time_s"]
            console.print(
                f"  {r['engine'] + '/' + r['model']:18} {100 * r['energy_drop_fraction']:9.2f}% "
                f"{100 * r['energy_lost_fraction']:7.2f}% {r['nu_end_deg']:9.2f}° "
                f"{(f'{sep:.0f}' if sep is not None else '-'):>9} "
                f"{r['final_sense'] or '-':>6} {r['h_drift_rel']:10.1e} "
                f"{r['energy_balance_rel']:10.1e} {r['wall_s']:7.2f}", markup=False)
        ref = next((r for r, key in zip(results, runs, strict=True) if key == REFERENCE),
                   None)
        rec = results[-1]

        def when(r):
            return "not reached" if r["separatrix_time_s"] is None else (
                f"{r['separatrix_time_s']:.2f} s")

        if ref is not None and rec is not ref:
            how = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                            for k, v in _options(rec).items())
            console.print(
                f"{rec['engine']}/{rec['model']} ({how}) vs {REFERENCE[0]}/{REFERENCE[1]}: "
                f"energy drop {100 * rec['energy_drop_fraction']:.3f} % vs "
                f"{100 * ref['energy_drop_fraction']:.3f} %, first crossing "
                f"{when(rec)} vs {when(ref)} "
                "(past the crossing the two agree in statistics, not in phase).", markup=False)
            console.print(reference_error_line(cfg, ref, 60.0 * minutes), markup=False)
        console.print(f"Time series written to {out}/ (Parquet; one file per run).",
                      markup=False)
        console.print(f"Rerun recording: {rrd}  (replay: amaps-mj replay {rrd})", markup=False)


def _options(res: dict) -> dict:
    """The engine options a run used, read back from its summary."""
    import dataclasses

    from amaps_mj.engines import registry

    names = [f.name for f in dataclasses.fields(registry[res["engine"]].options)]
    return {k: res[k] for k in names if res.get(k) is not None}


SHOWN = {"energy_drop_fraction": (1e-5, "energy drop", lambda b: f"{100 * b:.1e} %"),
         "separatrix_time_s": (1e-2, "first crossing", lambda b: f"{b:.1e} s")}
"""Summary entries of the comparison line: (the resolution it prints them at, label, how
the bound is written): 0.001 % of the energy drop, 0.01 s of the crossing time."""


def reference_error_line(cfg, ref: dict, t_end_s: float) -> str:
    """The reference's own error on the comparison line: its summary against a run at a
    tenth of its rtol (:mod:`analytic.reference_error`), each bound held against the
    resolution the line prints (a bound at or above it is said so)."""
    from amaps_mj.engines import get_engine
    from analytic.reference_error import TIGHTER_FACTOR, summary_bounds

    rtol = float(ref["rtol"])
    tight = get_engine(REFERENCE[0]).run(cfg, REFERENCE[1], t_end_s=t_end_s,
                                         sample_dt_s=ref.get("sample_dt_s"),
                                         rtol=rtol / TIGHTER_FACTOR, keep=False).summary()
    bounds = summary_bounds(ref, tight, SHOWN)
    parts, coarse = [], []
    for k, (resolution, label, text) in SHOWN.items():
        b = bounds[k]
        if b is None:
            continue
        parts.append(f"{label} {text(b)}")
        if not b < resolution:
            coarse.append(label)
    verdict = ("below the digits shown" if not coarse else
               f"NOT below the digits shown for {', '.join(coarse)}: tighten --rtol")
    return (f"{REFERENCE[0]}/{REFERENCE[1]} at rtol {rtol:g}, its own error bound (a run at "
            f"rtol {rtol / TIGHTER_FACTOR:g}): {', '.join(parts) or 'none determined'} "
            f"({verdict}).")

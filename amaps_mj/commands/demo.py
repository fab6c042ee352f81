"""``amaps-mj demo``: the main job, end to end in well under a minute.

Runs case K for 30 min of motion with the analytic engine in both fidelities
(paper: Pxy neglected; full: rigid slug) and the ball-jointed MuJoCo model with
the native Blasius callback (RK4), writes a Rerun recording of the MuJoCo run,
prints the runs side by side and says where the files are.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import console


def register(app: typer.Typer) -> None:
    @app.command("demo")
    def demo_command(
        case: Annotated[str, typer.Option(help="Table 1 case.")] = "K",
        minutes: Annotated[float, typer.Option(help="Minutes of motion.")] = 30.0,
        out: Annotated[Path, typer.Option(help="Folder for the output files.")] = Path(
            "out/demo"),
    ):
        """Run one case with every available engine and compare them."""
        from amaps_mj.commands.simulate import run_simulation
        from analytic.config import case_config

        cfg = case_config(case)
        runs = [("analytic", "paper"), ("analytic", "full"), ("mujoco", "full")]
        rrd = out / f"mujoco_full_{cfg.name}.rrd"
        results = []
        for engine, model in runs:
            results.append(run_simulation(
                cfg, engine, model, minutes, None, 1e-12, "RK4", None, "paper", None,
                out / f"{engine}_{model}_{cfg.name}.parquet", True, console,
                rrd=rrd if engine == "mujoco" else None))
        console.print(f"Case {cfg.name}, theta0 = {math.degrees(cfg.theta0_rad):g} deg, "
                      f"{minutes:g} min of motion:", markup=False)
        header = (f"  {'engine/model':18} {'(T0-T)/T0':>10} {'lost':>8} {'theta end':>10} "
                  f"{'t_sep s':>9} {'sense':>6} {'|h| drift':>10} {'E balance':>10} "
                  f"{'wall s':>7}")
        console.print(header, markup=False)
        for r in results:
            sep = r["separatrix_time_s"]
            console.print(
                f"  {r['engine'] + '/' + r['model']:18} {100 * r['energy_drop_fraction']:9.2f}% "
                f"{100 * r['energy_lost_fraction']:7.2f}% {r['theta_end_deg']:9.2f}° "
                f"{(f'{sep:.0f}' if sep is not None else '-'):>9} "
                f"{r['final_sense'] or '-':>6} {r['h_drift_rel']:10.1e} "
                f"{r['energy_balance_rel']:10.1e} {r['wall_s']:7.2f}", markup=False)
        mj, an = results[2], results[1]

        def when(r):
            return "not reached" if r["separatrix_time_s"] is None else (
                f"{r['separatrix_time_s']:.2f} s")

        drop_mj, drop_an = 100 * mj["energy_drop_fraction"], 100 * an["energy_drop_fraction"]
        console.print(
            f"MuJoCo (ball joint, RK4, dt {mj['dt']:.4g} s) vs analytic full: energy drop "
            f"{drop_mj:.3f} % vs {drop_an:.3f} %, first crossing "
            f"{when(mj)} vs {when(an)} "
            "(past the crossing the two agree in statistics, not in phase).", markup=False)
        console.print(f"Time series written to {out}/ (Parquet; one file per run).",
                      markup=False)
        console.print(f"Rerun recording: {rrd}  (replay: amaps-mj replay {rrd})", markup=False)

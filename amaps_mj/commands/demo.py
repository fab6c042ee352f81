"""``amaps-mj demo``: the main job, end to end.

Runs one case (K) for 30 min of motion with every engine installed
(:func:`amaps_mj.engines.available_engines`): the analytic engine in both fidelities
(paper: Pxy neglected; full: rigid slug), every other engine with its ``full`` model (the
analytic full model's assembly) or, without one, its first model, all at their engines'
default options (the registry's). It writes a Rerun recording of the MuJoCo run (of the
last run when MuJoCo is not installed), prints the runs side by side (which engines ran:
the table), the final nutation as the last cycle mean of nu (docs/model.md §9.2: past the
separatrix crossing the engines agree in statistics, not in phase, so nu at the last sample
differs by degrees between engines that agree in its cycle mean), says where the files
are and, on stderr at the end, which engines are not installed (with their install hint).
The files of an earlier demo in ``--out`` are replaced only with ``--force``
(refused, before any run, otherwise).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import console, err_console

REFERENCE = ("analytic", "full")
"""The run the others are compared with."""
RECORDED_ENGINE = "mujoco"
"""The engine whose run is recorded for Rerun (the last run when it is not installed)."""


def demo_runs(engines) -> list[tuple[str, str]]:
    """(engine, model) of the demo for the given registered engines, in registry order: the
    analytic engine's ``paper`` and ``full`` models, any other engine's ``full`` model, or
    its first (default) model when it has no ``full``."""
    runs = []
    for e in engines:
        if e.name == REFERENCE[0]:
            runs += [(e.name, m) for m in ("paper", "full") if m in e.models]
        else:
            runs.append((e.name, "full" if "full" in e.models else next(iter(e.models))))
    return runs


def register(app: typer.Typer) -> None:
    @app.command("demo")
    def demo_command(
        case: Annotated[str, typer.Option(help="Table 1 case.")] = "K",
        minutes: Annotated[float, typer.Option(help="Minutes of motion.")] = 30.0,
        out: Annotated[Path, typer.Option(help="Folder for the output files.")] = Path(
            "out/demo"),
        force: Annotated[bool, typer.Option(
            "--force", help="Replace the files of an earlier demo in --out (refused "
                            "otherwise).")] = False,
    ):
        """Run one case with every installed engine and compare them."""
        from amaps_mj.commands.simulate import run_with_progress
        from amaps_mj.engines import available_engines, registry
        from amaps_mj.output import prepare_outputs
        from amaps_mj.simulation import SimulationOptions
        from analytic.config import case_config

        cfg = case_config(case)
        have = set(available_engines())
        runs = demo_runs(e for e in registry.values() if e.name in have)
        recorded = next((r for r in runs if r[0] == RECORDED_ENGINE), runs[-1])
        rrd = out / f"{recorded[0]}_{recorded[1]}_{cfg.name}.rrd"
        series = {key: out / f"{key[0]}_{key[1]}_{cfg.name}.parquet" for key in runs}
        # Every output of the demo checked before its first run (an earlier demo's files
        # are replaced only with --force); each run checks its own again.
        for label, path in [*(("--out", p) for p in series.values()), ("--rrd", rrd)]:
            prepare_outputs({label: path}, force=force)
        results = []
        for key in runs:
            engine, model = key
            opts = SimulationOptions(
                engine=engine, model=model, minutes=minutes, out=series[key],
                rrd=rrd if key == recorded else None, force=force)
            results.append(run_with_progress(cfg, opts, err_console))
        console.print(f"Case {cfg.name}, theta0 = {math.degrees(cfg.theta0_rad):g} deg, "
                      f"{minutes:g} min of motion, {len(runs)} runs "
                      f"({', '.join(sorted(have, key=list(registry).index))} installed):",
                      markup=False)
        for line in table_lines(results):
            console.print(line, markup=False)
        console.print("  nu mean: the angle of body z to its final direction (docs/model.md "
                      "§9.2), time-averaged over the last nutation cycle.", markup=False)
        ref = next((r for r, key in zip(results, runs, strict=True) if key == REFERENCE),
                   None)

        def when(r):
            return "not reached" if r["separatrix_time_s"] is None else (
                f"{r['separatrix_time_s']:.2f} s")

        for rec in results:
            if ref is None or rec["engine"] == ref["engine"]:
                continue
            how = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                            for k, v in _options(rec).items())
            console.print(
                f"{rec['engine']}/{rec['model']} ({how}) vs {REFERENCE[0]}/{REFERENCE[1]}: "
                f"energy drop {100 * rec['energy_drop_fraction']:.3f} % vs "
                f"{100 * ref['energy_drop_fraction']:.3f} %, first crossing "
                f"{when(rec)} vs {when(ref)}, nu mean {_deg(rec['nu_mean_end_deg'])} vs "
                f"{_deg(ref['nu_mean_end_deg'])} "
                "(past the crossing the two agree in statistics, not in phase).", markup=False)
            console.print(reference_error_line(cfg, ref, 60.0 * minutes), markup=False)
        console.print(f"Time series written to {out}/ (Parquet; one file per run).",
                      markup=False)
        console.print(f"Rerun recording of {recorded[0]}/{recorded[1]}: {rrd}  "
                      f"(replay: amaps-mj replay {rrd})", markup=False)
        for e in registry.values():  # at the end: a refused input says only its one line
            if e.name not in have:
                err_console.print(f"amaps-mj: demo: the {e.name} engine is not installed, "
                                  f"not run ({e.install_hint})", markup=False)


def _deg(x: float | None, width: int = 0) -> str:
    """An angle in deg to 0.01, or "-" when not determined (no whole nutation cycle)."""
    return f"{'-':>{width}}" if x is None else f"{x:{width}.2f}°"


def table_lines(results: list[dict]) -> list[str]:
    """The side-by-side table of the runs' summaries (``simulate --json`` keys)."""
    lines = [f"  {'engine/model':18} {'(T0-T)/T0':>10} {'lost':>8} {'nu mean':>10} "
             f"{'t_sep s':>9} {'sense':>6} {'|h| drift':>10} {'E balance':>10} "
             f"{'wall s':>7}"]
    for r in results:
        sep = r["separatrix_time_s"]
        lines.append(
            f"  {r['engine'] + '/' + r['model']:18} {100 * r['energy_drop_fraction']:9.2f}% "
            f"{100 * r['energy_lost_fraction']:7.2f}% {_deg(r['nu_mean_end_deg'], 9)} "
            f"{(f'{sep:.0f}' if sep is not None else '-'):>9} "
            f"{r['final_sense'] or '-':>6} {r['h_drift_rel']:10.1e} "
            f"{r['energy_balance_rel']:10.1e} {r['wall_s']:7.2f}")
    return lines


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

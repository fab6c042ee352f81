"""``amaps-mj reproduce``: the paper's results against the testbed's engines.

Runs every Table 1 case with the analytic engine (``paper``: Pxy neglected; ``full``: Pxy
kept) and MuJoCo (``full``: bus pinned at the ring centre by a ball joint; ``free``: free
flight), collects the numbers into one JSON-serialisable dict (:func:`compute`), and
renders the Markdown report and the figures from that dict only (:func:`render`,
:func:`figures`). Nothing is tuned to the paper: the initial state is the default of
docs/model.md §6 (H = C w0 along inertial Z, body z tilted theta0 from H about body x,
slug at alpha = 0 at rest relative to the ring) and the paper's numbers are read from
:mod:`analytic.paper`.

Units: times in the JSON are s unless the key says otherwise (``_min``, ``_h``); energy
fractions are in percent where the key ends in ``_pct``; angles in deg where it ends in
``_deg``.

The same figures with the laminar-turbulent friction law: :mod:`amaps_mj.reports.friction_law`
(``reports/paper/friction-law.md``).
"""

from __future__ import annotations

import datetime as _dt
import math
from pathlib import Path

import numpy as np

from amaps_mj.engines.analytic_engine import DEFAULT_RTOL
from amaps_mj.reports import spreads
from amaps_mj.reports import stall as stall_report
from amaps_mj.reports.common import (
    Task,
    Timer,
    command_line,
    fmt,
    md_table,
    provenance_lines,
    pyplot,
    run_tasks,
    savefig,
    versions,
    write_report_files,
)
from analytic.run_metrics import CHECK_TIMES_MIN, EARLY_H, NU_MEAN_DONE_DEG, H, run_metrics

MUJOCO_OMEGA_DT_RAD = 0.1
"""MuJoCo RK4 step for the long runs, as Omega dt (Omega the engine's rate bound,
amaps_mj.step_size). benchmarks/results/mujoco.md measured an energy balance of 8.6e-7
over 6 h of case K at Omega dt = 0.268 rad with fifth-order convergence, so 0.1 rad is
expected near (0.1/0.268)^5 * 8.6e-7 = 6e-9; each run's measured balance is in the tables."""
ENERGY_BALANCE_MAX = 1e-6
"""Largest accepted relative energy balance |T + E - T0| / T0 of a run used here: energy
fractions are printed to 0.01 % = 1e-4, so 1e-6 leaves two digits of margin."""

FULL = {
    "cases": "ABCDEFGHIJK",
    "analytic_t_end_s": 24 * H,
    "mujoco_t_end_s": 6 * H,
    "theta0_deg": (89.9, 89.0, 85.0, 80.0),
    "sink_cases": "ABCDEFGHIJK",
    "sink_t_end_s": 1800.0,
}
QUICK = {
    "cases": "ABK",
    "analytic_t_end_s": 2 * H,
    "mujoco_t_end_s": 82 * 60.0,
    "theta0_deg": (89.0, 85.0),
    "sink_cases": "K",
    "sink_t_end_s": 900.0,
}
MUJOCO_CASES_QUICK = "AK"


# ============================================================== per-run metrics (workers)
def engine_task(engine: str, model: str, case: str, theta0_deg: float, t_end_s: float,
                series: bool | str, options: dict, report_keys: dict,
                stall: dict | None = None, stop_when_decided: bool = False) -> dict:
    """One run of a registered engine at the given options, summarized (run_metrics), with
    the options it used and the engine's summary entries ``report_keys`` (result key ->
    extra_summary key). ``stall``: also the stall laws (analytic.stall.stall_fit, these
    keyword arguments) under the key ``stall``; ``stop_when_decided``: the run stops once
    its final sense is decided (analytic.diagnostics.SenseDecider), t_end_s at most."""
    from amaps_mj.engines import get_engine
    from analytic.config import case_config

    cfg = case_config(case, theta0_rad=math.radians(theta0_deg))
    on_chunk = None
    if stop_when_decided:
        from analytic.diagnostics import SenseDecider

        on_chunk = SenseDecider().update
    run = get_engine(engine).run(cfg, model, t_end_s=t_end_s, on_chunk=on_chunk, **options)
    out = run_metrics(run.cfg, run.columns, series)
    out.update(engine=engine, model=model, **run.options, wall_s=run.wall_s, steps=run.steps)
    out.update({k: run.extra_summary.get(v) for k, v in report_keys.items()})
    if stall is not None:
        from analytic.stall import stall_fit

        c = run.columns
        out["stall"] = stall_fit(
            c["t_s"], np.column_stack([c["hx_kg_m2_s"], c["hy_kg_m2_s"], c["hz_kg_m2_s"]]),
            c["theta_rad"], c["alpha_dot_rad_s"], c["e_diss_J"], c["T_J"],
            run.cfg.energy_final_J, **stall)
    return out


RUNS = {
    "analytic": ({}, {}),
    "mujoco": ({"integrator": "RK4", "omega_dt_rad": MUJOCO_OMEGA_DT_RAD},
               {"omega_dt_rad": "dt_times_rate_bound_rad",
                "mj_energy_balance_rel": "mj_energy_balance_rel",
                "mj_h_vs_formula_max_rel": "mj_h_vs_formula_max_rel",
                "bus_translation_max_m": "bus_translation_max_m",
                "com_excursion_max_m": "com_excursion_max_m"}),
}
"""Engine -> (its options in this report, the summary entries kept). Analytic: DOP853 at
the engine's default rtol; MuJoCo: RK4 at Omega dt = MUJOCO_OMEGA_DT_RAD, shortened to an
integer divisor of the default sampling interval."""


def sink_task(case: str, t_end_s: float) -> dict:
    """Energy sink (closures 'paper' = Fitzgibbon-Smith a' = psi', and 'driven') against
    the full discrete model, plus each closure's separatrix time over 24 h."""
    from analytic import energy_sink as es
    from analytic.config import case_config

    cfg = case_config(case)
    r = es.compare_with_discrete(cfg, t_end_s=t_end_s)
    d = r["discrete"]
    out = {"t_end_s": t_end_s, "t_end_h": t_end_s / H, "t_end_min": t_end_s / 60.0,
           "long_h": 24.0, "discrete_lost_pct": 100.0 * d["fraction_lost"],
           "discrete_t_sep_s": d["t_separatrix_s"],
           "discrete_t_sep_h": None if d["t_separatrix_s"] is None else d["t_separatrix_s"] / H,
           "closures": {}}
    for key, v in r["variants"].items():
        closure = "paper" if key == "paper" else "driven"
        long = es.energy_sink(cfg, closure, out["long_h"] * H, n_out=200)
        mm = v["matched"][0] if v["matched"] else None
        out["closures"][key] = {
            "from_start_ratio": v["from_start_ratio"],
            "matched_ratio": None if mm is None else mm["ratio"],
            "rate_ratio_minor_median": (v["rate_ratio_minor"] or {}).get("median"),
            "rate_ratio_major_median": (v["rate_ratio_major"] or {}).get("median"),
            "t_sep_24h_h": None if long.t_separatrix_s is None else long.t_separatrix_s / H,
        }
    return out


def equilibrium_task(case: str) -> dict:
    """The slug's centrifugal equilibrium in spin about body y: the alpha that maximizes
    Iy(alpha) (minimum T at fixed |h|), nearest alpha = 0, deg."""
    from analytic.config import case_config

    cfg = case_config(case)
    a = np.radians(np.linspace(-180.0, 180.0, 36001))
    _, iy, _, _ = cfg.slug_moments(a)
    iy = np.asarray(iy)
    is_max = (iy >= np.roll(iy, 1)) & (iy >= np.roll(iy, -1))
    cand = a[is_max]
    best = cand[np.argmin(np.abs(cand))]
    return {"alpha_eq_deg": math.degrees(float(best)),
            "alpha0_from_eq_deg": abs(math.degrees(float(best)))}


# ================================================================================ compute
def _engine_run(engine: str, model: str, case: str, th: float, t_end_s: float, series,
                cost: float) -> Task:
    options, keys = RUNS[engine]
    return Task(f"{engine}/{model}/{case}/{th:g}", engine_task,
                dict(engine=engine, model=model, case=case, theta0_deg=th, t_end_s=t_end_s,
                     series=series, options=options, report_keys=keys), cost)


def plan(quick: bool) -> tuple[dict, list[Task]]:
    """The settings and the tasks of a run."""
    s = dict(QUICK if quick else FULL)
    tasks: list[Task] = []
    from analytic import paper

    stall_kw = stall_report.fit_kwargs(quick)
    for case in s["cases"]:
        w0 = paper.CASES[case][0]
        for fid in ("paper", "full"):
            for th in s["theta0_deg"]:
                cost = 0.3 + 1.2 * w0 / 60.0 * s["analytic_t_end_s"] / (24 * H)
                tasks.append(_engine_run("analytic", fid, case, th, s["analytic_t_end_s"],
                                         (th == paper.DEFAULT_THETA0_DEG) and (
                                             "cycles" if fid == "full" else True), cost))
                if th == paper.DEFAULT_THETA0_DEG and fid == stall_report.MODEL:
                    tasks[-1].kwargs["stall"] = stall_kw
    mj_cases = MUJOCO_CASES_QUICK if quick else s["cases"]
    for case in mj_cases:
        for model in ("full", "free"):
            cost = 0.5 + 5.0 * s["mujoco_t_end_s"] / (6 * H)
            tasks.append(_engine_run("mujoco", model, case, paper.DEFAULT_THETA0_DEG,
                                     s["mujoco_t_end_s"], True, cost))
    for case in s["sink_cases"]:
        tasks.append(Task(f"sink/{case}", sink_task,
                          dict(case=case, t_end_s=s["sink_t_end_s"]), 3.0))
    for case in s["cases"]:
        tasks.append(Task(f"equilibrium/{case}", equilibrium_task, dict(case=case), 0.05))
    s["mujoco_cases"] = mj_cases
    # Quick: only the engines the report runs anyway (an optional engine's compile and
    # cost stay out of the smoke run); full: every available engine that declares spreads.
    s["spreads"], s["_deferred"] = spreads.plan(s, tasks, RUNS, engine_task, stall_kw,
                                                (stall_report.MODEL,),
                                                only=set(RUNS) if quick else None)
    s["stall"] = stall_settings(stall_kw)
    return s, tasks


def stall_settings(kw: dict) -> dict:
    """The stall fit's settings as the report prints them (analytic.stall)."""
    from analytic import stall as st

    block_s = kw.get("block_s", st.BLOCK_S)
    return {**kw, "block_s": block_s, "block_min": block_s / 60.0, "n_boot": st.N_BOOT,
            "level": st.LEVEL, "level_pct": 100.0 * st.LEVEL, "seed": st.SEED,
            "nu_target_deg": NU_MEAN_DONE_DEG, "small_nu_exponent": st.SMALL_NU_EXPONENT,
            "expected": dict(st.EXPECTED_SMALL_NU)}


def compute(quick: bool = False, workers: int | None = None, progress: bool = True,
            console=None) -> dict:
    """Run everything and return the results dict (JSON-serialisable after clean_json)."""
    from analytic import paper

    settings, tasks = plan(quick)
    deferred = settings.pop("_deferred")
    with Timer() as tm:
        runs = run_tasks(tasks, workers, progress, "reproduce", console)
        more, settings["spreads_skipped"] = spreads.second_phase(settings["spreads"],
                                                                 deferred, runs)
        runs.update(run_tasks(more, workers, progress, "reproduce, spreads", console))
    from amaps_mj.reports.common import default_workers

    return {
        "report": "reproduce",
        "mode": "quick" if quick else "full",
        "command": command_line(),
        "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "wall_s": tm.s,
        "workers": default_workers() if workers is None else workers,
        "versions": versions(),
        "settings": {**settings, "theta0_default_deg": paper.DEFAULT_THETA0_DEG,
                     "alpha0_deg": 0.0, "alpha_dot0_rad_s": 0.0,
                     "mujoco_omega_dt_rad": MUJOCO_OMEGA_DT_RAD,
                     "energy_balance_max": ENERGY_BALANCE_MAX,
                     "nu_mean_done_deg": NU_MEAN_DONE_DEG,
                     "analytic_t_end_h": settings["analytic_t_end_s"] / H,
                     "analytic_rtol": DEFAULT_RTOL, "sep_check_h": 6.0, "startup_window_s": 120.0,
                     "power_window_min": 10.0, "early_diss_min": 10.0,
                     "check_times_min": list(CHECK_TIMES_MIN),
                     "sink_matched_window_s": [300.0, 300.0],
                     "mujoco_t_end_h": settings["mujoco_t_end_s"] / H,
                     "spread_time_rel_max": spreads.TIME_REL_MAX,
                     "spread_time_pct_max": 100.0 * spreads.TIME_REL_MAX,
                     "spread_nu_rel_max": spreads.NU_REL_MAX,
                     "spread_nu_pct_max": 100.0 * spreads.NU_REL_MAX,
                     "spread_energy_pp_max": spreads.ENERGY_PP_MAX,
                     "spread_check_h": list(spreads.CHECK_H),
                     "blasius_rn": list(paper.BLASIUS_RN_RANGE)},
        "paper": {"cases": {k: list(v) for k, v in paper.CASES.items()},
                  "table2_30min_pct": dict(paper.TABLE2_ENERGY_DECREASE_30MIN_PERCENT),
                  "fig7": dict(paper.FIG7_CLAIMS),
                  "stabilization_60rpm_h": paper.STABILIZATION_TIME_60RPM_H,
                  "stabilization_baines_h": paper.STABILIZATION_TIME_BAINES_H},
        "runs": runs,
    }


# ================================================================================ render
ENGINES = (("analytic", "paper"), ("analytic", "full"), ("mujoco", "full"), ("mujoco", "free"))
LABEL = {("analytic", "paper"): "an. paper", ("analytic", "full"): "an. full",
         ("mujoco", "full"): "MJ pinned", ("mujoco", "free"): "MJ free"}


def _run(res, engine, model, case, th=None):
    th = res["settings"]["theta0_default_deg"] if th is None else th
    return res["runs"].get(f"{engine}/{model}/{case}/{th:g}")


def _get(r, key):
    return None if r is None else r.get(key)


def _pct(x):
    return fmt(x, 2, "f")


def _hours(x, within):
    return f"not within {fmt(within, 3)} h" if x is None else fmt(x, 2, "f")


PAPER_PRINT_PP = 0.5
"""Half the last printed digit of the paper's energy figures (whole percent), percentage
points: a model figure within it of the paper's counts as the paper's figure."""
TILT_GRID_DEG = 0.01
"""Step of the tilt grid on which the common-tilt search interpolates, deg."""
FIDELITIES = ("paper", "full")
MEASURES = ("drop", "lost")


def _tilt_series(res, fid: str, case: str, key: str) -> tuple[list[float], list[float]]:
    """(tilts, values) of one figure over the tilts run, tilts increasing."""
    pts = sorted((th, _get(_run(res, "analytic", fid, case, th), key))
                 for th in res["settings"]["theta0_deg"])
    pts = [(th, v) for th, v in pts if v is not None]
    return [p[0] for p in pts], [p[1] for p in pts]


def tilts_giving(ths: list[float], vals: list[float], target: float) -> list[float]:
    """Every tilt, deg, at which the model figure equals target, the figure interpolated
    linearly between the tilts run (ths increasing); [] if none in the range."""
    out = []
    for i in range(len(ths) - 1):
        (t0, v0), (t1, v1) = (ths[i], vals[i]), (ths[i + 1], vals[i + 1])
        if v0 == v1:
            if v0 == target:
                out.append(t0)
        elif min(v0, v1) <= target <= max(v0, v1):
            out.append(t0 + (target - v0) / (v1 - v0) * (t1 - t0))
    return sorted({round(t, 9) for t in out})


def _matches_on_grid(ths, vals, target, grid):
    """Where on the tilt grid the interpolated figure is within PAPER_PRINT_PP of target."""
    if len(ths) < 2:
        return np.zeros(grid.size, bool)
    return np.abs(np.interp(grid, ths, vals) - target) <= PAPER_PRINT_PP


def assumption_sets(res) -> list[dict]:
    """For each set of assumptions (analytic fidelity, energy measure, one tilt in the
    range run): the tilts at which it gives every Table 2 figure to the paper's printed
    precision (+-PAPER_PRINT_PP, the figures interpolated linearly between the tilts
    run on a TILT_GRID_DEG grid), and how many Table 2 figures it reaches at any tilt."""
    ths = sorted(res["settings"]["theta0_deg"])
    grid = np.arange(ths[0], ths[-1] + TILT_GRID_DEG / 2, TILT_GRID_DEG)
    t2 = res["paper"]["table2_30min_pct"]
    out = []
    for fid in FIDELITIES:
        for m in MEASURES:
            ok = np.ones(grid.size, bool)
            reached = 0
            for case, val in t2.items():
                x, v = _tilt_series(res, fid, case, f"{m}_30min_pct")
                hit = _matches_on_grid(x, v, val, grid)
                reached += bool(hit.any())
                ok &= hit
            out.append({"fidelity": fid, "measure": m, "n_table2": len(t2),
                        "n_table2_reached": reached,
                        "common_tilt_deg": ([float(grid[ok].min()), float(grid[ok].max())]
                                            if ok.any() else None)})
    return out


def claims(res) -> list[dict]:
    """Each paper figure against both energy measures (analytic paper fidelity, the
    paper's own model), with the range over the initial tilts run, the tilts that would
    give it (interpolated) and whether one set of assumptions that gives all of Table 2
    gives it too (``reproduced_by``)."""
    sets = [a for a in assumption_sets(res) if a["common_tilt_deg"] is not None]
    ths = sorted(res["settings"]["theta0_deg"])
    grid = np.arange(ths[0], ths[-1] + TILT_GRID_DEG / 2, TILT_GRID_DEG)
    p = res["paper"]
    out = []
    items = [(c, 30.0, v, "Table 2") for c, v in p["table2_30min_pct"].items()]
    items += [("B", 80.0, p["fig7"]["B_80min_lost_percent"], "Fig. 7 B"),
              ("C", 80.0, p["fig7"]["C_80min_lost_percent"], "Fig. 7 C"),
              ("A", 30.0, p["fig7"]["A_30min_percent"], "Fig. 7 A"),
              ("A", 82.0, p["fig7"]["A_82min_percent_extrapolated"], "Fig. 7 A extrap.")]
    for case, tmin, val, src in items:
        r = _run(res, "analytic", "paper", case)
        if r is None or f"drop_{tmin:g}min_pct" not in r:
            continue
        row = {"source": src, "case": case, "t_min": tmin, "paper_pct": val}
        for m in ("drop", "lost"):
            key = f"{m}_{tmin:g}min_pct"
            vals = [_get(_run(res, "analytic", "paper", case, th), key)
                    for th in res["settings"]["theta0_deg"]]
            vals = [v for v in vals if v is not None]
            row[m] = r[key]
            row[f"{m}_min"], row[f"{m}_max"] = min(vals), max(vals)
            row[f"{m}_in_range"] = min(vals) <= val <= max(vals)
            row[f"{m}_tilt_deg"] = tilts_giving(*_tilt_series(res, "paper", case, key), val)
        row["reproduced_by"] = []
        for a in sets:
            lo, hi = a["common_tilt_deg"]
            x, v = _tilt_series(res, a["fidelity"], case, f"{a['measure']}_{tmin:g}min_pct")
            sel = (grid >= lo) & (grid <= hi)
            if _matches_on_grid(x, v, val, grid[sel]).any():
                row["reproduced_by"].append(f"{a['fidelity']}/{a['measure']}")
        row["closer"] = ("(T0-T)/T0" if abs(row["drop"] - val) <= abs(row["lost"] - val)
                         else "(T0-T)/(T0-Tf)")
        # How far each assumption moves the model's figure (percentage points, drop).
        key = f"drop_{tmin:g}min_pct"
        full = _get(_run(res, "analytic", "full", case), key)
        mjp = _get(_run(res, "mujoco", "full", case), key)
        mjf = _get(_run(res, "mujoco", "free", case), key)
        row["moves_pp"] = {
            "tilt": row["drop_max"] - row["drop_min"],
            "Pxy": None if full is None else full - row["drop"],
            "free flight": None if None in (mjp, mjf) else mjf - mjp,
            "measure": row["lost"] - row["drop"],
        }
        known = {k: v for k, v in row["moves_pp"].items() if v is not None}
        row["moved_most_by"] = max(known, key=lambda k: abs(known[k]))
        out.append(row)
    return out


def derive(res: dict) -> dict:
    """Numbers computed from the runs (differences, ratios, the claims table), stored in
    the JSON so that every printed number is a JSON value."""
    s = res["settings"]
    d = {"claims": claims(res), "assumption_sets": assumption_sets(res),
         "assumption_sets_rule": {"tolerance_pp": PAPER_PRINT_PP,
                                  "tilt_grid_deg": TILT_GRID_DEG},
         "assumptions": {}, "tilt_factor": {}, "spreads": spreads.spread_rows(res)}
    d["stall"] = stall_report.rows(res)
    for c in s["cases"]:
        rp, rf = _run(res, "analytic", "paper", c), _run(res, "analytic", "full", c)
        mf, mfree = _run(res, "mujoco", "full", c), _run(res, "mujoco", "free", c)

        def diff(a, b, key):
            va, vb = _get(a, key), _get(b, key)
            return None if va is None or vb is None else vb - va

        d["assumptions"][c] = {"mj_vs_full_d_drop30_pp": diff(rf, mf, "drop_30min_pct"),
                               "pxy_d_drop30_pp": diff(rp, rf, "drop_30min_pct"),
                               "pxy_d_t_sep_h": diff(rp, rf, "t_sep_h"),
                               "free_d_drop30_pp": diff(mf, mfree, "drop_30min_pct"),
                               "free_d_t_sep_h": diff(mf, mfree, "t_sep_h")}
        ths = s["theta0_deg"]
        v = [_get(_run(res, "analytic", "full", c, t), "t_sep_h") for t in ths]
        d["tilt_factor"][c] = (v[0] / v[-1] if len(ths) > 1 and None not in (v[0], v[-1])
                               else None)
    return d


def _hrs(x, within) -> str:
    """'0.31 h' or 'not within 2 h' (running text)."""
    return f"not within {fmt(within, 3)} h" if x is None else f"{fmt(x, 2, 'f')} h"


def render(res: dict, out_dir: Path | None = None) -> str:
    """The Markdown report, from the results dict only."""
    s = res["settings"]
    cases = s["cases"]
    th0 = s["theta0_default_deg"]
    L = [f"# Reproducing the AMAPS paper ({res['mode']} run)", ""]
    L += provenance_lines(res, "amaps-mj reproduce " + (
        "--quick" if res["mode"] == "quick" else "--out reports/paper --force"))
    L += ["", "## Set-up", "",
          f"- Initial state (docs/model.md §6, the default, not fitted): H = C w0 along "
          f"inertial Z, "
          f"body z tilted theta0 = {fmt(th0, 3)} deg from H about body x, slug at alpha0 = "
          f"{fmt(s['alpha0_deg'], 2)} deg at rest relative to the ring. The paper gives no "
          "tilt; the tilt sensitivity is below.",
          f"- Analytic engine: DOP853, rtol {fmt(s['analytic_rtol'], 2, 'e')}, "
          f"{fmt(s['analytic_t_end_h'], 3)} h per case. "
          f"MuJoCo: RK4, Omega dt = {fmt(s['mujoco_omega_dt_rad'], 2)} rad (Omega the "
          "engine's rate bound; reason in `amaps_mj/reports/reproduce.py`), "
          f"{fmt(s['mujoco_t_end_h'], 3)} h per case, paper inertia, native Blasius callback.",
          "- Energy measures: drop = (T0 - T)/T0; lost = (T0 - T)/(T0 - T_final), T_final "
          "the energy of pure spin about the major axis at the same |h|.",
          f"- Stabilized = cycle-mean of nu under {fmt(s['nu_mean_done_deg'], 2)} deg, nu the "
          "angle between body z and its final direction (docs/model.md §9.2: theta for a "
          "final sense +z, its supplement for -z, so a reversed run can stabilize too; an "
          "undecided run is measured to the end of body z that hz is on at its last sample) "
          "(the paper's 'mean value of theta to about 10 deg', its runs ending on +z; the "
          "slug model's limit).",
          f"- Accepted runs: energy balance |T + E - T0|/T0 under "
          f"{fmt(s['energy_balance_max'], 2, 'e')} (energies are printed to two decimals of a "
          "percent); the "
          "measured ones are in the conservation table.", ""]

    # ---------------------------------------------------------------- Table 2 / Fig 7
    L += ["## Table 2 and Fig. 7 side by side", "",
          f"Percent of energy at {fmt(s['check_times_min'][0], 3)} and "
          f"{fmt(s['check_times_min'][1], 3)} min, both measures, four engines "
          f"(theta0 = {fmt(th0, 3)} deg). 'paper' is the paper's figure where it gives one.", ""]
    for tmin in (30.0, 80.0):
        hdr = ["case", "paper %"] + [f"drop {LABEL[e]}" for e in ENGINES] + \
              [f"lost {LABEL[e]}" for e in ENGINES]
        rows = []
        for c in cases:
            pv = res["paper"]["table2_30min_pct"].get(c) if tmin == 30.0 else None
            if tmin == 80.0 and c in "BC":
                pv = res["paper"]["fig7"][f"{c}_80min_lost_percent"]
            if tmin == 30.0 and c == "A":
                pv = res["paper"]["fig7"]["A_30min_percent"]
            row = [c, fmt(pv, 3)]
            for m in ("drop", "lost"):
                for e in ENGINES:
                    row.append(_pct(_get(_run(res, *e, c), f"{m}_{tmin:g}min_pct")))
            rows.append(row)
        L += [f"**At {fmt(tmin, 3)} min**", "", md_table(hdr, rows), ""]
    cl = res["derived"]["claims"]
    sets = res["derived"]["assumption_sets"]
    rule = res["derived"]["assumption_sets_rule"]
    lo_th, hi_th = min(s["theta0_deg"]), max(s["theta0_deg"])
    tilt_range = f"{fmt(lo_th, 3)}..{fmt(hi_th, 3)}"
    L += ["**Which tilt each paper figure needs** (analytic `paper` fidelity, the paper's "
          "own model; range over the initial tilts run; 'tilt for drop/lost': the tilts at "
          "which the measure equals the paper's figure, interpolated linearly between the "
          f"tilts run, or none in {tilt_range} deg. The paper gives no tilt, so a figure "
          "counts as reproduced only when one set of assumptions (fidelity, measure, one "
          "tilt) gives all of Table 2 and that figure, each to the paper's printed "
          f"precision, within {fmt(rule['tolerance_pp'], 2)} percentage points)", ""]

    def _tilts(x):
        return ", ".join(fmt(v, 3) for v in x) if x else "none"

    rows = []
    for r in cl:
        rows.append([r["source"], r["case"], fmt(r["t_min"], 3), fmt(r["paper_pct"], 3),
                     _pct(r["drop"]), f"{_pct(r['drop_min'])} .. {_pct(r['drop_max'])}",
                     _tilts(r["drop_tilt_deg"]),
                     _pct(r["lost"]), f"{_pct(r['lost_min'])} .. {_pct(r['lost_max'])}",
                     _tilts(r["lost_tilt_deg"]), r["closer"],
                     ", ".join(r["reproduced_by"]) or "no"])
    L += [md_table(["figure", "case", "min", "paper %", "drop %", "drop range",
                    "tilt for drop deg", "lost %", "lost range", "tilt for lost deg",
                    "closer at default tilt", "reproduced"], rows), ""]
    L += ["**One set of assumptions for all of Table 2** (the tilts in "
          f"{tilt_range} deg, on a {fmt(rule['tilt_grid_deg'], 2)} deg grid, at which "
          "the set gives every Table 2 figure)", ""]
    L += [md_table(["fidelity", "measure", "Table 2 figures reached at some tilt",
                    "one tilt for all of Table 2"],
                   [[a["fidelity"], a["measure"],
                     f"{a['n_table2_reached']} of {a['n_table2']}",
                     ("none" if a["common_tilt_deg"] is None else
                      " .. ".join(fmt(v, 4) for v in a["common_tilt_deg"]))]
                    for a in sets]), ""]
    if not any(a["common_tilt_deg"] for a in sets):
        L += ["No set of assumptions run here reproduces Table 2: no single tilt gives all "
              "its figures with either fidelity and either energy measure, so no paper "
              "figure is marked reproduced.", ""]
    L += ["**Which assumption moves each figure** (percentage points of the model's "
          "(T0-T)/T0: tilt = spread over the tilts run; Pxy = analytic full - paper; free "
          "flight = MuJoCo free - pinned; measure = lost - drop)", ""]
    rows = [[r["source"], r["case"]] + [fmt(r["moves_pp"][k], 3) for k in
                                        ("tilt", "Pxy", "free flight", "measure")]
            + [r["moved_most_by"]] for r in cl]
    L += [md_table(["figure", "case", "tilt pp", "Pxy pp", "free flight pp", "measure pp",
                    "moved most by"], rows), ""]
    L += ["![Fig. 7 analogue](fig7_energy.png)", ""]

    # ---------------------------------------------------------------- full transition
    L += ["## The full transition (what the paper could not afford)", "",
          f"Analytic runs {fmt(s['analytic_t_end_h'], 3)} h, MuJoCo runs "
          f"{fmt(s['mujoco_t_end_h'], 3)} h. t_sep: first separatrix crossing (first zero "
          f"of hy). t10: first cycle with mean nu under "
          f"{fmt(s['nu_mean_done_deg'], 2)} deg (nu: angle to the final direction of body "
          "z; the cycle means below are of nu too). Paper: about "
          f"{fmt(res['paper']['stabilization_60rpm_h'], 2)} h for w0 = 60 rad/min; "
          f"Baines {fmt(res['paper']['stabilization_baines_h'], 2)} h.", ""]
    rows = []
    undet = {(r["model"], r["case"]): r["not_determined"]
             for r in res["derived"].get("spreads") or []}
    for c in cases:
        for e in ENGINES:
            r = _run(res, *e, c)
            if r is None:
                continue
            within = r["t_end_h"]
            nd = undet.get((e[1], c))
            rows.append([c, LABEL[e], _hours(r["t_sep_h"], within),
                         _hours(r["t_nu10_h"], within), r["final_sense"] or "undecided",
                         fmt(r["nu_mean_end_deg"], 3), fmt(r["nu_mean_min_deg"], 3),
                         _pct(r.get("lost_6h_pct")), _pct(r["lost_end_pct"]),
                         fmt(within, 3),
                         "-" if nd is None else
                         (", ".join(spreads.label(res, k) for k in nd) or "none")])
    L += [md_table(["case", "engine", "t_sep h", "t10 h", "final sense",
                    "cycle-mean nu end deg", "min cycle-mean nu deg", "lost 6 h %",
                    "lost end %", "run h", "not determined (spreads)"], rows), ""]
    L += ["![Cycle-mean nutation of every case](transition.png)", "",
          "![Fig. 8 analogue: the theta envelope](fig8_theta_envelope.png)", ""]
    L += spreads.render(res)
    L += stall_report.render(res)

    # ---------------------------------------------------------------- theta0 sensitivity
    L += ["## Sensitivity to the initial tilt theta0", "",
          "Analytic `full` (and `paper` for t_sep): first crossing, stabilization and the "
          "30-min energy drop per tilt.", ""]
    ths = s["theta0_deg"]
    hdr = ["case"] + [f"t_sep h @{fmt(t, 3)}" for t in ths] + \
        [f"t_sep paper h @{fmt(t, 3)}" for t in ths] + [f"drop 30 min % @{fmt(t, 3)}"
                                                         for t in ths]
    rows = []
    for c in cases:
        row = [c]
        for mdl, key in (("full", "t_sep_h"), ("paper", "t_sep_h"), ("full", "drop_30min_pct")):
            for t in ths:
                r = _run(res, "analytic", mdl, c, t)
                v = _get(r, key)
                row.append(_pct(v) if key.endswith("pct") else
                           _hours(v, _get(r, "t_end_h")))
        rows.append(row)
    L += [md_table(hdr, rows), "", "![t_sep against theta0](theta0_sensitivity.png)", ""]

    # ---------------------------------------------------------------- assumptions
    L += ["## The paper's model assumptions", "",
          "Pxy neglected (analytic paper vs full), free flight vs pinned (MuJoCo free vs "
          "full), and the Reynolds range of the Blasius law "
          f"({fmt(s['blasius_rn'][0], 4)} < Rn < {fmt(s['blasius_rn'][1], 2, 'e')}): share of "
          "time (and of dissipated energy) outside it.", ""]
    rows = []
    for c in cases:
        rf, mfree = _run(res, "analytic", "full", c), _run(res, "mujoco", "free", c)
        a = res["derived"]["assumptions"][c]
        d30, dsep = a["pxy_d_drop30_pp"], a["pxy_d_t_sep_h"]
        fd30, fsep = a["free_d_drop30_pp"], a["free_d_t_sep_h"]
        rows.append([c, fmt(d30, 3), fmt(dsep, 3), fmt(fd30, 3), fmt(fsep, 3),
                     fmt(_get(mfree, "bus_translation_max_m"), 3),
                     fmt(_get(rf, "reynolds_min"), 3), fmt(_get(rf, "reynolds_max"), 3),
                     _pct(_get(rf, "rn_below_30min_pct")), _pct(_get(rf, "rn_above_30min_pct")),
                     _pct(_get(rf, "rn_below_run_pct")), _pct(_get(rf, "rn_above_run_pct")),
                     _pct(_get(rf, "diss_below_rn_pct")), _pct(_get(rf, "diss_above_rn_pct"))])
    L += [md_table(["case", "Pxy: d drop30 (full-paper) pp", "Pxy: d t_sep h",
                    "free-pinned d drop30 pp", "free-pinned d t_sep h", "free bus travel m",
                    "Rn min", "Rn max", "% time Rn<2000 (30 min)", "% time Rn>1e5 (30 min)",
                    "% time Rn<2000 (run)", "% time Rn>1e5 (run)",
                    "% energy at Rn<2000", "% energy at Rn>1e5"], rows), ""]

    # ---------------------------------------------------------------- energy sink
    L += ["## The energy-sink approximation against the discrete model", "",
          "Closures: `paper` (Fitzgibbon and Smith, alpha-dot = psi-dot) and `driven` (the "
          "slug's own equation driven by the rigid polhode). Ratios sink/discrete: energy "
          "lost from the start; in a matched window (sink started at the discrete model's "
          f"cycle-mean polhode energy at {fmt(s['sink_matched_window_s'][0], 3)} s, "
          f"{fmt(s['sink_matched_window_s'][1], 3)} s long); the median dissipation-rate "
          "ratio at equal polhode energy on each side of the separatrix; and the first "
          "crossing.", ""]
    rows = []
    for c in s["sink_cases"]:
        r = res["runs"].get(f"sink/{c}")
        if r is None:
            continue
        for key, v in r["closures"].items():
            rows.append([c, key, fmt(r["t_end_min"], 3), _pct(r["discrete_lost_pct"]),
                         fmt(v["from_start_ratio"], 3), fmt(v["matched_ratio"], 3),
                         fmt(v["rate_ratio_minor_median"], 3),
                         fmt(v["rate_ratio_major_median"], 3),
                         _hours(r["discrete_t_sep_h"], r["t_end_h"]),
                         _hours(v["t_sep_24h_h"], r["long_h"])])
    L += [md_table(["case", "closure", "window min", "discrete lost %", "from-start ratio",
                    "matched ratio", "rate ratio minor side", "rate ratio major side",
                    "discrete t_sep h", "sink t_sep h"], rows), ""]

    # ---------------------------------------------------------------- conservation
    L += ["## Conservation of every run used", ""]
    rows = []
    worst = 0.0
    for c in cases:
        for e in ENGINES:
            r = _run(res, *e, c)
            if r is None:
                continue
            worst = max(worst, r["energy_balance_rel"])
            rows.append([c, LABEL[e], fmt(r["energy_balance_rel"], 2, "e"),
                         fmt(r["h_drift_rel"], 2, "e"), fmt(r.get("omega_dt_rad"), 3),
                         fmt(r["wall_s"], 3),
                         "pass" if r["energy_balance_rel"] < s["energy_balance_max"]
                         else "FAIL"])
    L += [md_table(["case", "engine", "energy balance", "|h| drift", "MJ Omega dt rad",
                    "wall s", f"< {fmt(s['energy_balance_max'], 2, 'e')}"], rows), ""]

    L += ["## Discussion (generated from the runs above)", ""]
    L += discussion(res)
    L += spreads.discussion(res)
    L += stall_report.discussion(res)
    return "\n".join(L) + "\n"


def discussion(res: dict) -> list[str]:
    """Bullet points, every number taken from the results."""
    s = res["settings"]
    cases = s["cases"]
    th0 = s["theta0_default_deg"]
    out = []
    cl = res["derived"]["claims"]
    t2 = [r for r in cl if r["source"] == "Table 2"]
    if t2:
        nd = sum(r["drop_in_range"] for r in t2)
        nl = sum(r["lost_in_range"] for r in t2)
        lo = min(r["drop"] for r in t2)
        hi = max(r["drop"] for r in t2)
        plo = min(r["paper_pct"] for r in t2)
        phi = max(r["paper_pct"] for r in t2)
        fl = [_run(res, "analytic", "full", r["case"])["drop_30min_pct"] for r in t2]
        sets = res["derived"]["assumption_sets"]
        need = "; ".join(
            f"{r['case']} {', '.join(fmt(v, 3) for v in r['drop_tilt_deg'])} deg"
            for r in t2 if r["drop_tilt_deg"]) or "none"
        never = [r["case"] for r in t2 if not r["drop_tilt_deg"]]
        common = [a for a in sets if a["common_tilt_deg"] is not None]
        out.append(
            f"- **Table 2 at the default tilt**: the paper gives {fmt(plo, 3)} to "
            f"{fmt(phi, 3)} % in 30 min for cases F-K; the paper's own model "
            f"(analytic `paper`, theta0 = {fmt(th0, 3)} deg) drops {_pct(lo)} to {_pct(hi)} "
            f"%, the full model (Pxy kept) {_pct(min(fl))} to {_pct(max(fl))} %. Inside the "
            f"tilt range run, {nd} of {len(t2)} figures are reached by (T0-T)/T0 and {nl} of "
            f"{len(t2)} by (T0-T)/(T0-Tf), each at its own tilt: (T0-T)/T0 needs theta0 = "
            f"{need} (interpolated between the tilts run)"
            + (f", and no tilt in the range gives {', '.join(never)}" if never else "")
            + ". "
            + ("No single set of assumptions (fidelity, measure, tilt) gives all of Table 2, "
               "so Table 2 is not reproduced." if not common else
               "All of Table 2 is given by " + "; ".join(
                   f"{a['fidelity']}/{a['measure']} at theta0 "
                   f"{' .. '.join(fmt(v, 4) for v in a['common_tilt_deg'])} deg"
                   for a in common) + "."))
    if cl:
        from collections import Counter

        cnt = Counter(r["moved_most_by"] for r in cl)
        out.append("- What moves the paper's energy figures most (largest shift among tilt, "
                   "Pxy, free flight and the energy measure, per figure): "
                   + ", ".join(f"{k} in {v} of {len(cl)}" for k, v in cnt.most_common())
                   + ".")
    for r in cl:
        if r["source"].startswith("Fig. 7"):
            verdict = ("reproduced by " + ", ".join(r["reproduced_by"])
                       if r["reproduced_by"] else "not reproduced")
            out.append(f"- {r['source']} (case {r['case']}, {fmt(r['t_min'], 3)} min): paper "
                       f"{fmt(r['paper_pct'], 3)} %, model drop {_pct(r['drop'])} % / lost "
                       f"{_pct(r['lost'])} % ({verdict}; tilt range of lost "
                       f"{_pct(r['lost_min'])} .. {_pct(r['lost_max'])} %).")
    small = [c for c in cases if res["paper"]["cases"][c][1] < 4.0]
    big = [c for c in cases if res["paper"]["cases"][c][1] >= 4.0]
    for grp, name in ((small, "R = 3.26 ft"), (big, "R = 4.35 ft")):
        if not grp:
            continue
        rr = [_run(res, "analytic", "full", c) for c in grp]
        d30 = [r["drop_30min_pct"] for r in rr]
        within6 = [c for c, r in zip(grp, rr, strict=True)
                   if r["t_sep_h"] is not None and r["t_sep_h"] <= s["sep_check_h"]]
        f10 = [r.get("diss_first10_of_30min_pct") for r in rr]
        f10 = [x for x in f10 if x is not None]
        out.append(f"- {name} cases ({', '.join(grp)}): 30-min drop {_pct(min(d30))} to "
                   f"{_pct(max(d30))} % (analytic full), of which {_pct(min(f10))} to "
                   f"{_pct(max(f10))} % in the first {fmt(s['early_diss_min'], 2)} min; cross "
                   "the separatrix within "
                   f"{fmt(s['sep_check_h'], 2)} h: {', '.join(within6) or 'none'} "
                   f"({len(within6)} of {len(grp)}).")
    # Stabilization time for 60 rad/min.
    for c in cases:
        if res["paper"]["cases"][c][0] != 60.0:
            continue
        r = _run(res, "analytic", "full", c)
        rp = _run(res, "analytic", "paper", c)
        out.append(
            f"- Stabilization, case {c} (w0 = 60 rad/min): cycle-mean nu under "
            f"{fmt(s['nu_mean_done_deg'], 2)} deg after "
            f"{_hrs(r['t_nu10_h'], r['t_end_h'])} (full) and "
            f"{_hrs(rp['t_nu10_h'], rp['t_end_h'])} (paper fidelity), against the "
            f"paper's {fmt(res['paper']['stabilization_60rpm_h'], 2)} h and Baines' "
            f"{fmt(res['paper']['stabilization_baines_h'], 2)} h; first crossing at "
            f"{_hrs(r['t_sep_h'], r['t_end_h'])} (full; final sense "
            f"{r['final_sense'] or 'undecided'}) and {_hrs(rp['t_sep_h'], rp['t_end_h'])} "
            f"(paper; final sense {rp['final_sense'] or 'undecided'}); lowest cycle mean "
            f"of nu {fmt(r['nu_mean_min_deg'], 3)} deg, at the end "
            f"{fmt(r['nu_mean_end_deg'], 3)} deg (full).")
        if r.get("power_last_over_peak") is not None:
            out.append(
                f"  - After the crossing the dissipation falls off (the stall): mean power "
                f"in the last hour {fmt(r['power_last_hour_W'], 3)} W = "
                f"{fmt(r['power_last_over_peak'], 2, 'e')} of the peak "
                f"{fmt(s['power_window_min'], 2)}-min mean "
                f"{fmt(r['power_peak_10min_W'], 3)} W; rms slug rate in the last hour "
                f"{fmt(r['adot_rms_last_hour_rad_s'], 3)} rad/s = "
                f"{fmt(r['adot_rms_last_hour_over_w0'], 3)} w0; at the last hour's power the "
                "rest of the energy to be lost would take "
                f"{fmt(r['remaining_time_at_last_rate_h'], 3)} h.")
    # Start-up swing.
    eq = [res["runs"][f"equilibrium/{c}"] for c in cases]
    sw = [_run(res, "analytic", "full", c)["startup_alpha_swing_deg"] for c in cases]
    betas = sorted({res["paper"]["cases"][c][2] for c in cases})
    eqs = {b: next(e["alpha0_from_eq_deg"] for c, e in zip(cases, eq, strict=True)
                   if res["paper"]["cases"][c][2] == b) for b in betas}
    out.append("- Start-up swing: alpha0 = 0 lies "
               + ", ".join(f"{fmt(v, 3)} deg (beta = {fmt(b, 2)} rad)" for b, v in eqs.items())
               + " from the slug's centrifugal equilibrium in spin about the minor axis "
               f"(Iy maximal); released at rest, the slug swings by {fmt(min(sw), 3)} to "
               f"{fmt(max(sw), 3)} deg in the first {fmt(s['startup_window_s'], 3)} s "
               "(analytic full).")
    # Pxy, free flight, Reynolds.
    dd = [res["derived"]["assumptions"][c]["pxy_d_drop30_pp"] for c in cases]
    big_c = cases[int(np.argmax(np.abs(dd)))]
    line = (f"- Pxy (paper vs full): the 30-min drop moves by {fmt(min(dd), 3)} to "
            f"{fmt(max(dd), 3)} percentage points (largest in case {big_c})")
    if t2:
        closer = [r["case"] for r in t2 if r["moves_pp"]["Pxy"] is not None
                  and abs(r["drop"] + r["moves_pp"]["Pxy"] - r["paper_pct"])
                  < abs(r["drop"] - r["paper_pct"])]
        line += (f"; keeping Pxy brings the 30-min drop closer to the paper's Table 2 in "
                 f"{len(closer)} of {len(t2)} cases ({', '.join(closer) or 'none'})")
    out.append(line + ".")
    senses = {c: (_run(res, "analytic", "paper", c)["final_sense"],
                  _run(res, "analytic", "full", c)["final_sense"]) for c in cases}
    rev = [f"{c} ({'paper' if a == '-z' else ''}{'/' if a == b == '-z' else ''}"
           f"{'full' if b == '-z' else ''})" for c, (a, b) in senses.items()
           if "-z" in (a, b)]
    out.append("- Final sense (the paper's ambiguity, which it says did not occur for its "
               "model): reversed spin (-z) in "
               + (", ".join(rev) if rev else "no case") + "; "
               + f"{sum(1 for a, b in senses.values() if a is None or b is None)} of "
               f"{len(cases)} cases have an undecided sense in at least one fidelity within "
               "the run.")
    fr = [(c, _run(res, "mujoco", "full", c), _run(res, "mujoco", "free", c))
          for c in s["mujoco_cases"]]
    fr = [x for x in fr if x[1] is not None and x[2] is not None]
    if fr:
        fd = [res["derived"]["assumptions"][c]["free_d_drop30_pp"] for c, _, _ in fr]
        tr = [b["bus_translation_max_m"] for _, _, b in fr]
        out.append(f"- Free flight vs pinned (MuJoCo): the 30-min drop moves by "
                   f"{fmt(min(fd), 3)} to {fmt(max(fd), 3)} percentage points; the bus "
                   f"travels up to {fmt(max(tr), 3)} m.")
    pre, post = [], []
    for c in s["mujoco_cases"]:
        dv = res["derived"]["assumptions"][c]["mj_vs_full_d_drop30_pp"]
        rf = _run(res, "analytic", "full", c)
        if dv is None:
            continue
        crossed = rf["t_sep_s"] is not None and rf["t_sep_s"] <= 1800.0
        (post if crossed else pre).append(dv)
    if pre or post:
        out.append("- MuJoCo pinned against analytic full (the same model): the 30-min drop "
                   "differs by at most "
                   + (f"{fmt(max(pre, key=abs), 2, 'e')} percentage points in the cases "
                      "not yet across the separatrix at 30 min" if pre else "-")
                   + (f", and by up to {fmt(max(post, key=abs), 3)} in those already "
                      "across (past the crossing two correct integrations part in phase and "
                      "agree in statistics only)" if post else "")
                   + "; the engine matrix is in the validation report.")
    bl = [_run(res, "analytic", "full", c)["rn_below_run_pct"] for c in cases]
    ab = [_run(res, "analytic", "full", c)["rn_above_30min_pct"] for c in cases]
    out.append(f"- Blasius range: over the whole runs the slug spends {_pct(min(bl))} to "
               f"{_pct(max(bl))} % of the time below Rn = {fmt(s['blasius_rn'][0], 4)} "
               f"(laminar), and in the first 30 min {_pct(min(ab))} to {_pct(max(ab))} % above "
               f"{fmt(s['blasius_rn'][1], 2, 'e')}: the friction law is extrapolated in both "
               "directions.")
    ths = s["theta0_deg"]
    if len(ths) > 1:
        ks = [(c, res["derived"]["tilt_factor"][c]) for c in cases
              if res["derived"]["tilt_factor"][c] is not None]
        if ks:
            out.append(f"- The tilt moves the first crossing: from theta0 = "
                       f"{fmt(ths[0], 3)} to {fmt(ths[-1], 3)} deg, t_sep shrinks by a factor "
                       f"{fmt(min(k for _, k in ks), 3)} to {fmt(max(k for _, k in ks), 3)} "
                       "(cases where both cross).")
    sk = [res["runs"].get(f"sink/{c}") for c in s["sink_cases"]]
    sk = [x for x in sk if x]
    if sk:
        rm = [x["closures"]["paper"]["rate_ratio_minor_median"] for x in sk
              if x["closures"]["paper"]["rate_ratio_minor_median"] is not None]
        fsr = [x["closures"]["paper"]["from_start_ratio"] for x in sk]
        mr = [x["closures"]["paper"]["matched_ratio"] for x in sk
              if x["closures"]["paper"]["matched_ratio"] is not None]
        out.append(f"- Energy sink, alpha-dot = psi-dot: from the initial state of "
                   f"docs/model.md §6 it "
                   f"dissipates {fmt(min(fsr), 2, 'e')} to {fmt(max(fsr), 2, 'e')} of the "
                   "discrete model's energy over the window; started at the discrete model's "
                   "own polhode energy after the start-up swing, "
                   + (f"{fmt(min(mr), 3)} to {fmt(max(mr), 3)}" if mr else "-")
                   + " of its decrease; at equal polhode energy on the minor-axis side its "
                   f"rate is {fmt(min(rm), 3)} to {fmt(max(rm), 3)} times the discrete one "
                   "(median).")
    return out


# ================================================================================ figures
FIG7_POINTS = (
    # (key in the paper's Fig. 7 claims, case, t min, legend text)
    ("A_30min_percent", "A", 30.0, "paper"),
    ("B_80min_lost_percent", "B", 80.0, "paper"),
    ("C_80min_lost_percent", "C", 80.0, "paper"),
    ("A_82min_percent_extrapolated", "A", 82.0, "paper's extrapolation"),
)
"""The paper's Fig. 7 numbers drawn on both energy measures (the paper does not say which
measure it plots; the claims table compares each figure with both)."""


def figures(res: dict, out_dir: Path) -> list[str]:
    """Write the PNGs; returns their names."""
    from amaps_mj.reports import style

    plt = pyplot()
    s = res["settings"]
    th0 = fmt(s["theta0_default_deg"], 3)
    names = []
    # Fig. 7 analogue: colour = case, line style = engine, paper points annotated.
    fig, axes = plt.subplots(1, 2, figsize=(2 * style.SIZE_PANEL[0] + 2.6,
                                            style.SIZE_PANEL[1] + 0.4))
    engines = [e for e in (("analytic", "paper"), ("analytic", "full"), ("mujoco", "full"))
               if any(_run(res, *e, c) is not None for c in "ABC")]
    t_max = max(tm for _, _, tm, _ in FIG7_POINTS)
    for c in "ABC":
        for e in engines:
            r = _run(res, *e, c)
            if r is None or "series" not in r:
                continue
            ser = r["series"]
            t = np.asarray(ser["energy_t_s"]) / 60.0
            sel = t <= t_max + 1e-9
            sel &= t > 0.0  # log axis
            kw = style.engine_style(e, c, "ABC".index(c))
            axes[0].plot(t[sel], np.asarray(ser["energy_drop_pct"])[sel], **kw)
            axes[1].plot(t[sel], np.asarray(ser["energy_lost_pct"])[sel], **kw)
    for ax in axes:
        for key, c, tm, _what in FIG7_POINTS:
            v = res["paper"]["fig7"][key]
            extrap = key.endswith("extrapolated")
            ax.plot([tm], [v], "o", ms=7, color=style.CASE_STYLE[c]["color"],
                    mfc="none" if extrap else style.CASE_STYLE[c]["color"], mew=1.5, zorder=6)
            ax.annotate(f"paper {c}: {fmt(v, 3)} % at {fmt(tm, 3)} min"
                        + (" (extrap.)" if extrap else ""), (tm, v),
                        xytext=(0, 7) if extrap else (-6, 0), textcoords="offset points",
                        ha="right", va="bottom" if extrap else "center", fontsize=7.5,
                        color=style.CASE_STYLE[c]["color"])
        ax.set_yscale("log")
        ax.set_ylim(top=3.0 * max(res["paper"]["fig7"][k] for k, *_ in FIG7_POINTS))
        ax.set_xlabel("time t (min)"), ax.grid(alpha=0.3, which="both")
    axes[0].set_title("energy drop")
    axes[0].set_ylabel("(T0 - T) / T0  (%)")
    axes[1].set_title("share of the energy to be lost")
    axes[1].set_ylabel("(T0 - T) / (T0 - T_final)  (%)")
    handles = [style.proxy(color=style.CASE_STYLE[c]["color"], lw=2.5, label=f"case {c}")
               for c in "ABC"]
    handles += [style.proxy(**{**style.engine_style(e, "A"), "color": "0.3",
                               "markevery": None, "label": style.ENGINE_STYLE[e]["label"]})
                for e in engines]
    handles += [style.proxy(color="0.3", marker="o", ls="none", ms=7, label="paper, Fig. 7"),
                style.proxy(color="0.3", marker="o", ls="none", ms=7, mfc="none", mew=1.5,
                            label="paper's extrapolation")]
    fig.legend(handles=handles, loc="center right", title=f"theta0 = {th0} deg")
    fig.suptitle("Energy lost to the damper, cases A-C (the paper's Fig. 7)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.78, 1))
    savefig(fig, out_dir / "fig7_energy.png", tight=False)
    names.append("fig7_energy.png")

    done = s["nu_mean_done_deg"]
    done_label = (f"{fmt(done, 2)} deg: stabilization criterion "
                  "(cycle mean of nu below it; nu = theta on +z)")
    # Fig. 8 analogue: envelope of case K, first hours and the whole run, and case E.
    fig, axes = plt.subplots(1, 3, figsize=(3 * style.SIZE_PANEL[0] + 0.6,
                                            style.SIZE_PANEL[1] + 0.7))
    panels = [("K", "early"), ("K", "cycle"), ("E" if "E" in s["cases"] else "A", "early")]
    for ax, (c, which) in zip(axes, panels, strict=True):
        r = _run(res, "analytic", "full", c)
        ser = r["series"]
        t = np.asarray(ser[f"{which}_t_s"]) / H
        if len(ser[f"{which}_max_deg"]):
            ax.fill_between(t, ser[f"{which}_min_deg"], ser[f"{which}_max_deg"], color="C0",
                            alpha=0.3, label="theta range within each nutation cycle")
        ax.plot(t, ser[f"{which}_mean_deg"], "C3", label="cycle mean of theta")
        if r["t_sep_h"] is not None:
            style.reference_line(ax, "first separatrix crossing", x=r["t_sep_h"], ls="--")
        style.reference_line(ax, done_label, y=done, color="g")
        ax.set_title(f"case {c}, analytic full, theta0 {th0} deg"
                     + (f", first {fmt(EARLY_H, 2)} h" if which == "early" else ""))
        ax.set_xlabel("time t (h)"), ax.set_ylabel("nutation angle theta (deg)")
        ax.grid(alpha=0.3)
    handles = {}
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="lower center", ncol=len(handles),
               frameon=False, fontsize=8)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    savefig(fig, out_dir / "fig8_theta_envelope.png", tight=False)
    names.append("fig8_theta_envelope.png")

    # The full transition, every case: colour, line style and staggered markers per case.
    fig, ax = plt.subplots(figsize=(style.SIZE_ONE[0] + 1.8, style.SIZE_ONE[1]))
    for c in s["cases"]:
        ser = _run(res, "analytic", "full", c)["series"]
        ax.plot(np.asarray(ser["cycle_t_s"]) / H, ser["cycle_mean_deg"], label=f"case {c}",
                **style.case_style(c))
    style.reference_line(ax, done_label.replace(": ", ":\n"), y=done)
    ax.set_xlabel("time t (h)"), ax.set_ylabel("cycle-mean nutation angle theta (deg)")
    # Three short lines: the axes is narrowed by the legend beside it, and a centred
    # title wider than the axes is cut at the figure's edge.
    ax.set_title(f"Spin-axis transition, analytic full model, theta0 = {th0} deg\n"
                 "theta = 90 deg: spin about the minor axis; towards 0 deg: about the\n"
                 "major axis +z (intended); towards 180 deg: about -z (reversed)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    savefig(fig, out_dir / "transition.png")
    names.append("transition.png")

    fig, ax = plt.subplots(figsize=(style.SIZE_ONE[0], style.SIZE_ONE[1]))
    ths = s["theta0_deg"]
    for c in s["cases"]:
        v = [_get(_run(res, "analytic", "full", c, t), "t_sep_h") for t in ths]
        xs = [90.0 - t for t, y in zip(ths, v, strict=True) if y is not None]
        ys = [y for y in v if y is not None]
        if ys:
            st = style.CASE_STYLE[c]
            ax.loglog(xs, ys, marker=st["marker"], color=st["color"], ls=st["ls"],
                      label=f"case {c}")
    ax.set_xlabel("initial angle of H from the minor axis, 90 deg - theta0 (deg)")
    ax.set_ylabel("first separatrix crossing t_sep (h)")
    ax.set_title(f"Analytic full model; a missing point: no crossing within "
                 f"{fmt(s['analytic_t_end_h'], 3)} h")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0))
    savefig(fig, out_dir / "theta0_sensitivity.png")
    names.append("theta0_sensitivity.png")
    return names


def write_report(res: dict, out_dir: Path) -> dict:
    """results.json, README.md and the PNGs into out_dir; returns the file paths."""
    res["derived"] = derive(res)
    return write_report_files(res, out_dir, figures, render)


def key_results(res: dict) -> dict:
    """The ``--json`` summary's results: per case (analytic full at the default tilt) the
    30-min drop, first crossing and final sense; how many paper figures each energy
    measure reaches inside the tilt range; the largest energy balance of any run used; the
    quantities the integration does not determine per model/case (spreads) and the stall
    exponents per case."""
    d = res.get("derived") or derive(res)
    cases = {}
    for c in res["settings"]["cases"]:
        r = _run(res, "analytic", "full", c)
        cases[c] = {k: r.get(k) for k in ("drop_30min_pct", "lost_30min_pct", "t_sep_h",
                                          "final_sense", "t_nu10_h")}
    cl = d.get("claims", [])
    bal = [r["energy_balance_rel"] for k, r in res["runs"].items()
           if k.startswith(("analytic/", "mujoco/"))]
    return {"analytic_full": cases,
            "paper_figures": {"n": len(cl),
                              "reached_by_drop": sum(bool(r["drop_in_range"]) for r in cl),
                              "reached_by_lost": sum(bool(r["lost_in_range"]) for r in cl),
                              "reproduced": sum(bool(r["reproduced_by"]) for r in cl)},
            "table2_one_set": [a for a in d.get("assumption_sets", [])
                               if a["common_tilt_deg"] is not None],
            "energy_balance_max_rel": max(bal) if bal else None,
            "energy_balance_accepted": res["settings"]["energy_balance_max"],
            "not_determined": {f"{r['model']}/{r['case']}": r["not_determined"]
                               for r in d.get("spreads", []) if r["not_determined"]},
            "stall": {r["case"]: {k: r["fit"][k]["exponent"]
                                  for k in ("adot_rms", "power", "dnu_dt")}
                      | {"t_to_10deg_h": r["fit"].get("t_to_target_h")}
                      for r in d.get("stall", []) if r["fit"].get("fitted")}}

"""``amaps-mj friction-law``: what the laminar-turbulent friction law changes.

The same runs with the slug's wall friction ``blasius`` (the paper's law at every rate,
docs/model.md §3) and ``laminar-turbulent`` (Hagen-Poiseuille below Rn_c = 1189.39,
Blasius above, docs/model.md §3.1), side by side: the 30-min figures (energy drop, the
theta envelope at 30 min), the transition (first separatrix crossing), the stall (nu at
the end of the 24-h run, the slug rate and power over the last hour) and the Reynolds
numbers each run spends in each regime.

Engines: the analytic ``full`` model (DOP853) at three tolerances, rtol 1e-12, 1e-13 and
1e-14, so that every difference between the laws is printed beside the spread the
integration itself leaves (docs/model.md §9.3: before the first crossing the slow cases
are not determined by the integration); MuJoCo pinned (``full``, RK4 at Omega dt = 0.05
and 0.025 rad), 2 h, for the 30-min figures and the transition of the cases that cross
within 2 h (D, E, I, J, K), as an independent engine on the same law. Initial state:
docs/model.md §6 at theta0 = 89 deg.

Writes ``friction-law.md`` and ``friction-law.json`` (default folder ``reports/paper``).
The Markdown is rendered from the JSON only; every printed number is a JSON value.
Units: times in s unless the key says ``_h`` or ``_min``; angles in deg (``_deg``);
shares in percent (``_pct``).
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import math
from pathlib import Path

import numpy as np

from amaps_mj.reports.common import (
    Task,
    Timer,
    command_line,
    fmt,
    json_and_render,
    md_table,
    provenance_lines,
    run_tasks,
    versions,
    write_text,
)
from analytic.run_metrics import H, run_metrics

LAWS = ("blasius", "laminar-turbulent")
MUJOCO_OMEGA_DT_RAD = (0.05, 0.025)
"""MuJoCo RK4 steps as Omega dt, rad: two, for a spread of the MuJoCo numbers too (at
the reproduce report's 0.1 rad the first crossing of case K moves by 25 s between the
laws and by 11 s between 0.1 and 0.05 rad with Blasius alone: not determined)."""
STALL_FROM_H = 6.0
"""Start of the stall window (after every case's first crossing but F's and A's), h."""
LAMINAR_SHARE_PCT = 1.0
"""The share of the stall's dissipation (percent) from which the findings name a case's
laminar regime (a stall below it, with the slug's rate above a_c, is called turbulent)."""
MARKDOWN, JSON = "friction-law.md", "friction-law.json"
REPORT_FILES = (MARKDOWN, JSON)
"""The files of this report (it writes beside reproduce's in reports/paper)."""

FULL = {"cases": "ABCDEFGHIJK", "rtols": (1e-12, 1e-13, 1e-14), "analytic_t_end_s": 24 * H,
        "mujoco_cases": "DEIJK", "mujoco_t_end_s": 2 * H,
        "mujoco_omega_dt_rad": MUJOCO_OMEGA_DT_RAD}
QUICK = {"cases": "K", "rtols": (1e-12, 1e-13), "analytic_t_end_s": 2 * H,
         "mujoco_cases": "K", "mujoco_t_end_s": 1800.0, "mujoco_omega_dt_rad": (0.05,)}


# ============================================================== per-run numbers (workers)
def regime_edges() -> tuple[float, ...]:
    """Rn edges of the regimes: laminar (< Rn_c), transitional (Rn_c .. 2000: Blasius
    used below its band), Blasius band (2000 .. 1e5), above (> 1e5)."""
    from analytic import paper, slug

    lo, hi = paper.BLASIUS_RN_RANGE
    return (0.0, slug.LAMINAR_TURBULENT_RN, lo, hi, math.inf)


REGIMES = ("laminar", "transitional", "band", "above")


def regime_shares(t: np.ndarray, rn: np.ndarray, e_diss: np.ndarray, t_from: float,
                  t_to: float) -> dict:
    """Time and dissipation shares (percent) of each regime in [t_from, t_to], s.

    A sample interval counts for the regime of its mean Rn (as
    :func:`analytic.diagnostics.blasius_outside_time`); the slug passes through the
    laminar range near each reversal in less than a sample interval, so the time share
    is the fraction of sample intervals, an average over many reversals."""
    sel = (t >= t_from - 1e-9) & (t <= t_to + 1e-9)
    t, rn, e = t[sel], rn[sel], e_diss[sel]
    if t.size < 2:
        return {}
    dt, de = np.diff(t), np.diff(e)
    mid = 0.5 * (rn[1:] + rn[:-1])
    edges = regime_edges()
    out = {"rn_min": float(rn.min()), "rn_max": float(rn.max())}
    span, diss = float(dt.sum()), float(de.sum())
    for name, a, b in zip(REGIMES, edges[:-1], edges[1:], strict=True):
        m = (mid >= a) & (mid < b)
        out[f"{name}_time_pct"] = 100.0 * float(dt[m].sum()) / span
        out[f"{name}_diss_pct"] = 100.0 * float(de[m].sum()) / diss if diss > 0 else None
    return out


def theta_envelope(t: np.ndarray, theta: np.ndarray, t_at: float) -> dict:
    """Largest, smallest and time-mean theta (deg) over the nutation cycle (between
    successive minima of theta, as :func:`analytic.diagnostics.cycle_mean_nutation`)
    that contains ``t_at`` (s); empty if no such cycle."""
    from scipy.signal import find_peaks

    mins, _ = find_peaks(-theta, prominence=math.radians(0.01))
    i = np.searchsorted(t[mins], t_at)
    if i == 0 or i >= mins.size:
        return {}
    a, b = mins[i - 1], mins[i] + 1
    th, tt = theta[a:b], t[a:b]
    mean = float(np.sum(0.5 * (th[1:] + th[:-1]) * np.diff(tt)) / (tt[-1] - tt[0]))
    return {"max_deg": math.degrees(float(th.max())), "min_deg": math.degrees(float(th.min())),
            "mean_deg": math.degrees(mean), "cycle_s": float(tt[-1] - tt[0])}


def _numbers(cfg, run) -> dict:
    """run_metrics plus the envelope at 30 min and the regime shares of three windows."""
    c = run.columns
    t, rn, e = c["t_s"], c["reynolds"], c["e_diss_J"]
    out = run_metrics(run.cfg, c, False)
    out["envelope_30min"] = theta_envelope(t, c["theta_rad"], 1800.0)
    out["regimes"] = {"30min": regime_shares(t, rn, e, 0.0, 1800.0),
                      "run": regime_shares(t, rn, e, 0.0, float(t[-1]))}
    # None: the run ends before the stall window starts (a quick run), so the window's
    # shares are not determined; the report says so rather than leaving the row out.
    out["regimes"]["stall"] = (regime_shares(t, rn, e, STALL_FROM_H * H, float(t[-1]))
                               if t[-1] > STALL_FROM_H * H else None)
    out["crossover_rate_rad_s"] = cfg.friction_crossover_rate_rad_s
    out["wall_s"], out["steps"] = run.wall_s, run.steps
    return out


def analytic_task(case: str, law: str, rtol: float, t_end_s: float) -> dict:
    """The analytic ``full`` model of ``case`` with friction ``law`` at ``rtol``."""
    from analytic import integrate
    from analytic.config import case_config

    cfg = dataclasses.replace(case_config(case), friction_law=law)
    return _numbers(cfg, integrate.integrate(cfg, "full", t_end_s=t_end_s, rtol=rtol))


def mujoco_task(case: str, law: str, t_end_s: float, omega_dt_rad: float) -> dict:
    """MuJoCo pinned (``full``), RK4 at ``omega_dt_rad`` (Omega dt, rad), with ``law``."""
    from amaps_mj.engines import mujoco_c
    from analytic.config import case_config

    cfg = dataclasses.replace(case_config(case), friction_law=law)
    run = mujoco_c.simulate(cfg, "full", "RK4", None, t_end_s=t_end_s,
                            omega_dt_rad=omega_dt_rad)
    out = _numbers(cfg, run)
    out["mj_energy_balance_rel"] = run.extra_summary.get("mj_energy_balance_rel")
    out["dt_s"] = run.options.get("dt_s")
    return out


# ================================================================================ compute
def _key(engine: str, case: str, law: str, tol: float) -> str:
    """Run key; ``tol`` is the rtol (analytic) or Omega dt in rad (MuJoCo)."""
    return f"{engine}/{case}/{law}/{tol:g}"


def plan(settings: dict) -> list[Task]:
    from analytic import paper

    tasks = []
    for case in settings["cases"]:
        w0 = paper.CASES[case][0]
        for law in LAWS:
            for rtol in settings["rtols"]:
                cost = (0.5 + w0 / 60.0 * settings["analytic_t_end_s"] / H
                        * (-math.log10(rtol) - 11.0))
                tasks.append(Task(_key("analytic", case, law, rtol), analytic_task,
                                  dict(case=case, law=law, rtol=rtol,
                                       t_end_s=settings["analytic_t_end_s"]), cost))
    for case in settings["mujoco_cases"]:
        for law in LAWS:
            for od in settings["mujoco_omega_dt_rad"]:
                tasks.append(Task(_key("mujoco", case, law, od), mujoco_task,
                                  dict(case=case, law=law, t_end_s=settings["mujoco_t_end_s"],
                                       omega_dt_rad=od),
                                  1.0 + 0.5 * settings["mujoco_t_end_s"] / H / od))
    return tasks


def compute(quick: bool = False, workers: int | None = None, progress: bool = True,
            console=None, settings: dict | None = None) -> dict:
    """Run everything and return the results dict (``settings`` overrides FULL/QUICK)."""
    from amaps_mj.reports.common import default_workers
    from analytic import paper, slug

    s = dict(settings or (QUICK if quick else FULL))
    with Timer() as tm:
        runs = run_tasks(plan(s), workers, progress, "friction-law", console)
    res = {"report": "friction-law", "mode": "quick" if quick or settings else "full",
           "command": command_line(),
           "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
           "wall_s": tm.s, "workers": default_workers() if workers is None else workers,
           "versions": versions(),
           "settings": {**s, "rtols": list(s["rtols"]), "laws": list(LAWS),
                        "mujoco_omega_dt_rad": list(s["mujoco_omega_dt_rad"]),
                        "analytic_t_end_h": s["analytic_t_end_s"] / H,
                        "mujoco_t_end_h": s["mujoco_t_end_s"] / H,
                        "stall_from_h": STALL_FROM_H,
                        "theta0_deg": paper.DEFAULT_THETA0_DEG,
                        "rn_crossover": slug.LAMINAR_TURBULENT_RN,
                        "rn_edges": list(regime_edges()[1:-1])},
           "runs": runs}
    res["derived"] = derive(res)
    return res


def _spread(vals: list) -> dict:
    """min, max and max - min of the non-None values: min and max None without a value,
    the spread None (not determined) with fewer than two (a quick run's one MuJoCo step
    has no spread, not a spread of zero)."""
    v = [x for x in vals if x is not None]
    if not v:
        return {"min": None, "max": None, "spread": None, "n": 0, "n_none": len(vals)}
    return {"min": min(v), "max": max(v), "spread": max(v) - min(v) if len(v) > 1 else None,
            "n": len(v), "n_none": len(vals) - len(v)}


QUANTITIES = {
    # name: (getter of one run's number, is a time or angle to compare)
    "drop_30min_pct": lambda r: r.get("drop_30min_pct"),
    "env_max_30min_deg": lambda r: r["envelope_30min"].get("max_deg"),
    "env_min_30min_deg": lambda r: r["envelope_30min"].get("min_deg"),
    "t_sep_s": lambda r: r.get("t_sep_s"),
    "t_sep_h": lambda r: r.get("t_sep_h"),
    "nu_mean_end_deg": lambda r: r.get("nu_mean_end_deg"),
    "lost_end_pct": lambda r: r.get("lost_end_pct"),
    "adot_rms_last_hour_rad_s": lambda r: r.get("adot_rms_last_hour_rad_s"),
    "power_last_hour_W": lambda r: r.get("power_last_hour_W"),
}


def derive(res: dict) -> dict:
    """Per case and quantity: each law's spread over the tolerances, the difference of
    the laws at the tightest tolerance and whether it exceeds the two spreads together
    ("resolved"); the same differences for MuJoCo."""
    s = res["settings"]
    runs = res["runs"]
    out = {}
    for case in s["cases"]:
        rows = {}
        for q, get in QUANTITIES.items():
            per_law = {}
            for law in LAWS:
                vals = [get(runs[_key("analytic", case, law, rt)]) for rt in s["rtols"]]
                per_law[law] = {"values": vals, **_spread(vals)}
            a = per_law["blasius"]["values"][-1]
            b = per_law["laminar-turbulent"]["values"][-1]
            diff = None if a is None or b is None else b - a
            sp = [per_law[law]["spread"] for law in LAWS]
            resolved = (None if diff is None or None in sp else abs(diff) > sp[0] + sp[1])
            row = {"blasius": per_law["blasius"], "laminar-turbulent": per_law[
                "laminar-turbulent"], "difference": diff, "resolved": resolved}
            if case in s["mujoco_cases"]:
                mj = {}
                for law in LAWS:
                    vals = [get(runs[_key("mujoco", case, law, od)])
                            for od in s["mujoco_omega_dt_rad"]]
                    mj[law] = {"values": vals, **_spread(vals)}
                ma, mb = (mj[law]["values"][-1] for law in LAWS)
                mj["difference"] = None if ma is None or mb is None else mb - ma
                row["mujoco"] = mj
            rows[q] = row
        out[case] = rows
    return out


# ================================================================================ render
def _ar(res, case, law):
    return res["runs"][_key("analytic", case, law, res["settings"]["rtols"][-1])]


def render(res: dict) -> str:
    """The Markdown report from the results dict only (every number through fmt)."""
    s, d = res["settings"], res["derived"]
    tight = s["rtols"][-1]
    L = ["# The laminar-turbulent friction law against Blasius", ""]
    L += [f"The slug's wall friction ``laminar-turbulent`` (docs/model.md §3.1): Darcy factor "
          f"f = 64/Rn below Rn_c = {fmt(s['rn_crossover'], 6)} and the paper's Blasius "
          f"f = 0.316 Rn^(-1/4) above, continuous, against ``blasius`` (docs/model.md §3, "
          f"the paper's law at every rate). Analytic ``full`` model, theta0 = "
          f"{fmt(s['theta0_deg'], 3)} deg, {fmt(s['analytic_t_end_h'], 3)} h, at rtol "
          + ", ".join(fmt(r, 1, 'e') for r in s["rtols"])
          + "; MuJoCo pinned, RK4 at Omega dt = "
          + ", ".join(fmt(x, 3) for x in s["mujoco_omega_dt_rad"])
          + f" rad, {fmt(s['mujoco_t_end_h'], 3)} h (MuJoCo columns: the finest step). "
          "A difference between the laws is called *resolved* when it exceeds the sum of "
          "the two laws' spreads over the tolerances (the part of the number the "
          "integration does not determine).", ""]
    regen = "amaps-mj friction-law" + (" --quick" if res["mode"] == "quick" else " --force")
    L += [*provenance_lines(res, regen), ""]
    L += ["## Findings", "", *findings(res), ""]

    L += [f"## 30-minute figures (analytic, rtol {fmt(tight, 1, 'e')})", ""]
    head = ["case", "drop 30 min % Blasius", "laminar-turbulent", "difference",
            "spread (B / LT)", "theta env. max/min 30 min deg Blasius", "laminar-turbulent",
            "MuJoCo drop diff. (spread over steps B / LT)"]
    rows = []
    for case in s["cases"]:
        dq = d[case]["drop_30min_pct"]
        eb = _ar(res, case, "blasius")["envelope_30min"]
        el = _ar(res, case, "laminar-turbulent")["envelope_30min"]
        mj = dq.get("mujoco", {})
        rows.append([case, fmt(dq["blasius"]["values"][-1], 6),
                     fmt(dq["laminar-turbulent"]["values"][-1], 6),
                     fmt(dq["difference"], 3, "e"),
                     f"{fmt(dq['blasius']['spread'], 2, 'e')} / "
                     f"{fmt(dq['laminar-turbulent']['spread'], 2, 'e')}",
                     f"{fmt(eb.get('max_deg'), 5)} / {fmt(eb.get('min_deg'), 5)}",
                     f"{fmt(el.get('max_deg'), 5)} / {fmt(el.get('min_deg'), 5)}",
                     _mj_diff(mj)])
    L += [md_table(head, rows), ""]

    L += ["## The transition: first separatrix crossing", ""]
    head = ["case", "t_sep Blasius h (min..max over rtol)", "laminar-turbulent h",
            "difference s", "resolved", "MuJoCo B / LT h (min..max over steps)"]
    rows = []
    for case in s["cases"]:
        dq, dh = d[case]["t_sep_s"], d[case]["t_sep_h"]
        mj = dh.get("mujoco", {})
        rows.append([case, _range_h(dh["blasius"]), _range_h(dh["laminar-turbulent"]),
                     fmt(dq["difference"], 4), fmt(dq["resolved"]),
                     " / ".join(_range_h(mj[law]) if law in mj else "-" for law in LAWS)])
    L += [md_table(head, rows), ""]

    L += [f"## The stall: the end of the {fmt(s['analytic_t_end_h'], 3)}-h run", ""]
    head = ["case", "nu end deg Blasius (min..max)", "laminar-turbulent", "difference deg",
            "resolved", "slug rms rate last hour rad/s B / LT", "power last hour W B / LT"]
    rows = []
    for case in s["cases"]:
        dq = d[case]["nu_mean_end_deg"]
        ra, pw = d[case]["adot_rms_last_hour_rad_s"], d[case]["power_last_hour_W"]
        rows.append([case, _range(dq["blasius"], 5), _range(dq["laminar-turbulent"], 5),
                     fmt(dq["difference"], 3), fmt(dq["resolved"]),
                     f"{fmt(ra['blasius']['values'][-1], 3)} / "
                     f"{fmt(ra['laminar-turbulent']['values'][-1], 3)}",
                     f"{fmt(pw['blasius']['values'][-1], 3)} / "
                     f"{fmt(pw['laminar-turbulent']['values'][-1], 3)}"])
    L += [md_table(head, rows), ""]

    L += ["## Reynolds numbers: time (and dissipation) per regime", "",
          f"Regimes: laminar Rn < {fmt(s['rn_edges'][0], 6)}; transitional up to "
          f"{fmt(s['rn_edges'][1], 4)} (Blasius used below its band); the Blasius band up "
          f"to {fmt(s['rn_edges'][2], 3, 'e')}; above. Laminar-turbulent runs, rtol "
          f"{fmt(tight, 1, 'e')}; percent of the window's time, in brackets of its "
          "dissipated energy. A sample interval counts for the regime of its mean Rn.", ""]
    head = ["case", "window", "Rn min..max", *REGIMES]
    rows = []
    for case in s["cases"]:
        r = _ar(res, case, "laminar-turbulent")["regimes"]
        for w in ("30min", "stall", "run"):
            g = r.get(w)
            if not g:  # a window the run does not reach (or holds no interval of)
                rows.append([case, w, _window_missing(s, w, g)] + ["-"] * len(REGIMES))
                continue
            rows.append([case, w, f"{fmt(g['rn_min'], 2, 'e')}..{fmt(g['rn_max'], 2, 'e')}"]
                        + [f"{fmt(g[f'{n}_time_pct'], 3)} ({fmt(g[f'{n}_diss_pct'], 2)})"
                           for n in REGIMES])
    L += [md_table(head, rows), ""]
    L += ["Windows: `30min` the first 30 min, `stall` from "
          f"{fmt(s['stall_from_h'], 2)} h to the end, `run` the whole run.", ""]
    return "\n".join(L)


def _window_missing(s: dict, window: str, shares) -> str:
    """Why a regime window has no shares: the run ends before it starts (None) or it
    holds fewer than two samples ({})."""
    if shares is None and window == "stall":
        return (f"not determined: the run ends at {fmt(s['analytic_t_end_h'], 3)} h, before "
                f"the window starts at {fmt(s['stall_from_h'], 2)} h")
    return "not determined: fewer than two samples in the window"


def _mj_diff(mj: dict) -> str:
    if not mj:
        return "-"
    if mj["blasius"]["n"] < 2 or mj["laminar-turbulent"]["n"] < 2:
        return f"{fmt(mj['difference'], 3, 'e')} (one step: no spread)"
    return (f"{fmt(mj['difference'], 3, 'e')} ({fmt(mj['blasius']['spread'], 2, 'e')} / "
            f"{fmt(mj['laminar-turbulent']['spread'], 2, 'e')})")


def _range_h(q: dict) -> str:
    if q["n"] == 0:
        return "none"
    txt = f"{fmt(q['min'], 5)}..{fmt(q['max'], 5)}"
    return txt + (f" ({fmt(q['n_none'], 1)} none)" if q["n_none"] else "")


def _range(q: dict, digits: int) -> str:
    if q["n"] == 0:
        return "-"
    return f"{fmt(q['min'], digits)}..{fmt(q['max'], digits)}"


def _k_resolved(k: dict, s: dict) -> str:
    """Which of case K's three changes exceed the integration's spread (from ``resolved``:
    True, False, or None when a spread is not determined)."""
    names = {"drop_30min_pct": "the energy drop at 30 min", "t_sep_s": "the first crossing",
             "nu_mean_end_deg": f"nu at {fmt(s['analytic_t_end_h'], 3)} h"}
    flags = {q: k[q]["resolved"] for q in names}
    if all(f is False for f in flags.values()):
        return ("None of the three is resolved: the law does not change case K's figures, "
                "its transition or its stall by more than the integration leaves "
                "undetermined.")
    word = {True: "resolved", False: "not resolved", None: "not determined (no spread)"}
    parts = [f"{word[flags[q]]}: {n}" for q, n in names.items()]
    return "Against the two spreads, " + "; ".join(parts) + "."


def _k_stall(res: dict) -> str:
    """Case K's stall: turbulent or not, from the slug's rate over the last hour against
    a_c and the laminar share of the stall window's dissipation; not determined when the
    run ends before the window starts."""
    s, k = res["settings"], res["derived"]["K"]
    lt = _ar(res, "K", "laminar-turbulent")
    rate = k["adot_rms_last_hour_rad_s"]["laminar-turbulent"]["values"][-1]
    rates = (f"the slug's rms rate over the last hour is {fmt(rate, 3)} rad/s, against a "
             f"crossover rate a_c of {fmt(lt['crossover_rate_rad_s'], 3)} rad/s")
    stall = lt["regimes"].get("stall")
    if not stall:
        return (f"The stall window (from {fmt(s['stall_from_h'], 2)} h) lies beyond this "
                f"{fmt(s['analytic_t_end_h'], 3)}-h run: whether the stall is turbulent is "
                f"not determined here; {rates}.")
    lam = stall["laminar_diss_pct"]
    turbulent = (rate is not None and rate > lt["crossover_rate_rad_s"]
                 and lam is not None and lam < LAMINAR_SHARE_PCT)
    return (f"The stall is {'turbulent' if turbulent else 'not turbulent throughout'}: "
            f"{rates}, and the laminar regime takes {fmt(lam, 2)} % of the stall's "
            "dissipation.")


def findings(res: dict) -> list[str]:
    """The summary paragraph: case K first, then the largest changes over the cases."""
    s, d = res["settings"], res["derived"]
    out = []
    if "K" in d:
        k = d["K"]
        sep, nu, drop = k["t_sep_s"], k["nu_mean_end_deg"], k["drop_30min_pct"]
        out.append(
            f"- Case K: the energy drop at 30 min changes by {fmt(drop['difference'], 2, 'e')} "
            f"percentage points ({fmt(drop['blasius']['values'][-1], 5)} % -> "
            f"{fmt(drop['laminar-turbulent']['values'][-1], 5)} %); the first crossing by "
            f"{fmt(sep['difference'], 3)} s, against a spread over the tolerances of "
            f"{fmt(sep['blasius']['spread'], 3)} s (Blasius) and "
            f"{fmt(sep['laminar-turbulent']['spread'], 3)} s (laminar-turbulent); nu at "
            f"{fmt(s['analytic_t_end_h'], 3)} h by {fmt(nu['difference'], 3)} deg "
            f"({fmt(nu['blasius']['values'][-1], 5)} -> "
            f"{fmt(nu['laminar-turbulent']['values'][-1], 5)} deg; spreads "
            f"{fmt(nu['blasius']['spread'], 2)} and {fmt(nu['laminar-turbulent']['spread'], 2)}"
            " deg). " + _k_resolved(k, s) + " " + _k_stall(res))
    res_drop = [c for c in s["cases"] if d[c]["drop_30min_pct"]["resolved"]]
    if res_drop:
        big = max(res_drop, key=lambda c: abs(d[c]["drop_30min_pct"]["difference"]))
        out.append(f"- 30-min energy drop changed by more than the spread in "
                   f"{', '.join(res_drop)}; the largest of these changes: case {big}, "
                   f"{fmt(d[big]['drop_30min_pct']['difference'], 2, 'e')} percentage "
                   "points.")
    res_sep = [c for c in s["cases"] if d[c]["t_sep_s"]["resolved"]]
    out.append("- First crossing changed by more than the integration's spread in: "
               + (", ".join(res_sep) if res_sep else "no case") + ".")
    for c in res_sep:
        sep = d[c]["t_sep_h"]
        out.append(f"- Case {c}: the first crossing moves from {_range_h(sep['blasius'])} h "
                   f"to {_range_h(sep['laminar-turbulent'])} h "
                   f"({fmt(d[c]['t_sep_s']['difference'], 4)} s).")
    lam, undetermined = [], []
    for c in s["cases"]:
        st = _ar(res, c, "laminar-turbulent")["regimes"].get("stall")
        if not st:
            undetermined.append(c)
            continue
        if (st.get("laminar_diss_pct") or 0.0) >= LAMINAR_SHARE_PCT:
            pw = d[c]["power_last_hour_W"]
            lam.append(f"{c} ({fmt(st['laminar_diss_pct'], 2)} % of the stall's "
                       f"dissipation laminar; power over the last hour "
                       f"{fmt(pw['blasius']['values'][-1], 3)} -> "
                       f"{fmt(pw['laminar-turbulent']['values'][-1], 3)} W)")
    out.append("- Where the laminar regime carries at least 1 % of the stall's dissipation "
               "(below a_c the laminar torque is larger than Blasius' by (a_c/|a'|)^(3/4)): "
               + ("; ".join(lam) if lam else "no case")
               + (f" (not determined for {', '.join(undetermined)}: the run ends at "
                  f"{fmt(s['analytic_t_end_h'], 3)} h, before the stall window starts at "
                  f"{fmt(s['stall_from_h'], 2)} h)" if undetermined else "") + ".")
    res_nu = [c for c in s["cases"] if d[c]["nu_mean_end_deg"]["resolved"]]
    out.append(f"- nu at {fmt(s['analytic_t_end_h'], 3)} h changed by more than the "
               "spread in: " + (", ".join(
                   f"{c} ({fmt(d[c]['nu_mean_end_deg']['difference'], 2, 'e')} deg)"
                   for c in res_nu) if res_nu else "no case") + ".")
    return out


def write_report(res: dict, out_dir: Path) -> dict:
    """friction-law.json and friction-law.md (rendered from the JSON text); both are made
    in memory first, so that a failure to render writes neither."""
    text, md = json_and_render(res, render)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text(out_dir / JSON, text)
    write_text(out_dir / MARKDOWN, md)
    return {"markdown": out_dir / MARKDOWN, "json": out_dir / JSON, "figures": []}


def key_results(res: dict) -> dict:
    d = res["derived"]
    case = "K" if "K" in d else next(iter(d))
    return {"case": case,
            "drop_30min_difference_pct": d[case]["drop_30min_pct"]["difference"],
            "t_sep_difference_s": d[case]["t_sep_s"]["difference"],
            "nu_end_difference_deg": d[case]["nu_mean_end_deg"]["difference"]}

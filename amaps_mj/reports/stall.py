"""The stall after capture in the reproduce report: the fitted power laws of the late hours.

The fits themselves are :func:`analytic.stall.stall_fit`, made in the worker of each
long run of the ``full`` model (the report's run and the spreads' other tolerances,
amaps_mj/reports/spreads.py); here they are collected per case (:func:`rows`) and
rendered (:func:`render`, :func:`discussion`) from the results only. Physics and the
expected exponents: docs/model.md §16.
"""

from __future__ import annotations

from amaps_mj.reports.common import fmt, md_table

LAWS = (("adot_rms", "slug rms rate"), ("power", "dissipated power"),
        ("dnu_dt", "-dnu/dt"), ("energy_slope", "d(T - T_final)/dnu"))
MODEL = "full"


def fit_kwargs(quick: bool) -> dict:
    """The stall_fit arguments of a report run: the module defaults (hours 6 to 24); the
    quick run's 2 h allow only hours 1 to 2, half an hour after the capture, in blocks of
    10 min."""
    from analytic import stall as st

    if quick:
        return {"window_h": [1.0, 2.0], "settle_h": 0.5, "min_window_h": 0.5,
                "block_s": 600.0}
    return {"window_h": list(st.WINDOW_H), "settle_h": st.SETTLE_H,
            "min_window_h": st.MIN_WINDOW_H}


def rows(res: dict) -> list[dict]:
    """Per case: the fit of the report's run and the range of each exponent and of the
    extrapolated time over every long run of the model (the tolerances of the spreads)."""
    s = res["settings"]
    th = s["theta0_default_deg"]
    groups = s.get("spreads", {}).get(MODEL, {})
    out = []
    for case in s["cases"]:
        base = res["runs"].get(f"analytic/{MODEL}/{case}/{th:g}") or {}
        fit = base.get("stall")
        if fit is None:
            continue
        others = [res["runs"].get(r["key"], {}).get("stall") for r in groups.get(case, [])]
        others = [f for f in others if f is not None]  # the long runs: those with a fit
        fits = [f for f in others if f.get("fitted")]
        row = {"case": case, "fit": fit, "n_fits": len(fits), "of": len(others),
               "range": {}}
        for law, _ in LAWS:
            v = [f[law]["exponent"] for f in fits]
            row["range"][law] = [min(v), max(v)] if v else None
        t10 = [f["t_to_target_h"] for f in fits if f.get("t_to_target_h") is not None]
        row["range"]["t_to_target_h"] = [min(t10), max(t10)] if t10 else None
        out.append(row)
    return out


def _exp(law: dict) -> str:
    return (f"{fmt(law['exponent'], 3, 'f')} +- {fmt(law['se'], 1, 'e')} "
            f"[{fmt(law['lo'], 3, 'f')}, {fmt(law['hi'], 3, 'f')}]")


def _rng(r, digits=3, kind="f"):
    return "-" if r is None else f"{fmt(r[0], digits, kind)} .. {fmt(r[1], digits, kind)}"


def render(res: dict) -> list[str]:
    """The stall section (Markdown lines)."""
    rr = res["derived"].get("stall") or []
    if not rr:
        return []
    fitted = [r for r in rr if r["fit"].get("fitted")]
    s = res["settings"]["stall"]
    ex = s["expected"]
    L = ["## The stall after capture, measured", "",
         "After the capture the momentum circles body z, the ring's axis: the slug is driven "
         "only at second order in nu (docs/model.md §16), so its rms rate, the power it "
         "dissipates and the fall of nu follow power laws of nu. Fitted by least squares "
         "in log-log over blocks of whole nutation cycles "
         f"({fmt(s['block_min'], 3)} min each) of hours "
         f"{fmt(s['window_h'][0], 3)} to {fmt(s['window_h'][1], 3)} of the analytic "
         f"`{MODEL}` runs (starting no earlier than {fmt(s['settle_h'], 2)} h after the "
         "last zero of hz; at least "
         f"{fmt(s['min_window_h'], 2)} h of window): exponent +- its regression standard "
         f"error [{fmt(s['level_pct'], 2)} % bootstrap percentile interval over the "
         f"blocks, {fmt(s['n_boot'], 6)} resamples]. Expected at small nu with Blasius "
         "friction: "
         + ", ".join(f"{lab} {fmt(ex[k], 3)}" for k, lab in LAWS)
         + ". 'over tolerances': the exponent's range over the analytic tolerances of "
         f"the spreads section. t to {fmt(s['nu_target_deg'], 2)} deg: the fitted "
         "-dnu/dt law integrated from the last block [interval from the bootstrap], and "
         "with the small-nu exponent through the last block's fitted rate.", ""]
    tab = []
    for r in fitted:
        f = r["fit"]
        tab.append([r["case"], f["sense"],
                    f"{fmt(f['window_h'][0], 3)} .. {fmt(f['window_h'][1], 3)}",
                    f"{fmt(f['nu_start_deg'], 3)} .. {fmt(f['nu_end_deg'], 3)}",
                    str(f["n_blocks"]),
                    *[_exp(f[k]) for k, _ in LAWS],
                    _rng(r["range"]["adot_rms"]), _rng(r["range"]["power"]),
                    _rng(r["range"]["dnu_dt"]),
                    (f"{fmt(f.get('t_to_target_h'), 4)} [{fmt(f.get('t_to_target_lo_h'), 4)}, "
                     f"{fmt(f.get('t_to_target_hi_h'), 4)}]"),
                    fmt(f.get("t_to_target_small_nu_h"), 4)])
    L += [md_table(["case", "side", "window h", "nu deg", "blocks",
                    *[f"{lab} exponent" for _, lab in LAWS],
                    "rms over tolerances", "power over tolerances", "dnu/dt over tolerances",
                    f"t to {fmt(s['nu_target_deg'], 2)} deg h (fitted law)",
                    "t h (small-nu exponent)"], tab), ""]
    skipped = [r for r in rr if not r["fit"].get("fitted")]
    if skipped:
        L += ["Not fitted: " + "; ".join(f"{r['case']} ({r['fit']['reason']})"
                                         for r in skipped) + ".", ""]
    return L


def discussion(res: dict) -> list[str]:
    rr = [r for r in (res["derived"].get("stall") or []) if r["fit"].get("fitted")]
    if not rr:
        return []
    a = [r["fit"]["adot_rms"]["exponent"] for r in rr]
    b = [r["fit"]["power"]["exponent"] for r in rr]
    c = [r["fit"]["dnu_dt"]["exponent"] for r in rr]
    g = [r["fit"]["energy_slope"]["exponent"] for r in rr]
    t = [r["fit"]["t_to_target_small_nu_h"] for r in rr
         if r["fit"].get("t_to_target_small_nu_h") is not None]
    s = res["settings"]["stall"]
    ex = s["expected"]
    p = res["paper"]
    many = min(t) >= 100.0 if t else False
    return [
        f"- **The stall** (cases {', '.join(r['case'] for r in rr)}): the slug's rms rate "
        f"grows as nu^{fmt(min(a), 3)} to nu^{fmt(max(a), 3)} and the dissipated power as "
        f"nu^{fmt(min(b), 3)} to nu^{fmt(max(b), 3)} (small-nu limit "
        f"{fmt(ex['adot_rms'], 3)} and {fmt(ex['power'], 3)}): the second-order drive of "
        "a ring about the final spin axis (docs/model.md §16). -dnu/dt goes as "
        f"nu^{fmt(min(c), 3)} to nu^{fmt(max(c), 3)}, not yet the small-nu "
        f"{fmt(ex['dnu_dt'], 3)}: at these angles the energy still to be lost rises with "
        f"nu more slowly than at small nu (the exponent of its slope is {fmt(min(g), 2)} "
        f"to {fmt(max(g), 2)}, against {fmt(ex['energy_slope'], 2)} there)."
        + (f" Extrapolated, nu reaches {fmt(s['nu_target_deg'], 2)} deg after "
           f"{fmt(min(t), 3)} to {fmt(max(t), 3)} h with the small-nu exponent, later "
           "with the fitted laws"
           + (": hundreds of hours" if many else "")
           + f", against the paper's {fmt(p['stabilization_60rpm_h'], 2)} h." if t else "")]

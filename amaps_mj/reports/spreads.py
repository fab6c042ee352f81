"""What the integration does not determine: a run's numbers as spreads over integrators.

Every registered, available engine that declares ``spread_options`` (a tuple of option
sets whose runs bracket its integration error: the tolerances of an adaptive integrator,
the steps of a fixed-step one) runs each of its models for every case at the default
tilt, once per option set; a run the reproduce report makes anyway is reused. The runs
of one model name integrate the same equations (analytic ``full`` and MuJoCo ``full``,
the bus pinned at the ring centre; docs/model.md §4.6) and form one group. Per group and
case every crossing time, final sense and end state is the spread over the group's runs
(:func:`spread_rows`), marked *determined* only where the spread is below the bound of
its kind (:data:`BOUNDS`).

Cost: each engine runs for the report's length of that engine (``<name>_t_end_s`` in the
report's settings, else the MuJoCo length); a run shorter than the longest length of
the group stops once its final sense is decided (:class:`analytic.diagnostics.SenseDecider`):
it adds a crossing time and a sense, the long runs give the end states. With MJX installed
its runs are about ten times the C engine's per simulated second (README, the MJX engine).

Report section and discussion: :func:`render`, :func:`discussion`, from the results only.
"""

from __future__ import annotations

from amaps_mj.reports.common import Task, fmt, md_table

TIME_REL_MAX = 0.01
"""Largest relative spread (max - min) / min of a time (first crossing, stabilization)
still called determined: the paper gives its times to two significant figures (4.5 h,
Baines' 3.8 h), whose half last digit is 1.1 % of 4.5 h; a spread below 1 % does not
change such a figure."""
NU_REL_MAX = 0.01
"""Largest relative spread of a cycle-mean nu at a fixed time still called determined:
the same two significant figures as the times (the paper's 'about 10 deg')."""
ENERGY_PP_MAX = 0.5
"""Largest spread of an energy fraction, percentage points, still called determined:
half the last printed digit of the paper's energy figures (whole percent), the tolerance
of the claims table (reproduce.PAPER_PRINT_PP)."""
CHECK_H = (6.0, 24.0)
"""The fixed times of the end states compared, h: the MuJoCo runs' and the analytic runs'
length in the full report (analytic.run_metrics gives nu and the energy lost there)."""
QUANTITIES = (
    # (result key, kind, label in the table; {0}, {1}: the times of CHECK_H)
    ("t_sep_h", "time", "t_sep h"),
    ("final_sense", "sense", "final sense"),
    ("t_nu10_h", "time", "t10 h"),
    ("drop_30min_pct", "energy", "drop 30 min %"),
    ("nu_mean_6h_deg", "nu", "nu {0} h deg"),
    ("lost_6h_pct", "energy", "lost {0} h %"),
    ("nu_mean_24h_deg", "nu", "nu {1} h deg"),
    ("lost_24h_pct", "energy", "lost {1} h %"),
)
"""The quantities reported as spreads: the crossing, the sense, stabilization (cycle-mean
nu under 10 deg), the 30-min energy drop (Table 2) and the end state at the CHECK_H."""
BOUNDS = {"time": TIME_REL_MAX, "nu": NU_REL_MAX, "energy": ENERGY_PP_MAX}


def engines_with_spreads() -> list[tuple[str, tuple[dict, ...]]]:
    """(engine name, its option sets) of every available engine that declares them."""
    from amaps_mj.engines import available_engines, registry

    return [(n, tuple(registry[n].spread_options)) for n in available_engines()
            if getattr(registry[n], "spread_options", None)]


def options_label(options: dict) -> str:
    """'rtol=1e-13' or 'integrator=RK4 omega_dt_rad=0.05' (the key of a run's options)."""
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}"
                    for k, v in options.items())


def plan(settings: dict, tasks: list[Task], base_runs: dict, engine_task, stall: dict | None,
         stall_models: tuple[str, ...], only: set[str] | None = None
         ) -> tuple[dict, list[tuple[str, str, dict, Task]]]:
    """Add the spread runs of the longest length to ``tasks`` (in place); return the
    groups {model: {case: [{"key", "engine", "options", "label", "t_end_h"}, ...]}} and
    the shorter runs, deferred to :func:`second_phase` as (model, case, row, task).

    ``base_runs``: engine -> (the report's options, its kept summary entries), the runs
    the report makes at the default tilt (reused when the options are the same);
    ``stall``: the stall_fit arguments for the runs of a model in stall_models that reach
    the end of the stall window; ``only``: the engines to use (None: all). The engines of
    the longest length run every case of the report, the others its MuJoCo cases."""
    from amaps_mj.engines import make_options, registry
    from analytic import paper

    th = paper.DEFAULT_THETA0_DEG
    have = {t.key: t for t in tasks}
    engines = [e for e in engines_with_spreads() if only is None or e[0] in only]
    length = {n: settings.get(f"{n}_t_end_s", settings["mujoco_t_end_s"]) for n, _ in engines}
    top = max(length.values(), default=0.0)
    groups: dict = {}
    deferred: list = []
    for name, option_sets in engines:
        eng = registry[name]
        base = base_runs.get(name)
        for model in eng.models:
            longest = max(length[n] for n, _ in engines if model in registry[n].models)
            for case in (settings["cases"] if length[name] >= top else
                         settings.get("mujoco_cases", settings["cases"])):
                rows = groups.setdefault(model, {}).setdefault(case, [])
                for opts in option_sets:
                    same = base is not None and make_options(eng, **opts) == make_options(
                        eng, **base[0])
                    key = (f"{name}/{model}/{case}/{th:g}" if same else
                           f"spread/{name}/{model}/{case}/{options_label(opts)}")
                    rows.append({"key": key, "engine": name, "options": dict(opts),
                                 "label": options_label(opts),
                                 "t_end_h": length[name] / 3600.0})
                    if key in have:
                        continue
                    fit = (stall if stall is not None and model in stall_models
                           and length[name] >= stall["window_h"][1] * 3600.0 else None)
                    w0 = paper.CASES[case][0]
                    cost = (0.3 + 1.2 * w0 / 60.0 * length[name] / 86400.0
                            if length[name] >= longest else
                            0.5 + 5.0 * length[name] / 21600.0)
                    t = Task(key, engine_task, dict(
                        engine=name, model=model, case=case, theta0_deg=th,
                        t_end_s=length[name], series=False, options=dict(opts),
                        report_keys=base[1] if base else {}, stall=fit,
                        stop_when_decided=length[name] < longest), cost)
                    have[key] = t
                    if length[name] < longest:
                        deferred.append((model, case, rows[-1], t))
                    else:
                        tasks.append(t)
    return groups, deferred


def second_phase(groups: dict, deferred: list, runs: dict) -> tuple[list[Task], dict]:
    """The deferred (shorter) runs worth making: those of a model and case where a run
    already made crosses the separatrix within the deferred run's length (elsewhere no
    run of the model crosses that early: a shorter run would only add 'no crossing' at
    the cost of its whole length). The others leave their group and are returned as
    {model: {case: [option labels]}} (``skipped``)."""
    tasks, skipped = [], {}
    for model, case, row, task in deferred:
        made = [runs.get(r["key"]) for r in groups[model][case]]
        cross = [x["t_sep_h"] for x in made if x and x.get("t_sep_h") is not None]
        if cross and min(cross) <= row["t_end_h"]:
            tasks.append(task)
        else:
            groups[model][case].remove(row)
            skipped.setdefault(model, {}).setdefault(case, []).append(
                f"{row['engine']} {row['label']}")
    return tasks, skipped


# ================================================================================ derive
def _time_spread(vals: list, ends: list[float], bound: float) -> dict:
    """A time that may not occur within a run: the runs that reach it, their spread, and
    whether a run long enough to see the earliest did not (a contradiction)."""
    hit = [v for v in vals if v is not None]
    out = {"n": len(hit), "of": len(vals)}
    if not hit:
        return {**out, "min": None, "max": None, "spread": None, "rel": None,
                "contradicted": False, "determined": True,
                "within_h": min(ends) if ends else None}
    lo, hi = min(hit), max(hit)
    contra = any(v is None and e >= lo for v, e in zip(vals, ends, strict=True))
    rel = (hi - lo) / lo if lo > 0 else None
    return {**out, "min": lo, "max": hi, "spread": hi - lo, "rel": rel,
            "contradicted": contra,
            "determined": (not contra) and rel is not None and rel < bound}


def _value_spread(vals: list, kind: str) -> dict:
    v = [x for x in vals if x is not None]
    if not v:
        return {"n": 0, "of": len(vals), "min": None, "max": None, "spread": None,
                "rel": None, "determined": None}
    lo, hi = min(v), max(v)
    rel = (hi - lo) / abs(lo) if lo else None
    det = (hi - lo) < BOUNDS[kind] if kind == "energy" else (rel is not None and
                                                             rel < BOUNDS[kind])
    return {"n": len(v), "of": len(vals), "min": lo, "max": hi, "spread": hi - lo,
            "rel": rel, "determined": bool(det)}


def _sense_spread(vals: list) -> dict:
    decided = [v for v in vals if v]
    kinds = sorted(set(decided))
    return {"n": len(decided), "of": len(vals), "senses": kinds,
            "n_plus": decided.count("+z"), "n_minus": decided.count("-z"),
            "n_undecided": len(vals) - len(decided),
            "determined": (len(kinds) == 1) if decided else None}


def spread_rows(res: dict) -> list[dict]:
    """Per model group and case: the runs and the spread of every quantity."""
    out = []
    for model, cases in res["settings"].get("spreads", {}).items():
        for case, runs in cases.items():
            rr = [res["runs"].get(r["key"]) for r in runs]
            present = [(r, x) for r, x in zip(runs, rr, strict=True) if x is not None]
            if len({r["engine"] for r, _ in present}) == 0:
                continue
            ends = [x["t_end_h"] for _, x in present]
            row = {"model": model, "case": case, "n_runs": len(present),
                   "engines": sorted({r["engine"] for r, _ in present}), "q": {}}
            for key, kind, _ in QUANTITIES:
                vals = [x.get(key) for _, x in present]
                if kind == "time":
                    row["q"][key] = _time_spread(vals, ends, BOUNDS[kind])
                elif kind == "sense":
                    row["q"][key] = _sense_spread(vals)
                else:
                    row["q"][key] = _value_spread(vals, kind)
            row["not_determined"] = [k for k, _, _ in QUANTITIES
                                     if row["q"][k]["determined"] is False]
            out.append(row)
    return out


def group_runs(res: dict) -> dict:
    """Per model: per engine, its option labels and run length, h (for the table's key)."""
    out: dict = {}
    for model, cases in res["settings"].get("spreads", {}).items():
        eng: dict = {}
        for rows in cases.values():
            for r in rows:
                e = eng.setdefault(r["engine"], {"options": [], "t_end_h": r["t_end_h"]})
                if r["options"] not in e["options"]:
                    e["options"].append(r["options"])
        out[model] = eng
    return out


# ================================================================================ render
def _range(q: dict, digits: int = 3, kind: str = "g") -> str:
    if q["min"] is None:
        return "-"
    s = (fmt(q["min"], digits, kind) if q["min"] == q["max"] else
         f"{fmt(q['min'], digits, kind)} .. {fmt(q['max'], digits, kind)}")
    return s if q["n"] == q["of"] else f"{s} ({q['n']} of {q['of']})"


def _time(q: dict) -> str:
    if q["min"] is None:
        return f"none within {fmt(q['within_h'], 3)} h"
    return _range(q, 3)


def _sense(q: dict) -> str:
    if not q["n"]:
        return "undecided"
    parts = [f"+z {q['n_plus']}" if q["n_plus"] else "",
             f"-z {q['n_minus']}" if q["n_minus"] else ""]
    txt = ", ".join(p for p in parts if p)
    return txt if q["n"] == q["of"] else f"{txt}, undecided {q['n_undecided']}"


def label(res: dict, key: str) -> str:
    """The table label of a quantity, its check times printed from the results."""
    lab = next(q[2] for q in QUANTITIES if q[0] == key)
    return lab.format(*(fmt(h, 3) for h in res["settings"]["spread_check_h"]))


def _opts(options: dict) -> str:
    return " ".join(f"{k}={fmt(v, 2) if isinstance(v, float) else v}"
                    for k, v in options.items())


def render(res: dict) -> list[str]:
    """The spreads section (Markdown lines)."""
    rows = res["derived"].get("spreads") or []
    if not rows:
        return []
    g = group_runs(res)
    L = ["## What the integration does not determine", "",
         "Every number below is the spread (min .. max) over the runs of one model: the "
         "analytic engine at three tolerances, each MuJoCo engine at two steps, every "
         "available engine that declares its settings (`spread_options`; a run shorter "
         "than the longest of its model stops once its sense is decided). '(k of n)': "
         "only k of the n runs reach it. A quantity is **determined** only where the "
         "spread is below its bound: times (t_sep, t10) and nu under "
         f"{fmt(res['settings']['spread_time_pct_max'], 2)} % and "
         f"{fmt(res['settings']['spread_nu_pct_max'], 2)} % of their value (the "
         "paper's two significant figures), energy fractions under "
         f"{fmt(res['settings']['spread_energy_pp_max'], 2)} percentage points (its whole "
         "percent), the final sense when every run that decides gives the same; a time "
         "is not determined either when one run reaches it and another long enough to see "
         "it does not. The last column names what is not determined.", ""]
    for model, engines in g.items():
        L.append(f"- `{model}`: " + "; ".join(
            f"{e} {', '.join(_opts(o) for o in v['options'])} ({fmt(v['t_end_h'], 3)} h)"
            for e, v in engines.items()))
    L.append("")
    tab = []
    for r in rows:
        q = r["q"]
        tab.append([r["case"], r["model"], str(r["n_runs"]), _time(q["t_sep_h"]),
                    _sense(q["final_sense"]), _time(q["t_nu10_h"]),
                    _range(q["drop_30min_pct"], 2, "f"), _range(q["nu_mean_6h_deg"]),
                    _range(q["lost_6h_pct"], 2, "f"), _range(q["nu_mean_24h_deg"]),
                    _range(q["lost_24h_pct"], 2, "f"),
                    ", ".join(label(res, k) for k in r["not_determined"]) or "-"])
    L += [md_table(["case", "model", "runs"] + [label(res, k) for k, _, _ in QUANTITIES]
                   + ["not determined"], tab), ""]
    sk = res["settings"].get("spreads_skipped") or {}
    if sk:
        L += ["Shorter runs not made, because no run of the model crosses within their "
              "length (they would add only 'no crossing'): "
              + "; ".join(f"{m} {c}: {', '.join(v)}" for m, cs in sk.items()
                          for c, v in cs.items()) + ".", ""]
    return L


def discussion(res: dict) -> list[str]:
    """Bullets: which of the paper's quantities no simulation of this model predicts."""
    rows = res["derived"].get("spreads") or []
    if not rows:
        return []
    models = sorted({r["model"] for r in rows})

    def cases(keys, model):
        return [r["case"] for r in rows if r["model"] == model
                and any(r["q"][k]["determined"] is False for k in keys)]

    def per_model(keys):
        return "; ".join(f"{m}: {', '.join(cases(keys, m)) or 'no case'}" for m in models)

    rr = [r for r in rows if r["q"]["t_sep_h"]["rel"] is not None
          and r["q"]["t_sep_h"]["determined"] is False]
    w = max(rr, key=lambda r: r["q"]["t_sep_h"]["rel"]) if rr else None
    line = "- **Not determined by the integration**: the first crossing in " + per_model(
        ["t_sep_h"])
    if w is not None:
        q = w["q"]["t_sep_h"]
        line += (f" (widest: case {w['case']}, {w['model']}, {fmt(q['min'], 3)} to "
                 f"{fmt(q['max'], 3)} h)")
    line += ("; the final sense in " + per_model(["final_sense"])
             + "; the end state (nu, energy lost) at "
             + f"{fmt(res['settings']['spread_check_h'][1], 3)} h in "
             + per_model(["nu_mean_24h_deg", "lost_24h_pct"])
             + ". Correct integrators part there by more than the bound, so no simulation "
             "of this model predicts these numbers: near the separatrix the motion "
             "amplifies any difference (tolerance, step, rounding), and what is left to "
             "say is a probability over initial states (the ambiguity report).")
    out = [line]
    d30 = sorted({c for m in models for c in cases(["drop_30min_pct"], m)})
    t10 = [r for r in rows if r["q"]["t_nu10_h"]["n"]]
    s = res["settings"]
    out.append("- **Determined**: the 30-min energy drop of Table 2 "
               + (f"except in {', '.join(d30)}" if d30 else "in every case and model")
               + f"; stabilization (cycle-mean nu under {fmt(s['nu_mean_done_deg'], 2)} "
               "deg) is "
               + ("reached by no run of any model, tolerance or step, so the paper's "
                  f"{fmt(res['paper']['stabilization_60rpm_h'], 2)} h is no property of "
                  "this model" if not t10 else
                  "reached in " + ", ".join(f"{r['case']} ({r['model']})" for r in t10))
               + ".")
    return out

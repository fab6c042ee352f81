"""``amaps-mj benchmarks``: every available engine over the closed-form problems.

The problems are :mod:`analytic.benchmarks` (docs/model.md §17). Each engine runs each
problem whose model it declares (``Engine.models``), over ladders read from its declared
facts: a tolerance ladder for its error-controlled integrator (``Engine.adaptive``), and
for each integrator of its validation plan whose nominal order has steps in the problem a
step ladder; plus one run at the engine's own defaults (what a user gets by default). A
problem the engine cannot run (no such model, a friction law or option it refuses) is
listed with the engine's own one-line reason.

Each ladder is classified (:func:`classify`):

* ``truncation``: the error falls at the nominal order (measured order within
  ORDER_SLACK of it) down the ladder: the engine converges to the closed form;
* ``floor``: the finest error lies within FLOOR_FACTOR of the floor that no step can
  go below: the engine's rounding (its validation plan's ``rounding_floor``, times the
  problem's ``rounding_gain``, e.g. 1/eps for a perturbation of relative size eps) or the
  measurement's own floor (``rounding`` or ``method``, whichever is larger);
* ``disagrees``: neither: the error does not fall at the order and stays above every
  floor. That is a finding (exit 1), with the errors printed.

Errors are printed normalized by the problem's tolerance (scipy's ``test_ivp`` shape).
Writes README.md, results.json and one figure per problem family into ``--out`` (default
``reports/benchmarks``); ``--quick``: one problem of each family on the analytic and the
MuJoCo C engines' two finest steps.
"""

from __future__ import annotations

import datetime as _dt
import itertools
import math
from pathlib import Path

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

ORDER_SLACK = 0.5
"""A ladder converges when its last measured order is at least nominal - ORDER_SLACK
(the observed order of a p-th order method approaches p from either side as the step
shrinks; 0.5 leaves room for the next term at the coarser steps)."""
FLOOR_FACTOR = 10.0
"""An error within this factor of a floor counts as at that floor (rounding accumulates as
a random walk over 1e4..1e6 steps, a factor of a few above the per-step level)."""

QUICK_ENGINES = ("analytic", "mujoco")
C_STEP_S = 2e-5
"""Wall time of one MuJoCo C RK4 step of the pinned model with the native callback, s
(measured 1.2e-5 to 3e-5 on this 2-core machine, idle to loaded); an engine's step costs
its validation plan's ``cost_factor`` times this."""
RUN_BUDGET_S = {"full": 120.0, "quick": 15.0}
"""The longest run a ladder asks of an engine, s (estimated from C_STEP_S and the engine's
cost factor): a slower rung is not run and says so (Drake's and Warp's steps cost 15 and 400
times the C engine's)."""


# ================================================================== workers (picklable)
def measure_task(problems: list, engine: str, options: dict, sample_dt_s: float) -> dict:
    """One run of ``engine`` shared by ``problems`` (the same configuration, model, length
    and sampling) with ``options``: per problem the measured value, its error, the steps,
    wall time and end time; or the engine's one-line refusal."""
    from amaps_mj.engines import get_engine
    from analytic.benchmarks import BenchmarkError
    from analytic.errors import AmapsError

    first = problems[0]
    try:
        run = get_engine(engine).run(first.cfg, first.model, t_end_s=first.t_end_s,
                                     sample_dt_s=sample_dt_s, **options)
    except AmapsError as exc:  # the engine's one-line refusal (a model, law or step)
        return {p.name: {"unsupported": str(exc)} for p in problems}
    common = {"steps": run.steps, "wall_s": run.wall_s,
              "t_end_s": float(run.columns["t_s"][-1])}
    out = {}
    for p in problems:
        try:
            value = p.measure(run.columns)
        except BenchmarkError as exc:
            out[p.name] = {"failed": str(exc), **common}
            continue
        out[p.name] = {"value": value, "error": p.error(value), **common}
    return out


def _shared_run(p) -> tuple:
    """What makes two problems' runs the same run."""
    return (p.cfg, p.model, p.t_end_s, p.sample_dt_s, tuple(sorted(p.steps.items())),
            p.rtols)


def floor_task(problem) -> dict:
    """The problem's method floor and its reference by the second closed form
    (:meth:`analytic.benchmarks.Problem.method_floor`, ``crosscheck_value``)."""
    return {"floor": problem.method_floor(), "crosscheck": problem.crosscheck_value()}


# ================================================================== plan
def _rounding_floor(engine) -> float:
    from amaps_mj.engines.base import FLOAT64_ROUNDING_FLOOR

    plan = engine.validation
    return (plan.rounding_floor if plan is not None else FLOAT64_ROUNDING_FLOOR).value


def ladders(engine, problem, quick: bool) -> list[dict]:
    """The engine's ladders on the problem, from its declared facts: its error-controlled
    integrator (``Engine.adaptive``: a tolerance ladder, nominal order 1 in the tolerance)
    and each validation-plan integrator with steps of its order;
    ``quick``: the two finest rungs, and one integrator per nominal order."""
    out = []
    adaptive = getattr(engine, "adaptive", None)
    if adaptive is not None:
        values = problem.rtols[-2:] if quick else problem.rtols
        select = dict(adaptive.select)
        label = "/".join([*select.values(), adaptive.tolerance_option])
        out.append({"label": label, "kind": "tolerance", "order": 1,
                    "option": adaptive.tolerance_option, "values": list(values),
                    "fixed": select})
    plan = engine.validation
    if plan is not None:
        seen = set()
        budget = RUN_BUDGET_S["quick" if quick else "full"]
        for integ, order in plan.integrators:
            steps = problem.steps.get(order)
            if not steps or (quick and order in seen):
                continue
            seen.add(order)
            values = steps[-2:] if quick else steps
            cost = {v: problem.t_end_s / v * C_STEP_S * plan.cost_factor for v in values}
            kept = [v for v in values if cost[v] <= budget]
            out.append({"label": integ, "kind": "step", "order": order,
                        "option": plan.step_option,
                        "values": kept, "fixed": {plan.integrator_option: integ},
                        "over_budget": {repr(v): cost[v] for v in values if v not in kept}})
    return out


def default_run_cost_s(engine, problem) -> float:
    """Estimated wall time of the engine's default run on the problem, s: a fixed-step
    engine at the finest step of the problem's highest-order ladder (the default steps lie
    near it: Omega dt 0.01 to 0.05 rad) at its cost factor; an adaptive one at no cost."""
    plan = engine.validation
    if plan is None or not problem.steps:
        return 0.0
    finest = problem.steps[max(problem.steps)][-1]
    return problem.t_end_s / finest * C_STEP_S * plan.cost_factor


def _sample_for(problem, kind: str, value: float) -> float:
    """The sampling interval of a run: the problem's for a tolerance ladder, a whole number
    of fixed steps near it for a step ladder."""
    if kind == "tolerance":
        return problem.sample_dt_s
    every = max(1, round(problem.sample_dt_s / value))
    return every * value


def plan(quick: bool, engines: list[str] | None = None):
    """(problems, engine names, tasks, run_of) of a run: one task per engine, rung and group of
    problems that share their run (:func:`_shared_run`), keyed by the group's first
    problem (``run_of`` maps each problem to that key's problem)."""
    from amaps_mj.engines import available_engines, registry
    from analytic import benchmarks as bm

    problems = bm.problems(quick)
    names = list(engines) if engines else (
        [e for e in QUICK_ENGINES if e in available_engines()] if quick
        else available_engines())
    groups: dict = {}
    for p in problems:
        groups.setdefault(_shared_run(p), []).append(p)
    tasks = []
    for p in problems:
        tasks.append(Task(f"floor/{p.name}", floor_task, {"problem": p}, 0.5))
    for group in groups.values():
        p = group[0]
        for name in names:
            eng = registry[name]
            if p.model not in eng.models:
                continue
            default_cost = default_run_cost_s(eng, p)
            if default_cost <= RUN_BUDGET_S["quick" if quick else "full"]:
                tasks.append(Task(f"run/{p.name}/{name}/default", measure_task,
                                  {"problems": group, "engine": name, "options": {},
                                   "sample_dt_s": p.sample_dt_s}, default_cost))
            for lad in ladders(eng, p, quick):
                for v in lad["values"]:
                    opts = {**lad["fixed"], lad["option"]: v}
                    cost = (p.t_end_s * 2e-4 if lad["kind"] == "tolerance"
                            else p.t_end_s / v * 2e-5)
                    tasks.append(Task(f"run/{p.name}/{name}/{lad['label']}/{v!r}",
                                      measure_task,
                                      {"problems": group, "engine": name, "options": opts,
                                       "sample_dt_s": _sample_for(p, lad["kind"], v)},
                                      cost))
    run_of = {q.name: g[0].name for g in groups.values() for q in g}
    return problems, names, tasks, run_of


# ================================================================== derive
def classify(errors: list[float], values: list[float], order: int, floor: float,
             tolerance: float) -> dict:
    """The regime of one ladder (module docstring): its measured orders, the finest error
    normalized by the tolerance, and ``regime`` truncation / floor / disagrees."""
    orders = []
    for i in range(len(errors) - 1):
        e0, e1, v0, v1 = errors[i], errors[i + 1], values[i], values[i + 1]
        if e0 > 0 and e1 > 0:
            orders.append(math.log(e0 / e1) / math.log(v0 / v1))
        else:
            orders.append(None)
    finest = errors[-1]
    if orders and orders[-1] is not None and orders[-1] >= order - ORDER_SLACK:
        regime = "truncation"
    elif finest <= FLOOR_FACTOR * floor:
        regime = "floor"
    else:
        regime = "disagrees"
    return {"orders": orders, "finest_error": finest, "normalized": finest / tolerance,
            "within_tolerance": finest <= tolerance, "regime": regime}


def derive(res: dict) -> dict:
    """Per problem and engine: the default run, each ladder's rows and regime, the reason
    of a problem an engine cannot run; the findings (ladders that disagree)."""
    from amaps_mj.engines import registry

    runs = res["runs"]
    out: dict = {"problems": {}, "findings": [], "sign_errors": [], "counts": {},
                 "crosschecks": {}}
    # Ladders by regime; "unsupported" counts engine-problem pairs and the ladders an
    # engine refused (fewer than two rungs it accepts).
    counts = {"truncation": 0, "floor": 0, "disagrees": 0, "unsupported": 0, "not run": 0}
    for p in res["problems"]:
        name = p["name"]
        method_floor = runs[f"floor/{name}"]["floor"]
        cross = runs[f"floor/{name}"]["crosscheck"]
        out["crosschecks"][name] = {
            "value": cross, "difference": None if cross is None else
            abs(cross - p["reference"]) / max(abs(p["reference"]), 1e-300)}
        gain = p["rounding_gain"]
        per_engine = {}
        for eng_name in res["engines"]:
            eng = registry[eng_name]
            if p["model"] not in eng.models:
                per_engine[eng_name] = {"unsupported": (
                    f"the {eng_name} engine has no model {p['model']!r} (its models: "
                    f"{', '.join(eng.models)})")}
                counts["unsupported"] += 1
                continue
            key = p["run_of"]
            default_key = f"run/{key}/{eng_name}/default"
            default = (runs[default_key][name] if default_key in runs else
                       {"not_run": "the default run is over the run budget at the engine's "
                                   "cost"})
            if "unsupported" in default:
                per_engine[eng_name] = {"unsupported": default["unsupported"]}
                counts["unsupported"] += 1
                continue
            rounding = _rounding_floor(eng) * gain
            floors = {"rounding": rounding, "method": method_floor}
            entry = {"default": default, "ladders": [], "floors": floors,
                     "default_normalized": (default["error"] / p["tolerance"]
                                            if "error" in default else None)}
            for lad in p["ladders"][eng_name]:
                rows = [{"rung": v, **runs[f"run/{key}/{eng_name}/{lad['label']}/{v!r}"][name]}
                        for v in lad["values"]]
                refused = [r for r in rows if "unsupported" in r]
                rows = [r for r in rows if "unsupported" not in r]
                errors = [r.get("error") for r in rows]
                over = lad.get("over_budget", {})
                if len(rows) < 2 and not refused and over:
                    cls = {"regime": "not run", "orders": [], "finest_error": None,
                           "normalized": None, "within_tolerance": False,
                           "reason": (f"{len(over)} of its rungs would take "
                                      f"{fmt(min(over.values()), 2)} s or more a run at "
                                      f"the engine's cost (budget "
                                      f"{fmt(RUN_BUDGET_S[res['mode']], 3)} s)")}
                elif len(rows) < 2:
                    cls = {"regime": "unsupported", "orders": [], "finest_error": None,
                           "normalized": None, "within_tolerance": False,
                           "reason": refused[0]["unsupported"] if refused else "no rung"}
                elif any(e is None for e in errors):
                    cls = {"regime": "disagrees", "orders": [], "finest_error": None,
                           "normalized": None, "within_tolerance": False,
                           "failed": next(r.get("failed", "")
                                          for r in rows if r.get("error") is None)}
                else:
                    floor = max(rounding, method_floor or 0.0)
                    cls = classify(errors, lad["values"], lad["order"], floor,
                                   p["tolerance"])
                    cls["floor_kind"] = ("rounding" if rounding >= (method_floor or 0.0)
                                         else "method")
                counts[cls["regime"]] += 1
                if cls["regime"] == "disagrees":
                    out["findings"].append({"problem": name, "engine": eng_name,
                                            "ladder": lad["label"], **cls})
                entry["ladders"].append({**lad, "rows": rows, **cls,
                                         "refused": [r["rung"] for r in refused]})
                if p["sign_matters"]:
                    out["sign_errors"] += [
                        {"problem": name, "engine": eng_name, "ladder": lad["label"],
                         "rung": r["rung"], "value": r["value"]}
                        for r in rows if r.get("value") is not None
                        and (r["value"] > 0) != (p["reference"] > 0)]
            per_engine[eng_name] = entry
        out["problems"][name] = per_engine
    out["counts"] = counts
    growth = [p for p in res["problems"] if p["family"] == "energy-sink growth"]
    if growth:
        name = growth[0]["name"]
        out["digits"] = _digits(out["problems"][name], name, runs[f"floor/{name}"]["floor"])
    return out


def _digits(per_engine: dict, name: str, floor: float) -> dict:
    """Digits of the growth rate each engine holds at each rung: -log10 of the relative
    error, or of the method floor where the error lies below it (the measurement
    determines no more digits than its floor allows)."""
    table = {"problem": name, "floor": floor, "floor_digits": -math.log10(floor),
             "rows": []}
    for eng_name, entry in per_engine.items():
        for lad in entry.get("ladders", []):
            for r in lad["rows"]:
                e = r.get("error")
                limited = e is not None and e <= floor
                table["rows"].append({
                    "engine": eng_name, "ladder": lad["label"], "rung": r["rung"],
                    "error": e, "limited_by_floor": limited,
                    "digits": None if not e else -math.log10(max(e, floor))})
    return table


# ================================================================== compute
def compute(quick: bool = False, workers: int | None = None, progress: bool = True,
            console=None, engines: list[str] | None = None) -> dict:
    """Run every engine over every problem and return the results dict."""
    from amaps_mj.engines import registry
    from amaps_mj.reports.common import default_workers

    problems, names, tasks, run_of = plan(quick, engines)
    with Timer() as tm:
        runs = run_tasks(tasks, workers, progress, "benchmarks", console)
    res = {"report": "benchmarks", "mode": "quick" if quick else "full",
           "command": command_line(),
           "date": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
           "wall_s": tm.s, "workers": default_workers() if workers is None else workers,
           "versions": versions(), "engines": names,
           "settings": {"order_slack": ORDER_SLACK, "floor_factor": FLOOR_FACTOR},
           "problems": [{
               "name": p.name, "family": p.family, "description": p.description,
               "model": p.model, "quantity": p.quantity, "reference": p.reference,
               "reference_source": p.reference_source, "tolerance": p.tolerance,
               "tolerance_reason": p.tolerance_reason, "absolute": p.absolute,
               "t_end_s": p.t_end_s, "sample_dt_s": p.sample_dt_s,
               "floor_source": p.floor_source, "sign_matters": p.sign_matters,
               "rounding_gain": p.rounding_gain,
               "run_of": run_of[p.name],
               "crosscheck_source": p.crosscheck_source,
               "ladders": {n: ladders(registry[n], p, quick) for n in names
                           if p.model in registry[n].models}}
               for p in problems],
           "runs": runs}
    res["derived"] = derive(res)
    return res


# ================================================================== render
def _cell(entry: dict) -> str:
    if "unsupported" in entry:
        return "n/a"
    if entry["default_normalized"] is None:
        return "not run" if "not_run" in entry["default"] else "failed"
    regimes = "/".join(sorted({lad["regime"] for lad in entry["ladders"]})) or "-"
    return f"{fmt(entry['default_normalized'], 2)} ({regimes})"


def render(res: dict) -> str:
    """The report's Markdown, from the results dict only (every number a JSON value)."""
    der = res["derived"]
    engines = res["engines"]
    c = der["counts"]
    lines = [
        "# Benchmarks: every engine over closed-form problems",
        "",
        "Each problem (docs/model.md §17) is a configuration and initial state, a quantity "
        "measured from a run, its closed-form value and a tolerance with its reason. "
        "Every available engine runs every problem its declared models allow, at its own "
        "defaults and down ladders of steps (or tolerances). Errors are printed divided "
        "by the problem's tolerance (1 = at tolerance). A ladder is *truncation* when its "
        "error falls at the integrator's order, *floor* when it stalls within a factor "
        f"{fmt(res['settings']['floor_factor'], 3)} of the engine's rounding or the "
        "measurement's own floor, and *disagrees* otherwise.",
        "",
        *provenance_lines(res, "amaps-mj benchmarks --out reports/benchmarks --force"),
        "",
        f"Ladders: {fmt(c['truncation'], 3)} converge at their order (truncation), "
        f"{fmt(c['floor'], 3)} reach a floor, {fmt(c['disagrees'], 3)} disagree with the "
        f"closed form; {fmt(c['unsupported'], 3)} engine-problem pairs or ladders lie outside "
        f"what the engine supports, {fmt(c['not run'], 3)} ladders were not run (over the "
        "run budget at the engine's cost).",
        "",
        "## Error at each engine's defaults / tolerance (regimes of its ladders)",
        "",
    ]
    rows = []
    for p in res["problems"]:
        per = der["problems"][p["name"]]
        rows.append([p["name"], fmt(p["tolerance"], 2)]
                    + [_cell(per[e]) for e in engines])
    lines += [md_table(["problem", "tolerance", *engines], rows), ""]
    unsupported = [(p["name"], e, der["problems"][p["name"]][e]["unsupported"])
                   for p in res["problems"] for e in engines
                   if "unsupported" in der["problems"][p["name"]][e]]
    unsupported += [(p["name"], f"{e} {lad['label']}", lad["reason"])
                    for p in res["problems"] for e in engines
                    for lad in der["problems"][p["name"]][e].get("ladders", [])
                    if lad["regime"] in ("unsupported", "not run")]
    if unsupported:
        lines += ["Outside what the engine supports (its own reason):", ""]
        lines += [f"- {p} on {e}: {why}" for p, e, why in unsupported]
        lines.append("")
    lines += ["## Findings", ""]
    if der["findings"]:
        for f in der["findings"]:
            why = f.get("failed") or (f"finest error {fmt(f['finest_error'], 3)}, "
                                      f"measured orders "
                                      f"{', '.join(fmt(o, 3) for o in f['orders'])}")
            lines.append(f"- **{f['problem']}** on {f['engine']} ({f['ladder']}): the error "
                         f"does not fall at the integrator's order and stays above every "
                         f"floor ({why}).")
    else:
        lines.append("Every ladder converges to its closed form at its order or reaches a "
                     "floor: no engine disagrees with a closed form.")
    lines.append("")
    if der["sign_errors"]:
        lines += ["Wrong sign (the run decays where the closed form grows, or the reverse: "
                  "a qualitatively wrong answer even where the ladder converges):", ""]
        lines += [f"- {e['problem']} on {e['engine']} {e['ladder']} at "
                  f"{fmt(e['rung'], 3)}: {fmt(e['value'], 6)}" for e in der["sign_errors"]]
        lines.append("")
    if "digits" in der:
        dg = der["digits"]
        lines += [f"## Digits of the growth rate ({dg['problem']})", "",
                  "-log10 of the relative error of the fitted rate against Re(lambda), at "
                  "each rung of each ladder; an error below the method floor "
                  f"({fmt(dg['floor'], 2)}, {fmt(dg['floor_digits'], 2)} digits) counts as "
                  "the floor's digits (the measurement determines no more).", ""]
        lines.append(md_table(["engine", "ladder", "step s or rtol", "relative error",
                               "digits", "limited by"],
                              [[r["engine"], r["ladder"], fmt(r["rung"], 3),
                                fmt(r["error"], 3), fmt(r["digits"], 3),
                                "method floor" if r["limited_by_floor"] else "the step"]
                               for r in dg["rows"]]))
        lines.append("")
    lines += ["## Problems", ""]
    for p in res["problems"]:
        per = der["problems"][p["name"]]
        cross = der["crosschecks"][p["name"]]
        floor = res["runs"][f"floor/{p['name']}"]["floor"]
        lines += [f"### {p['name']}", "",
                  f"{p['description']}. Quantity: {p['quantity']}; reference "
                  f"{fmt(p['reference'], 12)} from {p['reference_source']}.", ""]
        if cross["value"] is not None:
            lines += [f"Second closed form ({p['crosscheck_source']}): "
                      f"{fmt(cross['value'], 12)}, relative difference "
                      f"{fmt(cross['difference'], 2)}.", ""]
        lines += [f"Tolerance {fmt(p['tolerance'], 2)}: {p['tolerance_reason']}. Run "
                  f"{fmt(p['t_end_s'], 6)} s, sampled every {fmt(p['sample_dt_s'], 4)} s. "
                  f"Method floor {fmt(floor, 2)}: {p['floor_source']}.", ""]
        rows = []
        for e in engines:
            entry = per[e]
            if "unsupported" in entry:
                continue
            d = entry["default"]
            rows.append([e, "default", "-", fmt(d.get("value"), 12),
                         fmt(d.get("error"), 3), "-", "-"])
            for lad in entry["ladders"]:
                for i, r in enumerate(lad["rows"]):
                    o = lad["orders"][i - 1] if i > 0 and lad["orders"] else None
                    rows.append([e, lad["label"], fmt(r["rung"], 3), fmt(r.get("value"), 12),
                                 fmt(r.get("error"), 3), fmt(o, 3),
                                 lad["regime"] if i == len(lad["rows"]) - 1 else ""])
        if rows:
            lines.append(md_table(["engine", "ladder", "step s or rtol", "measured",
                                   "error", "order", "regime"], rows))
            lines.append("")
    lines += ["## Figures", ""]
    for fam in sorted({p["family"] for p in res["problems"]}):
        lines.append(f"![{fam}]({_figure_name(fam)})")
    lines.append("")
    return "\n".join(lines)


def _figure_name(family: str) -> str:
    return family.replace(" ", "_").replace("-", "_") + ".png"


def figures(res: dict, out_dir: Path) -> list[str]:
    """One figure per problem family: error against the steps taken (the work) per engine
    ladder, so that fixed-step and adaptive engines share one axis, with the tolerance and
    the method floor."""
    plt = pyplot()
    der = res["derived"]
    names = []
    for fam in sorted({p["family"] for p in res["problems"]}):
        probs = [p for p in res["problems"] if p["family"] == fam]
        ncols = min(3, len(probs))
        nrows = math.ceil(len(probs) / ncols)
        fig, axes = plt.subplots(nrows, ncols, figsize=(4.4 * ncols, 3.6 * nrows),
                                 squeeze=False)
        for ax in axes.flat[len(probs):]:
            ax.set_visible(False)
        for ax, p in zip(axes.flat, probs, strict=False):
            markers = itertools.cycle("osD^vP*X")
            for e, entry in der["problems"][p["name"]].items():
                for lad in entry.get("ladders", []):
                    pts = [(r["steps"], r["error"]) for r in lad["rows"] if r.get("error")]
                    if pts:
                        ax.loglog(*zip(*pts, strict=True), next(markers) + "-", ms=4,
                                  label=f"{e} {lad['label']}")
            floor = res["runs"][f"floor/{p['name']}"]["floor"]
            ax.axhline(p["tolerance"], color="k", ls="--", lw=0.8, label="tolerance")
            if floor:
                ax.axhline(floor, color="0.5", ls=":", lw=0.8, label="method floor")
            roundings = sorted({entry["floors"]["rounding"]
                                for entry in der["problems"][p["name"]].values()
                                if "floors" in entry})
            for r in roundings:
                ax.axhline(r, color="0.3", ls="-.", lw=0.8,
                           label=f"rounding x gain ({fmt(r, 2)})")
            ax.set_title(p["name"], fontsize=9)
            ax.set_xlabel("steps taken (work)")
            ax.set_ylabel("error" + (" (rad)" if p["absolute"] else " (relative)"))
            ax.legend(fontsize=6)
        name = _figure_name(fam)
        savefig(fig, out_dir / name)
        names.append(name)
    return names


def write_report(res: dict, out_dir: Path) -> dict:
    return write_report_files(res, out_dir, figures, render)


def key_results(res: dict) -> dict:
    der = res["derived"]
    return {"counts": der["counts"], "findings": len(der["findings"]),
            "sign_errors": len(der["sign_errors"])}


def failures(res: dict) -> list[str]:
    """The ladders that disagree with their closed form, or ``nothing compared`` when no
    ladder reached a verdict (every engine refused every problem): the command exits 1 on
    any."""
    der = res["derived"]
    c = der["counts"]
    if c["truncation"] + c["floor"] + c["disagrees"] == 0:
        return ["nothing compared (no engine ran a ladder on any problem)"]
    return [f"{f['problem']}/{f['engine']}/{f['ladder']}" for f in der["findings"]]


__all__ = ["classify", "compute", "derive", "failures", "key_results", "ladders",
           "measure_task", "plan", "render", "write_report"]

"""``amaps-mj validate --baseline FILE``: every metric of a validation held against a
committed one (``reports/validation/results.json``), each class with its tolerance and
the reason for it (:data:`TOLERANCES`).

Both results are re-derived from their runs (:func:`amaps_mj.reports.validate.derive`),
so a baseline written before the engines were named (its runs are the C engine's) or by
another version of this module compares on the same definitions. A metric is compared
only where both results have it, and a comparison that cannot compare fails
(:func:`cannot_compare`, exit 1 in the CLI):

* every metric of an engine in both results must have its partner, except the metrics a
  quick run is known to leave out: against a full result, those of steps outside the
  engine's quick grid (:func:`amaps_mj.reports.validate.grid`; the quick grid is the
  finest part of the full grid, so each of the quick run's metrics has a partner). A
  baseline from another grid, or whose step values were changed, shares no run and fails;
* an error or order that is not a finite number (NaN or infinity; ``null`` in a
  results.json, as :func:`amaps_mj.reports.common.clean_json` writes NaN) cannot move
  beyond a tolerance, so it fails rather than pass unseen;
* no metric compared at all fails.

An engine absent from either side is listed as not compared (``--engine`` restricts a
run); a baseline sharing no engine with the run compares nothing and fails.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from analytic.errors import AmapsError

TOLERANCES = {
    "error": {
        "rel": 0.10,
        "reason": "an error above the floor (floor_factor times the rounding floor or the "
                  "reference's own error) is the method's truncation error at that step, "
                  "fixed by the algorithm: rounding moves it by floor / error, under 10 % "
                  "there; a change beyond 10 % means the engine integrates differently. "
                  "Errors at the floor are rounding and not compared. A larger error is a "
                  "regression, a smaller one is reported as moved."},
    "order": {
        "abs": 0.2,
        "reason": "a measured order of an assessed step pair (both errors above the floor) "
                  "moves by under 0.05 with rounding (floor_factor 10); 0.2 is half the "
                  "smallest accepted band's margin (first_order: 0.1 below 1, 0.3 above), "
                  "so a move beyond it changes what the check measures: a regression."},
    "check": {
        "reason": "a check that passed in the baseline and fails now is a regression (the "
                  "run fails on it too); a check failing in both is reported, not a "
                  "regression."},
    "digest": {
        "reason": "informational: the sampled states' bytes change with the compiler, the "
                  "CPU's instruction set and the library's summation order; only the "
                  "error metrics say whether a change matters."},
    "wall": {
        "reason": "informational, not a regression: wall times depend on the machine and "
                  "its load (the ratio to the baseline is reported)."},
}


class BaselineError(AmapsError):
    """A baseline that cannot be read or is not a validate result (one line)."""


def load(path: Path) -> dict:
    """The baseline results, checked: readable, JSON, a validate result with runs."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise BaselineError(f"--baseline {path}: cannot read it ({exc.strerror or exc})") \
            from None
    except UnicodeDecodeError as exc:
        raise BaselineError(f"--baseline {path}: not UTF-8 text (byte {exc.start}: "
                            f"{exc.reason}); a results.json of amaps-mj validate is UTF-8 "
                            "JSON") from None
    try:
        res = json.loads(text)
    except ValueError as exc:
        raise BaselineError(f"--baseline {path}: not JSON ({exc})") from None
    if not (isinstance(res, dict) and res.get("report") == "validate"
            and isinstance(res.get("runs"), dict) and "reference_floor" in res["runs"]
            and isinstance(res.get("thresholds"), dict)):
        raise BaselineError(f"--baseline {path}: not the results.json of amaps-mj validate "
                            "(needs report 'validate', runs with reference_floor, and "
                            "thresholds)")
    _nan_for_null(res)
    try:
        _metrics(res)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise BaselineError(f"--baseline {path}: a validate result with missing or malformed "
                            f"entries ({type(exc).__name__}: {exc})") from None
    return res


def _nan_for_null(res: dict) -> None:
    """Each run's null errors back to NaN, in place (a results.json records NaN as null,
    :func:`amaps_mj.reports.common.clean_json`), so they are compared as non-finite."""
    for row in res["runs"].values():
        if not isinstance(row, dict):
            continue
        errs = row.get("errors", row)
        if isinstance(errs, dict):
            for k, v in errs.items():
                if v is None and k != "engine":
                    errs[k] = math.nan


def _number(v) -> float:
    """An error or order as a float; ``None`` (how a results.json records NaN) is NaN."""
    return math.nan if v is None else float(v)


def _metrics(res: dict) -> dict[str, tuple]:
    """metric name -> (class, value, floor, steps): every error, order, check, digest and
    wall time of a validate result, re-derived from its runs. ``steps`` is (engine,
    kind, integrator, the steps the metric depends on; None for a check of no one step). An order is
    every step pair's, None where it is not assessed (an error at the floor)."""
    from amaps_mj.reports import validate as va

    d = va.derive(res)
    out: dict[str, tuple] = {}
    fac = res["thresholds"]["floor_factor"]["value"]
    for key, row in res["runs"].items():
        parts = va.run_key(key).split("/")
        if len(parts) != 4 or parts[1] not in ("rigid", "damped"):
            continue
        kind = parts[1]
        dt = float(row["dt_s"])
        name = "/".join(parts[:3]) + f"/{dt:g}"
        steps = (parts[0], kind, parts[2], (dt,))
        keys = va.RIGID_KEYS if kind == "rigid" else va.DAMPED_KEYS
        for k in keys:
            out[f"{name}/{k}"] = ("error", _number(va._err(row, k)),
                                  fac * va.error_floor(res, kind, k, parts[0], parts[2]),
                                  steps)
        out[f"{name}/digest"] = ("digest", row["state_digest"], None, steps)
        out[f"{name}/wall_s"] = ("wall", float(row["wall_s"]), None, steps)
    for eng, e in d["engines"].items():
        for okey, o in e["orders"].items():
            kind, integ, k = okey.split("/")
            for p in o["pairs"]:
                out[f"{eng}/{kind}/{integ}/order/{k}/{p['dt'][0]:g}-{p['dt'][1]:g}"] = (
                    "order", _number(p["order"]) if p["assessed"] else None, None,
                    (eng, kind, integ, tuple(float(x) for x in p["dt"])))
    for c in d["checks"]:
        out[f"{c['id']}/check"] = ("check", c["result"], None, _check_steps(c["id"]))
    return out


def _check_steps(cid: str):
    """The steps a check depends on: a check of one run ends in its step
    (``mujoco/rigid/RK4/phase_bound/0.1``); an order or agreement check has none (its
    finest pair, which a quick run shares)."""
    parts = cid.split("/")
    try:
        return (parts[0], parts[1], parts[2], (float(parts[4]),)) if len(parts) == 5 \
            else None
    except ValueError:
        return None


COUNTED = ("error", "order", "check", "digest")
"""The classes counted as metrics (wall times are informational, one per run)."""


def _left_out_by_quick(steps, side: dict, other: dict) -> bool:
    """Whether a metric of ``side`` (full) depends on a step the quick ``other`` does
    not run: a step outside the engine's quick grid (:func:`validate.grid`)."""
    from amaps_mj.reports import validate as va

    if steps is None or side.get("mode") != "full" or other.get("mode") != "quick":
        return False
    eng, kind, integ, dts = steps
    try:
        order = dict(va.integrators(side, eng))[integ]
        quick = va.grid(True, eng)[f"{kind}_steps"][4 if order >= 4 else 1]
    except (AmapsError, KeyError, TypeError, ValueError):
        return False  # an engine or integrator this version does not know: no grid
    return any(dt not in quick for dt in dts)


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def compare(current: dict, baseline: dict) -> dict:
    """Every metric of ``current`` against ``baseline`` (:data:`TOLERANCES`).

    Returns moved (beyond tolerance, each with ``regression``), regressions (their
    names), the counts (``counts``: metrics of each side, paired, compared, at the floor,
    digests, left out by a quick run, in one result's engines only), the unmatched
    metrics of each side, the non-finite ones, the median wall-time ratio, the engines
    compared / not compared, and ``cannot_compare``: why the comparison cannot stand
    (empty when it can; :func:`cannot_compare`)."""
    now, base = _metrics(current), _metrics(baseline)

    def engines(m):
        return {k.split("/")[0] for k in m}

    common = engines(now) & engines(base)
    sides = {"run": (now, base, current, baseline), "baseline": (base, now, baseline, current)}
    counts = {"run": 0, "baseline": 0, "paired": 0, "compared": 0, "at_floor": 0,
              "not_assessed": 0, "digests": 0, "left_out_by_quick": 0, "other_engines": 0}
    unmatched: dict[str, list[str]] = {"run": [], "baseline": []}
    for label, (mine, theirs, res, other) in sides.items():
        for name, (cls, _, _, steps) in mine.items():
            if cls not in COUNTED:
                continue
            counts[label] += 1
            if name in theirs:
                continue
            if name.split("/")[0] not in common:
                counts["other_engines"] += 1
            elif _left_out_by_quick(steps, res, other):
                counts["left_out_by_quick"] += 1
            else:
                unmatched[label].append(name)
    moved, digests, walls, non_finite = [], {"same": 0, "changed": 0}, [], []
    for name in sorted(now.keys() & base.keys()):
        cls, a, floor, _ = now[name]
        _, b, _, _ = base[name]
        if cls in COUNTED:
            counts["paired"] += 1
        if cls == "error":
            bad = [w for w, v in (("run", a), ("baseline", b)) if not _finite(v)]
            if bad:
                non_finite.append({"metric": name, "class": cls, "in": bad, "now": a,
                                   "baseline": b})
                continue
            if max(a, b) < floor:
                counts["at_floor"] += 1
                continue  # both at the floor: rounding
            counts["compared"] += 1
            rel = abs(a - b) / b if b > 0 else math.inf
            if rel > TOLERANCES["error"]["rel"]:
                moved.append({"metric": name, "class": cls, "now": a, "baseline": b,
                              "change": f"{100 * (a - b) / b:+.1f} %" if b > 0 else "from 0",
                              "regression": a > b})
        elif cls == "order":
            if a is None or b is None:
                counts["not_assessed"] += 1  # an error at the floor in one result or both
                if (a is None) != (b is None):
                    moved.append({"metric": name, "class": cls, "now": a, "baseline": b,
                                  "change": "no longer assessed (an error at the floor)"
                                  if a is None else "now assessed", "regression": False})
                continue
            bad = [w for w, v in (("run", a), ("baseline", b)) if not _finite(v)]
            if bad:
                non_finite.append({"metric": name, "class": cls, "in": bad, "now": a,
                                   "baseline": b})
                continue
            counts["compared"] += 1
            if abs(a - b) > TOLERANCES["order"]["abs"]:
                moved.append({"metric": name, "class": cls, "now": a, "baseline": b,
                              "change": f"{a - b:+.3f}", "regression": True})
        elif cls == "check":
            counts["compared"] += 1
            if a != b and "FAIL" in (a, b):
                moved.append({"metric": name, "class": cls, "now": a, "baseline": b,
                              "change": f"{b} -> {a}", "regression": a == "FAIL"})
        elif cls == "digest":
            counts["digests"] += 1
            digests["same" if a == b else "changed"] += 1
        elif cls == "wall" and b > 0:
            walls.append(a / b)
    walls.sort()
    out = {"compared": counts["compared"], "counts": counts, "moved": moved,
           "regressions": [m["metric"] for m in moved if m["regression"]],
           "digests": digests, "unmatched": unmatched, "non_finite": non_finite,
           "wall_ratio_median": walls[len(walls) // 2] if walls else None,
           "engines_compared": sorted(common),
           "engines_not_compared": sorted(engines(now) ^ engines(base)),
           "only_now": len(now.keys() - base.keys()),
           "only_baseline": len(base.keys() - now.keys()),
           "tolerances": TOLERANCES}
    out["cannot_compare"] = cannot_compare(out)
    return out


def cannot_compare(cmp: dict) -> list[str]:
    """Why a comparison cannot stand (one phrase each, with the counts; empty when it
    can): metrics of an engine in both results without a partner (beyond those a quick
    run is known to leave out), errors or orders that are not finite, or nothing
    compared."""
    c, why = cmp["counts"], []
    for label, other in (("run", "baseline"), ("baseline", "run")):
        n = len(cmp["unmatched"][label])
        if n:
            why.append(f"{n} of the {c[label]} metrics of the {label} have no partner in "
                       f"the {other} (e.g. {cmp['unmatched'][label][0]})")
    if cmp["non_finite"]:
        first = cmp["non_finite"][0]
        why.append(f"{len(cmp['non_finite'])} error(s) or order(s) are not finite numbers "
                   f"(e.g. {first['metric']} in the {' and the '.join(first['in'])})")
    if c["compared"] == 0:
        why.append("no metric was compared")
    return why


def lines(cmp: dict, path: Path) -> list[str]:
    """Human lines: the totals, then each metric that moved beyond tolerance, then why
    the comparison cannot stand (if it cannot)."""
    n = len(cmp["regressions"])
    wr = cmp["wall_ratio_median"]
    c = cmp["counts"]
    out = [f"baseline {path}: {c['compared']} metrics compared of {c['run']} in the run and "
           f"{c['baseline']} in the baseline ({c['paired']} paired: {c['at_floor']} errors "
           f"at the floor, {c['not_assessed']} orders not assessed, {c['digests']} digests; "
           f"engines {', '.join(cmp['engines_compared']) or 'none'}), "
           f"{len(cmp['moved'])} moved beyond tolerance, {n} regression(s); digests "
           f"{cmp['digests']['same']} same, {cmp['digests']['changed']} changed; wall time "
           f"{'-' if wr is None else f'{wr:.2f}'} x baseline (median, informational)"]
    if c["left_out_by_quick"]:
        out.append(f"  left out: {c['left_out_by_quick']} metrics of steps outside the "
                   "quick grid (a quick run against a full result)")
    if cmp["engines_not_compared"]:
        out.append(f"  not compared (in one result only): "
                   f"{', '.join(cmp['engines_not_compared'])} ({c['other_engines']} metrics)")
    for m in cmp["moved"]:
        def fmtv(v, cls=m["class"]):
            return str(v) if cls == "check" or v is None else f"{v:.4g}"
        out.append(f"  {'REGRESSION' if m['regression'] else 'moved'} {m['metric']}: "
                   f"{fmtv(m['baseline'])} -> {fmtv(m['now'])} ({m['change']})")
    for m in cmp["non_finite"][:10]:
        out.append(f"  NOT FINITE {m['metric']}: {m['baseline']} -> {m['now']}")
    for why in cmp["cannot_compare"]:
        out.append(f"  CANNOT COMPARE: {why}")
    return out

"""``amaps-mj validate --baseline FILE``: every metric of a validation held against a
committed one (``reports/validation/results.json``), each class with its tolerance and
the reason for it (:data:`TOLERANCES`).

Both results are re-derived from their runs (:func:`amaps_mj.reports.validate.derive`),
so a baseline written before the engines were named (its runs are the C engine's) or by
another version of this module compares on the same definitions. A metric is compared
only where both results have it: a quick run (the finest steps of the full grid, the
same windows) against a full baseline compares its subset; an engine absent from either
side is listed as not compared.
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
    except UnicodeDecodeError:
        raise BaselineError(f"--baseline {path}: not UTF-8 text (a validate results.json "
                            "is)") from None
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
    try:
        _metrics(res)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise BaselineError(f"--baseline {path}: a validate result with missing or malformed "
                            f"entries ({type(exc).__name__}: {exc})") from None
    return res


def _metrics(res: dict) -> dict[str, tuple]:
    """metric name -> (class, value, floor): every error, order, check, digest and wall
    time of a validate result, re-derived from its runs."""
    from amaps_mj.reports import validate as va

    d = va.derive(res)
    out: dict[str, tuple] = {}
    fac = res["thresholds"]["floor_factor"]["value"]
    for key, row in res["runs"].items():
        parts = va.run_key(key).split("/")
        if len(parts) != 4 or parts[1] not in ("rigid", "damped"):
            continue
        kind = parts[1]
        name = "/".join(parts[:3]) + f"/{float(row['dt_s']):g}"
        keys = va.RIGID_KEYS if kind == "rigid" else va.DAMPED_KEYS
        for k in keys:
            out[f"{name}/{k}"] = ("error", float(va._err(row, k)),
                                  fac * va.error_floor(res, kind, k, parts[0], parts[2]))
        out[f"{name}/digest"] = ("digest", row["state_digest"], None)
        out[f"{name}/wall_s"] = ("wall", float(row["wall_s"]), None)
    for eng, e in d["engines"].items():
        for okey, o in e["orders"].items():
            kind, integ, k = okey.split("/")
            for p in o["pairs"]:
                if p["assessed"]:
                    out[f"{eng}/{kind}/{integ}/order/{k}/{p['dt'][0]:g}-{p['dt'][1]:g}"] = (
                        "order", float(p["order"]), None)
    for c in d["checks"]:
        out[f"{c['id']}/check"] = ("check", c["result"], None)
    return out


def compare(current: dict, baseline: dict) -> dict:
    """Every metric of ``current`` against ``baseline`` (:data:`TOLERANCES`).

    Returns moved (beyond tolerance, each with ``regression``), regressions (their
    names), counts of compared metrics, changed digests, the median wall-time ratio and
    the engines compared / not compared."""
    now, base = _metrics(current), _metrics(baseline)
    moved, digests, walls = [], {"same": 0, "changed": 0}, []
    compared = 0
    for name in sorted(now.keys() & base.keys()):
        cls, a, floor = now[name]
        _, b, _ = base[name]
        if cls == "error":
            if max(a, b) < floor:
                continue  # both at the floor: rounding
            compared += 1
            rel = abs(a - b) / b if b > 0 else math.inf
            if rel > TOLERANCES["error"]["rel"]:
                moved.append({"metric": name, "class": cls, "now": a, "baseline": b,
                              "change": f"{100 * (a - b) / b:+.1f} %" if b > 0 else "from 0",
                              "regression": a > b})
        elif cls == "order":
            compared += 1
            if abs(a - b) > TOLERANCES["order"]["abs"]:
                moved.append({"metric": name, "class": cls, "now": a, "baseline": b,
                              "change": f"{a - b:+.3f}", "regression": True})
        elif cls == "check":
            compared += 1
            if a != b and "FAIL" in (a, b):
                moved.append({"metric": name, "class": cls, "now": a, "baseline": b,
                              "change": f"{b} -> {a}", "regression": a == "FAIL"})
        elif cls == "digest":
            digests["same" if a == b else "changed"] += 1
        elif cls == "wall" and b > 0:
            walls.append(a / b)
    walls.sort()

    def engines(m):
        return {k.split("/")[0] for k in m}

    return {"compared": compared, "moved": moved,
            "regressions": [m["metric"] for m in moved if m["regression"]],
            "digests": digests,
            "wall_ratio_median": walls[len(walls) // 2] if walls else None,
            "engines_compared": sorted(engines(now) & engines(base)),
            "engines_not_compared": sorted(engines(now) ^ engines(base)),
            "only_now": len(now.keys() - base.keys()),
            "only_baseline": len(base.keys() - now.keys()),
            "tolerances": TOLERANCES}


def lines(cmp: dict, path: Path) -> list[str]:
    """Human lines: the totals, then each metric that moved beyond tolerance."""
    n = len(cmp["regressions"])
    wr = cmp["wall_ratio_median"]
    out = [f"baseline {path}: {cmp['compared']} metrics compared "
           f"(engines {', '.join(cmp['engines_compared']) or 'none'}), "
           f"{len(cmp['moved'])} moved beyond tolerance, {n} regression(s); digests "
           f"{cmp['digests']['same']} same, {cmp['digests']['changed']} changed; wall time "
           f"{'-' if wr is None else f'{wr:.2f}'} x baseline (median, informational)"]
    if cmp["engines_not_compared"]:
        out.append(f"  not compared (in one result only): "
                   f"{', '.join(cmp['engines_not_compared'])}")
    for m in cmp["moved"]:
        fmtv = (lambda v: f"{v:.4g}") if m["class"] != "check" else str
        out.append(f"  {'REGRESSION' if m['regression'] else 'moved'} {m['metric']}: "
                   f"{fmtv(m['baseline'])} -> {fmtv(m['now'])} ({m['change']})")
    return out

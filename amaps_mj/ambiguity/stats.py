"""Statistics of a sweep: counts, P(+z) with its Wilson interval, run-by-run agreement.

P(+z) is plus_z / n with undecided runs counted as not +z (the package docstring);
intervals are 95 % Wilson score intervals.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import binomtest, norm  # at import: a summary after an interrupt is prompt

Z95 = 1.959963984540054
"""The 97.5 % quantile of the standard normal (two-sided 95 %)."""

SENSE_CODE = {"+z": 1, "-z": -1, None: 0}
"""The final sense as a number (maps and neighbour statistics)."""


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson (1927) score interval for a binomial proportion k/n (95 % by default),
    from scipy.stats.binomtest; (0, 1) when there is no run."""
    if n <= 0:
        return (0.0, 1.0)
    level = 2.0 * norm.cdf(z) - 1.0
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return (float(ci.low), float(ci.high))


def runs_needed_for(p_lower: float, z: float = Z95) -> int:
    """Smallest n with Wilson lower bound >= p_lower when all n runs succeed: n/(n+z^2)."""
    return math.ceil(z * z * p_lower / (1.0 - p_lower))


def summarize(records: list[dict]) -> dict:
    """Counts, P(+z) with its Wilson interval, crossing-time distribution."""
    n = len(records)
    plus = sum(r["sense"] == "+z" for r in records)
    minus = sum(r["sense"] == "-z" for r in records)
    und = n - plus - minus
    tsep = np.array([r["t_sep_s"] for r in records if r["t_sep_s"] is not None], float)
    tdec = np.array([r["t_decided_s"] for r in records if r["t_decided_s"] is not None], float)

    def pct(a):
        if not a.size:
            return None
        q = np.percentile(a, [0, 5, 25, 50, 75, 95, 100])
        return dict(zip(("min", "p5", "p25", "median", "p75", "p95", "max"),
                        (float(x) for x in q), strict=True))

    return {
        "n": n, "plus_z": plus, "minus_z": minus, "undecided": und,
        "p_plus": plus / n if n else None,
        "ci95": list(wilson_interval(plus, n)),
        "undecided_fraction": und / n if n else None,
        "p_plus_among_decided": plus / (plus + minus) if plus + minus else None,
        "ci95_among_decided": list(wilson_interval(plus, plus + minus)),
        "t_sep_median_s": float(np.median(tsep)) if tsep.size else None,
        "t_sep_s": pct(tsep),
        "no_crossing": int(n - tsep.size),
        "t_decided_s": pct(tdec),
        "run_wall_s_mean": float(np.mean([r["wall_s"] for r in records])) if n else None,
    }


def agreement(a: list[dict], b: list[dict]) -> dict:
    """Run-by-run comparison of two sweeps over the same initial conditions."""
    by_b = {r["i"]: r for r in b}
    pairs = [(r, by_b[r["i"]]) for r in a if r["i"] in by_b]
    both = [(x, y) for x, y in pairs if x["sense"] and y["sense"]]
    agree = sum(x["sense"] == y["sense"] for x, y in both)
    return {"pairs": len(pairs), "both_decided": len(both), "agree": agree,
            "agree_fraction": agree / len(both) if both else None,
            "agree_ci95": list(wilson_interval(agree, len(both))),
            "changed": len(both) - agree,
            "changed_fraction": (len(both) - agree) / len(both) if both else None}


def intervals_overlap(s1: dict, s2: dict) -> bool:
    (a, b), (c, d) = s1["ci95"], s2["ci95"]
    return a <= d and c <= b

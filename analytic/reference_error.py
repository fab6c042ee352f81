"""The analytic engine as a reference at its own error level.

A reference must be shown to be more accurate than what it checks. Its error is measured,
not assumed: the run at ``rtol`` is repeated at ``rtol / TIGHTER_FACTOR``, and for any
quantity q (a summary entry, a column at the shared samples)

    bound(q) = BOUND_FACTOR * |q(rtol) - q(rtol / TIGHTER_FACTOR)|

is the error bound of q in the ``rtol`` run. Reason for BOUND_FACTOR = 2: if the error
falls at least 2 times per decade of rtol, err(rtol) <= |difference| + err(rtol / 10) <=
|difference| + err(rtol) / 2, so err(rtol) <= 2 |difference|. Measured on 600 s of case K
(pinned bus; energy lost against MuJoCo RK4 at 1/8 of its default step, 208.9004548375 J,
itself converged to 1e-9 J): the error is 2.7e-6, 5.7e-8, 1.9e-8 and 2.7e-9 J at rtol
1e-12, 1e-13, 1e-14 and 1e-15, so it falls 3 to 47 times per decade, and the bound
(5.4e-6, 7.5e-8, 3.3e-8 J at 1e-12 .. 1e-14) lies above the error each time.

A check that holds something against the reference refuses a tolerance that is not above
the reference's bound of the quantity it compares (:func:`check_tolerance`): such a check
would measure the reference, not the thing checked.

Pure numpy/scipy on :mod:`analytic.integrate` (no MuJoCo).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from analytic.config import AmapsConfig
from analytic.errors import AmapsError
from analytic.run import Run

TIGHTER_FACTOR = 10.0
"""The tighter run's rtol is the reference's divided by this (one decade)."""
BOUND_FACTOR = 2.0
"""The error bound is this times the difference to the tighter run (module docstring:
the error falls at least 2 times per decade of rtol)."""


class ReferenceTooCoarse(AmapsError):
    """A check's tolerance is not above the reference's own error bound (one line)."""


@dataclass(frozen=True)
class ReferencePair:
    """The reference run and its tighter twin (same configuration, model, grid)."""

    run: Run
    """The reference, at ``rtol``."""
    tighter: Run
    """The same run at ``rtol / TIGHTER_FACTOR``."""
    rtol: float

    @property
    def tighter_rtol(self) -> float:
        return self.rtol / TIGHTER_FACTOR

    def bound(self, quantity: Callable[[Run], float]) -> float:
        """The error bound of ``quantity(run)`` (a float of a run) in the reference run."""
        return BOUND_FACTOR * abs(float(quantity(self.run)) - float(quantity(self.tighter)))

    def summary_bound(self, key: str) -> float:
        """The error bound of the summary entry ``key`` (e.g. ``T_end_J``) of the reference."""
        b = summary_bounds(self.run.summary(), self.tighter.summary(), (key,))[key]
        if b is None:
            raise ReferenceTooCoarse(f"the reference's summary entry {key!r} is not "
                                     "determined in both runs")
        return b

    def column_bound(self, key: str) -> float:
        """The error bound of column ``key`` (max over the samples) in the reference run."""
        a, b = self.run.columns[key], self.tighter.columns[key]
        ta, tb = self.run.columns["t_s"], self.tighter.columns["t_s"]
        if ta.shape != tb.shape or not np.array_equal(ta, tb):
            raise ReferenceTooCoarse("the reference and its tighter run do not share their "
                                     "sample times")
        return BOUND_FACTOR * float(np.max(np.abs(a - b)))


def summary_bounds(summary: Mapping, tighter: Mapping, keys) -> dict[str, float | None]:
    """The error bounds of the entries ``keys`` of a reference's summary, from the summary of
    its tighter run (None where an entry is not determined in both, e.g. no crossing)."""
    out: dict[str, float | None] = {}
    for k in keys:
        a, b = summary.get(k), tighter.get(k)
        out[k] = (None if a is None or b is None
                  else BOUND_FACTOR * abs(float(a) - float(b)))
    return out


def reference_pair(cfg: AmapsConfig, model: str = "full", *, t_end_s: float,
                   sample_dt_s: float | None = None, rtol: float | None = None,
                   keep: bool = True) -> ReferencePair:
    """The analytic run of ``model`` for t_end_s (s) at ``rtol`` (None: the engine's
    default, :data:`analytic.integrate.DEFAULT_RTOL`) and at rtol / TIGHTER_FACTOR, on
    the same sample grid (``sample_dt_s``, s; None: the default)."""
    from analytic.integrate import DEFAULT_RTOL, integrate

    rtol = DEFAULT_RTOL if rtol is None else float(rtol)
    runs = [integrate(cfg, model, t_end_s=t_end_s, sample_dt_s=sample_dt_s, rtol=r,
                      keep=keep) for r in (rtol, rtol / TIGHTER_FACTOR)]
    return ReferencePair(run=runs[0], tighter=runs[1], rtol=rtol)


def check_tolerance(tolerance: float, bound: float, what: str) -> float:
    """The margin tolerance / bound (inf for a bound of 0) when ``tolerance`` lies above
    the reference's error ``bound`` of the quantity ``what`` compares; else
    :class:`ReferenceTooCoarse` naming both."""
    if not tolerance > bound:
        raise ReferenceTooCoarse(
            f"{what}: the tolerance {tolerance:.3g} is not above the reference's own error "
            f"bound {bound:.3g} (analytic run at rtol against rtol / {TIGHTER_FACTOR:g}); "
            "tighten the reference")
    return float("inf") if bound == 0.0 else tolerance / bound

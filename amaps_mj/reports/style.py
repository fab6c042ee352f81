"""One look for every figure the testbed writes (the reports and the ambiguity sweeps).

A figure must read without its caption: each axis names its quantity and unit, a legend
names every curve when there is more than one, and reference lines carry their meaning
in the legend (:func:`reference_line`, :func:`reference_band`). Curves that can overlap
(cases that never cross the separatrix, integrators with bitwise-equal states) stay
distinguishable by line style and staggered markers as well as by colour, and by drawing
order (:data:`CASE_STYLE`, :data:`ENGINE_STYLE`, :data:`INTEGRATOR_STYLE`).

:func:`apply` sets the shared matplotlib rcParams; ``amaps_mj.reports.common.pyplot``
calls it, so every plotting function gets the same fonts, grid and PNG size.
"""

from __future__ import annotations

RC = {
    "figure.dpi": 100,
    "savefig.dpi": 100,
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 7.5,
    "legend.framealpha": 0.9,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.4,
    "lines.markersize": 4.5,
    "image.cmap": "viridis",
}
"""Shared rcParams (PNGs at 100 dpi keep the committed reports small)."""

# Figure sizes (inches): one panel, a row of panels (per panel), a grid cell.
SIZE_ONE = (7.5, 4.5)
SIZE_PANEL = (4.4, 3.6)
SIZE_CELL = (3.6, 3.1)

# Eleven Table 1 cases: tab10 plus one, each with its own marker and line style, so two
# cases on the same curve (B and C both stay at 90 deg for 24 h) still show both.
_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
            "#7f7f7f", "#bcbd22", "#17becf", "#000000")
_MARKERS = ("o", "s", "^", "v", "D", "P", "X", "<", ">", "h", "*")
_LINES = ("-", "--", "-.", ":")
CASE_STYLE = {c: {"color": _COLOURS[i], "marker": _MARKERS[i], "ls": _LINES[i % 4]}
              for i, c in enumerate("ABCDEFGHIJK")}
"""Per Table 1 case: colour, marker, line style."""

ENGINE_STYLE = {
    ("analytic", "paper"): {"ls": "-", "lw": 3.0, "alpha": 0.45, "zorder": 2,
                            "marker": None, "label": "analytic, paper model (Pxy neglected)"},
    ("analytic", "full"): {"ls": "--", "lw": 1.5, "alpha": 1.0, "zorder": 3,
                           "marker": None, "label": "analytic, full model"},
    ("mujoco", "full"): {"ls": "none", "lw": 1.0, "alpha": 1.0, "zorder": 4,
                         "marker": "x", "label": "MuJoCo, bus pinned (ball joint)"},
    ("mujoco", "free"): {"ls": "none", "lw": 1.0, "alpha": 1.0, "zorder": 5,
                         "marker": "+", "label": "MuJoCo, free flight"},
}
"""Per (engine, model): line style, width, marker and drawing order. The widest, palest
line is drawn first so that the engines agreeing with it stay visible on top of it; the
MuJoCo runs are sparse markers, because they lie on the analytic full curve."""

INTEGRATOR_STYLE = {
    "RK4": {"color": "#1f77b4", "marker": "o", "ls": "-", "ms": 5, "zorder": 3},
    "Euler": {"color": "#ff7f0e", "marker": "s", "ls": "-", "ms": 9, "mfc": "none",
              "mew": 1.4, "lw": 2.6, "zorder": 2},
    "implicit": {"color": "#2ca02c", "marker": "^", "ls": "-.", "ms": 5, "zorder": 3},
    "implicitfast": {"color": "#d62728", "marker": "x", "ls": "--", "ms": 5, "zorder": 4},
}
"""Per MuJoCo integrator: Euler drawn wide with open markers underneath, implicitfast thin
on top (the two give bitwise-equal states on this model)."""

ENGINE_MARKS = {
    "mujoco": {},
    "mjx": {"ls": "--", "marker": "D", "ms": 6, "mfc": "none", "mew": 1.2, "lw": 1.2},
    "warp": {"ls": ":", "marker": "v", "ms": 6, "lw": 1.6},
    "basilisk": {"ls": "-.", "marker": "P", "ms": 6, "lw": 1.2},
}
"""Per engine, over an integrator's style (colour = integrator): the C engine keeps the
integrator's own line and marker; every other engine has its own line style and marker,
so that two engines with the same integrator never look alike (:func:`engine_mark`)."""
_OTHER_MARKS = ({"ls": (0, (5, 1, 1, 1)), "marker": "p", "ms": 6},
                {"ls": (0, (1, 3)), "marker": "h", "ms": 6, "mfc": "none"})


def engine_mark(engine: str, integrator_style: dict) -> dict:
    """Plot keywords of one (engine, integrator) series: the integrator's colour, the
    engine's line style and marker (:data:`ENGINE_MARKS`; an engine not listed gets one
    of two spare looks, by its name's hash)."""
    extra = ENGINE_MARKS.get(engine)
    if extra is None:
        extra = _OTHER_MARKS[sum(map(ord, engine)) % len(_OTHER_MARKS)]
    return {**integrator_style, **extra}


REFERENCE_STYLE = {"color": "k", "lw": 0.9, "zorder": 1.5}
BAND_STYLE = {"color": "0.85", "zorder": 0}


def apply() -> None:
    """Set the shared rcParams (call after choosing the backend)."""
    import matplotlib

    matplotlib.rcParams.update(RC)


def case_style(case: str, i: int = 0, markers: int = 12) -> dict:
    """Plot keywords of one case: colour, line style, and markers staggered along the curve
    (``markevery`` as a fraction of the axes diagonal, offset by case) so that cases on
    the same curve show alternating markers."""
    st = CASE_STYLE[case]
    step = 1.0 / markers
    k = "ABCDEFGHIJK".index(case)
    return {"color": st["color"], "ls": st["ls"], "marker": st["marker"],
            "markevery": (step * (k / 11.0), step), "ms": 4.5}


def engine_style(engine: tuple[str, str], case: str, k: int = 0, markers: int = 14) -> dict:
    """Plot keywords of one (engine, model) curve of one case: colour from the case, line
    style and markers from the engine. The k-th curve's dashes and markers are shifted, so
    that two cases on the same curve show alternating dashes and markers of both colours."""
    st = ENGINE_STYLE[engine]
    out = {"color": CASE_STYLE[case]["color"], "lw": st["lw"], "alpha": st["alpha"],
           "zorder": st["zorder"], "ls": st["ls"]}
    if st["ls"] == "--":
        out["ls"] = (2.5 * k, (4.0, 3.5))
    if st["marker"]:
        step = 1.0 / markers
        out.update(marker=st["marker"], ms=6, mew=1.3,
                   markevery=(step * ((k % 3) / 3.0 + 0.2), step))
    return out


REFERENCE_LOOKS = ({"ls": ":", "color": "k"}, {"ls": "--", "color": "0.45"},
                   {"ls": "-.", "color": "#b2182b"}, {"ls": (0, (1, 4)), "color": "#2166ac"})
"""Distinct looks for several reference lines on one axes (pass ``**REFERENCE_LOOKS[i]``
to :func:`reference_line`): line style and colour both differ."""


def reference_line(ax, label: str, y: float | None = None, x: float | None = None,
                   ls: str = ":", **kw):
    """A horizontal (``y``) or vertical (``x``) reference line named in the legend."""
    opts = {**REFERENCE_STYLE, "ls": ls, **kw}
    if (y is None) == (x is None):
        raise ValueError("give exactly one of x, y")
    return (ax.axhline(y, label=label, **opts) if y is not None
            else ax.axvline(x, label=label, **opts))


def reference_band(ax, lo: float, hi: float, label: str, vertical: bool = True, **kw):
    """A shaded reference range (an x range when ``vertical``) named in the legend."""
    opts = {**BAND_STYLE, **kw}
    return (ax.axvspan(lo, hi, label=label, **opts) if vertical
            else ax.axhspan(lo, hi, label=label, **opts))


def proxy(**kw):
    """A legend entry without data (e.g. 'colour = case', 'line style = engine')."""
    from matplotlib.lines import Line2D

    return Line2D([], [], **kw)

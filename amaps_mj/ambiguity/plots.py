"""Pictures of the ambiguity sweeps: the final-sense map, P(+z) against the rotor, t_sep.

PNG files through the reports' Agg backend and save helper.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from amaps_mj.ambiguity.spec import VARY_DEFAULTS, SweepSpec
from amaps_mj.ambiguity.stats import SENSE_CODE
from amaps_mj.reports.common import pyplot, savefig


def plot_map(records: list[dict], spec: SweepSpec, path: Path, title: str) -> Path:
    """The final sense over the grid plane of ``spec`` (PNG, Agg backend)."""
    from matplotlib.colors import ListedColormap

    plt = pyplot()

    (nx, xs), (ny, ys) = spec.grid
    z = np.full((len(xs), len(ys)), np.nan)
    for r in records:
        z[r["i"] // len(ys), r["i"] % len(ys)] = SENSE_CODE[r["sense"]]
    fig, ax = plt.subplots(figsize=(8, 4.8), dpi=110)
    cmap = ListedColormap(["#c0392b", "#bbbbbb", "#2e86c1"])
    ax.pcolormesh(np.asarray(xs), np.asarray(ys), z.T, cmap=cmap, vmin=-1.5, vmax=1.5,
                  shading="nearest")
    unit = {n: VARY_DEFAULTS[n][3] for n in (nx, ny)}
    ax.set_xlabel(f"{nx} ({unit[nx]})")
    ax.set_ylabel(f"{ny} ({unit[ny]})")
    ax.set_title(title, fontsize=10)
    from matplotlib.patches import Patch

    ax.legend(handles=[Patch(color="#2e86c1", label="+z (intended)"),
                       Patch(color="#c0392b", label="-z (reversed)"),
                       Patch(color="#bbbbbb", label="undecided")],
              loc="upper right", fontsize=8, framealpha=0.9)
    savefig(fig, path, dpi="figure")
    return path


def plot_rotor(curves: dict[str, list[dict]], path: Path, thresholds: dict) -> Path:
    """P(+z) against h_r/|H| with 95 % Wilson intervals, one curve per case."""
    from amaps_mj.reports import style

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(8.5, 4.5), dpi=110)
    offsets = (-0.003, 0.003, 0.0)  # spread the cases' error bars apart along x
    for (case, pts), off in zip(curves.items(), offsets, strict=False):
        f = np.array([p["rotor_fraction"] for p in pts]) + off
        pp = np.array([p["p_plus"] for p in pts])
        lo = np.array([p["ci95"][0] for p in pts])
        hi = np.array([p["ci95"][1] for p in pts])
        yerr = np.clip([pp - lo, hi - pp], 0.0, None)  # rounding may leave -1e-17
        st = style.CASE_STYLE.get(case, {"color": None, "marker": "o", "ls": "-"})
        ax.errorbar(f, pp, yerr=yerr, fmt=st["marker"], ls=st["ls"], color=st["color"],
                    capsize=3, ms=5, label=f"case {case} (95 % Wilson interval)")
    th = next(iter(thresholds.values()))  # cases J and K share the ring: one band
    style.reference_band(ax, th["with_slug_min"], th["with_slug_max"],
                         "energy-sink estimate: -z stops being an energy minimum")
    style.reference_line(ax, "rigid-body threshold h_r/|H| = A/B - 1",
                         x=th["rigid_A_over_B_minus_1"], color="0.4")
    style.reference_line(ax, "P(+z) = 0.999: the certification level", y=0.999, ls="--")
    ax.set_xlabel("gyrostat rotor momentum (about body +z) over the total, h_r / |H|  (-)")
    ax.set_ylabel("probability of the intended final sense, P(+z)  (-)")
    ax.set_ylim(0.0, 1.02)
    ax.set_title("Final sense against a gyrostat rotor (one point per sweep of random runs)")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    savefig(fig, path, dpi="figure")
    return path


def plot_tsep(samples: dict[str, list[float]], path: Path) -> Path:
    """Histograms of the first separatrix crossing time, one per label."""
    from amaps_mj.reports import style

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    allt = np.concatenate([np.asarray(ts, float) for ts in samples.values()] or [[]]) / 60.0
    bins = np.histogram_bin_edges(allt, bins=40) if allt.size else 40  # shared bins
    colours = [st["color"] for st in style.CASE_STYLE.values()]
    hatches = ("//", "\\\\", "..", "xx")
    for k, (label, ts) in enumerate(samples.items()):
        t = np.asarray(ts, float) / 60.0
        c = colours[k % len(colours)]
        ax.hist(t, bins=bins, color=c, alpha=0.35, hatch=hatches[k % len(hatches)],
                edgecolor=c, label=f"{label} ({t.size} runs)")
        ax.hist(t, bins=bins, histtype="step", color=c, lw=1.5)
    ax.set_xlabel("first separatrix crossing time t_sep (min)")
    ax.set_ylabel("runs per bin")
    ax.set_title("First separatrix crossing, over the runs of each sweep")
    ax.legend()
    savefig(fig, path, dpi="figure")
    return path

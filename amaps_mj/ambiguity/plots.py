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
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7.5, 4.5), dpi=110)
    for (case, pts), off in zip(curves.items(), (-0.003, 0.003, 0.0), strict=False):
        f = np.array([p["rotor_fraction"] for p in pts]) + off
        pp = np.array([p["p_plus"] for p in pts])
        lo = np.array([p["ci95"][0] for p in pts])
        hi = np.array([p["ci95"][1] for p in pts])
        yerr = np.clip([pp - lo, hi - pp], 0.0, None)  # rounding may leave -1e-17
        ax.errorbar(f, pp, yerr=yerr, fmt="o-", capsize=3, ms=4,
                    label=f"case {case}")
    th = next(iter(thresholds.values()))  # cases J and K share the ring: one band
    ax.axvspan(th["with_slug_min"], th["with_slug_max"], color="0.85", zorder=0)
    ax.axvline(th["rigid_A_over_B_minus_1"], color="0.5", ls=":", lw=1)
    ax.axhline(0.999, color="k", ls="--", lw=0.8)
    ax.set_xlabel("rotor momentum h_r / |H|")
    ax.set_ylabel("P(+z)  (95 % Wilson interval)")
    ax.set_ylim(0.0, 1.02)
    ax.set_title("Final sense against the gyrostat rotor; shaded: energy-sink estimate "
                 "of where -z stops being a minimum, dotted: A/B - 1", fontsize=8)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    savefig(fig, path, dpi="figure")
    return path


def plot_tsep(samples: dict[str, list[float]], path: Path) -> Path:
    """Histograms of the first separatrix crossing time, one per label."""
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for label, ts in samples.items():
        ax.hist(np.asarray(ts) / 60.0, bins=40, alpha=0.6, label=label)
    ax.set_xlabel("first separatrix crossing t_sep (min)")
    ax.set_ylabel("runs")
    ax.legend(fontsize=8)
    savefig(fig, path, dpi="figure")
    return path

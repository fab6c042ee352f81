"""The final sense over a plane of two initial-condition parameters (a grid sweep + PNG)."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from amaps_mj.ambiguity.execution import Execution, sweep_with_progress
from amaps_mj.ambiguity.plots import plot_map
from amaps_mj.ambiguity.spec import (
    CAP_S_DEFAULT,
    DECIDE_CYCLES_DEFAULT,
    VARY_DEFAULTS,
    SweepSpec,
    parse_vary,
)
from amaps_mj.ambiguity.stats import SENSE_CODE
from amaps_mj.ambiguity.store import check_out_dir
from analytic import domain
from analytic.config import AmapsConfig
from analytic.errors import AmapsError


@dataclass(frozen=True)
class MapOptions:
    """A map: axes ``x`` and ``y`` (parameters of ``--vary``) with ``nx`` x ``ny`` points
    over their default ranges or ``x_range``/``y_range`` (deg, or rad/s); the engine and
    model; the rotor h_r/|H|; the time cap (s) and the decision cycles; ``png_name``
    (relative to the output folder; default from the options)."""

    x: str = "tilt-direction"
    y: str = "theta0"
    nx: int = 72
    ny: int = 40
    x_range: tuple[float, float] | None = None
    y_range: tuple[float, float] | None = None
    engine: str = "analytic"
    model: str = "full"
    rotor_fraction: float = 0.0
    cap_s: float = CAP_S_DEFAULT
    decide_cycles: int = DECIDE_CYCLES_DEFAULT
    png_name: str | None = None

    def grid(self) -> tuple[tuple[str, tuple[float, ...]], ...]:
        """The two axes (name, values); a full turn in deg leaves out its repeated end."""
        names = [v.name for v in parse_vary(f"{self.x},{self.y}")]
        if self.x == self.y or len(names) != 2:
            raise AmapsError("--x and --y must be two different parameters")
        for k in (self.nx, self.ny):
            if isinstance(k, bool) or not isinstance(k, numbers.Integral) or k < 2:
                raise AmapsError("--nx and --ny must be at least 2")
        # The grid's run count within the domain of a sweep's N (analytic.domain).
        domain.check("n", self.nx * self.ny, "nx x ny (--nx x --ny)", AmapsError)
        axes = []
        for name, k, rng in ((self.x.lower(), self.nx, self.x_range),
                             (self.y.lower(), self.ny, self.y_range)):
            _, lo, hi, unit = VARY_DEFAULTS[name]
            if rng is not None:
                lo, hi = (float(v) for v in rng)
                if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                    raise AmapsError(f"the range of {name} must be LOW < HIGH, got {rng}")
            full_turn = unit == "deg" and hi - lo == 360.0
            vals = np.linspace(lo, hi, k, endpoint=not full_turn)
            axes.append((name, tuple(float(v) for v in vals)))
        return tuple(axes)

    def spec(self, cfg: AmapsConfig) -> SweepSpec:
        return SweepSpec(cfg=cfg, engine=self.engine, model=self.model, vary=(), seed=0,
                         rotor_fraction=self.rotor_fraction, cap_s=self.cap_s,
                         decide_cycles=self.decide_cycles, rtol=1e-10, integrator="RK4",
                         dt_s=None, grid=self.grid())


def neighbour_same_fraction(records: list[dict], spec: SweepSpec) -> float | None:
    """Of the pairs of grid neighbours (along x and along y) both decided, the fraction
    with the same sense: 1/2 for independent coin tosses, near 1 for smooth regions."""
    (_, xs), (_, ys) = spec.grid
    z = np.zeros((len(xs), len(ys)))
    for r in records:
        z[r["i"] // len(ys), r["i"] % len(ys)] = SENSE_CODE[r["sense"]]
    same = total = 0
    for a, b in ((z[1:, :], z[:-1, :]), (z[:, 1:], z[:, :-1])):
        ok = (a != 0) & (b != 0)
        same += int(np.count_nonzero((a == b) & ok))
        total += int(np.count_nonzero(ok))
    return same / total if total else None


def make_map(cfg: AmapsConfig, opts: MapOptions, run: Execution) -> dict:
    """Run the grid of ``opts`` (streamed to ``run.out_dir``, which is required) and
    draw it; the sweep's summary with ``png`` and ``neighbour_same_fraction``."""
    if run.out_dir is None:
        raise AmapsError("a map needs an output folder (--out)")
    spec = opts.spec(cfg)
    spec.validate()
    check_out_dir(run.out_dir)
    n = spec.grid_size()
    res = sweep_with_progress(spec, n, run, f"map {cfg.name}")
    zoom = "" if opts.x_range is None and opts.y_range is None else "_zoom"
    png = run.out_dir / (opts.png_name or f"map_{cfg.name}_{opts.engine}_{opts.x}_{opts.y}"
                                           f"_rotor{opts.rotor_fraction:g}{zoom}.png")
    title = (f"Final sense, case {cfg.name}, {opts.engine} {opts.model}, h_r/|H| = "
             f"{opts.rotor_fraction:g}: P(+z) = {res['p_plus']:.3f} over {n} grid points")
    plot_map(res["records"], spec, png, title)
    res["neighbour_same_fraction"] = neighbour_same_fraction(res["records"], spec)
    res.pop("records")
    res["png"] = str(png)
    return res

"""What a sweep runs: the parameters it varies, its spec (everything but N), the draws.

A sweep is identified by :meth:`SweepSpec.key` (a hash of :meth:`SweepSpec.describe`);
run i draws its initial condition from ``SeedSequence(seed, spawn_key=(i,))`` (see the
package docstring, "Reproducibility").
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from analytic import domain
from analytic.config import AmapsConfig
from analytic.diagnostics import DECIDE_CYCLES
from analytic.errors import AmapsError

CAP_S_DEFAULT = 5.0 * 3600.0
"""Time cap, s of motion: the transfer to apogee (about 5 h, docs/model.md)."""
DECIDE_CYCLES_DEFAULT = DECIDE_CYCLES
"""Full nutation cycles on one side (2 hy zeros each) that decide the sense."""
ANALYTIC_CHUNK_S = 150.0
"""Chunk of the analytic integration (restart point and decision latency), s."""
SAMPLES_PER_SPIN = 8
"""Sampling: 8 per initial spin period 2 pi/w0. The shortest nutation period (about
the minor axis, 1.43 spin periods for these moments) still gets 11 samples, so no
zero of hy or hz is missed; the analytic samples come from dense output and the
MuJoCo ones every k steps, so the sampling does not change the trajectory."""

ENGINES = ("analytic", "mujoco", "mjx", "warp")
MODELS = {"analytic": ("full", "paper"), "mujoco": ("full", "free"), "mjx": ("full", "free"),
          "warp": ("full", "free")}
INERTIAS = ("paper", "geometry")
STEP_RULES = ("sweep", "default")


def cap_s_from_minutes(cap_minutes: float) -> float:
    """The time cap in s from ``--cap-minutes`` (checked: finite and positive)."""
    if not (isinstance(cap_minutes, int | float) and math.isfinite(cap_minutes)
            and cap_minutes > 0):
        raise AmapsError(f"--cap-minutes must be positive, got {cap_minutes!r}")
    return 60.0 * cap_minutes


def sample_dt_s(cfg: AmapsConfig) -> float:
    """The sweep's sampling interval, s: 2 pi / w0 / SAMPLES_PER_SPIN."""
    return 2.0 * math.pi / cfg.spin_rate_rad_s / SAMPLES_PER_SPIN


@dataclass(frozen=True)
class VaryParam:
    """A parameter of the initial condition that a sweep draws uniformly in [lo, hi]."""

    name: str
    field: str
    lo: float
    hi: float
    unit: str  # 'deg' (stored as rad in the config) or 'rad/s'

    def to_field(self, value: float) -> float:
        return math.radians(value) if self.unit == "deg" else value


# Canonical order (the draw order), name -> (config field, default range, unit).
VARY_DEFAULTS: dict[str, tuple[str, float, float, str]] = {
    "tilt-direction": ("tilt_direction_rad", 0.0, 360.0, "deg"),
    "theta0": ("theta0_rad", 80.0, 89.5, "deg"),
    "alpha0": ("alpha0_rad", 0.0, 360.0, "deg"),
    "alpha-dot0": ("alpha_dot0_rad_s", -0.05, 0.05, "rad/s"),
}


def parse_vary(text: str | Iterable[str]) -> tuple[VaryParam, ...]:
    """Parse ``tilt-direction,theta0=85:89,...`` (ranges in deg, or rad/s for alpha-dot0)."""
    items = [s.strip() for s in (text.split(",") if isinstance(text, str) else text)]
    items = [s for s in items if s]
    if not items:
        raise AmapsError("--vary needs at least one parameter; choose from "
                         + ", ".join(VARY_DEFAULTS))
    out: dict[str, VaryParam] = {}
    for item in items:
        name, _, rng = item.partition("=")
        name = name.strip().lower().replace("_", "-")
        if name not in VARY_DEFAULTS:
            raise AmapsError(f"unknown parameter to vary {name!r}; choose from "
                             + ", ".join(VARY_DEFAULTS))
        fld, lo, hi, unit = VARY_DEFAULTS[name]
        if rng:
            try:
                a, b = (float(x) for x in rng.split(":"))
            except ValueError:
                raise AmapsError(f"--vary {item!r}: give a range as NAME=LOW:HIGH") from None
            if not (math.isfinite(a) and math.isfinite(b) and a <= b):
                raise AmapsError(f"--vary {item!r}: need finite LOW <= HIGH")
            lo, hi = a, b
        out[name] = VaryParam(name, fld, lo, hi, unit)
    return tuple(out[n] for n in VARY_DEFAULTS if n in out)


# ------------------------------------------------------------------------- the sweep spec
@dataclass(frozen=True)
class SweepSpec:
    """Everything that defines the runs of a sweep except their number."""

    cfg: AmapsConfig
    engine: str = "analytic"
    model: str = "full"
    vary: tuple[VaryParam, ...] = ()
    seed: int = 0
    rotor_fraction: float = 0.0
    """h_r / |H| of the gyrostat rotor (analytic: h_r added to hz; MuJoCo: the rotor hinge
    body of :func:`amaps_mj.model_builder.build_spec`, present only when h_r > 0)."""
    cap_s: float = CAP_S_DEFAULT
    decide_cycles: int = DECIDE_CYCLES_DEFAULT
    rtol: float = 1e-10
    integrator: str = "RK4"
    dt_s: float | None = None
    step_rule: str = "sweep"
    """MuJoCo's step when ``dt_s`` is None: ``sweep`` (:func:`amaps_mj.step_size.sweep_dt_s`,
    the largest step within the energy and |h| bounds over the cap) or ``default`` (the
    engine's default, Omega dt 0.01 rad)."""
    inertia: str = "paper"
    grid: tuple[tuple[str, tuple[float, ...]], ...] | None = None
    """Instead of random draws: a product grid ((name, values), (name, values)), run i
    the i-th point in row-major order (first name slowest)."""

    def validate(self) -> None:
        """Refuse a spec that cannot run (one line each), before anything is written.

        The engine's own options (tolerance, integrator, step) are checked by
        :func:`amaps_mj.ambiguity.runner.check_engine_options`."""
        if self.engine not in ENGINES:
            raise AmapsError(f"unknown engine {self.engine!r}; choose one of "
                             f"{', '.join(ENGINES)}")
        if self.model not in MODELS[self.engine]:
            raise AmapsError(f"--model {self.model!r} is not a model of the {self.engine} "
                             f"engine; choose one of {', '.join(MODELS[self.engine])}")
        if (isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer)
                or self.seed < 0):
            raise AmapsError(f"--seed must be a non-negative integer, got {self.seed!r}")
        if not (isinstance(self.rotor_fraction, int | float)
                and math.isfinite(self.rotor_fraction) and 0.0 <= self.rotor_fraction < 1.0):
            raise AmapsError(f"--rotor-fraction must lie in [0, 1), got {self.rotor_fraction!r}")
        if self.rotor_fraction > 0.0 and self.engine == "mujoco" and self.inertia != "paper":
            raise AmapsError("the MuJoCo rotor is built with --inertia paper only")
        if self.rotor_fraction > 0.0 and self.engine in ("mjx", "warp"):
            raise AmapsError(f"the {self.engine} engine does not run the gyrostat rotor; use "
                             "--engine mujoco for --rotor-fraction")
        # The stated domains (analytic.domain): the cap (and its length in spin periods),
        # the decision cycles.
        domain.check("cap_s", self.cap_s, "cap_s (--cap-minutes x 60)", AmapsError)
        domain.check_run_length(self.cap_s, self.cfg.spin_rate_rad_s,
                                "cap_s (--cap-minutes x 60)", AmapsError)
        domain.check("decide_cycles", self.decide_cycles, "decide_cycles (--decide-cycles)",
                     AmapsError)
        if self.step_rule not in STEP_RULES:
            raise AmapsError(f"--step-rule must be one of {', '.join(STEP_RULES)}, got "
                             f"{self.step_rule!r}")
        if not self.cfg.original_geometry and self.engine != "analytic" \
                and self.model == "free":
            raise AmapsError("a damper list is built on the ball joint only (--model full); "
                             "free flight is built for the original ring only")
        if not self.vary and not self.grid:
            raise AmapsError("nothing varies: give --vary")
        varied = {v.name for v in self.vary} | {n for n, _ in (self.grid or ())}
        if not self.cfg.original_geometry and varied & {"alpha0"}:
            raise AmapsError("--vary alpha0 sets the one ring's alpha0: a configuration with "
                             "a damper list keeps each damper's own starting angle "
                             "(docs/model.md §15); vary tilt-direction, theta0 or alpha-dot0")
        if self.grid:
            if len(self.grid) != 2 or any(len(v) < 2 for _, v in self.grid):
                raise AmapsError("a grid has two axes of at least 2 points each")
            if any(name not in VARY_DEFAULTS for name, _ in self.grid):
                raise AmapsError("a grid axis must be one of " + ", ".join(VARY_DEFAULTS))
            if not all(math.isfinite(x) for _, v in self.grid for x in v):
                raise AmapsError("the grid values must be finite")
        self._check_drawn_configs()
        from amaps_mj.ambiguity.runner import check_engine_options

        check_engine_options(self)

    def _check_drawn_configs(self) -> None:
        """Every configuration a run can draw lies in the domain: each varied parameter's
        range ends (and the grid's extremes), with the rotor, are valid configurations
        (the domains are intervals, so the values between are too)."""
        ranges = [(v.name, v.lo, v.hi) for v in self.vary]
        ranges += [(n, min(vals), max(vals)) for n, vals in (self.grid or ())]
        h_r = self.rotor_fraction * self.cfg.h_mag
        for name, lo, hi in ranges:
            fld, _, _, unit = VARY_DEFAULTS[name]
            for x in (lo, hi):
                value = math.radians(x) if unit == "deg" else x
                try:
                    self.cfg.replace(**{fld: value, "rotor_momentum_kg_m2_s": h_r})
                except AmapsError as exc:
                    raise AmapsError(f"--vary {name}={lo:g}:{hi:g} draws configurations "
                                     f"outside the domain: {exc}") from None

    def key(self) -> str:
        """A short hash of the spec (the name of its results file)."""
        d = self.describe()
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:12]

    def describe(self) -> dict:
        return {
            "config_toml": self.cfg.to_toml(), "case": self.cfg.name,
            "engine": self.engine, "model": self.model,
            "vary": [dataclasses.asdict(v) for v in self.vary], "seed": self.seed,
            "rotor_fraction": self.rotor_fraction, "cap_s": self.cap_s,
            "decide_cycles": self.decide_cycles,
            "rtol": self.rtol if self.engine == "analytic" else None,
            "integrator": self.integrator if self.engine != "analytic" else None,
            "dt_s": self.dt_s if self.engine != "analytic" else None,
            "inertia": self.inertia if self.engine != "analytic" else None,
            "grid": [[n, list(v)] for n, v in self.grid] if self.grid else None,
            "chunk_s": ANALYTIC_CHUNK_S if self.engine == "analytic" else None,
            "samples_per_spin": SAMPLES_PER_SPIN,
        } | ({"step_rule": self.step_rule}  # keys of analytic sweeps unchanged
             if self.engine != "analytic" and self.dt_s is None else {})

    # -------------------------------------------------------------- initial conditions
    def grid_size(self) -> int:
        return math.prod(len(v) for _, v in self.grid) if self.grid else 0

    def params(self, i: int) -> dict[str, float]:
        """The varied parameters of run i (deg, or rad/s), reproducible from the seed."""
        if self.grid:
            (nx, xs), (ny, ys) = self.grid
            return {nx: float(xs[i // len(ys)]), ny: float(ys[i % len(ys)])}
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(i,)))
        return {v.name: float(rng.uniform(v.lo, v.hi)) for v in self.vary}

    def run_config(self, i: int) -> AmapsConfig:
        p = self.params(i)
        changes = {VARY_DEFAULTS[n][0]: (math.radians(x) if VARY_DEFAULTS[n][3] == "deg"
                                         else x) for n, x in p.items()}
        changes["rotor_momentum_kg_m2_s"] = self.rotor_fraction * self.cfg.h_mag
        return self.cfg.replace(**changes)

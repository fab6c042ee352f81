"""The stated domain of every input: one table of ranges, each with its reason (SI units).

Every configuration value (:class:`analytic.config.AmapsConfig`, its ring dampers), every
run argument and every engine option of the command line and the Python API is checked
against :data:`DOMAINS` before anything runs or is created; inside the domain a run gives
finite results, outside it is refused in one line naming the Python argument (the CLI
prints it and exits with status 2). The bounds come from physics (what a spacecraft and a
ring damper can be) and from numerics (what keeps inertias, torques and step counts normal
finite floats); each entry says which. The relations between values (A > B > C, the
slug's size, its stiffness) are :data:`RELATIONS`, checked by :func:`check_relations`.
docs/domains.md is this table rendered by :func:`markdown` (a test keeps them equal).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from analytic.errors import AmapsError


class DomainError(AmapsError):
    """A value outside its stated domain (one-line message naming the argument)."""


@dataclass(frozen=True)
class Domain:
    """The closed (or half-open) range [lo, hi] of one input, its unit and the reason."""

    lo: float
    hi: float
    unit: str
    reason: str
    lo_open: bool = False
    hi_open: bool = False
    integer: bool = False
    shown: tuple[str, float] | None = None
    """(unit, factor) to state the range in another unit (deg for angles kept in rad)."""

    def interval(self) -> str:
        """The range as text, e.g. ``[1e-06, 1e+12] kg m^2``."""
        unit, f = self.shown or (self.unit, 1.0)
        lo, hi = self.lo * f, self.hi * f
        text = (("(" if self.lo_open else "[") + f"{lo:.6g}, {hi:.6g}"
                + (")" if self.hi_open else "]"))
        return f"{text} {unit}".rstrip()

    def contains(self, x: float) -> bool:
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return above and below


def _range(lo, hi, unit, reason, **kw) -> Domain:
    return Domain(float(lo), float(hi), unit, reason, **kw)


TWO_PI = 2.0 * math.pi

DOMAINS: dict[str, Domain] = {
    # ---------------------------------------------------------------- the assembly
    "A_kg_m2": _range(1e-6, 1e12, "kg m^2", "moments from a 10 cm, 0.1 kg body (1e-4) to "
                      "far beyond the ISS (1e8), with margin; products of four moments and "
                      "two rates (the stability determinant) stay normal floats"),
    "B_kg_m2": _range(1e-6, 1e12, "kg m^2", "as A_kg_m2"),
    "C_kg_m2": _range(1e-6, 1e12, "kg m^2", "as A_kg_m2"),
    "spin_rate_rad_s": _range(
        1e-4, 1e2, "rad/s", "one turn in 17 h to 955 rpm (spin-stabilized stages spin at "
        "30-120 rpm); at 1e2 rad/s a 600 s chunk is 1e4 spin periods, a bounded number of "
        "steps between two interrupt checks"),
    "theta0_rad": _range(0.0, math.pi, "rad", "the angle between body z and H",
                         shown=("deg", 180.0 / math.pi)),
    "tilt_direction_rad": _range(-1e4, 1e4, "rad", "an angle (any turn); beyond 1e4 rad "
                                 "its own rounding (eps x 1e4 = 2e-12 rad) exceeds the "
                                 "integration tolerance"),
    "alpha0_rad": _range(-1e4, 1e4, "rad", "as tilt_direction_rad"),
    "alpha_dot0_rad_s": _range(-1e3, 1e3, "rad/s", "bounded also by 10 w0 (relations)"),
    "rotor_momentum_kg_m2_s": _range(-1e18, 1e18, "kg m^2/s",
                                     "bounded also by 10 |h| (relations)"),
    # ---------------------------------------------------------------- the ring damper
    "ring_radius_m": _range(1e-2, 1e2, "m", "a ring from 1 cm to 100 m across (a "
                            "spacecraft's size); with the tube ratio and density bounds the "
                            "slug inertia rho S beta R^3 stays a normal float"),
    "tube_diameter_ratio": _range(1e-3, 1.0, "", "D/R: a tube narrower than 0.1 % of the "
                                  "ring is a capillary, not a ring damper; below 1 the tube "
                                  "stays clear of the ring's axis (thin-ring moments)",
                                  hi_open=True),
    "slug_angle_rad": _range(1e-3, TWO_PI, "rad", "the slug's span beta: the thin-ring "
                             "moments take differences such as sin 2(a+b) - sin 2a, whose "
                             "relative rounding is eps/beta (2e-13 at 1 mrad)", hi_open=True),
    "density_kg_m3": _range(1e-9, 1e5, "kg/m^3", "a near vacuum (the frictionless, rigid "
                            "limit: 1e-12 of mercury) to 4x the densest liquid (mercury "
                            "1.36e4); the slug inertia is bounded as well (relations)"),
    "viscosity_m2_s": _range(1e-9, 1e3, "m^2/s", "below liquid helium (2e-8) to above "
                             "bitumen-like fluids; the slug's stiffness is bounded as well "
                             "(relations): it decides the step count"),
    "tube_diameter_m": _range(1e-5, 2e2, "m", "a damper's tube, D/R in [1e-3, 2) of its "
                              "ring (relations)"),
    "centre_m": _range(-1e3, 1e3, "m", "each coordinate of a damper's centre: within 1 km "
                       "of the pivot (a spacecraft is under 110 m); keeps the parallel-axis "
                       "inertia M d^2 a normal float"),
    "dampers": _range(0, 16, "rings", "the count of a damper list: spacecraft carry one to "
                      "four; the final energy's Nelder-Mead search runs in N dimensions "
                      "(its cost grows as N^2 or faster: 16 rings take seconds) and the "
                      "MuJoCo callback registers at most 64 damped hinges", integer=True),
    # ---------------------------------------------------------------- a run
    "t_end_s": _range(0.0, 1e10, "s", "a run of at most 317 years of motion: run times, "
                      "sample and chunk counts stay exact in float64", lo_open=True),
    "sample_dt_s": _range(0.0, 600.0, "s", "positive and at most the run and 600 s: a "
                          "sample (where interrupts are looked at) at least every chunk "
                          "bound; at most 1e9 samples a run (amaps_mj.simulation.MAX_SAMPLES)",
                          lo_open=True),
    "rtol": _range(1e-15, 1e-2, "", "DOP853's relative tolerance: 1e-15 (4.5 eps) is the "
                   "finest the references use (the default 1e-14 checks its own error by a "
                   "run at rtol/10; case K, 600 s, at 1e-15 costs 1.9 times 1e-12 and its "
                   "energy lost still moves toward the finer results); below it the local "
                   "error estimate is rounding and the step shrinks without end; at 1e-2 and "
                   "above the result is not accurate to the first digit", hi_open=True),
    "accuracy": _range(1e-15, 0.1, "", "an error-controlled Drake integrator's target "
                       "accuracy (-O accuracy): as rtol, 1e-15 the finest (runge_kutta5 at "
                       "1e-15 runs; at 1e-300 Drake's step falls below its minimum); above "
                       "0.1 not one digit"),
    "hub_mass_kg": _range(1.0, 1e24, "kg", "the heavy-hub model's bus mass (-O hub_mass_kg): "
                          "the pinned limit converges as 1/mass and reaches float64 rounding "
                          "near 1e17 kg (measured on Drake's, 5.7e-15 from 1e17 to 1e24 kg); "
                          "beyond 1e24 nothing changes but the hub's moments near overflow "
                          "in products"),
    "chunk_s": _range(1e-3, 600.0, "s", "seconds of motion between two interrupt checks "
                      "(the README's promise: at most 600 s); a chunk of 1 ms keeps the "
                      "chunk count of the longest run below 2^53"),
    "dt_s": _range(0.0, 1e4, "s", "MuJoCo's step: positive, at most the step-size rule's "
                   "limit and 1e9 steps a run (amaps_mj.step_size)", lo_open=True),
    "omega_dt_rad": _range(0.0, 1.0, "rad", "the step as Omega dt: at most RK4's limit",
                           lo_open=True),
    # ---------------------------------------------------------------- sweeps
    "n": _range(1, 10**7, "runs", "the runs of a sweep: 1e7 analytic runs of case K take "
                "weeks on one machine; a larger N is a typo", integer=True),
    "workers": _range(1, 1024, "processes", "local worker processes", integer=True),
    "cap_s": _range(0.0, 1e7, "s", "a sweep's time cap: at most 116 days of motion (the "
                    "transfer to apogee is 5 h)", lo_open=True),
    "decide_cycles": _range(1, 10**4, "cycles", "nutation cycles that decide the sense",
                            integer=True),
    "batch_width": _range(1, 2**16, "runs", "runs stepped together by a batch engine",
                          integer=True),
}
"""Python argument or configuration key -> its domain (module docstring)."""

RELATIONS: dict[str, str] = {
    "principal moments": "A > B > C and A <= B + C (a rigid body's principal moments)",
    "slug inertia": "1e-16 <= (sum of the slugs' Iz) / C <= 1e3: from above eps/2 (the "
                    "slug still changes the bus's rates in float64; the rigid limit the "
                    "tests take is 3e-15) to 1e3 (the bus, not the fluid, carries the "
                    "spin). MuJoCo's step rule needs Iz >= 1e-12 A besides "
                    "(amaps_mj.step_size)",
    "slug stiffness": "S = |dQ/da'| / (Iz w) <= 1e3 at the slug rate w = w0 + |alpha-dot0|: "
                      "the friction's relaxation rate at most 1e3 spin rates, so an "
                      "explicit integrator needs at most a few thousand steps a spin "
                      "period (viscosity 1e300 would need 1e75)",
    "slug rate": "|alpha_dot0_rad_s| <= 10 w0: the slug's initial rate is of the spin's "
                 "order, the rate scale of the step-size rule and the stiffness bound",
    "rotor": "|rotor_momentum_kg_m2_s| <= 10 |h| (h = C w0): dual-spin designs carry a "
             "rotor momentum of the order of |h|; the step count grows with h_r / |h| "
             "(MuJoCo at 1e3 |h|: 5e6 steps a minute of motion)",
    "run length": "t_end_s at most 1e7 spin periods (2 pi / w0): a bounded step count",
}
"""Relations between values (checked by :func:`check_relations` and the configuration)."""

MAX_SPIN_PERIODS = 1e7
SLUG_INERTIA_RATIO = (1e-16, 1e3)
MAX_STIFFNESS = 1e3
MAX_SLUG_RATE_OVER_SPIN = 10.0
MAX_ROTOR_OVER_H = 10.0


def is_number(value) -> bool:
    """True for a real number (int, float, numpy scalars), not a bool."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check(key: str, value, name: str | None = None, error: type[Exception] = DomainError):
    """``value`` as a float (int for a count) if it lies in DOMAINS[key]; else one
    ``error`` line naming ``name`` (default ``key``): a TypeError-like wording for a
    non-number, the range and its reason for a value outside it."""
    d = DOMAINS[key]
    name = key if name is None else name
    if d.integer:
        if not isinstance(value, numbers.Integral) or isinstance(value, bool):
            raise error(f"{name} must be an integer, got {value!r}")
        x = int(value)
    else:
        if not is_number(value):
            raise error(f"{name} must be a number, got {value!r}")
        x = float(value)
        if not math.isfinite(x):
            raise error(f"{name} must be finite, got {value!r}")
    if not d.contains(x):
        raise error(f"{name} must lie in {d.interval()}, got {_shown(d, x)} ({d.reason})")
    return x


def _shown(d: Domain, x: float) -> str:
    if d.shown:
        return f"{x * d.shown[1]:.6g} {d.shown[0]}"
    return f"{x!r}"


def check_relations(*, C_kg_m2: float, spin_rate_rad_s: float, alpha_dot0_rad_s: float,
                    rotor_momentum_kg_m2_s: float, slugs, error=DomainError) -> None:
    """The relations of :data:`RELATIONS` that involve the slugs, the spin and the rotor.

    ``slugs``: (label, Iz kg m^2, beta rad, D/R, relaxation slope |dQ/da'| N m s at the
    rate scale) of each ring, label e.g. ``dampers[0].`` ('' for the one ring)."""
    w0 = spin_rate_rad_s
    if abs(alpha_dot0_rad_s) > MAX_SLUG_RATE_OVER_SPIN * w0:
        raise error(f"alpha_dot0_rad_s {alpha_dot0_rad_s!r} is above 10 w0 = "
                    f"{MAX_SLUG_RATE_OVER_SPIN * w0:.6g} rad/s ({RELATIONS['slug rate']})")
    h = C_kg_m2 * w0
    if abs(rotor_momentum_kg_m2_s) > MAX_ROTOR_OVER_H * h:
        raise error(f"rotor_momentum_kg_m2_s {rotor_momentum_kg_m2_s!r} is above 10 |h| = "
                    f"{MAX_ROTOR_OVER_H * h:.6g} kg m^2/s ({RELATIONS['rotor']})")
    total = 0.0
    rate = w0 + abs(alpha_dot0_rad_s)
    for label, iz, _beta, _ratio, slope in slugs:
        stiffness = slope / (iz * rate) if iz > 0.0 else math.inf
        if not stiffness <= MAX_STIFFNESS:
            raise error(f"{label}the slug's friction is too stiff: |dQ/da'| / (Iz w) = "
                        f"{stiffness:.3g} at w = {rate:.3g} rad/s, at most {MAX_STIFFNESS:g} "
                        "(lower viscosity_m2_s, or widen the tube)")
        total += iz
    lo, hi = SLUG_INERTIA_RATIO
    ratio = total / C_kg_m2
    if slugs and not lo <= ratio <= hi:
        raise error(f"the slug inertia is {ratio:.3g} of C (sum of Iz {total:.3g} kg m^2), "
                    f"outside [{lo:g}, {hi:g}] ({RELATIONS['slug inertia']}); change "
                    "ring_radius_m, tube_diameter_ratio, density_kg_m3 or the moments")


def check_run_length(t_end_s: float, spin_rate_rad_s: float, name: str = "t_end_s",
                     error=DomainError) -> float:
    """t_end_s in DOMAINS['t_end_s'] and at most :data:`MAX_SPIN_PERIODS` spin periods."""
    t = check("t_end_s", t_end_s, name, error)
    periods = t * spin_rate_rad_s / TWO_PI
    if periods > MAX_SPIN_PERIODS:
        raise error(f"{name} {t:.6g} s is {periods:.3g} spin periods; at most "
                    f"{MAX_SPIN_PERIODS:.0e} ({RELATIONS['run length']})")
    return t


def markdown() -> str:
    """docs/domains.md: the table and the relations (module docstring)."""
    lines = ["# The domain of every input", "",
             "Generated from `analytic/domain.py` (`DOMAINS`, `RELATIONS`); a test keeps this "
             "file equal to it. Inside these ranges a run gives finite results; outside, "
             "the command line prints one `amaps-mj: error:` line and exits with status 2, "
             "and the Python API raises a `ValueError` (`TypeError`-like wording for a "
             "value that is not a number) naming the Python argument, before anything "
             "runs or is written.", "",
             "| Argument or key | Range | Why |", "|---|---|---|"]
    for key, d in DOMAINS.items():
        lines.append(f"| `{key}` | {d.interval()}{' (integer)' if d.integer else ''} | "
                     f"{d.reason} |")
    lines += ["", "## Relations", ""]
    lines += [f"- **{k}**: {v}" for k, v in RELATIONS.items()]
    return "\n".join(lines) + "\n"

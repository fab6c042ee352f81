"""The paper's constants and Table 1, in the units the paper prints them.

This is the single source of truth for published parameters. Nothing else in
the project types a paper number; everything reads it from here, converted to
SI once by :func:`analytic.config.case_config`.
"""

from types import MappingProxyType

# Principal moments of the rigid assembly without the fluid, slug ft^2 (lb ft s^2).
A_SLUG_FT2 = 6920.0
"""Major moment, on body z."""
B_SLUG_FT2 = 5190.0
"""Intermediate moment, on body x."""
C_SLUG_FT2 = 1785.0
"""Minor moment, on body y."""

# Mercury.
RHO_LB_S2_PER_IN4 = 1.27e-3
"""Density of mercury, lb s^2 / in^4."""
NU_IN2_PER_S = 1.8e-4
"""Kinematic viscosity of mercury, in^2 / s."""

TUBE_DIAMETER_RATIO = 0.06
"""Tube diameter D over ring radius R: cross-section radius 3 % of R."""

BLASIUS_RN_RANGE = (2000.0, 1.0e5)
"""Reynolds numbers between which the Blasius law is quoted as valid."""

CASES = MappingProxyType(
    {
        # case: (w0 rad/min, R ft, beta rad)
        "A": (7.5, 3.26, 5.0),
        "B": (7.5, 3.26, 1.0),
        "C": (5.5, 3.26, 1.0),
        "D": (9.5, 4.35, 5.0),
        "E": (7.5, 4.35, 5.0),
        "F": (20.0, 3.26, 5.0),
        "G": (40.0, 3.26, 5.0),
        "H": (60.0, 3.26, 5.0),
        "I": (20.0, 4.35, 5.0),
        "J": (40.0, 4.35, 5.0),
        "K": (60.0, 4.35, 5.0),
    }
)
"""Table 1: initial spin rate w0 (rad/min), ring radius R (ft), slug span beta (rad)."""

TABLE2_ENERGY_DECREASE_30MIN_PERCENT = MappingProxyType(
    {"F": 37.0, "G": 46.0, "H": 51.0, "I": 40.0, "J": 50.0, "K": 58.0}
)
"""Table 2: percent decrease in kinetic energy in 30 min (claims to test)."""

FIG7_CLAIMS = MappingProxyType(
    {
        "B_80min_lost_percent": 32.0,
        "C_80min_lost_percent": 8.0,
        "A_30min_percent": 13.0,
        "A_82min_percent_extrapolated": 35.0,
    }
)
"""Fig. 7 and its text (percent of the energy to be lost; claims to test)."""

STABILIZATION_TIME_60RPM_H = 4.5
"""Projected total stabilization time for w0 = 60 rad/min, h (the paper)."""
STABILIZATION_TIME_BAINES_H = 2.5
"""Baines' older estimate for the same, h."""

DEFAULT_THETA0_DEG = 89.0
"""Default initial tilt of body z from H, deg. The paper gives no size (docs/model.md §6)."""

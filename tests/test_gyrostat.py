"""The energy-sink estimate of the rotor threshold against its closed form.

For the thin-ring slug (Ix, Iy, Pxy at slug angle alpha, scale s = rho S R^3 / 4, arc
beta) the larger eigenvalue of [[B + Ix, -Pxy], [-Pxy, C + Iy]] is, with phi = 2 alpha +
beta (derived by hand: Ix - Iy = -4 s sin(beta) cos(phi), Pxy = 2 s sin(beta) sin(phi)),

    J_max(phi) = (B + C)/2 + 2 s beta + sqrt(a + b cos(phi')),
    a = ((B - C)/2)^2 + 4 s^2 sin(beta)^2,  b = 2 |B - C| s |sin beta|,

phi' a shift of phi. Over alpha (phi covers two turns) its largest value is
max(B, C) + 2 s (beta + |sin beta|) and its smallest (B + C)/2 + 2 s beta +
| |B - C|/2 - 2 s |sin beta| |.
"""

import math

import pytest

from analytic.config import case_config
from analytic.gyrostat import ALPHA_GRID_POINTS, predicted_threshold


def closed_form(cfg):
    """(ratios, grid-miss bounds) from the formulas above, computed independently."""
    a, b, c = cfg.A_kg_m2, cfg.B_kg_m2, cfg.C_kg_m2
    s, beta = cfg.ring_inertia_scale_kg_m2, cfg.slug_angle_rad
    half, q = abs(b - c) / 2, 2 * s * abs(math.sin(beta))
    j_hi = (b + c) / 2 + 2 * s * beta + half + q
    j_lo = (b + c) / 2 + 2 * s * beta + abs(half - q)
    az = a + 4 * s * beta  # Iz = rho S beta R^3 = 4 s beta
    # The grid puts alpha 0.5 deg apart, so phi 1 deg apart: an extreme is missed by at
    # most half a step, dphi = pi/360, costing (1/2) |J''| dphi^2 with |J''| = b/(2 sqrt(a
    # +- b)) = |B-C| s |sin beta| / (half +- q) at the maximum / minimum of J_max.
    dphi = math.pi / 360
    miss_hi = 0.5 * abs(b - c) * s * abs(math.sin(beta)) / (half + q) * dphi**2
    miss_lo = 0.5 * abs(b - c) * s * abs(math.sin(beta)) / abs(half - q) * dphi**2
    ratios = {"rigid_A_over_B_minus_1": a / b - 1.0, "with_slug_min": az / j_hi - 1.0,
              "with_slug_max": az / j_lo - 1.0}
    # d(az/J) = az/J^2 dJ; x2 for rounding of the eigenvalue solver and the sums.
    bounds = {"with_slug_min": 2 * az / j_hi**2 * miss_hi,
              "with_slug_max": 2 * az / j_lo**2 * miss_lo}
    return ratios, bounds


@pytest.mark.parametrize("case", ["A", "D", "J", "K"])
def test_threshold_matches_the_closed_form(case):
    cfg = case_config(case)
    got = predicted_threshold(cfg)
    ref, bound = closed_form(cfg)
    assert got["rigid_A_over_B_minus_1"] == pytest.approx(ref["rigid_A_over_B_minus_1"],
                                                          rel=1e-15)
    for key in ("with_slug_min", "with_slug_max"):
        assert abs(got[key] - ref[key]) <= bound[key] + 1e-14  # + rounding of az/J
    # A grid can only fall short of the largest J_max: the lower end is not below the truth.
    assert got["with_slug_min"] >= ref["with_slug_min"] - 1e-14
    assert got["with_slug_min"] <= got["with_slug_max"]
    assert ALPHA_GRID_POINTS == 721


def test_threshold_of_the_paper_ring_lies_near_a_third():
    """Cases J and K (B = 7036.7, C = 2420.1, A = 9382.3 kg m^2): A/B - 1 = 1/3 by hand,
    and the slug only moves the band to 0.35-0.39 (the Monte Carlo of the ambiguity report
    sees P(+z) reach 1 there)."""
    th = predicted_threshold(case_config("K"))
    assert th["rigid_A_over_B_minus_1"] == pytest.approx(1 / 3, abs=1e-9)
    assert 0.33 < th["with_slug_min"] < th["with_slug_max"] < 0.40

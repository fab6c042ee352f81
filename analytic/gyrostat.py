"""Energy-sink estimate of the gyrostat rotor size that removes the reversed final state.

A rotor of constant axial momentum h_r about body z (the gyrostat of the ambiguity
study, ``docs/model.md``) makes the two final spins about z unequal in energy. This
module estimates, from energies alone, the rotor size above which the reversed spin
(body z along -H) is no longer an energy minimum, hence no longer a possible end state
under dissipation.
"""

from __future__ import annotations

import math

import numpy as np

from analytic.config import AmapsConfig

ALPHA_GRID_POINTS = 721
"""Slug positions alpha sampled over [0, 2 pi] (0.5 deg apart) for the extremes of J_max."""


def predicted_threshold(cfg: AmapsConfig) -> dict:
    """Energy-sink estimate of the rotor size h_r/|H| above which -z is no energy minimum.

    Final states: spin about body z with the slug riding along, T = (H -+ h_r)^2 /
    (2 (A + Iz)). Near -z (body z along -H), with transverse momentum components small,
    T ~ const + (1/2) sum_k h_k^2 (1/J_k - (1 + h_r/H)/(A + Iz)) over the locked x-y
    principal moments J_k(alpha) (the larger eigenvalue of [[B + Ix, -Pxy], [-Pxy,
    C + Iy]], thin-ring slug moments at slug angle alpha); the reversed state stops being
    a minimum when h_r/H > (A + Iz)/J_max - 1, J_max the largest x-y moment. Over the
    positions alpha the slug can take (sampled on :data:`ALPHA_GRID_POINTS` points) this
    gives a band. Rigid (no slug): A/B - 1.

    Returns the dimensionless ratios ``rigid_A_over_B_minus_1``, ``with_slug_min`` (from
    the largest J_max over alpha) and ``with_slug_max`` (from the smallest).
    """
    alphas = np.linspace(0.0, 2 * math.pi, ALPHA_GRID_POINTS)
    jmax = []
    for a in alphas:
        ix, iy, _, pxy = cfg.slug_moments(a)
        m = np.array([[cfg.B_kg_m2 + ix, -pxy], [-pxy, cfg.C_kg_m2 + iy]])
        jmax.append(np.linalg.eigvalsh(m)[-1])
    az = cfg.A_kg_m2 + cfg.slug_Iz_kg_m2
    return {"rigid_A_over_B_minus_1": cfg.A_kg_m2 / cfg.B_kg_m2 - 1.0,
            "with_slug_min": az / max(jmax) - 1.0, "with_slug_max": az / min(jmax) - 1.0}

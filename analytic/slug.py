"""The fluid slug of the ring damper: thin-ring inertia and Blasius friction.

All functions take SI inputs (m, rad, kg/m^3, m^2/s) and return SI outputs.
Spec sections 1 and 2 (AMAPS-MODEL.md). The slug occupies the ring arc
alpha <= s <= alpha + beta, in the body x-y plane, about body z.
"""

import math

import numpy as np


def cross_section_area_m2(ring_radius_m: float, tube_diameter_ratio: float) -> float:
    """Tube cross-section S = pi D^2 / 4 with D = ratio * R, m^2."""
    d = tube_diameter_ratio * ring_radius_m
    return math.pi * d * d / 4.0


def wetted_perimeter_m(ring_radius_m: float, tube_diameter_ratio: float) -> float:
    """Wetted perimeter of the tube cross-section P = pi D, m."""
    return math.pi * tube_diameter_ratio * ring_radius_m


def ring_inertia_scale(density_kg_m3, ring_radius_m, tube_diameter_ratio):
    """rho S R^3 / 4, the common factor of the thin-ring moments, kg m^2 per rad."""
    s = cross_section_area_m2(ring_radius_m, tube_diameter_ratio)
    return density_kg_m3 * s * ring_radius_m**3 / 4.0


def slug_mass_kg(density_kg_m3, ring_radius_m, slug_angle_rad, tube_diameter_ratio):
    """m_s = rho S beta R, kg."""
    s = cross_section_area_m2(ring_radius_m, tube_diameter_ratio)
    return density_kg_m3 * s * slug_angle_rad * ring_radius_m


def slug_centroid_offset_m(ring_radius_m: float, slug_angle_rad: float) -> float:
    """Distance of the slug's centre of mass from the ring centre, R sin(b/2)/(b/2), m."""
    half = 0.5 * slug_angle_rad
    return ring_radius_m * math.sin(half) / half


def thin_ring_moments(alpha, beta, scale):
    """Slug inertia about the ring centre in body axes (thin-ring formulas, spec 1).

    ``scale`` is rho S R^3 / 4 (kg m^2). Returns (Ix, Iy, Iz, Pxy) in kg m^2, with
        Ix  = scale [2 beta - sin 2(alpha+beta) + sin 2 alpha]
        Iy  = scale [2 beta + sin 2(alpha+beta) - sin 2 alpha]
        Iz  = 4 scale beta             (= rho S beta R^3)
        Pxy = scale [cos 2 alpha - cos 2(alpha+beta)]   (integral of x y dm)
    ``alpha`` may be an array.
    """
    s2a = np.sin(2.0 * alpha)
    s2ab = np.sin(2.0 * (alpha + beta))
    ix = scale * (2.0 * beta - s2ab + s2a)
    iy = scale * (2.0 * beta + s2ab - s2a)
    iz = 4.0 * scale * beta + 0.0 * alpha
    pxy = scale * (np.cos(2.0 * alpha) - np.cos(2.0 * (alpha + beta)))
    return ix, iy, iz, pxy


def blasius_coefficient(density_kg_m3, viscosity_m2_s, ring_radius_m, slug_angle_rad,
                        tube_diameter_ratio):
    """K of the Blasius torque Q = -K sign(a') |a'|^(7/4), N m s^(7/4).

    K = 0.316 rho P beta R^(15/4) / (8 (D/nu)^(1/4)), from the wall shear
    tau0 = (f/4) rho v^2 / 2 with f = 0.316 Rn^(-1/4), v = R a', acting on the
    wetted area P R beta at lever arm R (spec 2).
    """
    d = tube_diameter_ratio * ring_radius_m
    p = wetted_perimeter_m(ring_radius_m, tube_diameter_ratio)
    return (0.316 * density_kg_m3 * p * slug_angle_rad * ring_radius_m**3.75
            / (8.0 * (d / viscosity_m2_s) ** 0.25))


def reynolds_number(alpha_dot_rad_s, ring_radius_m, tube_diameter_ratio, viscosity_m2_s):
    """Rn = R D |a'| / nu (dimensionless); ``alpha_dot_rad_s`` may be an array."""
    d = tube_diameter_ratio * ring_radius_m
    return ring_radius_m * d * np.abs(alpha_dot_rad_s) / viscosity_m2_s


def blasius_torque(alpha_dot_rad_s, k):
    """Q = -K sign(a') |a'|^(7/4), N m."""
    return -k * np.sign(alpha_dot_rad_s) * np.abs(alpha_dot_rad_s) ** 1.75


def blasius_power(alpha_dot_rad_s, k):
    """Dissipation rate K |a'|^(11/4) >= 0, W (the energy leaving the system, -Q a')."""
    return k * np.abs(alpha_dot_rad_s) ** 2.75

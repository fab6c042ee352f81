"""The fluid slug of the ring damper: thin-ring inertia and wall friction.

All functions take SI inputs (m, rad, kg/m^3, m^2/s) and return SI outputs
(docs/model.md, state and equations). The slug occupies the ring arc
alpha <= s <= alpha + beta, in the body x-y plane, about body z.

Scalar kernels: the one home of each slug equation
--------------------------------------------------
:func:`ring_moments` (the thin-ring moments) and the friction laws
(:func:`blasius_law`, :func:`blasius_law_slope`, :func:`laminar_turbulent_law`,
:func:`laminar_turbulent_law_slope`, gathered in :data:`FRICTION_LAWS`;
:func:`blasius_law_roots` is the Blasius law in the MuJoCo callback's arithmetic)
are written once, with numpy functions on scalars, so the same source runs

* as plain Python or numpy (scalars, or arrays where noted),
* inside numba nopython code, the caller compiling it with ``numba.njit(kernel)``
  (the analytic right-hand side, the energy sink's slug equation),
* inside a numba ``cfunc`` (the native MuJoCo damping callback),

with the same IEEE operations in the same order everywhere. Every other module calls
them. A friction law is a :class:`FrictionLaw`; the configuration names it
(``AmapsConfig.friction_law``) and resolves it once with :func:`friction_law`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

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


def ring_moments(alpha, beta, scale):
    """Slug inertia about the ring centre in body axes (thin-ring formulas), a kernel.

    ``scale`` is rho S R^3 / 4 (kg m^2), ``alpha`` and ``beta`` in rad. Returns
    (Ix, Iy, Iz, Pxy) in kg m^2, with
        Ix  = scale [2 beta - sin 2(alpha+beta) + sin 2 alpha]
        Iy  = scale [2 beta + sin 2(alpha+beta) - sin 2 alpha]
        Iz  = 4 scale beta             (= rho S beta R^3)
        Pxy = scale [cos 2 alpha - cos 2(alpha+beta)]   (integral of x y dm)
    so that dIx/dalpha = 2 Pxy, dIy/dalpha = -2 Pxy, dPxy/dalpha = Iy - Ix.
    ``alpha`` may be an array (Iz is then still a scalar).
    """
    s2a = np.sin(2.0 * alpha)
    s2ab = np.sin(2.0 * (alpha + beta))
    ix = scale * (2.0 * beta - s2ab + s2a)
    iy = scale * (2.0 * beta + s2ab - s2a)
    iz = 4.0 * scale * beta
    pxy = scale * (np.cos(2.0 * alpha) - np.cos(2.0 * (alpha + beta)))
    return ix, iy, iz, pxy


def thin_ring_moments(alpha, beta, scale):
    """:func:`ring_moments` with Iz broadcast to the shape of ``alpha``, kg m^2."""
    ix, iy, iz, pxy = ring_moments(alpha, beta, scale)
    return ix, iy, iz + 0.0 * np.asarray(alpha, dtype=float), pxy


BLASIUS_FACTOR = 0.316
"""The paper's Blasius constant: f = 0.316 Rn^(-1/4) (the textbook value is 0.3164)."""

HAGEN_POISEUILLE_F_RN = 64.0
"""Hagen-Poiseuille (laminar pipe flow): f Rn = 64."""

LAMINAR_TURBULENT_RN = (HAGEN_POISEUILLE_F_RN / BLASIUS_FACTOR) ** (4.0 / 3.0)
"""Rn_c where 64/Rn = 0.316 Rn^(-1/4): (64/0.316)^(4/3) = 1189.39 (docs/model.md §3.1)."""


def blasius_coefficient(density_kg_m3, viscosity_m2_s, ring_radius_m, slug_angle_rad,
                        tube_diameter_ratio):
    """K of the Blasius torque Q = -K sign(a') |a'|^(7/4), N m s^(7/4).

    K = 0.316 rho P beta R^(15/4) / (8 (D/nu)^(1/4)), from the wall shear
    tau0 = (f/4) rho v^2 / 2 with f = 0.316 Rn^(-1/4), v = R a', acting on the
    wetted area P R beta at lever arm R (docs/model.md §3).
    """
    d = tube_diameter_ratio * ring_radius_m
    p = wetted_perimeter_m(ring_radius_m, tube_diameter_ratio)
    return (BLASIUS_FACTOR * density_kg_m3 * p * slug_angle_rad * ring_radius_m**3.75
            / (8.0 * (d / viscosity_m2_s) ** 0.25))


def reynolds_number(alpha_dot_rad_s, ring_radius_m, tube_diameter_ratio, viscosity_m2_s):
    """Rn = R D |a'| / nu (dimensionless); ``alpha_dot_rad_s`` may be an array."""
    d = tube_diameter_ratio * ring_radius_m
    return ring_radius_m * d * np.abs(alpha_dot_rad_s) / viscosity_m2_s


def blasius_law(alpha_dot_rad_s, k, crossover_rate_rad_s=0.0):
    """(Q, P) of the Blasius wall friction, a kernel: Q = -K sign(a')|a'|^(7/4) (N m),
    the generalized torque on the slug, and P = K|a'|^(11/4) = -Q a' >= 0 (W), the power
    it dissipates; a' in rad/s, K in N m s^(7/4) (:func:`blasius_coefficient`).
    ``crossover_rate_rad_s`` is the friction-law interface's second parameter
    (:class:`FrictionLaw`); Blasius is turbulent at every rate and ignores it.

    Arrays accepted; NaN rates give NaN. The powers are ``pow`` calls (the analytic
    reference's arithmetic since it was written); Python, numpy and numba all call
    the C library's ``pow`` for them, so the three agree bitwise.
    """
    mag = np.abs(alpha_dot_rad_s)
    return -k * np.copysign(mag**1.75, alpha_dot_rad_s), k * mag**2.75


def blasius_law_roots(alpha_dot_rad_s, k, crossover_rate_rad_s=0.0):
    """The Blasius (Q, P) of :func:`blasius_law` in the MuJoCo damping callback's
    arithmetic, a kernel (scalars only): |a'|^(3/4) = sqrt(|a'|) sqrt(sqrt(|a'|)),
    Q = -sign(a') K |a'| |a'|^(3/4), P = |Q| |a'|. Square roots are correctly rounded,
    so this is bitwise the same in every maths library; it agrees with
    :func:`blasius_law` to a few ulp (tests/test_kernels.py). Kept as the callback's form
    because the committed MuJoCo results depend on it bitwise: a final spin sense of the
    paper report (case H, free-flying model) changes with the last bit of the friction.
    ``crossover_rate_rad_s`` is ignored (as in :func:`blasius_law`).
    """
    a = abs(alpha_dot_rad_s)
    r = math.sqrt(a)
    q = k * (a * (r * math.sqrt(r)))
    return (q if alpha_dot_rad_s < 0.0 else -q), q * a


def blasius_law_slope(alpha_dot_rad_s, k, crossover_rate_rad_s=0.0):
    """dQ/da' = -(7/4) K |a'|^(3/4) of the Blasius torque, N m s (0 at a' = 0), a kernel
    (``crossover_rate_rad_s`` ignored)."""
    return -1.75 * k * np.abs(alpha_dot_rad_s) ** 0.75


def blasius_torque(alpha_dot_rad_s, k):
    """Q = -K sign(a') |a'|^(7/4), N m (:func:`blasius_law`)."""
    return blasius_law(alpha_dot_rad_s, k)[0]


def blasius_power(alpha_dot_rad_s, k):
    """Dissipation rate K |a'|^(11/4) >= 0, W (the energy leaving the system, -Q a')."""
    return blasius_law(alpha_dot_rad_s, k)[1]


def no_crossover_rate(viscosity_m2_s, ring_radius_m, tube_diameter_ratio):
    """The crossover rate of a law without one (Blasius): 0 rad/s."""
    return 0.0


def laminar_turbulent_crossover_rate(viscosity_m2_s, ring_radius_m, tube_diameter_ratio):
    """a_c = Rn_c nu_f / (R D), rad/s: the slug rate at which Rn = R D |a'| / nu_f equals
    :data:`LAMINAR_TURBULENT_RN`, where Hagen-Poiseuille and Blasius give the same f."""
    d = tube_diameter_ratio * ring_radius_m
    return LAMINAR_TURBULENT_RN * viscosity_m2_s / (ring_radius_m * d)


def laminar_turbulent_law(alpha_dot_rad_s, k, crossover_rate_rad_s):
    """(Q N m, P W) of the laminar-turbulent wall friction, a kernel (docs/model.md §3.1):
    the Darcy factor f = 64/Rn (Hagen-Poiseuille) below Rn_c and f = 0.316 Rn^(-1/4)
    (Blasius) above, continuous at Rn_c (:data:`LAMINAR_TURBULENT_RN`). With K the Blasius
    coefficient (:func:`blasius_coefficient`) and a_c = ``crossover_rate_rad_s`` (rad/s,
    > 0; :func:`laminar_turbulent_crossover_rate`):

        |a'| >= a_c:  Q = -K sign(a') |a'|^(7/4),  P = K |a'|^(11/4)     (Blasius)
        |a'| <  a_c:  Q = -K a_c^(3/4) a',          P = K a_c^(3/4) a'^2  (laminar)

    K a_c^(3/4) = 8 pi rho nu_f beta R^3, the Hagen-Poiseuille torque per unit rate. Written
    without a branch, with m = max(|a'|, a_c) and r = |a'| / m (r = 1 exactly when
    turbulent): Q = -K sign(a') m^(7/4) r and P = (K m^(11/4)) r^2, so at and above a_c
    the result is bitwise :func:`blasius_law`'s; arrays accepted; NaN rates give NaN.
    Q is continuous (C^0) with a slope that jumps by the factor 7/4 at |a'| = a_c.
    """
    mag = np.abs(alpha_dot_rad_s)
    m = np.maximum(mag, crossover_rate_rad_s)
    r = mag / m
    return -k * np.copysign(m**1.75 * r, alpha_dot_rad_s), (k * m**2.75) * (r * r)


def laminar_turbulent_law_slope(alpha_dot_rad_s, k, crossover_rate_rad_s):
    """dQ/da' of :func:`laminar_turbulent_law`, N m s, a kernel: -K a_c^(3/4) below a_c,
    -(7/4) K |a'|^(3/4) at and above (the value at |a'| = a_c is the turbulent side's)."""
    m = np.maximum(np.abs(alpha_dot_rad_s), crossover_rate_rad_s)
    lam = np.abs(alpha_dot_rad_s) < crossover_rate_rad_s
    return -k * m**0.75 * (1.0 + 0.75 * (1.0 - lam))


# ------------------------------------------------------------------- friction laws
@dataclass(frozen=True)
class FrictionLaw:
    """A wall-friction law of the slug: its kernels and its coefficient.

    Adding a law is one new entry of :data:`FRICTION_LAWS` (kernels of the same
    signatures) plus its tests; the analytic right-hand side, the energy sink, the
    stability code and the MuJoCo damping callback all take the law from here.
    """

    name: str
    law: Callable
    """Kernel (a' rad/s, coefficient, crossover rate rad/s) -> (Q N m, P W)."""
    callback_law: Callable
    """The same law as the MuJoCo damping callback evaluates it (scalar kernel; may be
    ``law`` itself, and should be for a new law)."""
    slope: Callable
    """Kernel (a' rad/s, coefficient, crossover rate) -> dQ/da', N m s."""
    coefficient: Callable
    """(density kg/m^3, viscosity m^2/s, R m, beta rad, D/R) -> the law's coefficient."""
    crossover_rate: Callable = no_crossover_rate
    """(viscosity m^2/s, R m, D/R) -> the law's second parameter, the slug rate a_c
    (rad/s) at which it changes regime (0: none). Every kernel takes (a', coefficient,
    crossover rate)."""


FRICTION_LAWS: dict[str, FrictionLaw] = {
    "blasius": FrictionLaw("blasius", blasius_law, blasius_law_roots, blasius_law_slope,
                           blasius_coefficient),
    "laminar-turbulent": FrictionLaw("laminar-turbulent", laminar_turbulent_law,
                                     laminar_turbulent_law, laminar_turbulent_law_slope,
                                     blasius_coefficient, laminar_turbulent_crossover_rate),
}
"""Friction laws by configuration name (``AmapsConfig.friction_law``)."""


def friction_law(name: str) -> FrictionLaw:
    """The law called ``name``; KeyError for an unknown one (the configuration checks
    the name first and raises a one-line ConfigError)."""
    return FRICTION_LAWS[name]

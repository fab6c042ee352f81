"""Benchmark problems with closed forms (docs/model.md §17), pure numpy/scipy.

Each problem is a small record in the shape of scipy's ``test_ivp.py``: the configuration
and initial state, the engine model it needs, the run's length and sampling, the quantity
measured from a run's columns, its closed-form value and the tolerance with its reason.
:mod:`amaps_mj.reports.benchmarks` runs every available engine over every problem its
declared models and options allow; nothing here knows an engine.

Families (:data:`FAMILIES`):

``torque-free``
    The bus alone (engine model ``rigid``). The polhode period P = 4 K(m) / lam of the
    body rates (:class:`analytic.rigid_exact.RigidSolution`) in the minor and the major
    family and near the separatrix; the flip interval P / 2 of the intermediate-axis
    (Dzhanibekov) motion; the attitude against the third-kind integral.
``slug damping``
    Steady spin about body z (the ring axis) with the slug turning relative to the ring
    under the laminar law: with wx = wy = 0, hz and the slug's momentum decouple from
    the transverse motion exactly, and the slug rate decays as exp(-c (1/Iz + 1/A) t),
    exactly (while |a'| stays below the crossover rate a_c).
``energy-sink growth``
    Spin about the minor axis with a linear friction law (the laminar branch of the
    laminar-turbulent law), started on the growing nutation eigenvector of the
    linearization (:func:`analytic.stability.linear_modes`): the run's nutation grows as
    exp(Re(lambda) t) with no other mode excited at first order, so a two-parameter fit
    (:func:`damped_sinusoid_fit`) gives the rate to many digits.

Measurements are defined so that their own error (the *method floor*) is known and lies
below the tolerance: the period from zero crossings refined by a local degree-5
polynomial (error O(h^6) in the sample spacing h), checked on samples of the exact
solution (:meth:`Problem.method_floor`); the growth rate from a variable-projection
least-squares fit whose floor is the O(eps^2) nonlinearity of a start at amplitude eps.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from analytic import discrete_model as dm
from analytic.config import AmapsConfig, case_config
from analytic.errors import AmapsError

FAMILIES = ("torque-free", "energy-sink growth", "slug damping")


class BenchmarkError(AmapsError):
    """A measurement that cannot be made from a run (one-line message)."""


@dataclass(frozen=True)
class Problem:
    """One benchmark problem (module docstring), SI units.

    ``measure(columns)`` returns the quantity from a run's sampled columns
    (:data:`analytic.run.COLUMNS`); ``error(measured)`` is its relative error against
    ``reference`` (``absolute`` problems: the measured value is itself the error, in the
    quantity's unit). ``steps`` holds the fixed-step ladders by nominal integrator
    order (s, coarse to fine), ``rtols`` the ladder of an adaptive engine.
    """

    name: str
    family: str
    description: str
    model: str
    """The engine model it needs: ``rigid`` (the bus alone) or ``full`` (pinned bus,
    hinged slug)."""
    cfg: AmapsConfig
    t_end_s: float
    sample_dt_s: float
    """The sampling interval asked for, s (a fixed-step engine samples at the nearest
    whole number of steps)."""
    quantity: str
    """What is measured, with its unit."""
    reference: float
    reference_source: str
    """The closed form the reference comes from."""
    measure: Callable[[Mapping[str, np.ndarray]], float]
    tolerance: float
    tolerance_reason: str
    steps: Mapping[int, tuple[float, ...]] = field(default_factory=dict)
    rtols: tuple[float, ...] = (1e-11, 1e-12, 1e-13, 1e-14)
    absolute: bool = False
    floor: Callable[[], float] | None = None
    """The measurement's own error on exact data (relative; absolute problems: in the
    quantity's unit), None where it needs a run (see :meth:`method_floor`)."""
    floor_source: str = ""
    rounding_gain: float = 1.0
    """How much larger the engine's relative rounding is in the measured quantity than in
    the state: 1 / (the measured signal's size relative to the state), e.g. 1/eps for a
    perturbation of relative size eps, or the quantity's conditioning on the energy
    (:func:`energy_conditioning`: 3e4 next to the separatrix)."""
    crosscheck: Callable[[], float] | None = None
    """The reference by a second, independent closed form (e.g. scipy's K(m), the roots of
    the hand-derived characteristic polynomial); the report prints the two side by side."""
    crosscheck_source: str = ""
    sign_matters: bool = False
    """True where the sign of the quantity is the physics (a growth rate: growth or
    decay): a measured value of the other sign is reported as a qualitative error."""

    def error(self, measured: float) -> float:
        """|measured - reference| relative to |reference| (absolute problems: |measured|)."""
        if self.absolute:
            return abs(measured - self.reference)
        return abs(measured - self.reference) / abs(self.reference)

    def crosscheck_value(self) -> float | None:
        """The reference by its second closed form (see ``crosscheck``)."""
        return None if self.crosscheck is None else float(self.crosscheck())

    def method_floor(self) -> float | None:
        """The error of the measurement itself (see ``floor``)."""
        return None if self.floor is None else float(self.floor())


# ------------------------------------------------------------------------ measurement
def refined_zero_crossings(t: np.ndarray, x: np.ndarray, points: int = 6) -> np.ndarray:
    """Times where the sampled smooth signal x changes sign, s: each sign change between
    samples i and i+1 refined by the root, in [t_i, t_i+1], of the polynomial of degree
    points - 1 through the ``points`` samples around it (interpolation error O(h^points)
    for a sample spacing h). Sign changes too near either end are left out."""
    t = np.asarray(t, float)
    x = np.asarray(x, float)
    s = np.signbit(x)
    idx = np.nonzero(s[1:] != s[:-1])[0]
    half = points // 2
    out = []
    for i in idx:
        lo, hi = i - half + 1, i + half + 1
        if lo < 0 or hi > t.size:
            continue
        tw, xw = t[lo:hi] - t[i], x[lo:hi]
        scale = tw[-1] - tw[0]
        poly = np.polynomial.Polynomial.fit(tw / scale, xw, points - 1, domain=[-1, 1],
                                            window=[-1, 1])
        span = (t[i + 1] - t[i]) / scale
        roots = poly.roots()
        real = roots[np.abs(roots.imag) <= 1e-9].real
        inside = real[(real >= -1e-12) & (real <= span + 1e-12)]
        if inside.size:
            out.append(t[i] + scale * float(inside[np.argmin(np.abs(inside - 0.5 * span))]))
    return np.asarray(out)


def crossing_interval(t: np.ndarray, x: np.ndarray) -> float:
    """The mean interval between successive zero crossings of x, s: the least-squares
    slope of the refined crossing times against their index (errors of the first and
    last crossings averaged over the whole run)."""
    z = refined_zero_crossings(t, x)
    if z.size < 3:
        raise BenchmarkError(f"{z.size} zero crossings in the run; the interval needs at "
                             "least 3 (a longer run or a closer sampling)")
    n = np.arange(z.size, dtype=float)
    return float(np.polyfit(n, z, 1)[0])


def _period_from_columns(columns: Mapping[str, np.ndarray], column: str,
                         per_interval: float) -> float:
    return per_interval * crossing_interval(columns["t_s"], columns[column])


def damped_sinusoid_fit(t: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(sigma 1/s, omega rad/s) of the least-squares fit x(t) = exp(sigma t) (a cos omega t
    + b sin omega t) (variable projection: a, b solved linearly for each sigma, omega).

    The starting point comes from the data alone: omega from the mean interval of the
    zero crossings, sigma from the ratio of the signal's rms over its last and first
    quarters."""
    from scipy.optimize import least_squares

    t = np.asarray(t, float)
    x = np.asarray(x, float)
    t0 = t[0]
    tt = t - t0
    omega0 = math.pi / crossing_interval(t, x)
    q = max(2, t.size // 4)
    span = tt[-q:].mean() - tt[:q].mean()
    sigma0 = math.log(np.sqrt(np.mean(x[-q:] ** 2)) / np.sqrt(np.mean(x[:q] ** 2))) / span

    def basis(p):
        e = np.exp(p[0] * tt)
        return np.column_stack([e * np.cos(p[1] * tt), e * np.sin(p[1] * tt)])

    def resid(p):
        m = basis(p)
        coef, *_ = np.linalg.lstsq(m, x, rcond=None)
        return m @ coef - x

    scale = [max(abs(sigma0), 1e-3 / span), omega0]
    sol = least_squares(resid, [sigma0, omega0], x_scale=scale, xtol=1e-15, ftol=1e-15,
                        gtol=1e-15, method="lm")
    return float(sol.x[0]), float(sol.x[1])


def _fit_from_columns(columns: Mapping[str, np.ndarray], column: str, part: int) -> float:
    """sigma (part 0, 1/s) or omega (part 1, rad/s) of :func:`damped_sinusoid_fit` on a
    column."""
    return damped_sinusoid_fit(columns["t_s"], columns[column])[part]


def _attitude_error(columns: Mapping[str, np.ndarray], cfg: AmapsConfig) -> float:
    """max over the run of the rotation angle between the run's attitude and the exact
    solution's (third-kind integral) from the configuration's initial state, rad."""
    from analytic.rigid_exact import rotation_angle

    sol = bus_rigid_solution(cfg)
    q = np.column_stack([columns["qw"], columns["qx"], columns["qy"], columns["qz"]])
    return float(np.max(rotation_angle(q, sol.quat(np.asarray(columns["t_s"], float)))))


# --------------------------------------------------------------------------- rigid
def bus_rigid_solution(cfg: AmapsConfig):
    """The exact torque-free motion of the configuration's bus (moments B, C, A on body x,
    y, z) from its initial state (:func:`analytic.discrete_model.initial_state`)."""
    from analytic.rigid_exact import RigidSolution

    y = dm.initial_state(cfg, "full")
    moments = np.array([cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2])
    return RigidSolution(list(moments), y[dm.IDX_H] / moments, y[dm.IDX_Q])


def rigid_config(theta0_deg: float, tilt_direction_deg: float = 0.0) -> AmapsConfig:
    """Case K's bus at w0 = 1 rad/s with the initial tilt theta0 (deg) in the direction
    tilt_direction (deg) (docs/model.md §6): the torque-free problems' start."""
    return case_config("K", spin_rate_rad_s=1.0, theta0_rad=math.radians(theta0_deg),
                       tilt_direction_rad=math.radians(tilt_direction_deg))


def _exact_samples_floor(cfg: AmapsConfig, t_end_s: float, sample_dt_s: float,
                         column_index: int, per_interval: float) -> float:
    sol = bus_rigid_solution(cfg)
    t = np.arange(0.0, t_end_s + 0.5 * sample_dt_s, sample_dt_s)
    measured = per_interval * crossing_interval(t, sol.omega(t)[:, column_index])
    target = sol.period * per_interval / 2.0
    return abs(measured - target) / target


def _period_crosscheck(cfg: AmapsConfig, per_interval: float) -> float:
    """per_interval / 2 x P with P = 4 K(m) / lam from scipy's complete elliptic integral
    (``ellipkm1`` of 1 - m, accurate next to the separatrix) instead of the exact
    solution's own arithmetic-geometric mean."""
    from scipy.special import ellipkm1

    sol = bus_rigid_solution(cfg)
    return per_interval / 2.0 * 4.0 * float(ellipkm1(sol.m1)) / sol.lam


def energy_conditioning(cfg: AmapsConfig, step: float = 1e-9) -> float:
    """|d ln P / d ln T| at fixed |h| for the configuration's bus: how much a relative
    error in the energy (rounding, which every engine's invariants carry) moves the
    period. Central difference over h moved on the sphere |h| = H along the gradient of
    T (relative size ``step``: next to the separatrix the period is far from linear over
    1e-6, so the step stays small; rounding leaves 1e-16 / step = 1e-7 of the ratio); the
    period is a function of T and |h| alone, so any move on the sphere that changes T
    gives the same ratio (2.7e5 at 1 - m = 1e-6, 1.2e3 for the flip interval's start)."""
    from analytic.rigid_exact import RigidSolution

    sol = bus_rigid_solution(cfg)
    moments = np.array([cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2])
    h = moments * sol.w0_body
    h_mag = float(np.linalg.norm(h))
    w = h / moments
    g = w - (w @ h) / h_mag**2 * h
    g = g / np.linalg.norm(g)
    out = []
    for sign in (1.0, -1.0):
        hp = h + sign * step * h_mag * g
        hp *= h_mag / np.linalg.norm(hp)
        sp = RigidSolution(list(moments), hp / moments)
        out.append((sp.energy, sp.period))
    (t1, p1), (t2, p2) = out
    return abs(math.log(p1 / p2) / math.log(t1 / t2))


RIGID_STEPS = {4: (0.1, 0.05, 0.025), 1: (0.004, 0.002, 0.001)}
"""Fixed steps of the torque-free problems, s (rate bound near 1 rad/s: RK4 Omega dt 0.1
to 0.025 rad, Euler 4e-3 to 1e-3 rad, inside the MuJoCo engine's step rule)."""

PERIOD_TOLERANCE = 1e-7
PERIOD_REASON = ("seven digits of the period: the exact solution holds it to 1e-14 and the "
                 "crossing refinement on its samples to the method floor (below 1e-10); RK4's "
                 "phase error at Omega dt 0.025 rad, (Omega dt)^4 / 120 per radian = 3e-9, "
                 "lies below it, a first-order integrator's does not")


def _rigid_problem(name: str, description: str, cfg: AmapsConfig, n_periods: float,
                   per_interval: float, quantity: str) -> Problem:
    sol = bus_rigid_solution(cfg)
    if not math.isfinite(sol.period):
        raise BenchmarkError(f"{name}: the start lies on the separatrix (no period)")
    t_end = n_periods * sol.period
    sample = sol.period / 200.0
    return Problem(
        name=name, family="torque-free", description=description, model="rigid", cfg=cfg,
        t_end_s=t_end, sample_dt_s=sample, quantity=quantity,
        reference=sol.period * per_interval / 2.0,
        reference_source=(f"{per_interval / 2:g} x P, P = 4 K(m) / lam (m = {sol.m:.12g}, "
                          f"{sol.family} family): analytic.rigid_exact"),
        measure=functools.partial(_period_from_columns, column="wx_rad_s",
                                  per_interval=per_interval),
        tolerance=PERIOD_TOLERANCE, tolerance_reason=PERIOD_REASON, steps=RIGID_STEPS,
        floor=functools.partial(_exact_samples_floor, cfg, t_end, sample, 0, per_interval),
        floor_source="the same measurement on samples of the exact solution",
        crosscheck=functools.partial(_period_crosscheck, cfg, per_interval),
        crosscheck_source="4 K(m) / lam with scipy.special.ellipkm1",
        rounding_gain=max(1.0, energy_conditioning(cfg)))


def polhode_period(family: str) -> Problem:
    """The polhode period in the ``minor`` or ``major`` family (theta0 60 or 10 deg;
    the separatrix of case K's bus lies at theta0 = 19.9 deg), from the zero crossings of
    the intermediate-axis rate wx (w2 = a2 sn u: zeros every P / 2)."""
    theta = {"minor": 60.0, "major": 10.0}[family]
    cfg = rigid_config(theta)
    return _rigid_problem(
        f"polhode_period_{family}", f"torque-free bus, {family} family (theta0 = {theta:g} "
        "deg): period of the body rates", cfg, 12, 2.0, "polhode period P, s")


def separatrix_theta0_deg(m1: float) -> float:
    """The theta0 (deg, tilt about body x) of case K's bus whose motion lies in the minor
    family with 1 - m = m1 (0 < m1 < 1), by root finding on the exact solution's m1
    (log m1 rises monotonically from the separatrix to pure minor-axis spin)."""
    from scipy.optimize import brentq

    cfg = rigid_config(45.0)
    # On the separatrix T = H^2 / (2 B): sin^2 theta0 (1/C - 1/A) = 1/B - 1/A.
    s2 = (1 / cfg.B_kg_m2 - 1 / cfg.A_kg_m2) / (1 / cfg.C_kg_m2 - 1 / cfg.A_kg_m2)
    sep = math.degrees(math.asin(math.sqrt(s2)))

    def gap(theta):
        return math.log(bus_rigid_solution(rigid_config(theta)).m1) - math.log(m1)

    return brentq(gap, sep + 1e-9, 89.0, xtol=1e-13)


def near_separatrix_period(m1: float = 1e-6) -> Problem:
    """The polhode period in the minor family just outside the separatrix (1 - m = m1):
    K(m) ~ ln(4 / sqrt(m1)) makes the period, and its error, sensitive to the energy."""
    theta = separatrix_theta0_deg(m1)
    cfg = rigid_config(theta)
    return _rigid_problem(
        "polhode_period_near_separatrix",
        f"torque-free bus next to the separatrix (1 - m = {m1:g}, theta0 = {theta:.9f} "
        "deg): period of the body rates", cfg, 6, 2.0, "polhode period P, s")


def flip_interval(tilt_direction_deg: float = 89.0) -> Problem:
    """The intermediate-axis (Dzhanibekov) motion: h starts near body x (the intermediate
    axis; theta0 = 0, tilted toward body z by 90 - tilt_direction deg), and the body
    flips every P / 2, the interval between sign changes of wx."""
    cfg = rigid_config(0.0, tilt_direction_deg)
    return _rigid_problem(
        "flip_interval", f"torque-free bus started {90 - tilt_direction_deg:g} deg from the "
        "intermediate axis: interval between flips (sign changes of wx)", cfg, 8, 1.0,
        "flip interval P / 2, s")


def attitude_problem() -> Problem:
    """The attitude over 10 polhode periods of the minor family against the exact
    solution's (the precession angle from the elliptic integral of the third kind)."""
    cfg = rigid_config(60.0)
    sol = bus_rigid_solution(cfg)
    return Problem(
        name="attitude_third_kind", family="torque-free",
        description="torque-free bus, minor family (theta0 = 60 deg): attitude over 10 "
                    "periods", model="rigid", cfg=cfg, t_end_s=10 * sol.period,
        sample_dt_s=sol.period / 50.0, quantity="max attitude error, rad",
        reference=0.0, reference_source="exact attitude (Pi(n; am u | m)): analytic.rigid_exact",
        measure=functools.partial(_attitude_error, cfg=cfg), tolerance=1e-7,
        tolerance_reason=("1e-7 rad over 10 periods: RK4's a-priori phase bound "
                          "(Omega dt)^4 Omega t / 120 at Omega dt 0.025 rad is 2e-8 rad here"),
        steps=RIGID_STEPS, absolute=True, floor=functools.partial(float, 0.0),
        floor_source="none: the reference is the exact solution itself")


# ------------------------------------------------------------------------- growth
GROWTH_AMPLITUDE = 1e-5
"""Amplitude eps of the start on the growing eigenvector (|dh| / |h|): the fit's floor is
the O(eps^2) nonlinearity, about 4e-9 relative at 1e-5 and 2.5e-7 at 1e-4, while the
integrator's absolute error relative to the perturbation grows as 1/eps."""

GROWTH_STEPS = {
    "K": {4: (0.2, 0.1, 0.05, 0.025), 1: (0.005, 0.0025)},
    "D": {4: (1.0, 0.5, 0.25, 0.125), 1: (0.025, 0.0125)},
    "H": {4: (0.1, 0.05, 0.025, 0.0125), 1: (0.0025, 0.00125)},
}
"""Fixed steps of the growth problems by case, s: each divides the 1 s sampling and lies
at Omega dt = 0.34 .. 0.04 rad (RK4) and 0.0084 .. 0.0042 rad (first order), within the
MuJoCo engine's step rule (first order: Omega dt <= 0.01 rad), Omega its rate bound
(1.68, 0.266 and 3.56 rad/s for K, D and H)."""


def eigenvector_start(cfg: AmapsConfig, law: str, eps: float = GROWTH_AMPLITUDE,
                      axis: str = "y") -> tuple[AmapsConfig, complex]:
    """The configuration that starts spin about ``axis`` on the growing eigenvector of the
    ``law`` linearization (:func:`analytic.stability.linear_modes`), and its eigenvalue.

    The start is the equilibrium moved by eps |h| u / |u_h|, u = Re(v e^{i phi}) with the
    phase phi that makes u's h part u_h largest (a real start on the mode pair lambda,
    conj(lambda)), written as theta0, tilt_direction, alpha0 and alpha-dot0 (docs/model.md §6):
    h = |h| (sin d sin chi, cos d, sin d cos chi), d = 90 deg - theta0.
    """
    from analytic.stability import full_state, linear_modes

    if axis != "y":
        raise BenchmarkError("the eigenvector start is written for spin about body y")
    modes = linear_modes(cfg.replace(friction_law=law), axis, law)
    lam, v = modes.growing_mode()
    h_rows = [i for i, c in enumerate(modes.coords) if c < 3]
    # The phase that makes the real start's h part largest: u = Re(v e^{i phi}).
    phi = -0.5 * np.angle(np.sum(v[h_rows] ** 2))
    u = (v * np.exp(1j * phi)).real
    dz = eps * cfg.h_mag * u / np.linalg.norm(u[h_rows])
    z = modes.perturbed_state(dz)
    hx, hz = z[0], z[2]
    d = math.asin(math.hypot(hx, hz) / cfg.h_mag)
    adot = float(dm.body_rates(full_state(z), modes.params)[1])
    start = cfg.replace(friction_law=law, theta0_rad=0.5 * math.pi - d,
                        tilt_direction_rad=math.atan2(hx, hz), alpha0_rad=float(z[3]),
                        alpha_dot0_rad_s=adot)
    return start, lam


FLOOR_RTOL = 1e-15
"""The tolerance of the growth problems' floor run (DOP853, the analytic model): the
finest the domain allows, a decade below the analytic engine's default, so that its
integration error lies below the O(eps^2) nonlinearity it measures."""


def _growth_floor(cfg: AmapsConfig, t_end_s: float, sample_dt_s: float, part: int,
                  reference: float) -> float:
    """The fit's own error on the analytic model at FLOOR_RTOL from the same start: the
    O(eps^2) nonlinearity of the finite amplitude (what no engine's step can remove)."""
    from analytic.integrate import integrate

    run = integrate(cfg, "full", t_end_s=t_end_s, sample_dt_s=sample_dt_s, rtol=FLOOR_RTOL)
    value = _fit_from_columns(run.columns, "hx_kg_m2_s", part)
    return abs(value - reference) / abs(reference)


def _characteristic_root(cfg: AmapsConfig, law: str, lam: complex, part: int) -> float:
    """Re or Im (``part`` 0 or 1) of the root of the closed-form characteristic polynomial
    (:func:`analytic.stability.minor_axis_characteristic_polynomial`) nearest lambda."""
    from analytic.stability import minor_axis_characteristic_polynomial

    law_cfg = cfg.replace(friction_law=law)
    c = -float(law_cfg.friction.slope(0.0, law_cfg.friction_coefficient,
                                      law_cfg.friction_crossover_rate_rad_s))
    roots = np.roots(minor_axis_characteristic_polynomial(law_cfg, c))
    root = roots[np.argmin(np.abs(roots - lam))]
    return float(root.real) if part == 0 else float(abs(root.imag))


def _linear_problem(case: str, law: str, t_end_s: float, part: int) -> Problem:
    cfg, lam = eigenvector_start(case_config(case), law)
    reference = lam.real if part == 0 else abs(lam.imag)
    what = ("growth rate sigma, 1/s", "Re") if part == 0 else ("nutation frequency omega, "
                                                                "rad/s", "Im")
    tol, reason = ((1e-6, "six digits of the rate (it sets the transfer time; 1e-6 of an "
                          "hour is 4 ms), above the fit's O(eps^2) floor") if part == 0 else
                   (1e-9, "nine digits of the frequency: it is known to rounding from the "
                          "eigenvalue, and the fit holds it far better than the rate (a "
                          "phase over ~100 cycles against an amplitude ratio of e^0.5)"))
    kind = "growth" if part == 0 else "frequency"
    return Problem(
        name=f"nutation_{kind}_{case}", family="energy-sink growth",
        description=f"case {case}, {law} law (its laminar branch: a linear damper), spin "
                    f"about the minor axis, start on the growing eigenvector (eps = "
                    f"{GROWTH_AMPLITUDE:g}): {what[0].split(',')[0]} of the nutation over "
                    f"{t_end_s:g} s",
        model="full", cfg=cfg, t_end_s=t_end_s, sample_dt_s=1.0, quantity=what[0],
        reference=reference,
        reference_source=(f"{what[1]}(lambda) of the linearization (analytic.stability."
                          f"linear_modes; lambda = {lam.real:.12g} + {lam.imag:.12g} i 1/s; "
                          "the roots of the closed-form characteristic polynomial agree)"),
        measure=functools.partial(_fit_from_columns, column="hx_kg_m2_s", part=part),
        tolerance=tol, tolerance_reason=reason, steps=GROWTH_STEPS[case],
        floor=functools.partial(_growth_floor, cfg, t_end_s, 1.0, part, reference),
        rounding_gain=1.0 / GROWTH_AMPLITUDE,
        floor_source=f"the fit on the analytic model at rtol {FLOOR_RTOL:g} (the O(eps^2) "
                     "nonlinearity of the start's amplitude)", sign_matters=part == 0,
        crosscheck=functools.partial(_characteristic_root, case_config(case), law, lam, part),
        crosscheck_source="the root of the closed-form characteristic polynomial "
                          "(docs/model.md §17.3)")


def nutation_growth(case: str = "K", law: str = "laminar-turbulent",
                    t_end_s: float = 2000.0) -> Problem:
    """The linear growth rate of nutation about the minor axis (the energy-sink
    instability) against Re(lambda) of the linearization, the start on its eigenvector."""
    return _linear_problem(case, law, t_end_s, 0)


def nutation_frequency(case: str = "K", law: str = "laminar-turbulent",
                       t_end_s: float = 2000.0) -> Problem:
    """The nutation frequency of the same run against Im(lambda)."""
    return _linear_problem(case, law, t_end_s, 1)


# --------------------------------------------------------------------------- slug
def _decay_from_columns(columns: Mapping[str, np.ndarray], column: str) -> float:
    """The rate sigma (1/s) of x = x0 exp(sigma t): the least-squares slope of log|x|."""
    t = np.asarray(columns["t_s"], float)
    x = np.abs(np.asarray(columns[column], float))
    if np.any(x == 0.0):
        raise BenchmarkError(f"{column} reaches zero: not an exponential decay")
    return float(np.polyfit(t, np.log(x), 1)[0])


def slug_spin_down(case: str = "K", fraction_of_crossover: float = 0.5,
                   t_end_s: float = 2000.0) -> Problem:
    """Spin about body z (theta0 = 0) with the slug started at a' = fraction x a_c under
    the laminar-turbulent law: the slug rate decays at exactly -c (1/Iz + 1/A).

    With wx = wy = 0 (h along body z for all time), hz = (A + Iz) wz + Iz a' and
    p_alpha = Iz (wz + a') give a' = p_alpha (1/Iz + 1/A) - hz / A, and dp_alpha/dt = -c a'
    (dT/dalpha vanishes with the transverse rates), so da'/dt = -c (1/Iz + 1/A) a'."""
    base = case_config(case, friction_law="laminar-turbulent")
    a_c = base.friction_crossover_rate_rad_s
    cfg = base.replace(theta0_rad=0.0, alpha_dot0_rad_s=fraction_of_crossover * a_c)
    c = -float(cfg.friction.slope(0.0, cfg.friction_coefficient, a_c))
    rate = -c * (1.0 / cfg.slug_Iz_kg_m2 + 1.0 / cfg.A_kg_m2)
    w_spin = cfg.h_mag / (cfg.A_kg_m2 + cfg.slug_Iz_kg_m2)
    return Problem(
        name=f"slug_spin_down_{case}", family="slug damping",
        description=f"case {case}, spin about the ring axis (theta0 = 0), the slug started "
                    f"at {fraction_of_crossover:g} of the crossover rate under the "
                    f"laminar-turbulent law: decay rate of the slug rate over {t_end_s:g} s",
        model="full", cfg=cfg, t_end_s=t_end_s, sample_dt_s=1.0,
        quantity="decay rate of a', 1/s", reference=rate,
        reference_source=(f"-c (1/Iz + 1/A), c = K a_c^(3/4) = {c:.9g} N m s, Iz = "
                          f"{cfg.slug_Iz_kg_m2:.9g}, A = {cfg.A_kg_m2:.9g} kg m^2 (exact: "
                          "the slug decouples from the transverse motion at theta0 = 0)"),
        measure=functools.partial(_decay_from_columns, column="alpha_dot_rad_s"),
        tolerance=1e-8,
        tolerance_reason=("eight digits: the rate is exact, the fit of log|a'| exact for an "
                          "exponential; the slug rate is 3e-3 of the spin rate, so the "
                          "state's rounding enters a' 400 times larger"),
        steps=GROWTH_STEPS[case], rounding_gain=w_spin / (fraction_of_crossover * a_c),
        floor=functools.partial(float, 0.0),
        floor_source="none: the decay is exactly exponential and the fit exact for it",
        sign_matters=True)


# --------------------------------------------------------------------------- suite
def problems(quick: bool = False) -> list[Problem]:
    """The benchmark problems; ``quick``: one of each family, shorter (the tests' subset)."""
    if quick:
        return [polhode_period("minor"), nutation_growth("K", t_end_s=1000.0),
                slug_spin_down("K", t_end_s=1000.0)]
    return [polhode_period("minor"), polhode_period("major"), near_separatrix_period(),
            flip_interval(), attitude_problem(), nutation_growth("K"), nutation_frequency("K"),
            nutation_growth("D"), nutation_growth("H", t_end_s=4000.0), slug_spin_down("K")]

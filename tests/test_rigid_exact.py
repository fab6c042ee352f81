"""The exact torque-free solution (analytic/rigid_exact.py) against a tight integrator.

The reference "truth" is scipy's DOP853 at rtol 1e-12 on Euler's equations
I w' = (I w) x w plus the quaternion kinematics q' = q (x) (0, w) / 2. Every
tolerance says why it is what it is. Errors are reported relative to |w(0)|
for rates and as a rotation angle (rad) for the attitude.
"""

from __future__ import annotations

import itertools
import math

import mpmath
import numpy as np
import pytest
from scipy.integrate import quad, solve_ivp

from analytic.errors import AmapsError
from analytic.rigid_exact import (
    RigidSolution,
    _ellipj_agm,
    quat_313,
    quat_conj,
    quat_mul,
    quat_to_matrix,
    rigid_solution,
    rotation_angle,
)

# The AMAPS rigid assembly (docs/model.md §1, §2.1): B (intermediate) on x, C (minor) on y,
# A (major) on z, kg m^2.
A_SI, B_SI, C_SI = 9382.26, 7036.70, 2420.14
AMAPS_I = np.array([B_SI, C_SI, A_SI])

RTOL = 1e-12


def _rhs(t, y, inertia):
    w, q = y[:3], y[3:]
    return np.concatenate([np.cross(inertia * w, w) / inertia,
                           0.5 * quat_mul(q, np.array([0.0, *w]))])


def integrate(inertia, w0, q0, t_eval):
    """DOP853, rtol 1e-12, atol 1e-14 of the scale (|w0| for rates, 1 for q); t_eval sorted."""
    wn = float(np.linalg.norm(w0))
    atol = np.r_[[1e-14 * wn] * 3, [1e-14] * 4]
    t_end = float(t_eval[-1]) if abs(t_eval[-1]) >= abs(t_eval[0]) else float(t_eval[0])
    sol = solve_ivp(_rhs, (0.0, t_end), np.r_[w0, q0], method="DOP853", rtol=RTOL, atol=atol,
                    t_eval=t_eval, args=(np.asarray(inertia, float),))
    assert sol.success, sol.message
    return sol.y[:3].T, sol.y[3:].T


def compare(sol, t):
    """(max rate error / |w0|, max rotation-angle error rad) against the integrator."""
    w_num, q_num = integrate(sol.inertia_body, sol.w0_body, sol.q0, t)
    ew = np.abs(sol.omega(t) - w_num).max() / np.linalg.norm(sol.w0_body)
    eq = rotation_angle(sol.quat(t), q_num).max()
    return ew, eq


def sorted_axes(inertia):
    """Body indices of the major, intermediate, minor axes."""
    return np.argsort(-np.asarray(inertia), kind="stable")


def state_with_rho(inertia, rho, w_mid=0.3, w_minor=1.0):
    """Body rates with 2 T I2 / H^2 - 1 = rho (rho > 0: minor family, < 0: major).

    With d = H^2 - 2 T I2 = -rho H^2, solve I1 (I1-I2) a^2 - I3 (I2-I3) b^2 = -rho H^2 for
    the major-axis rate a in closed form (H^2 contains a^2).
    """
    kmaj, kmid, kmin = sorted_axes(inertia)
    i1, i2, i3 = (float(inertia[k]) for k in (kmaj, kmid, kmin))
    b, c = w_minor, w_mid
    a2 = ((i3 * (i2 - i3) * b * b - rho * (i2 * i2 * c * c + i3 * i3 * b * b))
          / (i1 * (i1 - i2) + rho * i1 * i1))
    w = np.zeros(3)
    w[kmaj], w[kmid], w[kmin] = math.sqrt(a2), c, b
    return w


def rho_of(sol):
    i2 = np.sort(sol.inertia_body)[1]
    return 2.0 * sol.energy * i2 / sol.h_mag ** 2 - 1.0


def random_case(rng, perm, family):
    """Moments spaced >= 25 % apart, placed on the body axes by ``perm``; |w0| = 1 rad/s.

    The state is drawn until it is in ``family`` and |rho| > 0.05 (clear of the separatrix).
    Some sets break the triangle inequality I1 <= I2 + I3 of a real body; Euler's
    equations and the solution do not need it.
    """
    i2 = rng.uniform(1.0, 10.0)
    i_sorted = np.array([i2 * rng.uniform(1.25, 2.0), i2, i2 / rng.uniform(1.25, 3.0)])
    inertia = np.empty(3)
    inertia[list(perm)] = i_sorted
    for _ in range(1000):
        w0 = rng.normal(size=3)
        w0 /= np.linalg.norm(w0)
        sol = RigidSolution(inertia, w0)
        if sol.family == family and abs(rho_of(sol)) > 0.05:
            return sol
    raise AssertionError("no state found")  # pragma: no cover


def fd_derivative(f, t, h):
    """Fourth-order central difference of f at t (truncation ~h^4 f^(5) / 30)."""
    return (f(t - 2 * h) - 8 * f(t - h) + 8 * f(t + h) - f(t + 2 * h)) / (12 * h)


# ---------------------------------------------------------------- integration
@pytest.mark.slow
@pytest.mark.parametrize("w0, family", [
    # Spin mostly about the minor axis y with a tilt toward z: the AMAPS start.
    (np.array([0.01, 0.125, 0.02]), "minor"),
    # After migration: spin mostly about the major axis z.
    (np.array([0.05, 0.02, 0.1]), "major"),
])
def test_amaps_inertia_50_periods(w0, family):
    sol = RigidSolution(AMAPS_I, w0)
    assert sol.family == family
    t = np.linspace(0.0, 50.0 * sol.period, 1501)
    ew, eq = compare(sol, t)
    # The integrator's error dominates: it falls 10x per decade of rtol
    # (measured at 50 periods: rates 4.5e-12 / 4.3e-11, attitude 2.9e-10 /
    # 4.4e-10 for minor / major at rtol 1e-12; 6e-11 and 4.8e-11 attitude at
    # rtol 1e-13), so this exact solution is good to better than ~5e-11.
    # Tolerances ~10x the rtol-1e-12 values.
    assert ew < 5e-10
    assert eq < 3e-9


@pytest.mark.parametrize("k", range(6))
@pytest.mark.parametrize("family", ["major", "minor"])
def test_random_inertia_against_integration(k, family):
    # perm places (I1, I2, I3) on body axes: the even and the odd permutations
    # both occur, so the internal handedness fix is exercised. Each case has
    # its own seeded generator, so the 12 inertia sets and states all differ.
    perm = list(itertools.permutations(range(3)))[k]
    rng = np.random.default_rng([20261214, k, family == "major"])
    sol = random_case(rng, perm, family)
    t = np.linspace(0.0, 6.0 * sol.period, 301)
    ew, eq = compare(sol, t)
    # Measured <= 2.3e-11 (attitude) over 6 periods for these 12 states; the
    # integrator's phase drift is the whole error. 1e-9 keeps a >40x margin.
    assert ew < 1e-9
    assert eq < 1e-9


def test_backward_time_against_integration(rng):
    sol = random_case(rng, (1, 2, 0), "minor")
    t = np.linspace(0.0, -4.0 * sol.period, 201)
    ew, eq = compare(sol, t)
    # As the forward test: integrator phase drift over 4 periods, ~1e-11; 1e-9 is ~100x.
    assert ew < 1e-9
    assert eq < 1e-9


def test_general_q0_against_integration(rng):
    sol0 = random_case(rng, (2, 0, 1), "major")
    q0 = rng.normal(size=4)
    q0 /= np.linalg.norm(q0)
    sol = RigidSolution(sol0.inertia_body, sol0.w0_body, q0)
    # H in inertial axes is whatever q0 implies.
    h_dir = quat_to_matrix(q0) @ (sol.inertia_body * sol.w0_body)
    np.testing.assert_allclose(sol.h_inertial, h_dir, rtol=0, atol=1e-14 * sol.h_mag)
    t = np.linspace(0.0, 5.0 * sol.period, 201)
    ew, eq = compare(sol, t)
    # Same integrator-limited bound as the other ordinary states (~1e-11 measured).
    assert ew < 1e-9
    assert eq < 1e-9


@pytest.mark.parametrize("rho", [1e-6, -1e-6])
def test_near_separatrix_against_integration(rho):
    w0 = state_with_rho(AMAPS_I, rho, w_mid=0.01, w_minor=0.1)
    sol = RigidSolution(AMAPS_I, w0)
    # 2 T / H^2 is within 1e-6 relative of 1 / I_mid (the rounding of the
    # constructed state moves rho by ~1e-16 / 1e-6 = 1e-10 relative).
    assert rho_of(sol) == pytest.approx(rho, rel=1e-8)
    assert sol.family == ("minor" if rho > 0 else "major")
    assert sol.m1 < 1e-5   # m1 = rho H^2 (I1-I3) / ((I2-I3) X): rho times ~4.5 here
    t = np.linspace(0.0, 3.0 * sol.period, 601)
    ew, eq = compare(sol, t)
    # Ill-conditioned: the period is P = 4 K / lam with K ~ ln(4 / sqrt(m1)), so
    # lam dP = -2 dm1 / m1, m1 ~ 4.5 rho. A relative change e of the invariants
    # shifts the phase by ~2 e / m1 per period. Rounding alone gives e ~ 1e-15
    # (the integrator's ~500 steps; here, forming d = H^2 - 2 T I2 costs
    # 1e-16 / rho), i.e. ~1e-9 over 3 periods: measured 1.6e-9 .. 4.6e-9, and
    # the same from rtol 1e-10 to 1e-13 (a rounding floor, not truncation).
    # 1e-7 is a 20x margin; an error in the elliptic solution would be O(1).
    assert ew < 1e-7
    assert eq < 1e-7


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_exact_separatrix_is_the_limit(sign):
    # On the separatrix: d = I1 (I1-I2) wz^2 - I3 (I2-I3) wy^2 = 0 to rounding.
    wy = 0.1 * sign
    wz = 0.1 * math.sqrt(C_SI * (B_SI - C_SI) / (A_SI * (A_SI - B_SI)))
    w0 = np.array([0.01, wy, wz])
    sol = RigidSolution(AMAPS_I, w0)
    assert sol.family == "separatrix"
    assert sol.period == math.inf
    assert sol.m == 1.0
    assert math.isnan(sol.precession_per_period)
    # (1) Against the integrator while the orbit is still near the separatrix:
    # the saddle at the intermediate axis amplifies errors by ~e^(lam |t|), and
    # the rounded state itself leaves the separatrix after |lam t| ~ ln(1/sqrt(1e-16))
    # ~ 18; to |lam t| = 6 the amplification is ~400 on 1e-12-level integrator
    # errors (measured: rates 6e-13, attitude 2e-12). 1e-9 allows for that growth.
    for t_end in (6.0 / sol.lam, -6.0 / sol.lam):
        t = np.linspace(0.0, t_end, 201)
        ew, eq = compare(sol, t)
        assert ew < 1e-9
        assert eq < 1e-9
    # (2) The limit: states with |rho| = 1e-12 on both sides (periodic
    # formulas, AGM Jacobi functions) agree with it over |lam t| <= 5. Their
    # initial states differ by ~1e-12 relative, which the saddle grows by up to
    # e^5 ~ 150: ~1.5e-10 (measured 9e-11). 2e-9 is a >10x margin.
    t = np.linspace(-5.0, 5.0, 101) / sol.lam
    for rho in (1e-12, -1e-12):
        near = RigidSolution(AMAPS_I, state_with_rho(AMAPS_I, rho, w_mid=0.01, w_minor=wy))
        assert near.family == ("minor" if rho > 0 else "major")
        assert np.abs(near.omega(t) - sol.omega(t)).max() / np.linalg.norm(w0) < 2e-9
        assert rotation_angle(near.quat(t), sol.quat(t)).max() < 2e-9
    # (3) As t -> +-inf the body goes to a pure spin about the intermediate axis x.
    w_far = sol.omega(np.array([-60.0, 60.0]) / sol.lam)
    h = sol.h_mag
    np.testing.assert_allclose(np.abs(w_far[:, 0]), h / B_SI, rtol=1e-12)  # e^-60 ~ 1e-26
    np.testing.assert_allclose(w_far[:, 1:], 0.0, atol=1e-20)


def test_pure_spins_are_uniform_rotations():
    for w0, family in (([0.0, 0.0, 0.2], "major"), ([0.0, 0.2, 0.0], "minor"),
                       ([0.2, 0.0, 0.0], "separatrix")):
        sol = RigidSolution(AMAPS_I, np.array(w0))
        assert sol.family == family
        t = np.linspace(-30.0, 30.0, 7)
        np.testing.assert_array_equal(sol.omega(t), np.tile(w0, (7, 1)))
        # q(t) = q0 (x) exp(w t / 2): rotation by |w| t about the spin axis.
        ang = rotation_angle(sol.quat(t), np.tile(sol.q0, (7, 1)))
        expected = np.abs((0.2 * t + np.pi) % (2 * np.pi) - np.pi)
        np.testing.assert_allclose(ang, expected, atol=1e-14)  # rounding of cos/sin
        with pytest.raises(AmapsError):
            sol.euler313(0.0)


# ------------------------------------------------------ integrator-free checks
def _cases():
    """Ordinary, near-separatrix (rho = 1e-6) and AGM-regime (m1 < 1e-9) states."""
    return [
        (AMAPS_I, np.array([0.01, 0.125, 0.02])),
        (AMAPS_I, np.array([0.05, 0.02, 0.1])),
        (np.array([3.0, 5.0, 2.0]), np.array([0.4, -0.7, 0.5])),
        (AMAPS_I, state_with_rho(AMAPS_I, 1e-6, 0.01, 0.1)),
        (AMAPS_I, state_with_rho(AMAPS_I, -1e-12, 0.01, 0.1)),   # m1 ~ 1e-12: AGM path
        (AMAPS_I, state_with_rho(AMAPS_I, 1e-12, 0.01, 0.1)),
        # Almost a pure spin about the intermediate axis x: m1 ~ 1e-16, below
        # what 1 - m can hold in double (m1 is kept unrounded on the AGM path).
        (AMAPS_I, np.array([0.1, 1e-9, 0.0])),
    ]


N_CASES = len(_cases())


@pytest.mark.parametrize("case", range(N_CASES))
def test_invariants_and_initial_state(case):
    inertia, w0 = _cases()[case]
    sol = RigidSolution(inertia, w0)
    # omega(0) = w0 and q(0) = q0: rounding of the amplitude/phase round trip,
    # a few ulp of |w| (measured <= 1e-15 relative); 1e-13 is 100x.
    np.testing.assert_allclose(sol.omega(0.0), w0, rtol=0, atol=1e-13 * np.linalg.norm(w0))
    np.testing.assert_allclose(sol.quat(0.0), sol.q0, rtol=0, atol=1e-14)
    # Over 1e4 periods (t ~ 1e5..1e7 s): T and H from omega(t), and h in
    # inertial axes, stay constant. Each time is evaluated on its own, so only
    # rounding enters (measured: T, H <= 7e-16, inertial h <= 3e-15 relative;
    # phi and psi are reduced mod 4 pi before the half-angle sums, else h
    # would show eps * phi ~ 1e-11 here). Tolerances ~30x the measured values.
    t = np.linspace(0.0, 1e4 * min(sol.period, 1e4), 2001)
    w = sol.omega(t)
    e = 0.5 * np.sum(inertia * w * w, axis=1)
    hb = sol.h_body(t)
    np.testing.assert_allclose(e, sol.energy, rtol=2e-14)
    np.testing.assert_allclose(np.linalg.norm(hb, axis=1), sol.h_mag, rtol=2e-14)
    h_in = np.einsum("nij,nj->ni", sol.rotation_matrix(t), hb)
    np.testing.assert_allclose(h_in, np.broadcast_to(sol.h_inertial, h_in.shape), rtol=0,
                               atol=1e-13 * sol.h_mag)
    # Default q0 takes h(0) onto inertial +Z with body-z 3-1-3 angle phi0 = 0.
    np.testing.assert_allclose(sol.h_inertial, [0.0, 0.0, sol.h_mag], atol=1e-14 * sol.h_mag)
    hb0 = inertia * w0
    q_expected = quat_313(0.0, math.atan2(math.hypot(hb0[0], hb0[1]), hb0[2]),
                          math.atan2(hb0[0], hb0[1]))
    np.testing.assert_allclose(sol.q0, q_expected, rtol=0, atol=1e-15)


@pytest.mark.parametrize("case", range(N_CASES))
def test_local_equations_hold_everywhere(case):
    """Euler's equations and q' = q (x) (0, w)/2 by 4th-order finite differences.

    Local checks do not suffer from the separatrix ill-conditioning, so they
    are tight even where the integrator comparison cannot be.
    """
    inertia, w0 = _cases()[case]
    sol = RigidSolution(inertia, w0)
    wn = np.linalg.norm(w0)
    # Step ~1e-3 of the fastest time scale, a power of 2, and times that are
    # multiples of it, so t +- h, t +- 2h are exact. Truncation ~(1e-3)^4 / 30
    # ~ 3e-14 relative; rounding ~eps |phi| / (h |w|), with phi ~ 100 rad at 13
    # periods: ~1e-11. (At thousands of periods the rounding of phi ~ 1e4 rad
    # alone reaches 1e-9 here: large t is checked by the invariants instead.)
    h = 2.0 ** math.floor(math.log2(1e-3 / max(sol.lam, wn)))
    t = np.array([-37.3, 0.0, 12.5, 0.77 * sol.period, 13.3 * sol.period])
    t = np.round(t / h) * h
    dw = fd_derivative(sol.omega, t, h)
    w = sol.omega(t)
    euler = np.cross(inertia * w, w) / inertia
    scale = np.max(np.abs(euler)) + 1e-3 * wn * max(sol.lam, wn)
    # 1e-9 of the derivative scale: measured <= 1e-11 (rates) and 7e-11
    # (quaternion, near the separatrix), so >10x margin.
    assert np.abs(dw - euler).max() / scale < 1e-9
    dq = fd_derivative(sol.quat, t, h)
    q = sol.quat(t)
    kin = 0.5 * quat_mul(q, np.concatenate([np.zeros((t.size, 1)), w], axis=1))
    assert np.abs(dq - kin).max() / wn < 1e-9


@pytest.mark.parametrize("case", range(N_CASES))
def test_precession_angle_against_quadrature(case):
    """phi(t) (elliptic integral of the third kind) against adaptive quadrature of phi'."""
    inertia, w0 = _cases()[case]
    sol = RigidSolution(inertia, w0)
    e_axes = [k for k in range(3) if k != sorted_axes(inertia)[0 if sol.family == "major" else 2]]

    def phidot(tt):
        w = sol.omega(tt)
        i_e, w_e = inertia[e_axes], w[e_axes]
        return sol.h_mag * np.sum(i_e * w_e ** 2) / np.sum(i_e ** 2 * w_e ** 2)

    t_end = 2.5 * sol.period
    # quad on each quarter period at epsabs 1e-13: the sum of 10 pieces carries
    # ~1e-12 rad; phi itself reaches 220 rad (measured difference <= 1.1e-13).
    edges = np.linspace(0.0, t_end, 11)
    phi_q = np.cumsum([quad(phidot, a, b, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
                       for a, b in itertools.pairwise(edges)])
    phi, _, _ = sol.euler313(edges[1:])
    np.testing.assert_allclose(phi, phi_q, rtol=0, atol=2e-11)
    # One full period advances phi by precession_per_period, from any start
    # (rounding of phi ~ 100 rad: ~1e-15 relative measured).
    p1, _, _ = sol.euler313(np.array([0.3, 0.3 + sol.period]) * 1.0)
    assert p1[1] - p1[0] == pytest.approx(sol.precession_per_period, rel=1e-12)


@pytest.mark.parametrize("case", range(N_CASES))
def test_periodicity(case):
    inertia, w0 = _cases()[case]
    sol = RigidSolution(inertia, w0)
    t = np.linspace(-3.0, 3.0, 13) * sol.period + 0.123
    # Rates repeat exactly after one period: rounding of u + 4K only
    # (measured <= 2.4e-14 of |w0|).
    np.testing.assert_allclose(sol.omega(t + sol.period), sol.omega(t), rtol=0,
                               atol=1e-12 * np.linalg.norm(w0))
    # The attitude repeats up to a rotation about H by precession_per_period,
    # the same for every t: q(t+P) q(t)* = exp(n dphi / 2) (measured <= 6e-14).
    d = quat_mul(sol.quat(t + sol.period), quat_conj(sol.quat(t)))
    n = sol.h_inertial / sol.h_mag
    half = 0.5 * sol.precession_per_period
    expected = np.r_[math.cos(half), math.sin(half) * n]
    d *= np.sign(d @ expected)[:, None]
    np.testing.assert_allclose(d, np.tile(expected, (t.size, 1)), rtol=0, atol=1e-12)
    # The rate period is 4 K / lam: w(t + P/2) has the two oscillating components
    # reversed and the circled one unchanged (dn has period 2K, sn and cn 4K).
    kc = sorted_axes(inertia)[0 if sol.family == "major" else 2]
    wh = sol.omega(t + 0.5 * sol.period)
    w = sol.omega(t)
    np.testing.assert_allclose(wh[:, kc], w[:, kc], atol=1e-12 * np.linalg.norm(w0))
    others = [k for k in range(3) if k != kc]
    np.testing.assert_allclose(wh[:, others], -w[:, others], atol=1e-12 * np.linalg.norm(w0))


def test_amaps_major_family_uses_body_z_euler_angles():
    # With A on z and the polhode circling z, theta is the nutation angle of docs/model.md §9.1,
    # cos(theta) = hz / |h|, and psi = atan2(hx, hy).
    sol = RigidSolution(AMAPS_I, np.array([0.05, 0.02, 0.1]))
    t = np.linspace(0.0, 3.0 * sol.period, 600)
    _, theta, psi = sol.euler313(t)
    hb = sol.h_body(t)
    np.testing.assert_allclose(np.cos(theta), hb[:, 2] / sol.h_mag, atol=1e-14)
    np.testing.assert_allclose(np.exp(1j * psi), np.exp(1j * np.arctan2(hb[:, 0], hb[:, 1])),
                               atol=1e-13)
    # psi and phi are continuous (unwrapped): no jumps of 2 pi between samples.
    # (600 samples over 3 periods: psi moves < 0.2 rad per sample.)
    assert np.abs(np.diff(psi)).max() < 0.5
    assert np.abs(np.diff(sol.quat(t), axis=0)).max() < 0.25


def test_shapes_and_scalar_time():
    sol = rigid_solution(AMAPS_I, [0.01, 0.125, 0.02])
    assert sol.omega(1.0).shape == (3,)
    assert sol.quat(1.0).shape == (4,)
    assert sol.h_body(np.zeros((2, 5))).shape == (2, 5, 3)
    assert sol.quat(np.zeros((2, 5))).shape == (2, 5, 4)
    np.testing.assert_allclose(np.linalg.norm(sol.quat(np.linspace(0, 1e5, 11)), axis=-1), 1.0,
                               atol=1e-14)  # unit to rounding


def test_agm_jacobi_against_mpmath():
    # The m1 < 1e-9 path (scipy's ellipj uses a first-order expansion there).
    mpmath.mp.dps = 30
    for m1 in (5e-10, 1e-12, 1e-15):
        m = 1.0 - m1
        k = float(mpmath.ellipk(mpmath.mpf(m)))
        u = np.linspace(-k, k, 17)
        sn, cn, dn = _ellipj_agm(u, 1.0 - m)
        ref = np.array([[float(mpmath.ellipfun(f, mpmath.mpf(x), m=mpmath.mpf(m)))
                         for x in u] for f in ("sn", "cn", "dn")])
        # Measured <= 2e-13 absolute (at m1 = 1e-15, u near K, where the AGM's
        # arcsin steps are ill-conditioned); 1e-12 keeps a 5x margin.
        assert np.abs(np.array([sn, cn, dn]) - ref).max() < 1e-12


@pytest.mark.parametrize("inertia, w0", [
    ([1.0, 1.0, 2.0], [0.1, 0.2, 0.3]),      # not distinct
    ([1.0, -1.0, 2.0], [0.1, 0.2, 0.3]),     # not positive
    ([1.0, 2.0, 3.0], [0.0, 0.0, 0.0]),      # at rest
    ([1.0, 2.0], [0.1, 0.2, 0.3]),           # wrong shape
])
def test_bad_input_is_refused(inertia, w0):
    with pytest.raises(AmapsError):
        RigidSolution(inertia, w0)

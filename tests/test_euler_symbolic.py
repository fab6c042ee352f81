"""The symbolically derived 3-1-3 Euler-angle form against the body-momentum model and the paper."""

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from analytic import discrete_model as dm
from analytic import euler_symbolic as es
from analytic.config import case_config

EPS = np.finfo(float).eps
MIN_SIN_THETA = 0.2
"""Cross-checks stay away from the Euler-angle singularity at sin(theta) = 0."""


def _random_body_state(rng, cfg, p):
    """A random body-momentum state: any slug rate, attitude with sin(theta) >= MIN_SIN_THETA."""
    while True:
        y = np.zeros(dm.N_STATE)
        y[dm.IDX_H] = rng.normal(size=3) * cfg.h_mag
        y[dm.IDX_ALPHA] = rng.uniform(0.0, 2.0 * math.pi)
        y[dm.IDX_P] = rng.normal() * cfg.slug_Iz_kg_m2 * cfg.spin_rate_rad_s
        q = rng.normal(size=4)
        y[dm.IDX_Q] = q / np.linalg.norm(q)
        if abs(math.sin(es.angles_from_quat(y[dm.IDX_Q])[1])) >= MIN_SIN_THETA:
            return y


@pytest.mark.parametrize("fidelity", ["paper", "full"])
def test_rhs_matches_discrete_model(fidelity):
    """dh/dt, dalpha/dt, dp_alpha/dt implied by the Euler form equal derivative_numpy."""
    cfg = case_config("K")
    p = dm.params_vector(cfg, fidelity)
    rng = np.random.default_rng(20240601)
    for _ in range(12):
        y = _random_body_state(rng, cfg, p)
        x = es.euler_state_from_body(y, p)
        implied = es.body_derivative_from_euler(x, es.rhs(0.0, x, p), p)
        direct = dm.derivative_numpy(0.0, y, p)[:5]
        w, adot = dm.body_rates(y, p)
        assert abs(adot) > 0.0  # the Blasius term is exercised
        m, _ = es.mass_matrix_and_forcing(x, p)
        # Every term of dh/dt = h x w and of dp/dt = dT/dalpha + Q is of size |h||w|
        # (|Q| is smaller here). The Euler form solves M q'' = Q - F: a backward-stable
        # LU solve loses up to ~cond(M) * eps relative; 64 covers the O(10) rounded
        # operations in assembling F, M and the chain-rule sums. Measured ~1e-16 * |h||w|.
        scale = np.linalg.norm(y[dm.IDX_H]) * np.linalg.norm(w)
        tol = 64.0 * EPS * np.linalg.cond(m) * scale
        np.testing.assert_allclose(implied, direct, rtol=0.0, atol=tol)


@pytest.mark.parametrize("fidelity", ["paper", "full"])
def test_state_converters_round_trip(fidelity):
    """body -> Euler -> body reproduces h, alpha, p_alpha and the attitude (up to q -> -q)."""
    cfg = case_config("J")
    p = dm.params_vector(cfg, fidelity)
    rng = np.random.default_rng(7)
    for _ in range(8):
        y = _random_body_state(rng, cfg, p)
        back = es.body_state_from_euler(es.euler_state_from_body(y, p), p)
        # h and p_alpha go through w = J^-1 h and back (J condition number ~ A/C ~ 4):
        # a few ulp of |h|; 1e-13 relative leaves a wide margin.
        np.testing.assert_allclose(back[:5], y[:5], rtol=0.0, atol=1e-13 * cfg.h_mag)
        sign = 1.0 if np.dot(back[dm.IDX_Q], y[dm.IDX_Q]) > 0 else -1.0
        # Quaternion -> angles -> quaternion: unit-size entries, atan2/acos round-off ~1e-16;
        # 1e-12 allows the 1/sin(theta) <= 5 amplification near the singular band.
        np.testing.assert_allclose(sign * back[dm.IDX_Q], y[dm.IDX_Q], atol=1e-12)


def test_euler_angles_singular_at_theta_zero():
    """The converter refuses theta = 0, where phi and psi are not separable."""
    cfg = case_config("K")
    p = dm.params_vector(cfg, "paper")
    y = dm.initial_state(cfg, "paper")
    y[dm.IDX_Q] = dm.quat_from_313(0.3, 0.0, 0.2)
    with pytest.raises(ValueError, match="singular"):
        es.euler_state_from_body(y, p)
    assert sp.simplify(es.rate_matrix().det() + sp.sin(es.THETA)) == 0


@pytest.mark.parametrize("fidelity", ["paper", "full"])
def test_short_integration_agrees(fidelity):
    """30 s of case K at theta0 = 60 deg: both forms, DOP853 rtol 1e-11, same trajectory."""
    cfg = case_config("K", theta0_rad=math.radians(60.0))
    p = dm.params_vector(cfg, fidelity)
    y0 = dm.initial_state(cfg, fidelity)
    x0 = es.euler_state_from_body(y0, p)
    t_eval = np.linspace(0.0, 30.0, 16)
    body = solve_ivp(dm.derivative_numpy, (0.0, 30.0), y0, method="DOP853", rtol=1e-11,
                     atol=1e-12 * np.maximum(1.0, np.abs(y0)), args=(p,), t_eval=t_eval)
    euler = solve_ivp(es.rhs, (0.0, 30.0), x0, method="DOP853", rtol=1e-11, atol=1e-12,
                      args=(p,), t_eval=t_eval)
    assert body.success and euler.success
    # theta stays far from the singularity (it ranges ~53..121 deg over these 30 s).
    assert np.min(np.abs(np.sin(euler.y[1]))) > 0.5
    # The slug moves: a' reaches ~0.4 rad/s, so friction and the slug coupling are exercised.
    assert np.max(np.abs(euler.y[7])) > 0.1
    for k in range(t_eval.size):
        yb = body.y[:, k]
        ye = es.body_state_from_euler(euler.y[:, k], p)
        # Two independent rtol 1e-11 integrations: global errors of ~100 * rtol after
        # ~1000 steps of a mildly unstable (minor-axis) motion; measured 1.5e-11
        # relative to |h|, so 1e-9 keeps a factor ~70 margin.
        np.testing.assert_allclose(ye[:3], yb[:3], rtol=0.0, atol=1e-9 * cfg.h_mag)
        assert abs(ye[dm.IDX_ALPHA] - yb[dm.IDX_ALPHA]) < 1e-9
        assert abs(ye[dm.IDX_P] - yb[dm.IDX_P]) < 1e-9 * cfg.h_mag
        sign = 1.0 if np.dot(ye[dm.IDX_Q], yb[dm.IDX_Q]) > 0 else -1.0
        np.testing.assert_allclose(sign * ye[dm.IDX_Q], yb[dm.IDX_Q], atol=1e-9)


@pytest.fixture(scope="module")
def comparison():
    return {c.name: c for c in es.compare_with_paper("paper")}


def test_paper_correct_equations_not_flagged(comparison):
    """The printed x and z Euler equations agree with the derivation exactly."""
    for name in ("x (body Euler x)", "z (body Euler z)"):
        assert not comparison[name].misprinted
        assert comparison[name].difference == 0


def test_paper_second_equation_misprint(comparison):
    """Printed '-theta' psi' sin(theta) sin(psi)' in d(wy)/dt must be '-phi' psi' ...'."""
    c = comparison["y (body Euler y)"]
    assert c.misprinted
    phid, thetad, psid, _ = es.QD_SYMS
    expected = ((es.C + es.IY_F(es.ALPHA)) * (phid - thetad) * psid
                * sp.sin(es.THETA) * sp.sin(es.PSI))
    assert sp.simplify(c.difference - expected) == 0


def test_paper_friction_term_misprint(comparison):
    """Printed +K a'^(7/4): right for a' > 0 only; K sign(a')|a'|^(7/4) is the torque law."""
    c = comparison["alpha (slug)"]
    assert c.misprinted
    ad = es.QD_SYMS[3]
    u = sp.Symbol("u", positive=True)
    assert sp.simplify(c.difference.subs(ad, u)) == 0
    k = es.paper_blasius_coefficient()
    neg = sp.simplify((c.difference / k).subs(ad, -1))
    # For a' = -1 the printed term is (-1)^(7/4) (complex) where +K sign|.| gives -K.
    assert complex(neg) == pytest.approx(complex((-1) ** 1.75 + 1.0))


def test_paper_blasius_factor_misprint(comparison):
    """Blasius f = 0.316 Rn^(-1/4) gives the printed K a'^(7/4); the printed f does not."""
    c = comparison["Blasius f"]
    assert c.misprinted
    good, ad = es.blasius_torque_magnitude(printed=False)
    bad, _ = es.blasius_torque_magnitude(printed=True)
    k = es.paper_blasius_coefficient()
    assert sp.simplify(good - k * ad ** sp.Rational(7, 4)) == 0
    assert sp.simplify(bad / good - (es.RING_R * es.TUBE_D * ad / es.NU) ** sp.Rational(1, 2)) == 0


def test_blasius_coefficient_matches_slug_module():
    """The printed (and derived) K, evaluated in SI, equals analytic.slug's K for case K."""
    cfg = case_config("K")
    k = es.paper_blasius_coefficient().subs({
        es.RHO: cfg.density_kg_m3, es.WET_P: cfg.wetted_perimeter_m, es.BETA: cfg.slug_angle_rad,
        es.RING_R: cfg.ring_radius_m, es.TUBE_D: cfg.tube_diameter_m, es.NU: cfg.viscosity_m2_s})
    # Same formula evaluated two ways (sympy Float vs math): a few ulp.
    assert float(k) == pytest.approx(cfg.blasius_K, rel=1e-13)


def test_z_equation_in_body_rates_is_euler():
    """The derived third equation, rewritten in w, is dhz/dt + wx hy - wy hx (paper fidelity)."""
    lhs = es.to_body_rates(es.derived_paper_form("paper")[2])
    wxd, wyd, wzd = es.WDOT_SYMS
    ix, iy = es.IX_F(es.ALPHA), es.IY_F(es.ALPHA)
    expected = (es.A * wzd + es.IZ * (wzd + es.QDD_SYMS[3])
                + es.WX * es.WY * ((es.C + iy) - (es.B + ix)))
    assert sp.expand(lhs - expected) == 0


def test_symbolic_thin_ring_moments_equal_the_numeric_kernel(rng):
    """The sympy thin-ring moments (kept as an independent statement) and the kernel
    analytic.slug.ring_moments agree."""
    from analytic import slug

    cfg = case_config("K")
    subs = es._thin_ring_subs()
    beta, scale = cfg.slug_angle_rad, cfg.ring_inertia_scale_kg_m2
    num = {es.BETA: beta, es.SCALE: scale}
    for alpha in rng.uniform(-2.0 * math.pi, 2.0 * math.pi, 8):
        ix, iy, iz, pxy = slug.ring_moments(alpha, beta, scale)
        ref = [float(subs[f](alpha).subs(num)) for f in (es.IX_F, es.IY_F, es.PXY_F)]
        # 4 ulp of the moment scale 4 beta scale: the sines are evaluated twice by
        # different libraries (sympy/mpmath and the C library), each correctly rounded
        # or within 1 ulp, then combined by three additions.
        tol = 4 * EPS * 4.0 * beta * scale
        assert ix == pytest.approx(ref[0], abs=tol)
        assert iy == pytest.approx(ref[1], abs=tol)
        assert pxy == pytest.approx(ref[2], abs=tol)
        assert iz == pytest.approx(float(subs[es.IZ].subs(num)), rel=2 * EPS)

"""Linear stability of steady spin: rigid closed form, energy-sink signs, FD Jacobian."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from analytic import discrete_model as dm
from analytic import stability as st
from analytic.config import case_config

EPS = np.finfo(float).eps


def _random_inertia(rng):
    """Distinct principal moments obeying the triangle inequality, in a random orientation."""
    while True:
        m = rng.uniform(1.0, 10.0, size=3) * 1e3
        if 2.0 * m.max() < m.sum() and np.min(np.diff(np.sort(m))) > 50.0:
            break
    r = Rotation.random(random_state=rng).as_matrix()
    return m, r @ np.diag(m) @ r.T


def test_rigid_closed_form_random_inertias():
    """Eigenvalues = +-sqrt(-w^2 (Ik - Ii)(Ik - Ij)/(Ii Ij)) for every principal axis."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        moments, inertia = _random_inertia(rng)
        h_mag = rng.uniform(0.5, 5.0) * 1e3
        names = ("a", "b", "c")
        res = st.rigid_stability(inertia, h_mag, names=names)
        srt = np.sort(moments)
        for k, r in enumerate(sorted(res, key=lambda r: r.spin_rate_rad_s, reverse=True)):
            # sorted by spin rate descending = moment ascending (|h| fixed)
            expected = st.rigid_closed_form(srt, k, h_mag)
            got = np.sort_complex(r.eigenvalues)
            # eigh of a rotated J and eigvals of a 2x2: backward-stable, errors ~ eps * ||J||
            # amplified by the moment ratios (<= 10): 1e-12 * w is ~500 eps headroom.
            tol = 1e-12 * h_mag / srt[k]
            np.testing.assert_allclose(got, np.sort_complex(expected), rtol=0.0, atol=tol)


def test_rigid_verdicts_case_k():
    """Slug locked: intermediate x unstable; minor y and major z marginal (pure imaginary)."""
    cfg = case_config("K")
    for fidelity in ("paper", "full"):
        v = {a: st.spin_stability(cfg, a, "rigid", fidelity).verdict for a in st.AXES}
        assert v == {"x": "linearly unstable", "y": "marginally stable (pure imaginary)",
                     "z": "marginally stable (pure imaginary)"}


def test_rigid_verdicts_random():
    rng = np.random.default_rng(5)
    for _ in range(10):
        moments, inertia = _random_inertia(rng)
        res = st.rigid_stability(inertia, 1e3, names=("a", "b", "c"))
        by_rate = sorted(res, key=lambda r: r.spin_rate_rad_s)  # major, intermediate, minor
        assert [r.verdict for r in by_rate] == [
            "marginally stable (pure imaginary)", "linearly unstable",
            "marginally stable (pure imaginary)"]


@pytest.mark.parametrize("fidelity", ["paper", "full"])
def test_equilibria_are_equilibria(fidelity):
    """derivative_numpy vanishes at every relative equilibrium used."""
    cfg = case_config("K")
    p = dm.params_vector(cfg, fidelity)
    for axis, lst in st.stability_report(cfg, "frictionless", fidelity).items():
        for r in lst:
            y = st.full_state(st.equilibrium(cfg, axis, r.alpha_rad, fidelity))
            w, adot = dm.body_rates(y, p)
            # Residual terms of size |h||w| cancel to round-off (alpha from (n pi - beta)/2 is
            # rounded, Pxy ~ eps * rho S R^3): 1e-13 relative is a few hundred ulp.
            scale = cfg.h_mag * np.linalg.norm(w)
            assert np.max(np.abs(dm.derivative_numpy(0.0, y, p)[:5])) < 1e-13 * scale
            assert abs(adot) < 1e-15 * np.linalg.norm(w)


def _fd_jacobian(z, p, rel):
    """Central differences of derivative_numpy in z = (h, alpha, p_alpha)."""
    h_mag = float(np.linalg.norm(z[:3]))
    steps = np.array([h_mag, h_mag, h_mag, 1.0, h_mag]) * rel
    jac = np.zeros((5, 5))
    y = st.full_state(z)
    for j in range(5):
        e = np.zeros(dm.N_STATE)
        e[j] = steps[j]
        jac[:, j] = (dm.derivative_numpy(0.0, y + e, p)[:5]
                     - dm.derivative_numpy(0.0, y - e, p)[:5]) / (2.0 * steps[j])
    return jac


def _dimensionless(jac, h_mag):
    """Rows and columns scaled by the state units (|h| for h and p_alpha, 1 rad for alpha)."""
    s = np.array([h_mag, h_mag, h_mag, 1.0, h_mag])
    return jac * s[None, :] / s[:, None]


@pytest.mark.parametrize("fidelity", ["paper", "full"])
def test_jacobian_matches_finite_differences(fidelity):
    """The symbolic linearization equals central differences of derivative_numpy (K = 0)."""
    cfg = case_config("K")
    p = dm.params_vector(cfg, fidelity)
    p[dm.P_K] = 0.0  # frictionless: derivative_numpy has no viscous damper to compare
    rng = np.random.default_rng(3)
    states = [st.equilibrium(cfg, a, r.alpha_rad, fidelity)
              for a, lst in st.stability_report(cfg, "rigid", fidelity).items() for r in lst]
    states.append(np.array([*rng.normal(size=3) * cfg.h_mag, 1.1, 0.3 * cfg.h_mag]))
    for z in states:
        sym = _dimensionless(st.jacobian(z, p), cfg.h_mag)
        fd = _dimensionless(_fd_jacobian(z, p, 1e-5), cfg.h_mag)
        # Step 1e-5 (in units of |h| or rad): truncation ~ step^2 * f''' ~ 1e-10 of the
        # entries, round-off ~ eps / step ~ 2e-11; measured ~1e-10 of max|J|. 1e-8 keeps
        # a factor 100 margin.
        np.testing.assert_allclose(sym, fd, rtol=0.0, atol=1e-8 * np.max(np.abs(sym)))


def test_viscous_column_and_blasius_slope():
    """Damping enters as Q'(a') grad(a') in the p_alpha row; Blasius slope is 0 at a' = 0."""
    cfg = case_config("K")
    p = dm.params_vector(cfg, "full")
    z = st.equilibrium(cfg, "y", st.equilibrium_alphas(cfg.slug_angle_rad)["centred on body y"])
    c = 12.5
    diff = st.jacobian(z, p, damping=c) - st.jacobian(z, p)
    # grad(a') by central differences of body_rates (linear in h, p for fixed alpha).
    grad = np.zeros(5)
    for j in range(5):
        e = np.zeros(dm.N_STATE)
        e[j] = 1e-6 * (1.0 if j == 3 else cfg.h_mag)
        y = st.full_state(z)
        grad[j] = (dm.body_rates(y + e, p)[1] - dm.body_rates(y - e, p)[1]) / (2 * e[j])
    # Same finite-difference error budget as above (step 1e-6, smooth function): 1e-7 rel.
    np.testing.assert_allclose(diff[4], -c * grad, rtol=1e-7, atol=1e-9 * c * np.abs(grad).max())
    assert np.all(diff[:4] == 0.0)
    # At a' = 0 (to round-off) the Blasius torque adds nothing to first order.
    jb = st.jacobian(z, p, blasius=True)
    j0 = st.jacobian(z, p)
    # |a'| ~ 1e-17 at the rounded equilibrium: 1.75 K |a'|^(3/4) ~ 1e-10 in the p row.
    np.testing.assert_allclose(jb, j0, rtol=0.0, atol=1e-8 * np.abs(j0).max())


@pytest.mark.parametrize("fidelity", ["paper", "full"])
def test_blasius_linearization_equals_frictionless(fidelity):
    cfg = case_config("K")
    for axis in st.AXES:
        a = st.spin_stability(cfg, axis, "blasius", fidelity)
        b = st.spin_stability(cfg, axis, "frictionless", fidelity)
        assert a.verdict == b.verdict
        # Differ only by the round-off Blasius slope (above): 1e-9 of the spin rate.
        np.testing.assert_allclose(np.sort_complex(a.eigenvalues), np.sort_complex(b.eigenvalues),
                                   rtol=0.0, atol=1e-9 * b.spin_rate_rad_s)


@pytest.mark.parametrize("fidelity", ["paper", "full"])
def test_energy_sink_signs_with_viscous_damper(fidelity):
    """Kane-Levinson: with dissipation the minor axis grows; the major axis does not.

    Minor axis y, slug at its frictionless-marginal position: frictionless eigenvalues
    pure imaginary, viscous ones with a positive real part. Major axis z (the ring's
    own axis): the slug-rate mode decays at -c (1/Iz + 1/A) and nothing grows; the
    nutation pair stays on the imaginary axis, because the slug couples to nutation
    only quadratically when the spin axis is the ring axis.
    """
    cfg = case_config("K")
    y0 = st.spin_stability(cfg, "y", "frictionless", fidelity)
    assert y0.slug_position == "centred on body y"
    assert y0.verdict == "marginally stable (pure imaginary)"
    for c_scale in (0.1, 1.0):
        c = c_scale * st.equivalent_viscous_coefficient(cfg)
        y = st.spin_stability(cfg, "y", "viscous", fidelity, damping=c)
        assert y.verdict == "linearly unstable"
        # Growth rates here are >= 1e-4 1/s, orders above the 1e-9 * ||J|| zero band.
        assert y.max_real_part > 1e-4
        z = st.spin_stability(cfg, "z", "viscous", fidelity, damping=c)
        assert z.max_real_part <= st.REAL_PART_RTOL * z.spin_rate_rad_s  # the zero band
        slug_mode = z.eigenvalues[np.argmin(np.abs(z.eigenvalues.imag))]
        rate = c * (1.0 / cfg.slug_Iz_kg_m2 + 1.0 / cfg.A_kg_m2)
        # A 3x3 eigenvalue, isolated (|gap| ~ 0.2 1/s): round-off ~ eps ||J||; 1e-10 rel.
        assert slug_mode.real == pytest.approx(-rate, rel=1e-10)
        assert z.verdict == "marginally stable (pure imaginary)"


def test_intermediate_axis_unstable_in_every_model():
    cfg = case_config("K")
    for model in st.MODELS:
        for r in st.stability_report(cfg, model, "full")["x"]:
            assert r.verdict == "linearly unstable"


def test_equilibrium_alpha_check():
    cfg = case_config("K")
    with pytest.raises(ValueError, match="not a relative equilibrium"):
        st.spin_stability(cfg, "y", alpha=0.0)
    a = st.equilibrium_alphas(cfg.slug_angle_rad)
    # Pxy(alpha) = 0 at both roots (2 alpha + beta = n pi), to round-off of the sines.
    for alpha in a.values():
        assert abs(math.sin(2 * alpha + cfg.slug_angle_rad)) < 1e-14


@pytest.mark.parametrize("configured", ["blasius", "laminar-turbulent"])
def test_the_laminar_turbulent_law_is_a_linear_damper_whatever_the_configured_law(configured):
    """Below a_c the law is Hagen-Poiseuille, Q = -K a_c^(3/4) a': at a' = 0 a linear
    damper c = K a_c^(3/4), with a_c = Rn_c nu / (R D) and Rn_c = (64/0.316)^(4/3)
    (the crossover where 64/Rn = 0.316 Rn^(-1/4)) computed here from the two friction
    factors. Its eigenvalues are the viscous model's at that c (the same Jacobian:
    equal to rounding, 1e-12 of the spin rate), the minor axis is linearly unstable
    (the energy-sink sign), and the result does not depend on the law the
    configuration names."""
    cfg = case_config("K").replace(friction_law=configured)
    rn_c = (64.0 / 0.316) ** (4.0 / 3.0)
    a_c = rn_c * cfg.viscosity_m2_s / (cfg.ring_radius_m * cfg.tube_diameter_m)
    c = case_config("K").friction_coefficient * a_c**0.75
    for axis in st.AXES:
        lt = st.spin_stability(cfg, axis, "laminar-turbulent", "full")
        visc = st.spin_stability(cfg, axis, "viscous", "full", damping=c)
        np.testing.assert_allclose(np.sort_complex(lt.eigenvalues),
                                   np.sort_complex(visc.eigenvalues),
                                   rtol=0.0, atol=1e-12 * visc.spin_rate_rad_s)
        assert "linear damper" in lt.note
    assert st.spin_stability(cfg, "y", "laminar-turbulent", "full").verdict == \
        "linearly unstable"

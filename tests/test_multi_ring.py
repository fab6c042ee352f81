"""The N-ring model (docs/model.md §15): identities, the symbolic derivation, the paper's
ring as a special case, and the paper fidelity refused off the original geometry."""

import dataclasses

import numpy as np
import pytest

from analytic import discrete_model as dm
from analytic import multi_ring as mr
from analytic import rings_symbolic as rs
from analytic import slug
from analytic.config import ConfigError, RingDamper, case_config
from analytic.integrate import integrate


def _three_rings():
    cfg = case_config("K")
    return cfg.replace(dampers=(
        cfg.rings[0],
        RingDamper(axis=(0.3, 1.0, 0.2), centre_m=(0.2, -0.1, 1.2), ring_radius_m=0.6,
                   tube_diameter_m=0.04, slug_angle_rad=2.0, alpha0_rad=0.4),
        RingDamper(axis=(1.0, 0.0, 0.0), centre_m=(0.0, 0.0, -1.5), ring_radius_m=0.4,
                   tube_diameter_m=0.03, slug_angle_rad=4.0)))


def _random_states(cfg, count, seed=0):
    """States with random momenta, angles and slug momenta of the run's own scales."""
    rng = np.random.default_rng(seed)
    p = mr.params_vector(cfg)
    n = len(cfg.rings)
    y0 = mr.initial_state(cfg)
    out = []
    for _ in range(count):
        y = y0.copy()
        y[0:3] = rng.normal(size=3) * cfg.h_mag
        y[3:3 + n] = rng.uniform(0.0, 2.0 * np.pi, n)
        y[3 + n:3 + 2 * n] = rng.normal(size=n) * y0[3 + n:3 + 2 * n].std() * 3 + 10.0
        out.append(y)
    return p, out


def test_energy_identity_and_constant_momentum_at_random_states():
    cfg = _three_rings()
    p, states = _random_states(cfg, 5)
    n = len(cfg.rings)
    for y in states:
        dy = mr.derivative_numpy(0.0, y, p)
        w, adot = mr.body_rates(y, p)
        # dT/dt along the flow by a central difference of T(y + e dy), e = 1e-5 s. Its
        # error: O(e^2) truncation (~1e-10 of the exchange terms) plus the rounding of T,
        # a few ulp of T over 2 e: 100 * 2.2e-16 * T / e.
        eps = 1e-5
        t_mid = mr.kinetic_energy(y, p)
        dtdt = (mr.kinetic_energy(y + eps * dy, p) - mr.kinetic_energy(y - eps * dy, p)) / (2 * eps)
        q_sum = sum(float(mr._friction(adot[k], p[mr.N_HEADER + mr.RING_STRIDE * k + 15],
                                          p[mr.N_HEADER + mr.RING_STRIDE * k + 16])[0])
                    * adot[k] for k in range(n))
        # The conservative exchange terms alpha-dot_k dT/dalpha_k, which must cancel in
        # dT/dt, are of order 1: a wrong term would miss by that much.
        exchange = sum(abs(mr.ring_force(p, k, y[3 + k], *w, adot[k]) * adot[k]) for k in range(n))
        assert exchange > 1e3 * (100 * 2.2e-16 * t_mid / eps)
        assert dtdt == pytest.approx(q_sum, abs=100 * 2.2e-16 * t_mid / eps + 1e-10 * exchange)
        assert dy[3 + 2 * n] == pytest.approx(-q_sum, rel=1e-13)  # e_diss rate = -sum Q a'
        # d|h|/dt = h.(h x w)/|h| = 0: rounding only (a few ulp of |h| |dh|).
        h = y[0:3]
        assert abs(h @ dy[0:3]) <= 1e-14 * np.linalg.norm(h) * np.linalg.norm(dy[0:3])


def test_symbolic_derivation_equals_the_compiled_right_hand_side():
    cfg = _three_rings()
    p, states = _random_states(cfg, 4, seed=1)
    comp = mr.compiled(cfg.friction_law)
    for y in states:
        sym = rs.derivative(y, p)
        num = mr.derivative_numpy(0.0, y, p)
        # Two evaluation orders of the same expressions, one linear solve each (condition
        # number ~ A / Iz ~ 20): agreement to ~1e-13 of each component's scale.
        np.testing.assert_allclose(num, sym, rtol=1e-11, atol=1e-12 * np.abs(sym).max())
        # The compiled batch evaluator gives the same rates and T as the Python reference.
        w = np.empty((1, 3))
        a = np.empty((1, 3))
        e = np.empty(1)
        comp.rates_batch_into(w, a, e, y[None, :].copy(), p)
        w_ref, a_ref = mr.body_rates(y, p)
        np.testing.assert_allclose(w[0], w_ref, rtol=1e-13, atol=1e-16)
        np.testing.assert_allclose(a[0], a_ref, rtol=1e-12, atol=1e-15)
        alpha = y[3:6]
        t_sym = rs.kinetic_energy_from_rates(w_ref, a_ref, alpha, p)
        assert e[0] == pytest.approx(t_sym, rel=1e-12)


def test_the_papers_ring_as_a_list_is_the_one_ring_full_model():
    cfg = case_config("K")
    listed = cfg.replace(dampers=cfg.rings)
    p0, p1 = dm.params_vector(cfg, "full"), mr.params_vector(listed)
    rng = np.random.default_rng(2)
    y = dm.initial_state(cfg, "full")
    np.testing.assert_array_equal(mr.initial_state(listed), y)
    for _ in range(5):
        y[0:3] = rng.normal(size=3) * cfg.h_mag
        y[3] = rng.uniform(0.0, 2.0 * np.pi)
        y[4] = rng.normal() * 500.0
        # The same equations, written in two orders of operation: a few ulp.
        np.testing.assert_allclose(mr.derivative_numpy(0.0, y, p1), dm.derivative_numpy(0.0, y, p0),
                                   rtol=1e-13, atol=1e-13 * cfg.h_mag)
    # Trajectories over 60 s agree to the integrator's error (rtol 1e-12, ~1e3 steps).
    a = integrate(cfg, "full", t_end_s=60.0)
    b = integrate(listed, "full", t_end_s=60.0)
    np.testing.assert_allclose(b.states, a.states, rtol=0, atol=1e-8 * cfg.h_mag)


def test_a_run_without_a_list_keeps_the_one_ring_code_path_bitwise():
    # The same configuration through the one-ring model's own pieces, stepped by hand with
    # the same solver calls as integrate: bit for bit the same states.
    from analytic._cyrk import solve_segment
    from analytic.integrate import _tolerances

    cfg = case_config("A")
    run = integrate(cfg, "paper", t_end_s=120.0, chunk_s=60.0, sample_dt_s=1.0, rtol=1e-12)
    p = dm.params_vector(cfg, "paper")
    y = dm.initial_state(cfg, "paper")
    rt, at = _tolerances(cfg, y, p, 1e-12)
    rows = [y[None, :]]
    for a, b in ((0.0, 60.0), (60.0, 120.0)):
        t_eval = np.arange(a + 1.0, b + 0.5, 1.0)
        ys, _ = solve_segment(dm.compiled(cfg.friction_law).address, a, b, y, t_eval, p, rt, at)
        rows.append(ys)
        y = ys[-1].copy()
        y[dm.IDX_Q] /= np.linalg.norm(y[dm.IDX_Q])
    np.testing.assert_array_equal(run.states, np.concatenate(rows))


def test_paper_fidelity_is_refused_off_the_original_geometry():
    cfg = _three_rings()
    for call in (lambda: integrate(cfg, "paper", t_end_s=1.0),
                 lambda: dm.params_vector(cfg, "full"),
                 lambda: mr.params_vector(cfg, "paper")):
        with pytest.raises(ConfigError) as exc:
            call()
        assert "\n" not in str(exc.value)


def test_a_three_ring_run_keeps_momentum_and_energy_balance():
    cfg = _three_rings()
    run = integrate(cfg, "full", t_end_s=120.0)
    c = run.columns
    assert run.states.shape[1] == mr.n_state(3)
    # |h| and T + E_diss are invariants of the equations; the integrator (rtol 1e-12 on
    # every component, ~1e3 steps) keeps them to ~1e-10 relative.
    assert np.ptp(c["h_mag_kg_m2_s"]) < 1e-10 * cfg.h_mag
    total = c["T_J"] + c["e_diss_J"]
    assert np.ptp(total) < 1e-9 * total[0]
    assert c["e_diss_J"][-1] > 0.0


def test_laminar_turbulent_law_per_ring_takes_each_rings_own_crossover_rate():
    """Each ring's block carries its own a_c (docs/model.md §3.1): on a three-ring state
    with slug rates on both sides of the rings' crossovers, the energy state's rate is
    -sum Q_k a'_k with Q_k the law written out per ring (the kernel, independently called
    with that ring's K and a_c from its own damper)."""
    cfg = _three_rings().replace(friction_law="laminar-turbulent")
    p = mr.params_vector(cfg)
    n = len(cfg.rings)
    crossovers = [d.friction_crossover_rate_rad_s("laminar-turbulent") for d in cfg.rings]
    assert all(c > 0 for c in crossovers)
    # Slug momenta solved so the slug rates are 0.3 a_c, then 3 a_c, ring by ring (the
    # rates are affine in the slug momenta at fixed h and angles: one linear solve).
    y = mr.initial_state(cfg)
    law = slug.laminar_turbulent_law
    y[3 + n:3 + 2 * n] = 0.0
    a0 = mr.body_rates(y, p)[1]
    jac = np.empty((n, n))
    for j in range(n):
        e = y.copy()
        e[3 + n + j] = 1.0
        jac[:, j] = mr.body_rates(e, p)[1] - a0
    for scale in (0.3, 3.0):
        y[3 + n:3 + 2 * n] = np.linalg.solve(jac, scale * np.array(crossovers) - a0)
        assert mr.body_rates(y, p)[1] == pytest.approx(scale * np.array(crossovers), rel=1e-9)
        dy = mr.derivative_numpy(0.0, y, p, "laminar-turbulent")
        _, adot = mr.body_rates(y, p)
        q = [law(adot[k], cfg.rings[k].friction_coefficient("laminar-turbulent"),
                 crossovers[k])[0] for k in range(n)]
        # One sum of N products: a few ulp of the largest term.
        expected = -sum(q[k] * adot[k] for k in range(n))
        assert dy[3 + 2 * n] == pytest.approx(expected, rel=1e-13)
        blasius = mr.derivative_numpy(0.0, y, p, "blasius")
        if scale < 1.0:  # below a_c the laminar law differs from Blasius: the test can fail
            assert abs(dy[3 + 2 * n] - blasius[3 + 2 * n]) > 1e-3 * abs(blasius[3 + 2 * n])


# ------------------------------------------------------------ T_final of ring lists
def _paper_ring(cfg, **kw):
    return RingDamper(ring_radius_m=cfg.ring_radius_m, tube_diameter_m=cfg.tube_diameter_m,
                      slug_angle_rad=cfg.slug_angle_rad, density_kg_m3=cfg.density_kg_m3,
                      viscosity_m2_s=cfg.viscosity_m2_s, **kw)


@pytest.mark.parametrize("h_r", [0.0, 800.0])
@pytest.mark.parametrize("sense", [+1, -1])
def test_final_energy_of_the_paper_ring_as_a_list_is_the_closed_form(h_r, sense):
    """One ring about z through the pivot, given as a damper list: the search finds the
    one-ring closed form (|h| - sense h_r)^2 / (2 (A + Iz)); the energy is flat in the
    slug angle and the search stops at 1e-13 relative (its fatol)."""
    base = dataclasses.replace(case_config("K"), rotor_momentum_kg_m2_s=h_r)
    listed = dataclasses.replace(base, dampers=(_paper_ring(base),))
    assert listed.energy_final_sense_J(sense) == pytest.approx(
        base.energy_final_sense_J(sense), rel=1e-12)


@pytest.mark.parametrize("h_r", [0.0, 800.0])
def test_final_energy_of_an_off_axis_ring_is_the_least_locked_energy(h_r):
    """A transverse ring 2.2 m off the spin axis beside the paper's ring: T_final lies
    below the locked energy of 20000 random slug angles and spin directions (sampled
    independently of the search) and within 1e-3 of their least one, and differs from
    the one-ring formula by percents (the slugs shift and tilt the major axis)."""
    base = dataclasses.replace(case_config("K"), rotor_momentum_kg_m2_s=h_r)
    cfg = dataclasses.replace(base, dampers=(
        _paper_ring(base), _paper_ring(base, axis=(1.0, 0.0, 0.0), centre_m=(0.0, 2.2, 0.0))))
    tf = cfg.energy_final_J
    p = mr.params_vector(cfg)
    rng = np.random.default_rng(3)
    sampled = []
    for _ in range(20000):
        alpha = rng.uniform(0.0, 2.0 * np.pi, 2)
        u = np.array([*rng.normal(0.0, 0.05, 2), 1.0])  # near +z: the +z sense
        b = cfg.h_mag * u / np.linalg.norm(u) - np.array([0.0, 0.0, h_r])
        sampled.append(0.5 * b @ np.linalg.solve(mr.locked_inertia(alpha, p)[0], b))
    sampled = np.array(sampled)
    assert sampled.min() >= tf * (1.0 - 1e-12)  # nothing sampled lies below the minimum
    assert sampled.min() <= tf * (1.0 + 1e-3)  # and the samples come close to it
    assert abs(tf / base.energy_final_J - 1.0) > 0.01


_DEGENERATE_RING = """
import ctypes, json
from pathlib import Path
import numpy as np
from analytic import multi_ring as mr
from analytic.config import load_toml
cfg = load_toml(Path("configs/dampers/tilted_30deg.toml"))
p = mr.params_vector(cfg)
y = mr.initial_state(cfg)
p[mr.N_HEADER + 13] = 0.0  # the ring's line density (kg/m): slug inertia Iz = 0, w = h / 0
rhs = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p,
                       ctypes.c_void_p)(mr.compiled().address)
dy = np.zeros_like(y)
rhs(dy.ctypes.data, 0.0, y.ctypes.data, p.ctypes.data)
print(json.dumps(bool(np.isfinite(dy).all())))
"""


def test_a_degenerate_ring_gives_nan_derivatives_not_an_exception(tmp_path):
    """The multi-ring right-hand side with a ring of zero slug inertia (inputs built
    directly, past any configuration check), a C callback: the divisions give NaN, which
    the integrator refuses. Under numba's default error model the callback raised, numba
    printed the exception and returned with dy unwritten (left at its zeros, finite)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    out = subprocess.run([sys.executable, "-c", _DEGENERATE_RING], env=env,
                         capture_output=True, text=True, check=True,
                         cwd=Path(__file__).resolve().parents[1])
    assert "Exception" not in out.stderr and "Error" not in out.stderr
    assert out.stdout.strip() == "false"  # NaN in dy

"""The discrete-parameter model: identities, conservation, and an independent integrator.

The kinetic energy used as reference here is the sum of squares of docs/model.md §4.2
(with the -Pxy wx wy term of §4.6), written out in this file, not the model's
own ``kinetic_energy``.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from analytic import discrete_model as dm
from analytic.config import case_config
from analytic.integrate import default_sample_dt as integrate_dt
from analytic.integrate import integrate

FIDELITIES = ["paper", "full"]


def sum_of_squares_energy(y, cfg, fidelity):
    """T = (B+Ix) wx^2/2 + (C+Iy) wy^2/2 + A wz^2/2 + Iz (wz + a')^2/2 - f Pxy wx wy."""
    p = dm.params_vector(cfg, fidelity)
    (wx, wy, wz), adot = dm.body_rates(y, p)
    ix, iy, iz, pxy = cfg.slug_moments(y[dm.IDX_ALPHA])
    f = 1.0 if fidelity == "full" else 0.0
    return (0.5 * (cfg.B_kg_m2 + ix) * wx**2 + 0.5 * (cfg.C_kg_m2 + iy) * wy**2
            + 0.5 * cfg.A_kg_m2 * wz**2 + 0.5 * iz * (wz + adot) ** 2 - f * pxy * wx * wy)


def random_state(rng, cfg):
    """A random state of the right magnitudes (h of size |h|, any alpha, some slug rate)."""
    y = np.zeros(dm.N_STATE)
    h = rng.normal(size=3)
    y[dm.IDX_H] = cfg.h_mag * h / np.linalg.norm(h)
    y[dm.IDX_ALPHA] = rng.uniform(-10, 10)
    y[dm.IDX_P] = cfg.slug_Iz_kg_m2 * cfg.spin_rate_rad_s * rng.normal()
    q = rng.normal(size=4)
    y[dm.IDX_Q] = q / np.linalg.norm(q)
    return y


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("case", ["B", "K"])
def test_momentum_is_the_gradient_of_the_sum_of_squares_energy(fidelity, case, rng):
    """h = dT/dw and p_alpha = dT/da' (the rates the model inverts are consistent)."""
    cfg = case_config(case)
    p = dm.params_vector(cfg, fidelity)
    for _ in range(20):
        y = random_state(rng, cfg)
        w, adot = dm.body_rates(y, p)
        ix, iy, iz, pxy = cfg.slug_moments(y[dm.IDX_ALPHA])
        f = 1.0 if fidelity == "full" else 0.0
        h_expected = [(cfg.B_kg_m2 + ix) * w[0] - f * pxy * w[1],
                      (cfg.C_kg_m2 + iy) * w[1] - f * pxy * w[0],
                      cfg.A_kg_m2 * w[2] + iz * (w[2] + adot)]
        # A 2x2 solve and back: a few ulps of |h|.
        np.testing.assert_allclose(h_expected, y[dm.IDX_H], rtol=0, atol=1e-13 * cfg.h_mag)
        assert iz * (w[2] + adot) == pytest.approx(y[dm.IDX_P], abs=1e-13 * cfg.h_mag)
        assert dm.kinetic_energy(y, p) == pytest.approx(sum_of_squares_energy(y, cfg, fidelity),
                                                        rel=1e-14)


@pytest.mark.parametrize("fidelity", FIDELITIES)
@pytest.mark.parametrize("case", ["A", "C", "K"])
def test_energy_rate_equals_blasius_power_and_h_is_constant(fidelity, case, rng):
    """dT/dt = Q a' and d|h|/dt = 0 as identities at random states.

    dT/dt is the directional derivative of the sum-of-squares energy along the model's dy/dt,
    by a 4th-order central difference with step eps: truncation O(eps^4) and
    round-off O(1e-16/eps) relative to T times the fastest rate.
    """
    cfg = case_config(case)
    p = dm.params_vector(cfg, fidelity)
    for _ in range(20):
        y = random_state(rng, cfg)
        dy = dm.derivative_numpy(0.0, y, p)
        _, adot = dm.body_rates(y, p)
        q_torque = -cfg.blasius_K * math.copysign(abs(adot) ** 1.75, adot)
        eps = 1e-4 / np.max(np.abs(dy[:5]) / np.r_[[cfg.h_mag] * 3, 1.0, cfg.h_mag])

        def energy_at(s, y=y, dy=dy):
            return sum_of_squares_energy(y + s * dy, cfg, fidelity)

        dtdt = (8 * (energy_at(eps) - energy_at(-eps))
                - (energy_at(2 * eps) - energy_at(-2 * eps))) / (12 * eps)
        scale = sum_of_squares_energy(y, cfg, fidelity) * np.max(np.abs(dy[:5]) / np.r_[
            [cfg.h_mag] * 3, 1.0, cfg.h_mag])
        assert dtdt == pytest.approx(q_torque * adot, abs=1e-8 * scale)
        assert dy[dm.IDX_E] == pytest.approx(-q_torque * adot, rel=1e-14)
        # d|h|^2/dt = 2 h . (h x w) = 0: only round-off of the products remains.
        assert abs(np.dot(y[dm.IDX_H], dy[dm.IDX_H])) <= 1e-14 * cfg.h_mag * np.linalg.norm(
            dy[dm.IDX_H])


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_initial_state_follows_model_section_6(fidelity):
    cfg = case_config("K", theta0_rad=math.radians(70.0), alpha0_rad=0.4)
    p = dm.params_vector(cfg, fidelity)
    y0 = dm.initial_state(cfg, fidelity)
    w, adot = dm.body_rates(y0, p)
    assert adot == pytest.approx(0.0, abs=1e-15 * cfg.spin_rate_rad_s)  # slug at rest
    np.testing.assert_allclose(dm.inertia_matrix(0.4, p) @ w, cfg.h0_body(), rtol=1e-14,
                               atol=1e-12 * cfg.h_mag)
    # The attitude takes h(0) onto inertial +Z.
    qw, qx, qy, qz = y0[dm.IDX_Q]
    rot = np.array([
        [1 - 2 * (qy**2 + qz**2), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx**2 + qz**2), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx**2 + qy**2)]])
    np.testing.assert_allclose(rot @ y0[dm.IDX_H], [0, 0, cfg.h_mag], atol=1e-12 * cfg.h_mag)


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_compiled_integrator_matches_scipy_on_the_python_rhs(fidelity):
    """CyRK's DOP853 on the numba RHS vs scipy's DOP853 on the un-compiled Python RHS.

    Both at rtol 1e-12 over 120 s of case K with theta0 = 60 deg (fast slug motion):
    two independent implementations of the same method, each with global error of
    order 1e-10 relative here, must agree to 1e-8 of each component's scale.
    """
    cfg = case_config("K", theta0_rad=math.radians(60.0))
    p = dm.params_vector(cfg, fidelity)
    y0 = dm.initial_state(cfg, fidelity)
    t_eval = np.linspace(0, 120.0, 13)
    ours = integrate(cfg, fidelity, t_end_s=120.0, sample_dt_s=10.0, rtol=1e-12)
    ref = solve_ivp(dm.derivative_numpy, (0, 120.0), y0, method="DOP853", t_eval=t_eval,
                    args=(p,), rtol=1e-12, atol=1e-12 * cfg.h_mag)
    # Scales: |h| for momenta, 10 rad for alpha, T0 for the dissipated energy, 1 for q.
    t0_energy = dm.kinetic_energy(y0, p)
    scale = np.r_[[cfg.h_mag] * 3, 10.0, cfg.h_mag, t0_energy, 1, 1, 1, 1]
    np.testing.assert_array_less(np.abs(ours.y - ref.y.T) / scale, 1e-8)


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_long_run_conservation_is_tied_to_rtol(fidelity):
    """Energy balance and |h| over 3 h of case K at three tolerances.

    The integrator keeps each step's local error under the tolerance, so a conserved
    quantity can drift at most by (steps x rtol) relative (no cancellation assumed);
    and tightening rtol by 100 must shrink the drift (by at least 10).
    """
    cfg = case_config("K")
    results = {}
    for rtol in (1e-7, 1e-9, 1e-11):
        tr = integrate(cfg, fidelity, t_end_s=3 * 3600.0, sample_dt_s=5.0, rtol=rtol)
        s = tr.summary()
        results[rtol] = s
        assert s["energy_balance_rel"] <= tr.steps * rtol
        assert s["h_drift_rel"] <= tr.steps * rtol
    for hi, lo in ((1e-7, 1e-9), (1e-9, 1e-11)):
        assert results[lo]["energy_balance_rel"] < results[hi]["energy_balance_rel"] / 10
        assert results[lo]["h_drift_rel"] < results[hi]["h_drift_rel"] / 10


def test_interrupt_keeps_the_samples_computed_so_far():
    cfg = case_config("K")
    seen = []

    def on_chunk(cols):
        seen.append(cols["t_s"][-1])
        if len(seen) == 3:
            raise KeyboardInterrupt

    tr = integrate(cfg, "full", t_end_s=3600.0, chunk_s=100.0, on_chunk=on_chunk)
    assert tr.interrupted
    # seen = [0 (initial sample), end of chunk 1, end of chunk 2]; chunks end on the last
    # sample before each 100 s boundary.
    assert tr.t[-1] == seen[-1]
    assert 200.0 - integrate_dt(cfg) < seen[-1] <= 200.0
    assert tr.y.shape[0] == tr.t.size


def test_early_stop_from_the_chunk_callback():
    cfg = case_config("K")
    tr = integrate(cfg, "full", t_end_s=3600.0, chunk_s=100.0,
                   on_chunk=lambda cols: cols["t_s"][-1] >= 450.0)
    assert 500.0 - integrate_dt(cfg) < tr.t[-1] <= 500.0  # the chunk that passed 450 s
    assert not tr.interrupted


def test_bad_fidelity_and_run_length():
    from analytic.config import ConfigError

    cfg = case_config("K")
    with pytest.raises(ConfigError, match="unknown model fidelity"):
        dm.params_vector(cfg, "exact")
    with pytest.raises(ConfigError, match=r"t_end_s must lie in \(0, 1e\+10\] s"):
        integrate(cfg, "full", t_end_s=0.0)
    with pytest.raises(ConfigError, match="rtol"):
        integrate(cfg, "full", t_end_s=10.0, rtol=0.5)


def test_sampling_coarser_than_chunks_still_integrates_to_the_end():
    """A sample interval longer than the chunk length (regression: the loop stopped)."""
    cfg = case_config("K")
    coarse = integrate(cfg, "full", t_end_s=300.0, sample_dt_s=100.0, chunk_s=60.0)
    fine = integrate(cfg, "full", t_end_s=300.0, sample_dt_s=1.0, chunk_s=600.0)
    np.testing.assert_allclose(coarse.t, [0.0, 100.0, 200.0, 300.0])
    # Restarting at chunk ends changes the step sequence; both runs carry the global
    # error of rtol 1e-10, which after 300 s of case K is of order 1e-7 |h| (the flow
    # amplifies errors strongly; it is far larger past the separatrix, so stay before it).
    np.testing.assert_allclose(coarse.y[-1, :3], fine.y[-1, :3], atol=1e-6 * cfg.h_mag)


@pytest.mark.parametrize("fidelity", FIDELITIES)
def test_gyrostat_rotor_keeps_the_identities(fidelity, rng):
    """With a rotor of constant axial momentum h_r: hz = A wz + Iz (wz + a') + h_r, and
    dT/dt = Q a' still holds with T excluding the rotor's constant axial energy
    (central differences as in the test above)."""
    cfg = case_config("K", rotor_momentum_kg_m2_s=0.2 * case_config("K").h_mag)
    p = dm.params_vector(cfg, fidelity)
    for _ in range(10):
        y = random_state(rng, cfg)
        w, adot = dm.body_rates(y, p)
        iz = cfg.slug_Iz_kg_m2
        assert cfg.A_kg_m2 * w[2] + iz * (w[2] + adot) + cfg.rotor_momentum_kg_m2_s == (
            pytest.approx(y[2], abs=1e-12 * cfg.h_mag))
        dy = dm.derivative_numpy(0.0, y, p)
        eps = 1e-4 / np.max(np.abs(dy[:5]) / np.r_[[cfg.h_mag] * 3, 1.0, cfg.h_mag])

        def energy_at(s, y=y, dy=dy):
            return dm.kinetic_energy(y + s * dy, p)

        dtdt = (8 * (energy_at(eps) - energy_at(-eps))
                - (energy_at(2 * eps) - energy_at(-2 * eps))) / (12 * eps)
        q_torque = -cfg.blasius_K * math.copysign(abs(adot) ** 1.75, adot)
        scale = dm.kinetic_energy(y, p) / eps * 1e-4
        assert dtdt == pytest.approx(q_torque * adot, abs=1e-8 * scale)


def test_a_small_rotor_converges_to_the_plain_model_at_first_order():
    """The gyrostat with h_r = s |H| against the plain model (h_r = 0), 300 s of case K
    (before the separatrix crossing near 20 min, where the flow amplifies differences
    without bound). The solution is smooth in h_r, so y(s) - y(0) = c s + O(s^2): the
    second difference y(2s) - 2 y(s) + y(0) is O(s^2), a fraction O(s) of y(s) - y(0).
    Measured at s = 1e-4 (h over |H|, alpha in rad, p_alpha over |H|): the largest
    difference 2.6e-4 (in alpha) and the second difference 9.6e-4 of it; bound 1e-2
    (the O(s) term with a margin of 10, plus the integration noise at rtol 1e-12, about
    1e-9 = 4e-6 of the difference). A rotor term that were dropped
    gives a zero difference; a limit other than the plain model gives a second
    difference as large as the first one."""
    base = case_config("K")
    s = 1e-4

    def run(h_r):
        y = integrate(base.replace(rotor_momentum_kg_m2_s=h_r), "full", t_end_s=300.0,
                      rtol=1e-12).y
        return np.column_stack([y[:, :3] / base.h_mag, y[:, dm.IDX_ALPHA],
                                y[:, dm.IDX_P] / base.h_mag])

    y0, y1, y2 = run(0.0), run(s * base.h_mag), run(2 * s * base.h_mag)
    first = np.max(np.abs(y1 - y0))
    assert first > 1e-2 * s  # the rotor acts (measured 2.6 s)
    assert np.max(np.abs(y2 - 2 * y1 + y0)) < 1e-2 * first


def test_rotor_makes_the_plus_z_final_state_the_lower_energy_one():
    """(|h| - h_r)^2 < (|h| + h_r)^2 for h_r > 0: dissipation prefers body z along +H."""
    cfg = case_config("K", rotor_momentum_kg_m2_s=0.1 * case_config("K").h_mag)
    assert cfg.energy_final_sense_J(+1) < cfg.energy_final_sense_J(-1)
    assert cfg.energy_final_J == cfg.energy_final_sense_J(+1)

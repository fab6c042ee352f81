"""The damped MuJoCo models (pinned and free) against the analytic ``full`` model.

The models and their formulas: docs/model.md §4.6 and §8.

Case K (w0 = 60 rad/min, R = 4.35 ft, beta = 5 rad), theta0 = 89 deg, paper inertia,
RK4 with the native Blasius callback. Reference values come only from the analytic side
(:func:`analytic.integrate.integrate`, DOP853).

Reference tolerance. The analytic engine's default is rtol 1e-12
(analytic.integrate.DEFAULT_RTOL); measured on this case, the analytic
engine at 1e-12 differs from itself at 1e-14 by 4.5e-9 rad in theta over the first
300 s, more than MuJoCo's RK4 error at dt = 0.025 s (7.9e-9 rad), so it would mask the
convergence being measured. The reference is therefore rtol 1e-14, and its own error is
bounded by its difference from rtol 1e-13 (E_REF below; measured 2.5e-10 rad in theta).

Window. The first separatrix crossing of this case is at 1124 s (analytic, any rtol
<= 1e-13). The flow is very sensitive: two correct integrations part after the crossing,
and even before it errors grow by orders of magnitude between 300 and 900 s (MuJoCo at
dt = 0.025 s: 8e-9 rad at 300 s, 6e-6 rad at 900 s in theta). The state comparison uses
the first 300 s (48 spin periods, 0.27 of the time to the crossing), where every RK4
error measured is in its asymptotic regime.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from amaps_mj import physics
from amaps_mj.engines import mujoco_c
from amaps_mj.reports.free_vs_ball import free_vs_ball
from analytic import integrate
from analytic.config import case_config

CFG = case_config("K")
WINDOW_S = 300.0
SAMPLE_DT_S = 0.4
"""A multiple of every step used (0.1, 0.05, 0.025 s), so all runs share the grid."""
RK4_STEPS = (0.1, 0.05, 0.025)
KEYS = ("T_J", "theta_rad", "alpha_rad")
# RK4 order band, the same reasoning as tests/test_mujoco_rigid.py: the apparent order of
# a max-norm error mixes the dt^4 term and the fifth-order drift of the invariants.
RK4_ORDER_STATE = (3.5, 5.0)


def max_err(a: dict, b: dict, key: str) -> float:
    """max |a - b| over the shared samples; T relative to T0 (J / J), angles in rad."""
    n = min(a["t_s"].size, b["t_s"].size)
    np.testing.assert_allclose(a["t_s"][:n], b["t_s"][:n], rtol=1e-12, atol=1e-9)
    scale = float(b["T_J"][0]) if key == "T_J" else 1.0
    return float(np.max(np.abs(a[key][:n] - b[key][:n]))) / scale


@pytest.fixture(scope="module")
def reference():
    ref = integrate.integrate(CFG, "full", t_end_s=WINDOW_S, sample_dt_s=SAMPLE_DT_S,
                              rtol=1e-14).columns
    coarser = integrate.integrate(CFG, "full", t_end_s=WINDOW_S, sample_dt_s=SAMPLE_DT_S,
                                  rtol=1e-13).columns
    e_ref = {k: max_err(coarser, ref, k) for k in KEYS}
    return ref, e_ref


def mujoco(dt, t_end=WINDOW_S, sample_dt=SAMPLE_DT_S):
    return mujoco_c.simulate(CFG, "full", "RK4", dt, t_end_s=t_end, sample_dt_s=sample_dt)


def test_initial_state_is_the_analytic_one(reference):
    ref, _ = reference
    c = mujoco(0.05, t_end=0.4).columns
    for key in ("T_J", "theta_rad", "alpha_rad", "alpha_dot_rad_s", "wx_rad_s", "wy_rad_s",
                "wz_rad_s", "hx_kg_m2_s", "hy_kg_m2_s", "hz_kg_m2_s", "qw", "qx", "qy", "qz"):
        # 1e-15 relative to the column's scale: the same numbers pass through the analytic
        # initial_state/body_rates and MuJoCo's qpos/qvel (copies), then through two
        # implementations of the same formulas (a few roundings apart).
        scale = max(1.0, float(np.max(np.abs(ref[key]))))
        assert abs(c[key][0] - ref[key][0]) <= 4e-15 * scale, key


def test_rk4_converges_to_the_analytic_full_model_at_fourth_order(reference):
    """T(t), theta(t), alpha(t) over the window, against the analytic reference.

    Tolerance (derived, not fitted): with d(dt) = max |x_dt - x_dt/2| (MuJoCo against
    itself) and e(dt) = max |x_dt - x_ref|, the triangle inequality gives
    e(dt) <= d(dt) + e(dt/2) + E_ref, and e(dt/2) <= e(dt)/2 wherever the error is at least
    first order, so e(dt) <= 2 d(dt) + 2 E_ref. A MuJoCo model that converged to something
    else than the analytic model (a wrong inertia, a missing term) would fail it however
    small the step, since d(dt) -> 0 while e(dt) would not.
    """
    ref, e_ref = reference
    runs = {dt: mujoco(dt).columns for dt in RK4_STEPS}
    dt_def = physics.AmapsPhysics(CFG).default_dt(SAMPLE_DT_S)
    runs[dt_def] = mujoco(dt_def).columns
    runs[dt_def / 2] = mujoco(dt_def / 2).columns
    errs = {dt: {k: max_err(c, ref, k) for k in KEYS} for dt, c in runs.items()}
    print("\nreference error (rtol 1e-13 vs 1e-14):", {k: f"{v:.2e}" for k, v in e_ref.items()})
    for dt, e in errs.items():
        print(f"dt {dt:.5f} s (Omega dt {dt * 1.706:.4f} rad):",
              {k: f"{v:.2e}" for k, v in e.items()})
    for key in ("theta_rad", "alpha_rad"):
        for a, b in itertools.pairwise(RK4_STEPS):
            p = math.log2(errs[a][key] / errs[b][key])
            assert RK4_ORDER_STATE[0] <= p <= RK4_ORDER_STATE[1], (key, a, p)
    # T converges irregularly: Q = -K sign(a')|a'|^(7/4) is C^1 only at a' = 0, and the
    # slug reverses 45 times in the window, so steps straddling a reversal lose order
    # (measured p = 4.5, 4.9, 1.6, 2.8 from dt = 0.2 down to 0.0125; a smooth law on the
    # same model gives 4.0 to 4.2). Only the first order the tolerance derivation needs is
    # asserted for T.
    for a, b in itertools.pairwise(RK4_STEPS):
        assert errs[b]["T_J"] <= 0.5 * errs[a]["T_J"], (a, errs[a], errs[b])
    for dt, half in ((0.1, 0.05), (0.05, 0.025), (dt_def, dt_def / 2)):
        for key in KEYS:
            d = max_err(runs[dt], runs[half], key)
            assert errs[dt][key] <= 2.0 * d + 2.0 * e_ref[key], (dt, key, errs[dt][key], d)
    # At the default step MuJoCo's error is below the reference's own: the agreement is
    # to integrator precision (measured 1e-12 in T, 1e-10 rad in theta and alpha).
    for key in KEYS:
        assert errs[dt_def][key] <= 2.0 * max_err(runs[dt_def], runs[dt_def / 2], key) \
            + 2.0 * e_ref[key]


def test_energy_balance_and_momentum_over_30_minutes_rk4_5ms():
    """The MuJoCo engine's acceptance bounds: T0 - T(t) = E_diss to 1e-8 relative and |h|
    drift below 1e-9 over 30 min of motion, RK4 at dt = 5 ms (Omega dt = 0.0085 rad). The
    dissipated energy is MuJoCo's activation state, so the balance has RK4's order; the
    first crossing (1124 s) and the passage to the major axis are inside the run. Also
    MuJoCo's own diagnostics: its energy flag and subtree momentum must match the formulas
    of docs/model.md §4.2 and §8, whose inputs are its state, to 1e-12 (the builder's slug
    inertial equals the thin-ring formulas to 1e-12, tests/test_model_builder.py;
    everything else is rounding)."""
    run = mujoco(0.005, t_end=1800.0, sample_dt=0.5)
    s, x = run.summary(), run.extra_summary
    print("\n30 min RK4 5 ms:", {k: s[k] for k in ("energy_balance_rel", "h_drift_rel",
                                                  "separatrix_time_s", "energy_drop_fraction",
                                                  "final_sense")}, x)
    assert s["t_end_s"] == pytest.approx(1800.0, abs=1e-9)
    assert s["energy_balance_rel"] < 1e-8
    assert s["h_drift_rel"] < 1e-9
    assert x["mj_energy_balance_rel"] < 1e-8
    assert x["mj_h_drift_rel"] < 1e-9
    assert x["mj_h_vs_formula_max_rel"] < 1e-12
    assert x["mj_T_vs_formula_max_rel"] < 1e-12
    assert s["separatrix_time_s"] is not None and s["separatrix_time_s"] < 1800.0


def test_first_separatrix_crossing_time_matches_the_analytic_engine():
    """The first crossing time, the most sensitive quantity before the phases part.

    Tolerance, derived as for the states: |t_dt - t_ref| <= 2 |t_dt - t_dt/2| + 2 E_ref,
    E_ref = |t(rtol 1e-13) - t(rtol 1e-14)| (analytic), assuming at least first-order
    convergence of the crossing time (it is a smooth function of the state). Measured:
    analytic 1124.075 s (1e-14), 1124.103 s (1e-13), 1122.75 s (1e-12); MuJoCo at 5 ms
    1124.12 s.
    """
    t_ref = [integrate.integrate(CFG, "full", t_end_s=1200.0, sample_dt_s=0.25,
                                 rtol=rt).summary()["separatrix_time_s"] for rt in (1e-14, 1e-13)]
    t_mj = [mujoco(dt, t_end=1200.0, sample_dt=0.25).summary()["separatrix_time_s"]
            for dt in (0.005, 0.0025)]
    print(f"\nfirst crossing: analytic {t_ref}, MuJoCo 5 / 2.5 ms {t_mj}")
    assert abs(t_mj[0] - t_ref[0]) <= 2 * abs(t_mj[0] - t_mj[1]) + 2 * abs(t_ref[1] - t_ref[0])


def test_free_flight_keeps_the_mass_centre_and_reports_the_difference():
    """Free flight (docs/model.md §8). The free model's system mass centre stays at the origin; its
    angular momentum about the mass centre and its energy balance hold as in the ball
    model (same reasons, same bounds). The free-vs-ball difference is a physical effect
    the paper ignores: :func:`amaps_mj.reports.free_vs_ball.free_vs_ball` reports it, this test
    prints it and asserts nothing about its size."""
    rep = free_vs_ball(CFG, 1800.0, sample_dt_s=0.5)
    print("\nfree vs ball, case K, 30 min:", rep)
    # The mass centre starts at the origin at rest (to rounding, 1e-16 m). A real motion
    # of it (a missing reaction, a wrong initial velocity) would be of the size of the bus
    # translation (0.1 m); RK4's error in it is fourth-order small (measured 2e-8 of it at
    # the default step). 1e-6 of the translation separates the two.
    assert rep["com_excursion_max_m"] <= 1e-6 * rep["bus_translation_max_m"]
    assert rep["bus_translation_max_m"] > 0.0
    assert rep["h_drift_rel_free"] < 1e-9
    assert rep["energy_balance_rel_free"] < 1e-8
    for key in ("T_diff_max_rel", "theta_diff_max_deg", "alpha_diff_max_rad"):
        assert math.isfinite(rep["before_first_crossing"][key])
        assert math.isfinite(rep["whole_run"][key])


def test_free_model_momentum_formula_matches_mujoco():
    """The free columns' h (about the system mass centre, h_P - M rho x u) and T (with the
    translation) against MuJoCo's subtree momentum and energy flag, and the initial state:
    L_G(0) = h(0) of the analytic engine (free_initial="momentum"). 1e-12: rounding only
    (the same state through two implementations; the builder's inertials to 1e-12)."""
    run = mujoco_c.simulate(CFG, "free", "RK4", None, t_end_s=120.0, sample_dt_s=SAMPLE_DT_S)
    x = run.extra_summary
    assert x["mj_h_vs_formula_max_rel"] < 1e-12
    assert x["mj_T_vs_formula_max_rel"] < 1e-12
    h0 = CFG.h0_body()
    h = run.h_body()[0]
    assert np.max(np.abs(h - h0)) <= 1e-12 * CFG.h_mag
    # rates: the free model's differ from the ball model's by M rho x (w x rho)-terms
    rates = mujoco_c.simulate(CFG, "free", "RK4", None, t_end_s=1.0, sample_dt_s=SAMPLE_DT_S,
                        free_initial="rates")
    ball = mujoco(None, t_end=1.0)
    for key in ("wx_rad_s", "wy_rad_s", "wz_rad_s"):
        assert rates.columns[key][0] == ball.columns[key][0]
        assert run.columns[key][0] != ball.columns[key][0]

"""The sweep step rule (amaps_mj.step_size, "Sweep step"): its bounds hold on real runs."""

import numpy as np
import pytest

from amaps_mj import ambiguity as amb
from amaps_mj import step_size
from amaps_mj.ambiguity import runner
from amaps_mj.engines import mujoco_c
from amaps_mj.physics import AmapsPhysics
from analytic.config import case_config


@pytest.mark.parametrize("case,t_end_s", [("K", 2400.0), ("D", 5400.0), ("H", 1800.0)])
def test_the_sweep_step_keeps_energy_and_momentum_within_its_bounds(case, t_end_s):
    """Case K (the largest error coefficient), D (its transient after 30 min) and H (the
    other ring radius) at the sweep step, through the first separatrix crossing of K and D
    (where most of the error is made): the energy balance and |h| drift stay under the
    rule's stated bounds (the bounds themselves are the tolerance: the rule claims them
    for any run up to the cap)."""
    cfg = case_config(case)
    spec = amb.SweepSpec(cfg=cfg, engine="mujoco", vary=amb.parse_vary("tilt-direction"),
                         cap_s=t_end_s)
    opts = runner.engine_options(spec)
    assert opts["omega_dt_rad"] == step_size.sweep_omega_dt_rad("RK4", t_end_s)
    run = mujoco_c.simulate(cfg, "full", t_end_s=t_end_s,
                            sample_dt_s=amb.spec.sample_dt_s(cfg),
                            omega_dt_rad=opts["omega_dt_rad"])
    c = run.columns
    bal = np.max(np.abs(c["T_J"] + c["e_diss_J"] - c["T_J"][0])) / c["T_J"][0]
    h = c["h_mag_kg_m2_s"]
    drift = np.max(np.abs(h - h[0])) / h[0]
    assert bal <= step_size.SWEEP_ENERGY_BALANCE_MAX
    assert drift <= step_size.SWEEP_H_DRIFT_MAX
    # The step is the rule's: Omega dt at most the rule's, an integer divisor of the sampling.
    x = run.extra_summary["dt_times_rate_bound_rad"]
    assert x <= opts["omega_dt_rad"] * (1 + 1e-12)
    k = amb.spec.sample_dt_s(cfg) / run.extra_summary["dt"]
    assert k == pytest.approx(round(k), rel=1e-12)


def test_the_sweep_step_is_chosen_from_the_rate_bound_and_the_cap():
    """One Omega dt for every configuration (so dt = Omega dt / Omega differs per case),
    smaller for caps past the measured 5 h (error grown as T / 5 h: (1/2)^(1/5) for 10 h),
    first-order integrators at their default; an explicit --dt or --step-rule default
    turns the rule off."""
    x5 = step_size.sweep_omega_dt_rad("RK4", 5 * 3600.0)
    assert step_size.sweep_omega_dt_rad("RK4", 600.0) == x5
    assert step_size.sweep_omega_dt_rad("RK4", 10 * 3600.0) == pytest.approx(x5 * 0.5 ** 0.2)
    assert step_size.sweep_omega_dt_rad("Euler", 600.0) == step_size.DT_DEFAULT_RAD["Euler"]
    # The bound that decides is met with equality by the envelope coefficient.
    worst = max(c * x5 ** 5 / b for c, b in (
        (step_size.SWEEP_ERROR_COEFF["energy_balance"], step_size.SWEEP_ENERGY_BALANCE_MAX),
        (step_size.SWEEP_ERROR_COEFF["h_drift"], step_size.SWEEP_H_DRIFT_MAX)))
    assert worst == pytest.approx(1.0)
    dts = {}
    for case in ("K", "H"):
        cfg = case_config(case)
        spec = amb.SweepSpec(cfg=cfg, engine="mujoco", vary=amb.parse_vary("tilt-direction"))
        dts[case] = runner.default_step_s(cfg, spec)
        ph = AmapsPhysics(cfg, sample_dt_s=amb.spec.sample_dt_s(cfg))
        assert dts[case] * ph.rate_bound <= x5 * (1 + 1e-12)
        assert dts[case] * ph.rate_bound > x5 * 0.8  # at most one step per sample more
    assert dts["K"] != dts["H"]
    base = dict(cfg=case_config("K"), engine="mujoco", vary=amb.parse_vary("tilt-direction"))
    assert "omega_dt_rad" not in runner.engine_options(amb.SweepSpec(**base, dt_s=0.1))
    assert "omega_dt_rad" not in runner.engine_options(amb.SweepSpec(**base,
                                                                     step_rule="default"))
    assert amb.SweepSpec(**base).key() != amb.SweepSpec(**base, step_rule="default").key()
    with pytest.raises(amb.spec.AmapsError, match="--step-rule"):
        amb.SweepSpec(**base, step_rule="fast").validate()

"""The Basilisk engine (amaps_mj/engines/basilisk.py) against the MuJoCo engine.

Skipped without the ``basilisk`` extra (``pip install 'amaps-mj[basilisk]'``, or
``make test-basilisk``). Short runs of case K (60 s of motion at most); the 600 s
versions of these checks are the report reports/validation/basilisk.md.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("Basilisk", reason="bsk is not installed (pip install "
                    "'amaps-mj[basilisk]'; make test-basilisk)")

from amaps_mj.cli import main
from amaps_mj.engines import basilisk, get_engine, mujoco_c
from amaps_mj.physics import AmapsPhysics
from analytic.config import case_config
from analytic.errors import AmapsError
from analytic.run import COLUMNS

CFG = case_config("K")
DT = 0.005  # a whole number of ns, near the MuJoCo default for case K (5.83 ms)
T_END = 60.0
SAMPLE = 1.0
W = ("wx_rad_s", "wy_rad_s", "wz_rad_s")


def mujoco_undamped(joint: str, t_end_s: float = T_END) -> dict:
    """The MuJoCo engine's columns with no slug friction (no callback installed)."""
    ph = AmapsPhysics(CFG, joint=joint, dt_s=DT)
    return mujoco_c.run_loop(ph, t_end_s, round(SAMPLE / DT),
                             diagnostics_columns=False).columns


def rates(c: dict) -> np.ndarray:
    return np.column_stack([c[k] for k in W])


def quats(c: dict) -> np.ndarray:
    return np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]])


@pytest.fixture(scope="module")
def frictionless():
    run = get_engine("basilisk").run(CFG, "free", t_end_s=T_END, sample_dt_s=SAMPLE,
                                     dt_s=DT, friction="none")
    return run, mujoco_undamped("free")


# ---------------------------------------------------------------- the column contract
def test_the_run_carries_the_contract(frictionless):
    run, _ = frictionless
    assert list(run.columns) == [c.name for c in COLUMNS]
    for c in COLUMNS:
        assert run.columns[c.name].dtype == np.dtype(c.dtype), c.name
        assert run.columns[c.name].shape == (round(T_END / SAMPLE) + 1,), c.name
    np.testing.assert_allclose(run.t, SAMPLE * np.arange(61), rtol=0, atol=1e-12)
    assert run.columns["e_diss_J"].max() == 0.0  # frictionless
    assert run.engine == "basilisk" and run.model == "free" and run.dt_s == DT


# ------------------------------------------------------------ against MuJoCo's free
def test_frictionless_basilisk_equals_mujoco_free_to_rounding(frictionless):
    # The same bus, slug and initial state, the same classical RK4 at the same step: the
    # two differ by rounding only. 12000 steps of at most ~1e-16 rad/s of rounding each
    # bound the drift by ~1e-12 rad/s (measured: 8e-16); a wrong slug inertia (about the
    # ring centre instead of its mass centre, or a 1e-9 relative error) shows at 1e-10
    # or more.
    run, m = frictionless
    np.testing.assert_allclose(rates(run.columns), rates(m), rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.columns["alpha_rad"], m["alpha_rad"], rtol=0, atol=1e-11)
    np.testing.assert_allclose(run.columns["T_J"], m["T_J"], rtol=1e-12)


def test_the_attitude_agrees_and_the_quaternion_sign_is_continuous(frictionless):
    # Basilisk integrates MRPs, MuJoCo a quaternion: different RK4 truncation errors of
    # the attitude (dt^4 per unit time: ~1e-12 here, measured 1.4e-12); 1e-10 is far below
    # any frame or sign error (order 1). The sign: each sample within 90 deg of the last
    # (0.87 rad/s over 1 s is 0.43 rad of quaternion angle), so the dot products are > 0.
    run, m = frictionless
    q, qm = quats(run.columns), quats(m)
    np.testing.assert_allclose(q, qm * np.sign(np.einsum("ij,ij->i", q, qm))[:, None],
                               rtol=0, atol=1e-10)
    assert np.all(np.einsum("ij,ij->i", q[1:], q[:-1]) > 0.0)
    assert np.any(q[:, 0] < 0.0)  # the MRP short set (w >= 0) was left: continuity did it


def test_basilisks_own_momentum_and_energy_equal_the_formulas(frictionless):
    # Basilisk's totRotAngMomPntC_N and totRotEnergy against the free-flight formulas of
    # amaps_mj.free_flight applied to its states: two independent computations of the same
    # quantities, equal to rounding (measured 1e-15 relative).
    run, _ = frictionless
    assert run.extra_summary["bsk_h_vs_formula_max_rel"] < 1e-13
    assert run.extra_summary["bsk_T_vs_formula_max_rel"] < 1e-13


# --------------------------------------------------------------- the pinned limit
def test_the_heavy_hub_converges_to_the_pinned_model_as_one_over_mass():
    # MuJoCo full (ball) at the same step; the gap in body rates scales as 1/M (the mass
    # centre's offset m_s r_c / M): measured 4.7e-7 and 4.7e-9 rad/s at 1e8 and 1e10 kg
    # after 60 s, ratio 99.8. The band 80-120 excludes 1/M^2 (ratio 1e4) and no
    # convergence (1).
    ball = mujoco_undamped("ball", 30.0)
    gaps = []
    for mass in (1e8, 1e10):
        r = basilisk.simulate(CFG, "heavy-hub", dt_s=DT, friction="none", hub_mass_kg=mass,
                              t_end_s=30.0, sample_dt_s=SAMPLE)
        gaps.append(np.max(np.abs(rates(r.columns) - rates(ball))))
    assert 80.0 < gaps[0] / gaps[1] < 120.0
    assert gaps[1] < 1e-7


# ------------------------------------------------------------ the held Blasius torque
@pytest.fixture(scope="module")
def held():
    runs = {dt: basilisk.simulate(CFG, "free", dt_s=dt, friction="blasius", t_end_s=T_END,
                                  sample_dt_s=SAMPLE) for dt in (0.01, 0.005)}
    ref = mujoco_c.simulate(CFG, "free", "RK4", DT, t_end_s=T_END, sample_dt_s=SAMPLE)
    return runs, ref


def test_the_held_torque_converges_at_first_order(held):
    # The torque is held over each task step (zero-order hold): the energy lost errs by
    # c dt. MuJoCo's value (the law at every RK4 stage, 4th order: 4e-10 J between 5 and
    # 2.5 ms) is the reference; Basilisk's errors are ~5e-4 and 1e-3 J. Halving the step
    # halves the error: ratio 2 (measured 2.03); the band 1.8-2.2 excludes order 2 (4)
    # and order 0 (1).
    runs, ref = held
    e_ref = ref.columns["e_diss_J"][-1]
    err = {dt: r.columns["e_diss_J"][-1] - e_ref for dt, r in runs.items()}
    assert 1.8 < err[0.01] / err[0.005] < 2.2
    assert abs(err[0.005]) < 1e-2  # and the right value: 34.68 J lost in 60 s


def test_the_held_torques_work_is_the_energy_lost(held):
    # e_diss sums -Q (alpha(t + dt) - alpha(t)), the exact work of a constant torque, so
    # T0 - T - E is the RK4 error of the held-torque motion (measured 2e-10 J at 10 ms, of
    # T0 = 1050 J): 1e-8 J. A torque applied one step off from the one summed errs by
    # ~Q a' dt, 1e-4 J or more.
    runs, _ = held
    for r in runs.values():
        c = r.columns
        assert np.max(np.abs(c["T_J"][0] - c["T_J"] - c["e_diss_J"])) < 1e-8
        assert c["e_diss_J"][-1] > 30.0


def test_keep_false_streams_the_same_summary():
    kw = {"t_end_s": 4.0, "sample_dt_s": 0.5, "dt_s": DT, "chunk_s": 1.0}
    a = basilisk.simulate(CFG, "free", **kw)
    b = basilisk.simulate(CFG, "free", keep=False, **kw)
    assert not b.kept and b.columns["t_s"].size < a.columns["t_s"].size
    sa, sb = a.summary(), b.summary()
    for k in ("T0_J", "T_end_J", "energy_balance_rel", "h_drift_rel", "alpha_dot_max_rad_s"):
        assert sb[k] == pytest.approx(sa[k], rel=1e-12, abs=1e-300), k


# ------------------------------------------------------------------ the step grid
def test_the_default_step_falls_on_the_sampling_grid():
    run = basilisk.simulate(CFG, "free", t_end_s=2.0, sample_dt_s=0.5)
    omega = run.extra_summary["dt_rate_bound_rad_s"]
    assert run.extra_summary["dt_ns"] * round(0.5 / run.dt_s) == 500_000_000
    # About the MuJoCo rule's Omega dt = 0.01 rad, never longer.
    assert 0.005 < run.dt_s * omega <= 0.01 * (1 + 1e-12)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"dt_s": 0.0050000001}, "whole number of ns"),
    ({"hub_mass_kg": 1e9}, "heavy-hub model only"),
    ({"friction": "viscous"}, "friction must be one of"),
    ({"dt_s": 5.0}, "too large"),
])
def test_bad_options_are_refused_in_one_line(kwargs, match):
    with pytest.raises(AmapsError, match=match) as exc:
        basilisk.simulate(CFG, "free", t_end_s=1.0, sample_dt_s=0.5, **kwargs)
    assert "\n" not in str(exc.value)


def test_simulate_runs_the_engine_from_the_command_line(capsys, tmp_path):
    out = tmp_path / "b.parquet"
    assert main(["simulate", "--engine", "basilisk", "--model", "heavy-hub", "--case", "K",
                 "--minutes", "0.05", "--dt", "0.005", "-O", "friction=none",
                 "--no-progress", "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["engine"] == "basilisk" and out.exists()
    assert res["energy_balance_rel"] < 1e-12 and res["model"] == "heavy-hub"


@pytest.mark.parametrize(("integrator", "dt"), [("RK4", DT), ("Euler", 0.0005)])
def test_the_rigid_bus_equals_mujocos_rigid_bus(integrator, dt):
    # The bus alone (no slug) in both: the same explicit method on the same torque-free
    # rigid body, rounding apart (measured 1e-16 rad/s over 20 s, RK4 and Euler alike);
    # 1e-13 leaves room for ulp-level rounding per step. Euler's energy error (6e-4 J
    # here) is the method's, and equal in both.
    r = basilisk.simulate(CFG, "rigid", integrator=integrator, dt_s=dt, t_end_s=20.0,
                          sample_dt_s=SAMPLE)
    ph = AmapsPhysics(CFG, joint="ball", slug=False, integrator=integrator, dt_s=dt)
    m = mujoco_c.run_loop(ph, 20.0, round(SAMPLE / dt), diagnostics_columns=False).columns
    np.testing.assert_allclose(rates(r.columns), rates(m), rtol=0, atol=1e-13)
    np.testing.assert_allclose(r.columns["T_J"], m["T_J"], rtol=1e-13)
    assert not r.columns["alpha_rad"].any() and not r.columns["e_diss_J"].any()


def test_an_interrupt_in_on_chunk_keeps_the_samples_so_far():
    seen = []

    def on_chunk(cols):
        seen.append(cols["t_s"][-1])
        if len(seen) == 3:
            raise KeyboardInterrupt

    r = basilisk.simulate(CFG, "free", dt_s=DT, t_end_s=10.0, sample_dt_s=0.5, chunk_s=2.0,
                          on_chunk=on_chunk, friction="none")
    assert r.interrupted and r.columns["t_s"][-1] == pytest.approx(4.0) and len(seen) == 3

"""The Drake engine (amaps_mj/engines/drake.py) against MuJoCo and the exact rigid body.

Skipped without the ``drake`` extra (``pip install 'amaps-mj[drake]'``, or ``make
test-drake``). Short runs of case K (60 s of motion at most); the 600 s agreement numbers
are in the README's Drake section.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

pytest.importorskip("pydrake", reason="drake is not installed (pip install "
                    "'amaps-mj[drake]'; make test-drake)")

from amaps_mj import geometry
from amaps_mj.engines import drake, get_engine, mujoco_c
from amaps_mj.physics import AmapsPhysics
from amaps_mj.reports import validate
from analytic import rigid_exact
from analytic.config import case_config
from analytic.errors import AmapsError
from analytic.run import COLUMNS

CFG = case_config("K")
DT = 0.005  # near the MuJoCo default step of case K (5.83 ms); 200 steps per sample
T_END = 60.0
SAMPLE = 1.0
W = ("wx_rad_s", "wy_rad_s", "wz_rad_s")
FREE_BUS_MASS_KG = geometry.default_geometry().total_mass_kg


def rates(c: dict) -> np.ndarray:
    return np.column_stack([c[k] for k in W])


def quats(c: dict) -> np.ndarray:
    return np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]])


def random_states(n: int, seed: int = 7):
    """Random bus attitudes, rates (rad/s), origin positions and velocities, slug angles
    and rates: states far from the run's, so that every term of the dynamics counts."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.normal(size=4)
        yield (q / np.linalg.norm(q), rng.normal(size=3), rng.normal(size=3),
               0.1 * rng.normal(size=3), rng.uniform(-np.pi, np.pi), rng.normal())


def largest_acceleration_gap(joint: str, dm: drake.DrakeModel, n: int = 300,
                             cfg=CFG, rate_scale: float = 1.0) -> float:
    """Largest |MuJoCo - Drake| / max|MuJoCo| of (body angular acceleration, origin
    acceleration (free), slug acceleration, dissipation rate) at n random states (slug
    rates scaled by ``rate_scale``), the configuration's friction law on."""
    ph = AmapsPhysics(cfg, joint=joint, dt_s=DT)
    worst = 0.0
    with ph.damping():
        for q, w, pos, vel, alpha, adot in random_states(n):
            adot *= rate_scale
            ph.bus_quat, ph.bus_omega, ph.alpha, ph.alpha_dot = q, w, alpha, adot
            if joint == "free":
                ph.bus_pos, ph.bus_vel = pos, vel
            else:
                pos, vel = np.zeros(3), np.zeros(3)
            mujoco.mj_forward(ph.model, ph.data)
            qacc = ph.data.qacc
            dm.set_physical_state(q, w, pos, vel, alpha, adot)
            acc = dm.accelerations()
            mj = [qacc[ph.layout.bus_omega], [qacc[ph.layout.alpha_dot]]]
            dk = [acc["w_dot"], [acc["alpha_ddot"]]]
            if joint == "free":
                mj.append(qacc[ph.layout.bus_vel])
                dk.append(acc["a"])
            mj, dk = np.concatenate(mj), np.concatenate(dk)
            worst = max(worst, float(np.max(np.abs(mj - dk)) / np.max(np.abs(mj))))
            # the dissipation rate E' against the law's own power P (analytic.slug)
            p_law = float(cfg.friction.law(adot, cfg.friction_coefficient,
                                           cfg.friction_crossover_rate_rad_s)[1])
            worst = max(worst, abs(p_law - acc["e_dot"]) / p_law)
    return worst


# ------------------------------------------------------------ the dynamics, pointwise
def test_accelerations_equal_mujocos_free_model_at_random_states():
    # Two independent articulated-body computations of the same bus, slug and Blasius
    # torque: equal to float64 rounding (a few 1e-16 per operation over ~100 operations;
    # measured 5e-15). A slug inertia about the ring centre instead of its mass centre,
    # or a torque on the wrong axis, is off at order 1e-3 or more.
    dm = drake.DrakeModel(CFG, FREE_BUS_MASS_KG)
    assert largest_acceleration_gap("free", dm) < 1e-13


@pytest.mark.parametrize("rate_scale", [1e-3, 1.0])
def test_the_laminar_turbulent_law_acts_as_in_mujoco(rate_scale):
    # The configuration's law is the one the friction system evaluates: the
    # laminar-turbulent law (a_c = 1.3e-3 rad/s in case K) below a_c (slug rates ~1e-3)
    # and above (~1), against MuJoCo's callback of the same law: rounding, as above.
    cfg = CFG.replace(friction_law="laminar-turbulent")
    dm = drake.DrakeModel(cfg, FREE_BUS_MASS_KG)
    assert largest_acceleration_gap("free", dm, 100, cfg, rate_scale) < 1e-13


def test_the_heavy_hub_equals_mujocos_ball_joint_to_rounding():
    # At 1e18 kg the heavy hub's 1/mass distance from the pinned bus (1.3e-4 relative at
    # 1e6 kg, so ~1e-16 here) lies under rounding: the accelerations equal the MuJoCo
    # ball-joint model's as closely as the free model's equal MuJoCo's free model
    # (1e-13, the test above). At 1e12 kg the gap is 1.3e-10 (the 1/mass term): the bound
    # tells the default mass from a too-light one.
    dm = drake.DrakeModel(CFG, drake.DEFAULT_HEAVY_HUB_MASS_KG)
    assert largest_acceleration_gap("ball", dm) < 1e-13
    light = drake.DrakeModel(CFG, 1e12)
    assert largest_acceleration_gap("ball", light, n=20) > 1e-11


def test_derivatives_follow_every_state_write():
    # Drake clears its cached derivatives only when the state is written through the
    # context's mutable accessors (a write through a kept reference goes unseen). The
    # engine's set_state must give the derivatives of the new state: those a fresh model
    # computes at it (bitwise: the same arithmetic), and not the old ones.
    dm = drake.DrakeModel(CFG, FREE_BUS_MASS_KG)
    x0 = dm.state()
    d0 = dm.derivatives()
    x1 = x0.copy()
    x1[dm._iq] = [0.5, 0.5, 0.5, 0.5]
    x1[-1] += 3.0  # E: no effect on the motion; the quaternion does change it
    dm.set_state(x1)
    d1 = dm.derivatives()
    fresh = drake.DrakeModel(CFG, FREE_BUS_MASS_KG)
    fresh.set_state(x1)
    assert not np.array_equal(d1, d0)
    np.testing.assert_array_equal(d1, fresh.derivatives())
    dm.set_state(x0)
    np.testing.assert_array_equal(dm.derivatives(), d0)


# ------------------------------------------------------------------- the rigid bus
def rigid_errors(dt: float, periods: int = 5) -> tuple[float, float]:
    """(largest |w - w_exact| / |w0|, the RK4 phase bound) of the rigid bus at step dt."""
    cfg = validate.rigid_config()
    period = validate.rigid_period_s(cfg)
    run = get_engine("drake").run(cfg, "rigid", t_end_s=periods * period,
                                  sample_dt_s=round(period / 20 / dt) * dt, dt_s=dt)
    c = run.columns
    w = rates(c)
    sol = rigid_exact.RigidSolution([cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2], w[0],
                                    quats(c)[0])
    rate = run.extra_summary["dt_rate_bound_rad_s"]
    bound = (dt * rate) ** 4 * rate * float(c["t_s"][-1]) / 120.0
    err_w = float(np.max(np.linalg.norm(w - sol.omega(c["t_s"]), axis=1))
                  / np.linalg.norm(w[0]))
    err_q = float(np.max(rigid_exact.rotation_angle(quats(c), sol.quat(c["t_s"]))))
    return max(err_w, err_q), bound


def test_the_rigid_bus_follows_the_exact_solution_at_fourth_order():
    # The exact torque-free solution (Jacobi elliptic functions, ~1e-13) over 5 nutation
    # periods: the errors lie under RK4's a-priori phase bound (Omega dt)^4 Omega t / 120
    # (validate's rigid_rk4_phase_bound), and halving the step divides them by 2^p with p
    # in validate's RK4 band [3.5, 5.0] (its reason: the dt^4 phase error mixed with the
    # fifth-order invariant drift).
    e1, b1 = rigid_errors(0.1)
    e2, b2 = rigid_errors(0.05)
    assert e1 < b1 and e2 < b2
    assert 3.5 <= math.log2(e1 / e2) <= 5.0


# ------------------------------------------------------------------- runs against MuJoCo
@pytest.fixture(scope="module")
def frictionless():
    run = drake.simulate(CFG, "free", t_end_s=T_END, sample_dt_s=SAMPLE, dt_s=DT,
                         friction="none")
    ph = AmapsPhysics(CFG, joint="free", dt_s=DT)
    mj = mujoco_c.run_loop(ph, T_END, round(SAMPLE / DT), diagnostics_columns=False).columns
    return run, mj


def test_the_run_carries_the_contract(frictionless):
    run, _ = frictionless
    assert list(run.columns) == [c.name for c in COLUMNS]
    for c in COLUMNS:
        assert run.columns[c.name].dtype == np.dtype(c.dtype), c.name
        assert run.columns[c.name].shape == (round(T_END / SAMPLE) + 1,), c.name
    np.testing.assert_allclose(run.t, SAMPLE * np.arange(61), rtol=0, atol=1e-9)
    assert run.columns["e_diss_J"].max() == 0.0  # frictionless
    assert run.engine == "drake" and run.model == "free"


def test_frictionless_free_flight_agrees_with_mujoco(frictionless):
    # The same dynamics (tests above) through two RK4s at the same step: MuJoCo advances
    # the attitude on the quaternion manifold, this one the quaternion as a 4-vector
    # (normalized per step), so they differ by RK4 truncation errors, (Omega dt)^4 per
    # unit time with Omega dt = 0.0086: ~1e-12 rad/s over 60 s (measured 600 s: a few
    # 1e-12). 1e-10 is far below any frame or inertia error (1e-6 and up).
    run, mj = frictionless
    np.testing.assert_allclose(rates(run.columns), rates(mj), rtol=0, atol=1e-10)
    q, qm = quats(run.columns), quats(mj)
    np.testing.assert_allclose(q, qm * np.sign(np.einsum("ij,ij->i", q, qm))[:, None],
                               rtol=0, atol=1e-10)
    np.testing.assert_allclose(run.columns["T_J"], mj["T_J"], rtol=1e-12)


def test_drakes_kinetic_energy_equals_the_formula(frictionless):
    # MultibodyPlant.CalcKineticEnergy against amaps_mj.free_flight's formula on the same
    # states: two independent computations, equal to rounding (measured 2e-15 relative).
    run, _ = frictionless
    assert run.extra_summary["drake_T_vs_formula_max_rel"] < 1e-13


@pytest.fixture(scope="module")
def damped():
    run = drake.simulate(CFG, "free", t_end_s=T_END, sample_dt_s=SAMPLE, dt_s=DT)
    mj = {dt: mujoco_c.simulate(CFG, "free", "RK4", dt, t_end_s=T_END,
                                sample_dt_s=SAMPLE).columns for dt in (DT, DT / 2)}
    return run, mj


def test_the_energy_state_balances_the_kinetic_energy(damped):
    # E is a continuous state integrated with the motion (dE/dt = -Q a'), so T + E = T0
    # holds to RK4's error at Omega dt = 0.0086 (the step rule: ~1e-13 relative over
    # 600 s at 0.01 rad); 1e-11 leaves a factor 100 and fails for a torque and an energy
    # rate that disagree (a torque held over a step is off at 1e-5, tests of Basilisk).
    run, _ = damped
    c = run.columns
    t0 = c["T_J"][0]
    assert c["e_diss_J"][-1] > 30.0  # the friction acts: 34.7 J lost in 60 s
    assert np.max(np.abs(c["T_J"] + c["e_diss_J"] - t0)) / t0 < 1e-11


def test_the_energy_lost_agrees_with_the_c_engine_at_the_same_step(damped):
    # Both evaluate the law at every RK4 stage: they differ by the two RK4 truncation
    # errors, each of the order of the C engine's own change from dt to dt/2 (its error
    # estimate, 15/16 of its error at dt). 3 times that change bounds the difference
    # (fourth order both; the constants differ by the attitude update); a held or
    # once-per-step torque errs at 1e-3 J, far above it (tests of Basilisk).
    run, mj = damped
    e = run.columns["e_diss_J"][-1]
    change = abs(mj[DT]["e_diss_J"][-1] - mj[DT / 2]["e_diss_J"][-1])
    assert abs(e - mj[DT]["e_diss_J"][-1]) < 3.0 * change + 1e-12 * e
    assert run.extra_summary["friction_calls"] == 4 * run.steps  # every RK4 stage


def test_the_pinned_energy_lost_agrees_with_mujocos_ball_model():
    # heavy-hub (1e18 kg) against MuJoCo full at the same step, 30 s: as the free model
    # against MuJoCo free (the dynamics equal to rounding; RK4 truncation differences,
    # ~1e-12 of the 20 J lost here). 1e-9 J is far under a torque error (1e-3 J).
    run = drake.simulate(CFG, "heavy-hub", t_end_s=30.0, sample_dt_s=SAMPLE, dt_s=DT)
    mj = mujoco_c.simulate(CFG, "full", "RK4", DT, t_end_s=30.0, sample_dt_s=SAMPLE)
    assert abs(run.columns["e_diss_J"][-1] - mj.columns["e_diss_J"][-1]) < 1e-9
    np.testing.assert_allclose(rates(run.columns), rates(mj.columns), rtol=0, atol=1e-10)


# ---------------------------------------------------------------- Drake's integrators
def test_drakes_integrators_evaluate_the_torque_at_every_stage():
    # runge_kutta3: 3 derivative evaluations a step, each one friction-law call. The
    # fixed step of Drake's Simulator may add a step of ~1e-16 s where the accumulated
    # time falls short of a sample (one per sample at most), so steps are counted from
    # Drake's integrator; the ratio is exact.
    run = drake.simulate(CFG, "free", integrator="runge_kutta3", t_end_s=2.0,
                         sample_dt_s=SAMPLE, dt_s=DT)
    x = run.extra_summary
    assert x["derivative_evaluations"] == 3 * run.steps
    assert x["friction_calls"] == 3 * run.steps
    assert 400 <= run.steps <= 402


def test_drakes_runge_kutta5_agrees_with_rk4_and_caps_its_step():
    # Fixed-step runge_kutta5 (order 5) and the RK4 here at 5 ms differ by RK4's
    # truncation error, ~1e-12 relative in 10 s; error-controlled at accuracy 1e-10 with
    # the step capped at 5 ms it takes no step above the cap and agrees to its accuracy.
    kw = dict(t_end_s=10.0, sample_dt_s=SAMPLE, dt_s=DT)
    rk4 = drake.simulate(CFG, "free", **kw).columns["e_diss_J"][-1]
    rk5 = drake.simulate(CFG, "free", integrator="runge_kutta5", **kw)
    ec = drake.simulate(CFG, "free", integrator="runge_kutta5", accuracy=1e-10, **kw)
    assert abs(rk5.columns["e_diss_J"][-1] - rk4) < 1e-10 * rk4
    assert abs(ec.columns["e_diss_J"][-1] - rk4) < 1e-8 * rk4
    assert ec.extra_summary["largest_step_s"] <= DT * (1.0 + 1e-9)  # never above the cap


# --------------------------------------------------------------------- the refusals
@pytest.mark.parametrize(("model", "options", "cfg", "words"), [
    ("full", {}, CFG, "BallRpyJoint"),
    ("free", {"integrator": "RK5"}, CFG, "unknown Drake integrator"),
    ("free", {"accuracy": 1e-9}, CFG, "no error estimate"),
    ("free", {"integrator": "explicit_euler", "accuracy": 1e-9}, CFG, "no error estimate"),
    ("free", {"hub_mass_kg": 1e9}, CFG, "heavy-hub model only"),
    ("heavy-hub", {"hub_mass_kg": -1.0}, CFG, r"hub_mass_kg must lie in \[1, 1e\+24\] kg"),
    ("free", {"friction": "viscous"}, CFG, "friction must be one of"),
    ("free", {"dt_s": 5.0}, CFG, "too large"),
    ("free", {}, CFG.replace(dampers=(CFG.rings[0],)), "one ring only"),
    ("free", {}, CFG.replace(rotor_momentum_kg_m2_s=10.0), "rotor"),
])
def test_what_the_engine_cannot_do_is_refused_in_one_line(model, options, cfg, words):
    with pytest.raises(AmapsError, match=words) as err:
        get_engine("drake").run(cfg, model, t_end_s=1.0, **options)
    assert "\n" not in str(err.value)

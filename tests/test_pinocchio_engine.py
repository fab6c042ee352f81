"""The Pinocchio engine (amaps_mj/engines/pinocchio.py) against MuJoCo, the exact rigid body
and its own energy balance.

Skipped without the ``pinocchio`` extra (``pip install 'amaps-mj[pinocchio]'``, or
``make test-pinocchio``). Case K; windows of 20 nutation periods (rigid) and 60 to 120 s
(damped), so the file runs in about a minute; the 600 s numbers are in the README.

The engine shares only parameters with MuJoCo (the compiled model's masses, inertias and
joint frames, the initial state and the step rule): its accelerations are Pinocchio's
articulated-body algorithm and its integrator is its own, so agreement with MuJoCo checks
both sides.
"""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

pytest.importorskip("pinocchio", reason="pin is not installed (pip install "
                    "'amaps-mj[pinocchio]'; make test-pinocchio)")

import mujoco

from amaps_mj.cli import main
from amaps_mj.engines import get_engine, mujoco_c
from amaps_mj.engines.pinocchio import PinocchioModel, simulate
from amaps_mj.physics import AmapsPhysics, make_physics
from analytic import rigid_exact as rx
from analytic.config import RingDamper, case_config
from analytic.errors import AmapsError
from analytic.integrate import default_sample_dt

CFG = case_config("K")
DT = 0.005  # near the C engine's default step for case K (5.83 ms), a divisor of 1 s
W = ("wx_rad_s", "wy_rad_s", "wz_rad_s")
ENGINE = get_engine("pinocchio")

# RK4's apparent orders (tests/test_mujoco_rigid.py gives the reasons): the w and attitude
# errors mix the dt^4 phase error with the invariants' fifth-order drift, so 4 to 5, with
# 0.5 below 4 for the scatter of a maximum over samples.
RK4_ORDER_STATE = (3.5, 5.0)


def rates(c: dict) -> np.ndarray:
    return np.column_stack([c[k] for k in W])


def quats(c: dict) -> np.ndarray:
    return np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]])


# ------------------------------------------------------------------ accelerations
@pytest.mark.parametrize(("joint", "slug", "damped"), [("ball", True, True),
                                                       ("free", True, True),
                                                       ("ball", False, False)])
def test_accelerations_equal_mujocos_at_random_states(joint, slug, damped):
    # 2000 random states (random attitude, rates and slug rate of case K's size, random
    # slug angle) with the friction torque on: Pinocchio's aba against MuJoCo's mj_forward
    # (its composite-rigid-body mass matrix, RNE bias and Cholesky solve, the native
    # friction callback). Both are exact Newton-Euler in float64 by different algorithms:
    # they differ by the rounding of a few hundred operations amplified by the mass
    # matrix's condition number (~10 here), ~1e-14 relative; 1e-12 leaves a margin of 100,
    # while a slug inertia wrong by 1e-9 relative, or the friction torque at a stale rate,
    # shows at 1e-9 or more.
    ph = AmapsPhysics(CFG, joint=joint, slug=slug, dt_s=DT)
    pm = PinocchioModel(ph, "config" if damped else "none")
    m, d = ph.model, mujoco.MjData(ph.model)
    rng = np.random.default_rng(7)
    scale = float(np.linalg.norm(ph.bus_omega))
    worst = 0.0
    with ph.damping():
        for _ in range(2000):
            qpos = np.zeros(m.nq)
            qpos[:] = rng.uniform(-math.pi, math.pi, m.nq)
            for a, _ in pm.quats:
                qpos[a:a + 4] = rng.normal(size=4)
                qpos[a:a + 4] /= np.linalg.norm(qpos[a:a + 4])
            qvel = scale * rng.normal(size=m.nv)
            d.qpos[:], d.qvel[:] = qpos, qvel
            mujoco.mj_forward(m, d)
            mine = pm.mujoco_qacc(qpos, qvel)
            worst = max(worst, float(np.max(np.abs(mine - d.qacc)) / np.max(np.abs(d.qacc))))
    assert 0.0 <= worst < 1e-12, worst


# -------------------------------------------------------------- against MuJoCo's runs
@pytest.fixture(scope="module")
def frictionless_free():
    run = ENGINE.run(CFG, "free", t_end_s=60.0, sample_dt_s=1.0, dt_s=DT, friction="none")
    ph = AmapsPhysics(CFG, joint="free", dt_s=DT)
    return run, mujoco_c.run_loop(ph, 60.0, round(1.0 / DT), diagnostics_columns=False).columns


def test_the_free_run_carries_the_c_engines_grid_and_no_friction(frictionless_free):
    run, m = frictionless_free
    np.testing.assert_array_equal(run.t, m["t_s"])  # the same steps, sampled alike
    assert run.columns["e_diss_J"].max() == 0.0
    assert run.engine == "pinocchio" and run.dt_s == DT
    assert run.extra_summary["derivative_evaluations"] == 4 * run.steps  # 4 per RK4 step


def test_frictionless_free_flight_equals_mujoco_free_to_rounding(frictionless_free):
    # The same bodies and initial state, RK4 at the same step. In zero gravity the body-
    # frame dynamics (w, alpha, the bus velocity in bus axes) do not depend on the attitude,
    # so the two differ only by rounding: 12000 steps of ~1e-16 rad/s each bound the drift
    # by ~1e-12 rad/s (a wrong slug inertia, 1e-9 relative, shows at 1e-10 or more).
    run, m = frictionless_free
    np.testing.assert_allclose(rates(run.columns), rates(m), rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.columns["alpha_rad"], m["alpha_rad"], rtol=0, atol=1e-11)
    np.testing.assert_allclose(run.columns["T_J"], m["T_J"], rtol=1e-12)
    # Pinocchio's own kinetic energy (computeKineticEnergy) is the T_J formula's, to
    # rounding (free flight: translation included).
    assert run.extra_summary["pin_T_vs_formula_max_rel"] < 1e-13


def test_the_attitude_agrees_with_mujocos_to_the_rk4_error(frictionless_free):
    # The attitude is integrated differently (this engine: the quaternion as a 4-vector in
    # RK4; MuJoCo: its own quaternion update), so the two differ by RK4 truncation errors
    # of order (Omega dt)^4 Omega t / 120 = 4e-9 rad at Omega ~1 rad/s, dt = 5 ms, 60 s.
    run, m = frictionless_free
    angle = rx.rotation_angle(quats(run.columns), quats(m))
    assert angle.max() < 4e-9, angle.max()


CFG_TWO_RINGS = CFG.replace(dampers=(CFG.rings[0], RingDamper(
    axis=(1.0, 0.0, 0.0), centre_m=(0.0, 0.3, 1.2), ring_radius_m=0.8, tube_diameter_m=0.05,
    slug_angle_rad=3.0)))
"""Case K with a second ring (tests/test_dampers_mujoco.py's configuration)."""


@pytest.mark.parametrize("cfg", [CFG, CFG.replace(friction_law="laminar-turbulent"),
                                 CFG_TWO_RINGS],
                         ids=["blasius", "laminar-turbulent", "two-rings"])
def test_the_pinned_energy_loss_equals_the_c_engines_at_the_same_step(cfg):
    # Model full (the bus pinned), friction at every RK4 stage in both engines, the same law
    # kernel (the callback's), 120 s at 5 ms. The dynamics in bus axes do not involve the
    # attitude, so the two RK4 runs differ by rounding only: 24000 steps of ~1e-16 relative
    # each give ~1e-14 on E (random walk; measured 2e-15), 1e-12 relative leaves margin; a
    # torque held over the step instead (first order) is off by ~1e-4 relative here.
    run = ENGINE.run(cfg, "full", t_end_s=120.0, sample_dt_s=1.0, dt_s=DT)
    c = get_engine("mujoco").run(cfg, "full", t_end_s=120.0, sample_dt_s=1.0, dt_s=DT)
    e, e_c = run.columns["e_diss_J"], c.columns["e_diss_J"]
    assert e[-1] > 1.0  # the friction acted
    np.testing.assert_allclose(e, e_c, rtol=1e-12, atol=1e-12 * e_c[-1])
    np.testing.assert_allclose(rates(run.columns), rates(c.columns), rtol=0, atol=1e-12)
    assert run.extra_summary["torque_evaluations"] == 4 * run.steps


# ------------------------------------------------------------- energy balance
@pytest.mark.parametrize("model", ["full", "free"])
def test_the_damped_energy_balance_closes_at_fourth_order(model):
    # T + E = T0 exactly for the motion; RK4 keeps it to its truncation error, the same
    # for E (integrated with the state) as for T. Over 60 s of case K with Omega dt =
    # 0.05 and 0.025 rad the imbalance falls as dt^4 or faster (the invariants' local error
    # is fifth order: apparent order 4 to 5.5), and stays below 1e-9 of T0 (the rounding
    # floor, 1e-13, is far below).
    bal = []
    for dt in (0.05, 0.025):
        run = ENGINE.run(CFG, model, t_end_s=60.0, sample_dt_s=1.0, dt_s=dt)
        c = run.columns
        bal.append(float(np.max(np.abs(c["T_J"] + c["e_diss_J"] - c["T_J"][0])) / c["T_J"][0]))
    assert bal[1] < 1e-9, bal
    assert 3.5 <= math.log2(bal[0] / bal[1]) <= 5.5, bal


def test_dop853_closes_the_balance_and_matches_rk4():
    # DOP853 at rtol 1e-12 (error per step ~1e-12 relative, a few hundred steps): balance
    # below 1e-10 of T0. Its E against RK4's at 5 ms (RK4's own error there, from the energy-
    # balance test's dt^4 scaling, ~1e-13): a tolerance-controlled method's global error is
    # its local errors summed over its steps and carried by the motion's sensitivity, not
    # rtol (measured: 5e-10 relative over 60 s, 2.7e-9 over 600 s), so 5e-9 relative.
    dop = ENGINE.run(CFG, "full", t_end_s=60.0, sample_dt_s=1.0, integrator="DOP853",
                     rtol=1e-12)
    rk4 = ENGINE.run(CFG, "full", t_end_s=60.0, sample_dt_s=1.0, dt_s=DT)
    c = dop.columns
    assert np.max(np.abs(c["T_J"] + c["e_diss_J"] - c["T_J"][0])) / c["T_J"][0] < 1e-10
    np.testing.assert_array_equal(c["t_s"], np.arange(61.0))  # the analytic engine's grid
    np.testing.assert_allclose(c["e_diss_J"], rk4.columns["e_diss_J"], rtol=5e-9,
                               atol=5e-9 * c["e_diss_J"][-1])
    assert dop.extra_summary["rtol"] == 1e-12 and dop.extra_summary["torque_evaluations"] > 0


# ------------------------------------------------------- the rigid body, exact
def rigid_errors(integrator: str, **opts) -> tuple[dict, rx.RigidSolution, dict]:
    ph = AmapsPhysics(CFG, joint="ball", slug=False, dt_s=DT)
    sol = rx.RigidSolution([ph.cfg.B_kg_m2, ph.cfg.C_kg_m2, ph.cfg.A_kg_m2], ph.bus_omega,
                           ph.bus_quat)
    run = simulate(CFG, "rigid", integrator=integrator, t_end_s=20 * sol.period,
                   sample_dt_s=sol.period / 20.0 if integrator == "DOP853" else
                   opts["dt_s"] * max(1, round(sol.period / 20.0 / opts["dt_s"])), **opts)
    c = run.columns
    w = rates(c)
    return ({"w": float(np.max(np.linalg.norm(w - sol.omega(run.t), axis=1))
                        / np.linalg.norm(w[0])),
             "attitude": float(np.max(rx.rotation_angle(quats(c), sol.quat(run.t)))),
             "t_end": float(run.t[-1]), "rate_bound": ph.rate_bound}, sol, run.extra_summary)


def test_rk4_is_fourth_order_in_rates_and_attitude_against_the_exact_rigid_body():
    # The bus alone against analytic/rigid_exact.py (exact to ~1e-13) over 20 nutation
    # periods at dt = 0.1, 0.05, 0.025 s (Omega ~1 rad/s). The quaternion as a 4-vector
    # keeps RK4 fourth order in attitude (a stage-wise exponential map without its
    # correction term would be second order there while the rates stay fourth order).
    steps = (0.1, 0.05, 0.025)
    errs = [rigid_errors("RK4", dt_s=dt)[0] for dt in steps]
    for key in ("w", "attitude"):
        for e0, e1 in itertools.pairwise(errs):
            p = math.log2(e0[key] / e1[key])
            assert RK4_ORDER_STATE[0] <= p <= RK4_ORDER_STATE[1], (key, p, errs)
    # The a-priori phase bound (tests/test_mujoco_rigid.py): (Omega dt)^4 Omega t / 120.
    for dt, e in zip(steps, errs, strict=True):
        om = e["rate_bound"]
        phase = (om * dt) ** 4 * om * e["t_end"] / 120.0
        assert e["w"] <= phase and e["attitude"] <= phase, (dt, e, phase)


def test_a_stagewise_lie_group_rk4_would_be_second_order_in_attitude():
    # Why the engine integrates the quaternion as a 4-vector: the obvious RK4 on
    # Pinocchio's configuration space (each stage q0 (+) c dt v_i by pinocchio.integrate,
    # the step q0 (+) dt (v1 + 2 v2 + 2 v3 + v4) / 6, no commutator correction) keeps the
    # rates fourth order (they do not depend on the attitude here) but loses the attitude
    # to second order: the step's rotation vector lacks the dexp correction
    # theta x w / 2 + ... of the body rates (an O(dt^3) local error). Measured on the rigid bus
    # against the exact solution over 20 periods at dt = 0.1, 0.05 s; the bands are the
    # orders' (2 +- 0.3 for the attitude, the RK4 state band for the rates).
    import pinocchio as pin

    ph = AmapsPhysics(CFG, joint="ball", slug=False, dt_s=DT)
    pm = PinocchioModel(ph, "none")
    sol = rx.RigidSolution([ph.cfg.B_kg_m2, ph.cfg.C_kg_m2, ph.cfg.A_kg_m2], ph.bus_omega,
                           ph.bus_quat)
    m, d, tau = pm.model, pm.data, np.zeros(3)
    errs = []
    for dt in (0.1, 0.05):
        q, v = pm.pin_q(ph.bus_quat), ph.bus_omega.copy()
        att, rate = 0.0, 0.0
        for k in range(1, round(20 * sol.period / dt) + 1):
            a1 = pin.aba(m, d, q, v, tau)
            v2 = v + 0.5 * dt * a1
            a2 = pin.aba(m, d, pin.integrate(m, q, 0.5 * dt * v), v2, tau)
            v3 = v + 0.5 * dt * a2
            a3 = pin.aba(m, d, pin.integrate(m, q, 0.5 * dt * v2), v3, tau)
            v4 = v + dt * a3
            a4 = pin.aba(m, d, pin.integrate(m, q, dt * v3), v4, tau)
            q = pin.integrate(m, q, dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4))
            v = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            if k % 20 == 0:
                t = np.array([k * dt])
                att = max(att, float(rx.rotation_angle(np.array([[q[3], *q[:3]]]),
                                                       sol.quat(t))[0]))
                rate = max(rate, float(np.linalg.norm(v - sol.omega(t)[0])))
        errs.append((att, rate))
    p_att = math.log2(errs[0][0] / errs[1][0])
    p_rate = math.log2(errs[0][1] / errs[1][1])
    assert 1.7 <= p_att <= 2.3 and RK4_ORDER_STATE[0] <= p_rate <= RK4_ORDER_STATE[1], errs


def test_dop853_follows_the_exact_rigid_body_to_its_tolerance():
    # rtol 1e-12 over 20 periods (a few hundred steps): the global error grows to about
    # rtol times the number of steps, ~1e-10 (measured 5e-11 in attitude); 1e-9 bounds it,
    # four decades below RK4's attitude error at 0.1 s.
    e, _, extra = rigid_errors("DOP853", rtol=1e-12)
    assert e["w"] < 1e-9 and e["attitude"] < 1e-9, e
    assert extra["torque_evaluations"] == 0  # no slug


# ------------------------------------------------------------------ the domains
@pytest.mark.parametrize(("model", "kwargs", "match"), [
    ("full", {"integrator": "Euler"}, "unknown Pinocchio integrator"),
    ("full", {"friction": "viscous"}, "friction must be one of"),
    ("full", {"rtol": 1e-10}, "--rtol applies to the DOP853"),
    ("full", {"integrator": "DOP853", "dt_s": 0.01}, "--dt and --omega-dt apply to the RK4"),
    ("full", {"dt_s": 0.01, "omega_dt_rad": 0.01}, "--dt or as --omega-dt, not both"),
    ("full", {"integrator": "DOP853", "rtol": 0.5}, "--rtol must lie in"),
    ("full", {"integrator": "DOP853", "rtol": 1e-15}, "--rtol must lie in"),
    ("full", {"t_end_s": -1.0}, "run length must be positive"),
    ("full", {"sample_dt_s": 0.0}, "sample interval must be positive"),
    ("full", {"dt_s": 10.0}, "dt"),
    ("full", {"inertia": "file"}, "--inertia must be paper or geometry"),
    ("pendulum", {}, "unknown Pinocchio model"),
])
def test_bad_arguments_are_refused_in_one_line(model, kwargs, match):
    args = {"t_end_s": 1.0, "sample_dt_s": 0.5, **kwargs}
    with pytest.raises(AmapsError, match=match) as exc:
        simulate(CFG, model, **args)
    assert "\n" not in str(exc.value)


def test_a_damper_list_in_free_flight_is_refused_naming_what_is_supported():
    with pytest.raises(AmapsError, match="pinned bus only: use --model full") as exc:
        simulate(CFG_TWO_RINGS, "free", t_end_s=1.0)
    assert "\n" not in str(exc.value)


def test_simulate_runs_the_engine_from_the_command_line(capsys, tmp_path):
    out = tmp_path / "pin.parquet"
    assert main(["simulate", "--engine", "pinocchio", "--model", "free", "--case", "K",
                 "--minutes", "0.05", "--dt", "0.005", "-O", "friction=none",
                 "--no-progress", "--out", str(out), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["engine"] == "pinocchio" and out.exists() and res["model"] == "free"
    assert res["energy_balance_rel"] < 1e-12
    # --omega-dt: the C engine's step for it (Omega dt = 0.1 rad shortened to a divisor of
    # the sampling interval), from the C engine's own rule.
    assert main(["simulate", "--engine", "pinocchio", "--case", "K", "--minutes", "0.05",
                 "--omega-dt", "0.1", "--no-progress", "--out", str(tmp_path / "o.parquet"),
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    c_engine = AmapsPhysics(CFG, omega_dt_rad=0.1, sample_dt_s=default_sample_dt(CFG))
    assert res["dt_s"] == c_engine.dt and res["dt_times_rate_bound_rad"] <= 0.1


def test_the_command_line_refuses_an_option_of_another_engine(capsys):
    assert main(["simulate", "--engine", "pinocchio", "--case", "K", "--minutes", "0.05",
                 "-O", "device=cpu", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not apply to the pinocchio engine" in err[0]


def test_the_geometry_inertia_is_the_c_engines_too():
    # --inertia geometry: the bus moments MuJoCo computes from the geometry, read from the
    # same compiled model; frictionless free flight, 10 s at 5 ms: rounding only (see the
    # free-flight test: 2000 steps, 1e-13 rad/s).
    run = ENGINE.run(CFG, "free", t_end_s=10.0, sample_dt_s=1.0, dt_s=DT, friction="none",
                     inertia="geometry")
    ph = AmapsPhysics(CFG, joint="free", inertia="geometry", dt_s=DT)
    m = mujoco_c.run_loop(ph, 10.0, round(1.0 / DT), diagnostics_columns=False).columns
    assert run.cfg.A_kg_m2 == ph.cfg.A_kg_m2 != CFG.A_kg_m2
    np.testing.assert_allclose(rates(run.columns), rates(m), rtol=0, atol=1e-13)


def test_a_model_with_a_damper_list_has_one_revolute_joint_per_ring():
    ph = make_physics(CFG_TWO_RINGS, joint="ball", dt_s=DT)
    pm = PinocchioModel(ph)
    assert [j.shortname() for j in pm.model.joints[1:]] == [
        "JointModelSpherical", "JointModelRevoluteUnaligned", "JointModelRevoluteUnaligned"]
    assert pm.nd == 2


def test_validate_plans_the_rigid_and_damped_checks_with_rk4():
    # What `amaps-mj validate --engine pinocchio` runs (its report is checked by running the
    # command; this pins the plan): RK4 on the rigid bus and on the damped full model, with
    # the steps of the quick grid in both modes (a slow engine's short grid).
    from amaps_mj.reports import validate

    for quick in (True, False):
        _, tasks = validate.plan(quick, ["pinocchio"])
        mine = {t.key: t.kwargs for t in tasks if t.key.startswith("pinocchio/")}
        assert set(mine) == {"pinocchio/rigid/RK4", "pinocchio/damped/RK4"}
        assert mine["pinocchio/rigid/RK4"]["steps"] == validate.QUICK["rigid_steps"][4]
        assert mine["pinocchio/damped/RK4"]["steps"] == validate.QUICK["damped_steps"][4]

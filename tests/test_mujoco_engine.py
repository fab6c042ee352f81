"""The MuJoCo engine (amaps_mj.physics, amaps_mj.step_size, amaps_mj.engines.mujoco_c):
state access, initial state, the time-step rule, the run loop, the command line, and
the integrator checks (the MuJoCo integrators behave as documented on the AMAPS model).

Case K unless stated; short runs (seconds of motion) except where a test says why.
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from amaps_mj import damping, physics, step_size
from amaps_mj import model_builder as mb
from amaps_mj.cli import main
from amaps_mj.engines import mujoco_c
from amaps_mj.output import read_series
from analytic import discrete_model, integrate
from analytic.config import case_config
from analytic.errors import AmapsError

CFG = case_config("K")


# Every test starts and ends with no passive callback and an empty registry.
pytestmark = pytest.mark.usefixtures("no_callback_leak")


# --------------------------------------------------------------------- state access
@pytest.mark.parametrize("joint", ["ball", "free"])
def test_named_state_matches_the_layout(joint):
    ph = physics.AmapsPhysics(CFG, joint=joint, dt_s=0.01)
    lay = mb.state_layout(ph.model)
    assert np.array_equal(ph.bus_quat, ph.data.qpos[lay.bus_quat])
    assert np.array_equal(ph.bus_omega, ph.data.qvel[lay.bus_omega])
    assert ph.alpha == ph.data.qpos[lay.alpha] and ph.alpha_dot == ph.data.qvel[lay.alpha_dot]
    ph.alpha_dot = 0.25
    assert ph.data.qvel[lay.alpha_dot] == 0.25
    if joint == "free":
        assert np.array_equal(ph.bus_pos, ph.data.qpos[lay.bus_pos])
        assert np.array_equal(ph.bus_vel, ph.data.qvel[lay.bus_vel])
    else:
        assert np.array_equal(ph.bus_pos, np.zeros(3))
    assert ph.energy_dissipated == 0.0
    assert ph.model.opt.timestep == 0.01
    assert ph.model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert np.array_equal(ph.model.opt.gravity, np.zeros(3))
    assert ph.model.opt.enableflags & mujoco.mjtEnableBit.mjENBL_ENERGY


@pytest.mark.parametrize("joint", ["ball", "free"])
@pytest.mark.parametrize(("theta0_deg", "tilt_deg", "alpha0"), [(89.0, 0.0, 0.0),
                                                                (60.0, 35.0, 0.7)])
def test_initial_state_is_model_section_6(joint, theta0_deg, tilt_deg, alpha0):
    """H = C w0 along world Z, theta(0) = theta0, slug at alpha0 at rest, from MuJoCo's
    own momentum (subtree angular momentum: about the pivot for ball, about the system
    mass centre for free). 1e-12 relative: rounding in MuJoCo's subtree sums and in the
    initial-state algebra (a 3x3 solve for free)."""
    cfg = CFG.replace(theta0_rad=math.radians(theta0_deg),
                      tilt_direction_rad=math.radians(tilt_deg), alpha0_rad=alpha0)
    ph = physics.AmapsPhysics(cfg, joint=joint, dt_s=0.01)
    diag = ph.mujoco_diagnostics()
    np.testing.assert_allclose(diag["h_world"], [0.0, 0.0, cfg.h_mag], rtol=0,
                               atol=1e-12 * cfg.h_mag)
    # In body axes the analytic h(0) (AmapsConfig.h0_body: body y leans from H by
    # 90 deg - theta0 in the tilt direction; theta(0) = theta0 for tilt direction 0).
    h = ph.angular_momentum
    np.testing.assert_allclose(h, cfg.h0_body(), rtol=0, atol=1e-12 * cfg.h_mag)
    if tilt_deg == 0.0:
        assert math.degrees(math.acos(h[2] / np.linalg.norm(h))) == pytest.approx(
            theta0_deg, abs=1e-9)
    assert ph.alpha == alpha0
    # At rest to rounding: body_rates forms alpha-dot as p_alpha / Iz - wz (observed 9e-19).
    assert abs(ph.alpha_dot) <= 1e-15 * cfg.spin_rate_rad_s
    y0 = discrete_model.initial_state(ph.cfg, "full")
    assert np.array_equal(ph.bus_quat, y0[discrete_model.IDX_Q] / np.linalg.norm(
        y0[discrete_model.IDX_Q]))
    if joint == "free":
        # System mass centre at the origin and at rest (rounding of the construction).
        np.testing.assert_allclose(diag["com"], 0.0, atol=1e-15)
        mujoco.mj_subtreeVel(ph.model, ph.data)
        np.testing.assert_allclose(ph.data.subtree_linvel[1], 0.0, atol=1e-15)
    else:
        w, adot = discrete_model.body_rates(y0, ph.mass.params)
        assert np.array_equal(ph.bus_omega, w) and ph.alpha_dot == adot


def test_formulas_match_mujoco_after_steps():
    """The momentum and energy of docs/model.md §4.2 and §8 from MuJoCo's state against MuJoCo's own
    (subtree momentum + r x Mv about the pivot, energy flag after mj_forward), mid-run
    with a moving slug. 1e-12 relative: the builder's slug inertial equals the thin-ring
    formulas to 1e-12 (tests/test_model_builder.py), the rest is rounding."""
    for joint in ("ball", "free"):
        ph = physics.AmapsPhysics(CFG, joint=joint, dt_s=0.01)
        with ph.damping():
            ph.step(3000)
        assert abs(ph.alpha_dot) > 0.01  # the slug is moving
        diag = ph.mujoco_diagnostics()
        np.testing.assert_allclose(diag["h_body"], ph.angular_momentum, rtol=0,
                                   atol=1e-12 * CFG.h_mag)
        assert diag["T"] == pytest.approx(ph.kinetic_energy, rel=1e-12)


def test_paper_inertia_is_the_configurations():
    ph = physics.AmapsPhysics(CFG, dt_s=0.01)
    assert (ph.cfg.A_kg_m2, ph.cfg.B_kg_m2, ph.cfg.C_kg_m2) == (CFG.A_kg_m2, CFG.B_kg_m2,
                                                                  CFG.C_kg_m2)
    assert ph.mass.bus_offdiag_rel == 0.0
    assert ph.mass.slug_mass_kg == pytest.approx(CFG.slug_mass_kg, rel=1e-15)


def test_geometry_inertia_runs_with_its_own_moments():
    ph = physics.AmapsPhysics(CFG, inertia="geometry", dt_s=0.01)
    c = ph.cfg
    assert c.A_kg_m2 > c.B_kg_m2 > c.C_kg_m2
    assert c.A_kg_m2 != CFG.A_kg_m2
    # Principal axes on the body axes (geometry.ALIGNMENT_TOL_RAD is 1e-9 rad).
    assert ph.mass.bus_offdiag_rel < 1e-9
    # H = C w0 with the C that is simulated.
    assert np.linalg.norm(ph.mujoco_diagnostics()["h_world"]) == pytest.approx(
        c.C_kg_m2 * c.spin_rate_rad_s, rel=1e-12)


# -------------------------------------------------------------------------- time step
def test_rate_bound_is_below_the_joint_space_inertia_and_bounds_the_rates():
    """Omega = sqrt(2 T0 / lambda) with lambda = min(C, z-block eigenvalue): checked against
    the smallest eigenvalue of MuJoCo's own joint-space inertia (mj_fullM) over alpha, and
    against the largest sqrt(|w|^2 + alpha-dot^2) of a 10 min run."""
    ph = physics.AmapsPhysics(CFG, dt_s=0.01)
    p = ph.mass.params
    iz = 4.0 * p[discrete_model.P_SCALE] * p[discrete_model.P_BETA]
    lam = min(p[discrete_model.P_C],
              0.5 * ((p[discrete_model.P_A] + 2 * iz) - math.sqrt(p[discrete_model.P_A] ** 2
                                                                   + 4 * iz * iz)))
    assert ph.rate_bound == pytest.approx(math.sqrt(2 * ph.kinetic_energy / lam), rel=1e-15)
    d = mujoco.MjData(ph.model)
    m_full = np.empty((ph.model.nv, ph.model.nv))
    lam_mj = math.inf
    for a in np.linspace(0.0, math.pi, 181):
        d.qpos[:] = ph.data.qpos
        d.qpos[ph.layout.alpha] = a
        mujoco.mj_forward(ph.model, d)
        mujoco.mj_fullM(ph.model, d, m_full)
        lam_mj = min(lam_mj, float(np.linalg.eigvalsh(m_full)[0]))
    # lambda is a lower bound of the true smallest eigenvalue (the slug's x-y part is
    # positive semi-definite); 1e-12 relative for rounding in the eigenvalue solver.
    assert lam <= lam_mj * (1 + 1e-12)
    run = mujoco_c.simulate(CFG, "full", t_end_s=600.0, sample_dt_s=0.5)
    c = run.columns
    rates = np.sqrt(c["wx_rad_s"] ** 2 + c["wy_rad_s"] ** 2 + c["wz_rad_s"] ** 2
                    + c["alpha_dot_rad_s"] ** 2)
    assert rates.max() <= ph.rate_bound
    print(f"\nOmega = {ph.rate_bound:.4f} rad/s, largest rate seen {rates.max():.4f} rad/s")


def test_default_step_rule():
    sample = integrate.default_sample_dt(CFG)
    ph = physics.AmapsPhysics(CFG, sample_dt_s=sample)
    dt = ph.dt
    steps = sample / dt
    assert steps == pytest.approx(round(steps), abs=1e-9)  # an integer number per sample
    assert ph.rate_bound * dt <= step_size.DT_DEFAULT_RAD["RK4"]
    # the largest such step: one step fewer per sample would exceed the default angle
    assert ph.rate_bound * sample / (round(steps) - 1) > step_size.DT_DEFAULT_RAD["RK4"]
    assert dt == pytest.approx(0.0058178, rel=1e-4)  # case K, stated in the docstring
    euler = physics.AmapsPhysics(CFG, integrator="Euler")
    assert euler.dt * euler.rate_bound == pytest.approx(step_size.DT_DEFAULT_RAD["Euler"],
                                                        rel=1e-12)


@pytest.mark.parametrize("integrator", step_size.INTEGRATORS)
def test_too_large_a_step_is_refused_with_the_limit(integrator):
    ph = physics.AmapsPhysics(CFG, integrator=integrator)
    limit = step_size.DT_LIMIT_RAD[integrator] / ph.rate_bound
    physics.AmapsPhysics(CFG, integrator=integrator, dt_s=limit)  # the limit itself is accepted
    with pytest.raises(AmapsError, match=r"too large for this spin.*Omega dt <= ") as exc:
        physics.AmapsPhysics(CFG, integrator=integrator, dt_s=1.01 * limit)
    assert f"{step_size.DT_LIMIT_RAD[integrator]:g} rad" in str(exc.value)
    assert "\n" not in str(exc.value)
    with pytest.raises(AmapsError, match="positive"):
        physics.AmapsPhysics(CFG, integrator=integrator, dt_s=0.0)


@pytest.mark.parametrize("integrator", step_size.INTEGRATORS)
def test_an_omega_dt_beyond_the_limit_is_refused(integrator):
    """As a --dt beyond the limit: shortening 1e300 rad to the sampling interval would run
    a step nobody asked for (and the file recorded 1e300)."""
    limit = step_size.DT_LIMIT_RAD[integrator]
    physics.AmapsPhysics(CFG, integrator=integrator, omega_dt_rad=limit)  # accepted
    for rad in (1.01 * limit, 1e300):
        with pytest.raises(AmapsError, match=rf"--omega-dt .* too large: {integrator} needs "
                                             rf"Omega dt <= {limit:g} rad"):
            physics.AmapsPhysics(CFG, integrator=integrator, omega_dt_rad=rad)


def test_the_omega_dt_a_run_records_is_the_one_it_used(tmp_path):
    """--omega-dt 0.9 rad on case K: dt = 0.9 / Omega is longer than the sampling interval
    (2 pi / 20 w0), so the step is shortened to it. The file records the step's own
    Omega dt (dt times the rate bound: a product of two recorded numbers, so 1e-12), not
    0.9."""
    out = tmp_path / "k.parquet"
    assert main(["simulate", "--case", "K", "--engine", "mujoco", "--omega-dt", "0.9",
                 "--minutes", "0.1", "--out", str(out), "--no-progress"]) == 0
    from amaps_mj.output import read_metadata

    meta = read_metadata(out)
    sample = integrate.default_sample_dt(CFG)
    omega = physics.AmapsPhysics(CFG, sample_dt_s=sample).rate_bound
    assert 0.9 / omega > sample  # the step is clamped
    assert float(meta["dt_s"]) == pytest.approx(sample, rel=1e-12)
    assert float(meta["omega_dt_rad"]) == pytest.approx(sample * omega, rel=1e-12)
    assert float(meta["omega_dt_rad"]) < 0.9


def test_bad_options_are_refused():
    with pytest.raises(AmapsError, match="unknown integrator"):
        mujoco_c.simulate(CFG, "full", "rk4", t_end_s=1.0)
    with pytest.raises(AmapsError, match="unknown MuJoCo model"):
        mujoco_c.simulate(CFG, "paper", t_end_s=1.0)
    with pytest.raises(AmapsError, match="run length"):
        mujoco_c.simulate(CFG, "full", t_end_s=-1.0)
    with pytest.raises(AmapsError):
        mujoco_c.simulate(CFG, "full", inertia="cad", t_end_s=1.0)
    with pytest.raises(AmapsError, match="-O friction of the mujoco engine"):
        mujoco_c.ENGINE.run(CFG, "full", t_end_s=1.0, friction="viscous")


def test_a_batch_path_refuses_the_frictionless_option():
    # The MJX and Warp batch paths run damped only: friction=none is refused, not ignored.
    o = mujoco_c.MujocoOptions(friction="none")
    with pytest.raises(AmapsError, match="batch path"):
        mujoco_c.check_friction(mujoco_c.ENGINE, o, batch=True)
    mujoco_c.check_friction(mujoco_c.ENGINE, o)  # one run at a time: accepted


@pytest.mark.parametrize("model", ["full", "free"])
def test_friction_none_leaves_the_slug_frictionless(model):
    # Without friction the model is conservative: T stays at T0 to RK4's truncation error
    # (about 1e-13 of T0 over 600 s at Omega dt 0.01 rad, amaps_mj/step_size.py; 1e-11 over
    # 20 s at 5 ms is loose) and no energy is dissipated, while the damped run loses some.
    e = mujoco_c.ENGINE
    none = e.run(CFG, model, t_end_s=20.0, sample_dt_s=1.0, dt_s=0.005, friction="none")
    damped = e.run(CFG, model, t_end_s=20.0, sample_dt_s=1.0, dt_s=0.005)
    T = none.columns["T_J"]
    assert np.max(np.abs(T - T[0])) < 1e-11 * T[0]
    assert np.all(none.columns["e_diss_J"] == 0.0)
    assert none.extra_summary["damped"] is False
    assert damped.columns["e_diss_J"][-1] > 1.0  # case K loses about 19 J in 20 s
    assert np.max(np.abs(none.columns["alpha_dot_rad_s"])) > 0.0  # the slug still moves


# ---------------------------------------------------------------------------- the run
def test_columns_have_the_analytic_keys_and_mujoco_diagnostics():
    ana = integrate.integrate(CFG, "full", t_end_s=1.0, sample_dt_s=0.5).columns
    for model in ("full", "free"):
        run = mujoco_c.simulate(CFG, model, t_end_s=2.0, sample_dt_s=0.5)
        assert set(ana) <= set(run.columns)
        assert {"mj_hx_kg_m2_s", "mj_hy_kg_m2_s", "mj_hz_kg_m2_s", "mj_T_J"} <= set(run.columns)
        assert ({"com_x_m", "bus_x_m"} <= set(run.columns)) == (model == "free")
        np.testing.assert_allclose(run.columns["t_s"], [0.0, 0.5, 1.0, 1.5, 2.0], atol=1e-12)
        assert run.steps == round(2.0 / run.dt_s)
        assert set(run.summary()) == set(integrate.integrate(
            CFG, "full", t_end_s=2.0, sample_dt_s=0.5).summary())
        assert run.y.shape == (5, discrete_model.N_STATE)


def test_on_chunk_streams_and_stops():
    seen = []

    def on_chunk(cols):
        seen.append(cols["t_s"].copy())
        return cols["t_s"][-1] >= 20.0

    run = mujoco_c.simulate(CFG, "full", t_end_s=100.0, sample_dt_s=1.0, chunk_s=10.0,
                      on_chunk=on_chunk)
    assert seen[0].tolist() == [0.0]  # the initial sample first, as the analytic engine
    assert [s[-1] for s in seen[1:]] == pytest.approx([10.0, 20.0])
    assert run.columns["t_s"][-1] == pytest.approx(20.0)
    assert np.array_equal(np.concatenate(seen), run.columns["t_s"])
    assert not run.interrupted


def test_keyboard_interrupt_keeps_the_samples():
    calls = {"n": 0}

    def on_chunk(cols):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt

    run = mujoco_c.simulate(CFG, "full", t_end_s=100.0, sample_dt_s=1.0, chunk_s=10.0,
                      on_chunk=on_chunk)
    assert run.interrupted
    assert run.columns["t_s"][-1] == pytest.approx(20.0)  # the chunk being reported is kept
    assert run.summary()["t_end_s"] == pytest.approx(20.0)


def test_native_and_python_callbacks_give_identical_runs():
    """damping.py evaluates the law with the same correctly rounded operations in both."""
    a = mujoco_c.simulate(CFG, "full", t_end_s=30.0, sample_dt_s=0.5, native=True).columns
    b = mujoco_c.simulate(CFG, "full", t_end_s=30.0, sample_dt_s=0.5, native=False).columns
    for key in a:
        assert np.array_equal(a[key], b[key]), key


# -------------------------------------------- the integrators behave as documented
def _trajectory(joint, integrator, slug=True, n=500, dt=0.002):
    ph = physics.AmapsPhysics(CFG, joint=joint, integrator=integrator, dt_s=dt, slug=slug)
    out = []
    with ph.damping():
        for _ in range(n):
            ph.step()
            out.append(ph.state_vector())
    return np.array(out)


@pytest.mark.parametrize(("joint", "slug"), [("ball", True), ("free", True), ("ball", False)])
def test_implicitfast_is_euler_on_this_model_pinned(joint, slug):
    """Pinned (MuJoCo issue 3553, PR 3554): implicitfast drops the Coriolis
    derivatives except for a free body without jointed descendants. The AMAPS bus is a
    ball body, or a free body with the hinged slug, so implicitfast is bitwise Euler here
    (the rigid ball bus too); implicit keeps the derivatives and differs (observed 9e-6
    in the state after 1 s)."""
    euler = _trajectory(joint, "Euler", slug)
    fast = _trajectory(joint, "implicitfast", slug)
    implicit = _trajectory(joint, "implicit", slug)
    assert np.array_equal(euler, fast)
    assert np.max(np.abs(implicit - euler)) > 1e-7


def test_implicitfast_is_implicit_on_the_free_rigid_bus_pinned():
    """The other side of MuJoCo issue 3553 / PR 3554: the free rigid bus (no jointed descendant)
    keeps its Coriolis derivatives in implicitfast, so it leaves Euler and follows implicit
    (observed 2e-19 apart after 1 s: the two assemble the same derivative differently)."""
    euler = _trajectory("free", "Euler", slug=False)
    fast = _trajectory("free", "implicitfast", slug=False)
    implicit = _trajectory("free", "implicit", slug=False)
    assert np.max(np.abs(fast - euler)) > 1e-7
    # 1e-15 absolute on states of order 1: rounding, versus 4e-6 from Euler.
    assert np.max(np.abs(fast - implicit)) < 1e-15


def _dense_qderiv(model, data):
    dm = np.zeros((model.nv, model.nv))
    for i in range(model.nv):
        for k in range(model.D_rownnz[i]):
            j = model.D_rowadr[i] + k
            dm[i, model.D_colind[j]] = data.qDeriv[j]
    return dm


@pytest.mark.parametrize("integrator", ["implicit", "implicitfast"])
def test_callback_force_is_explicit_in_the_implicit_integrators_pinned(integrator):
    """Pinned (MuJoCo issue 2433): forces from mjcb_passive never enter qDeriv, so the
    implicit integrators step the Blasius force explicitly. On the AMAPS model, from a
    state with a slug rate of 0.5 rad/s: qDeriv is bitwise the same with and without the
    callback, and the callback's effect on the new velocity is exactly the explicit
    h (M - h D)^-1 Q e_slug (to 1e-12 relative: numpy's solve against MuJoCo's LU of the
    same 4x4 matrix), not the implicit (M - h (D + dQ/dv e e^T))^-1 h Q e_slug."""
    h = 0.005
    runs = {}
    for with_cb in (False, True):
        ph = physics.AmapsPhysics(CFG, integrator=integrator, dt_s=h)
        ph.alpha_dot = 0.5
        mujoco.mj_forward(ph.model, ph.data)
        q0 = damping.blasius_law(ph.alpha_dot, ph.cfg.blasius_K)[0]
        if with_cb:
            with ph.damping():
                ph.step()
        else:
            ph.step()
        m_full = np.empty((ph.model.nv, ph.model.nv))
        mujoco.mj_fullM(ph.model, ph.data, m_full)  # M of the step's start state
        runs[with_cb] = (ph.data.qvel.copy(), ph.data.qDeriv.copy(),
                         _dense_qderiv(ph.model, ph.data), m_full, ph.layout.alpha_dot)
    v0, d0, dm, m_full, k = runs[False]
    v1, d1, _, _, _ = runs[True]
    assert np.array_equal(d0, d1)
    e = np.zeros(len(v0))
    e[k] = 1.0
    explicit = h * np.linalg.solve(m_full - h * dm, q0 * e)
    np.testing.assert_allclose(v1 - v0, explicit, rtol=1e-12, atol=1e-12 * abs(explicit[k]))
    dq_dv = -1.75 * CFG.blasius_K * 0.5 ** 0.75
    implicit = h * np.linalg.solve(m_full - h * (dm + dq_dv * np.outer(e, e)), q0 * e)
    assert abs(implicit[k] - explicit[k]) > 1e3 * 1e-12 * abs(explicit[k])


def test_energy_drifts_as_documented_on_the_damped_model():
    """Documented MuJoCo behaviour: Euler (and implicitfast, the same here) is explicit in
    the gyroscopic terms, so energy grows: T + E_diss - T0 >= 0 and |h| >= |h0| all along;
    implicit dissipates: both <= 0; RK4 keeps both to its error (1e-8 and 1e-9, the
    30-minute bounds of tests/test_mujoco_vs_analytic.py, here over 2 min at 5 ms).
    Observed after 2 min at 5 ms: +1.5e-3, -1.4e-3, 3e-14."""
    out = {}
    for integ in ("Euler", "implicitfast", "implicit", "RK4"):
        c = mujoco_c.simulate(CFG, "full", integ, 0.005, t_end_s=120.0).columns
        bal = (c["T_J"] + c["e_diss_J"] - c["T_J"][0]) / c["T_J"][0]
        dh = c["h_mag_kg_m2_s"] / c["h_mag_kg_m2_s"][0] - 1.0
        out[integ] = (bal, dh)
    for integ in ("Euler", "implicitfast"):
        bal, dh = out[integ]
        assert bal.min() >= 0.0 and bal[-1] > 1e-4 and dh.min() >= 0.0 and dh[-1] > 1e-4
    bal, dh = out["implicit"]
    assert bal.max() <= 0.0 and bal[-1] < -1e-4 and dh.max() <= 0.0 and dh[-1] < -1e-4
    bal, dh = out["RK4"]
    assert np.max(np.abs(bal)) < 1e-8 and np.max(np.abs(dh)) < 1e-9
    assert np.array_equal(out["Euler"][0], out["implicitfast"][0])


# ------------------------------------------------------------------------ command line
def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("model", ["full", "free"])
def test_simulate_command_end_to_end(capsys, tmp_path, model):
    out = tmp_path / f"{model}.parquet"
    res = run_json(capsys, ["simulate", "--engine", "mujoco", "--model", model, "--case", "K",
                            "--minutes", "2", "--json", "--no-progress", "--out", str(out)])
    assert res["engine"] == "mujoco" and res["model"] == model
    # The run ends at the first step at or after --minutes (here 120.0032 s).
    assert res["integrator"] == "RK4" and res["steps"] == math.ceil(120.0 / res["dt"])
    assert res["dt"] == pytest.approx(0.0058178, rel=1e-4)
    assert 2.0 <= res["minutes_run"] <= 2.0 + res["dt"] / 60.0
    # RK4 at the default step over 2 min: both far below the 30-minute bounds 1e-8 / 1e-9
    # (tests/test_mujoco_vs_analytic.py).
    assert res["energy_balance_rel"] < 1e-8 and res["h_drift_rel"] < 1e-9
    assert res["mj_h_vs_formula_max_rel"] < 1e-12
    assert ("com_excursion_max_m" in res) == (model == "free")
    series = read_series(out)
    assert series["t_s"][-1] == pytest.approx(res["minutes_run"] * 60.0, rel=1e-15)
    assert "mj_T_J" in series
    t0, t_end = series["T_J"][0], series["T_J"][-1]
    assert res["energy_drop_fraction"] == pytest.approx((t0 - t_end) / t0, rel=1e-12)


def test_simulate_command_refuses_a_large_step(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # without --out simulate writes under ./out
    assert main(["simulate", "--engine", "mujoco", "--case", "K", "--minutes", "1",
                 "--dt", "0.7", "--json", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "too large for this spin" in err and "Omega dt <= 1 rad" in err


def test_more_steps_between_two_samples_than_a_chunk_is_refused_before_any_step():
    # A held interrupt is acted on after a whole sample: 1e7 steps between two samples
    # (dt 1e-7 s, 1 s samples) would keep a Ctrl-C waiting about a minute; at most
    # MAX_STEPS_PER_SAMPLE (1e6, about 10 s) are accepted: 1.1e6 is refused too, before a step.
    from amaps_mj.engines import get_engine
    from amaps_mj.engines.mujoco_c import MAX_STEPS_PER_SAMPLE
    from amaps_mj.physics import MujocoEngineError
    from analytic.config import case_config

    eng = get_engine("mujoco")
    with pytest.raises(MujocoEngineError, match=r"MuJoCo steps between two samples"):
        eng.run(case_config("K"), "full", t_end_s=60.0, sample_dt_s=1.0, dt_s=1e-7)
    with pytest.raises(MujocoEngineError, match=r"1\.1e\+06 MuJoCo steps"):
        eng.run(case_config("K"), "full", t_end_s=2.0, sample_dt_s=1.0,
                dt_s=1.0 / (1.1 * MAX_STEPS_PER_SAMPLE))

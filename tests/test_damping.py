"""The Blasius passive-force callback (amaps_mj.damping) on small inline models.

Models, in the style of MuJoCo's own python/mujoco/*_test.py:
  * SLUG: a bus on a ball joint (diagonal inertia 5, 2, 7 kg m^2) with a hinged child
    about bus z (the slug: 1 kg off the axis), plus the energy-state actuator;
  * RIGID: a free-flying box, no hinge, no callback registration;
  * HINGE: one hinge on the world (a 1-dof rotor), for exact one-step formulas.
Gravity is off everywhere. Tolerances: 1 ulp of a double is 2.2e-16 relative.
"""

from __future__ import annotations

import ctypes
import math

import mujoco
import numpy as np
import pytest

from amaps_mj import _mjstruct, damping

SLUG_XML = """
<mujoco>
  <option gravity="0 0 0" integrator="{integrator}" timestep="{dt}">
    <flag energy="enable"/>
  </option>
  <worldbody>
    <body name="bus">
      <joint name="ball" type="ball" damping="{ball_damping}"/>
      <inertial pos="0 0 0" mass="100" diaginertia="5 2 7"/>
      <body name="slug">
        <joint name="slug" type="hinge" axis="0 0 1" damping="{slug_damping}"/>
        <inertial pos="0.8 0.2 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""

RIGID_XML = """
<mujoco>
  <option gravity="0 0 0" integrator="RK4" timestep="0.01"/>
  <worldbody>
    <body name="box">
      <freejoint/>
      <geom type="box" size="0.5 0.3 0.2" density="1000"/>
    </body>
  </worldbody>
</mujoco>
"""

HINGE_XML = """
<mujoco>
  <option gravity="0 0 0" integrator="{integrator}" timestep="{dt}"/>
  <worldbody>
    <body>
      <joint name="rotor" type="hinge" axis="0 0 1" damping="{damping}"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 {inertia}"/>
    </body>
  </worldbody>
</mujoco>
"""

SLUG_QVEL0 = (0.3, 1.0, 0.2, 2.0)
"""Bus rates (rad/s, body frame) and slug rate a' (rad/s); a' crosses zero within 2 s."""

INTEGRATORS = ("Euler", "implicit", "implicitfast", "RK4")


def slug_model(integrator="RK4", dt=0.01, ball_damping=0.0, slug_damping=0.0, energy=True):
    spec = mujoco.MjSpec.from_string(SLUG_XML.format(
        integrator=integrator, dt=dt, ball_damping=ball_damping, slug_damping=slug_damping))
    if energy:
        damping.add_energy_state(spec, joint="slug")
    return spec.compile()


def slug_data(model):
    d = mujoco.MjData(model)
    d.qvel[:] = SLUG_QVEL0
    return d


def trajectory(model, data, nstep):
    """qpos, qvel, act after each of nstep steps."""
    out = []
    for _ in range(nstep):
        mujoco.mj_step(model, data)
        out.append(np.concatenate([data.qpos, data.qvel, data.act]))
    return np.array(out)


# Every test starts and ends with no passive callback and an empty registry.
pytestmark = pytest.mark.usefixtures("no_callback_leak")


# ------------------------------------------------------------------ struct offsets
def test_offsets_point_at_the_live_arrays_of_another_model():
    """The verified offsets, read in the slug model's mjData, give its own array pointers."""
    off = _mjstruct.data_offsets()
    m = slug_model()
    d = mujoco.MjData(m)
    for name in ("qvel", "qfrc_passive", "ctrl", "act"):
        assert 0 < off[name] < _mjstruct.data_struct_size()
        ptr = ctypes.c_uint64.from_address(d._address + off[name]).value
        assert ptr == getattr(d, name).ctypes.data, name


# ------------------------------------------------------------------ the force law
@pytest.mark.parametrize("native", [True, False])
def test_force_equals_the_blasius_law_at_set_velocities(native, tmp_path, monkeypatch):
    # MuJoCo writes its warning about the NaN control below to MUJOCO_LOG.TXT in the
    # working directory: keep it under tmp_path.
    monkeypatch.chdir(tmp_path)
    K = 1.7
    m = slug_model()
    d = mujoco.MjData(m)
    with damping.blasius_damping(m, K, dof="slug", energy_act=damping.ENERGY_ACTUATOR,
                                 native=native) as h:
        assert h.dof == 3 and h.act_adr == 0
        for v in (-10.0, -2.0, -0.5, -1e-3, -1e-12, 0.0, 1e-12, 1e-3, 0.5, 2.0, 10.0):
            d.qvel[:] = (0.1, -0.2, 0.3, v)
            mujoco.mj_forward(m, d)
            # The law written out independently here (a test oracle, not the kernel).
            expected = -K * math.copysign(abs(v) ** 1.75, v) if v else 0.0
            # 1e-15 relative: sqrt(a) sqrt(sqrt(a)) versus pow, a few ulp (2.2e-16 each).
            assert d.qfrc_passive[3] == pytest.approx(expected, rel=1e-15, abs=0.0)
            assert d.ctrl[0] == pytest.approx(K * abs(v) ** 2.75, rel=1e-15, abs=0.0)
            # No joint damping on the ball: nothing else is passive, exactly.
            assert np.all(d.qfrc_passive[:3] == 0.0)
            # The energy actuator applies no force (zero gain, no bias), exactly.
            assert np.all(d.qfrc_actuator == 0.0) and d.actuator_force[0] == 0.0
    d.qvel[3] = float("nan")
    with damping.blasius_damping(m, K, dof=3, energy_act=0, native=native):
        mujoco.mj_forward(m, d)
        assert math.isnan(d.qfrc_passive[3]) and math.isnan(d.ctrl[0])


def test_law_helper_matches_analytic_module():
    from analytic import slug

    for v in (-3.0, -0.01, 0.0, 0.02, 4.0):
        q, p = damping.blasius_law(v, 2.5)
        # The damping law is the kernel slug.blasius_law_roots itself: exactly equal.
        assert (q, p) == slug.blasius_law_roots(v, 2.5)
        # 1e-15 relative against the analytic model's pow form: a few ulp (2.2e-16 each).
        assert q == pytest.approx(float(slug.blasius_torque(v, 2.5)), rel=1e-15, abs=0.0)
        assert p == pytest.approx(float(slug.blasius_power(v, 2.5)), rel=1e-15, abs=0.0)
        assert p == -q * v  # P = q |a'| is the same product as -Q a': exact


@pytest.mark.parametrize("native", [True, False])
def test_adds_to_joint_damping_instead_of_overwriting(native):
    K, c_slug, c_ball = 0.8, 0.3, 0.05
    m = slug_model(ball_damping=c_ball, slug_damping=c_slug)
    d = mujoco.MjData(m)
    d.qvel[:] = (0.4, -0.3, 0.2, -1.3)
    mujoco.mj_forward(m, d)
    bare = d.qfrc_passive.copy()
    np.testing.assert_array_equal(bare, -np.array([c_ball, c_ball, c_ball, c_slug]) * d.qvel)
    with damping.blasius_damping(m, K, dof="slug", energy_act=0, native=native):
        mujoco.mj_forward(m, d)
        q, _ = damping.blasius_law(-1.3, K)
        # The sum is formed by one double addition: exact equality.
        assert d.qfrc_passive[3] == bare[3] + q
        np.testing.assert_array_equal(d.qfrc_passive[:3], bare[:3])


# ------------------------------------------------------------------ process-global safety
def test_two_slug_models_and_a_rigid_model_in_one_process():
    """Stepped alternately, each model follows exactly its own solo trajectory."""
    n = 60
    ma, mb, mr = slug_model(), slug_model(), mujoco.MjModel.from_xml_string(RIGID_XML)

    def rigid_data():
        d = mujoco.MjData(mr)
        d.qvel[:] = (0.1, 0.0, -0.2, 0.5, 1.5, -0.3)
        return d

    with damping.blasius_damping(ma, 0.5, dof="slug", energy_act=0):
        solo_a = trajectory(ma, slug_data(ma), n)
    with damping.blasius_damping(mb, 3.0, dof="slug", energy_act=0):
        solo_b = trajectory(mb, slug_data(mb), n)
    solo_r = trajectory(mr, rigid_data(), n)
    assert not np.array_equal(solo_a, solo_b)  # the two K give different motions

    da, db, dr = slug_data(ma), slug_data(mb), rigid_data()
    mixed = {"a": [], "b": [], "r": []}
    with damping.blasius_damping(ma, 0.5, dof="slug", energy_act=0), \
            damping.blasius_damping(mb, 3.0, dof="slug", energy_act=0):
        assert len(damping.registered_models()) == 2
        for _ in range(n):
            for key, m, d in (("a", ma, da), ("r", mr, dr), ("b", mb, db)):
                mujoco.mj_step(m, d)
                mixed[key].append(np.concatenate([d.qpos, d.qvel, d.act]))
            # The rigid model's passive force stays exactly zero.
            assert np.all(dr.qfrc_passive == 0.0)
    np.testing.assert_array_equal(np.array(mixed["a"]), solo_a)
    np.testing.assert_array_equal(np.array(mixed["b"]), solo_b)
    np.testing.assert_array_equal(np.array(mixed["r"]), solo_r)


def test_blocks_ending_out_of_order_keep_the_other_model_damped():
    """A in, B in, A out: B stays registered and the callback stays installed; the
    callback installed before the first block comes back only when the last one ends."""
    ma, mb = slug_model(), slug_model()

    def previous(model, data):
        pass

    mujoco.set_mjcb_passive(previous)
    try:
        block_a = damping.blasius_damping(ma, 0.5, dof="slug", energy_act=0)
        block_b = damping.blasius_damping(mb, 3.0, dof="slug", energy_act=0)
        block_a.__enter__()
        block_b.__enter__()
        installed = mujoco.get_mjcb_passive()
        assert installed is not previous
        block_a.__exit__(None, None, None)
        assert damping.registered_models() == [mb._address]
        assert mujoco.get_mjcb_passive() is installed
        d = slug_data(mb)
        mujoco.mj_forward(mb, d)
        assert d.qfrc_passive[3] == damping.blasius_law(SLUG_QVEL0[3], 3.0)[0]
        block_b.__exit__(None, None, None)
        assert mujoco.get_mjcb_passive() is previous
        assert damping.registered_models() == []
    finally:
        mujoco.set_mjcb_passive(None)


def test_native_and_python_blocks_cannot_be_open_together():
    ma, mb = slug_model(), slug_model()
    with damping.blasius_damping(ma, 0.5, dof="slug", energy_act=0):
        with pytest.raises(ValueError, match="cannot be active at the same time"):
            with damping.blasius_damping(mb, 0.5, dof="slug", energy_act=0, native=False):
                pass
        assert damping.registered_models() == [ma._address]


def test_two_models_on_two_threads_with_overlapping_blocks():
    """Thread A opens its block, thread B opens its block, A steps and closes it while B
    is still stepping (mj_step releases the GIL: the steps really run concurrently).
    Both trajectories, dissipated energy included, equal their solo runs bitwise."""
    import threading

    n = 400
    ka, kb = 0.5, 3.0
    ma, mb = slug_model(), slug_model()
    with damping.blasius_damping(ma, ka, dof="slug", energy_act=0):
        solo_a = trajectory(ma, slug_data(ma), n)
    with damping.blasius_damping(mb, kb, dof="slug", energy_act=0):
        solo_b = trajectory(mb, slug_data(mb), n)
    assert solo_a[-1, -1] > 0.1 and solo_b[-1, -1] > 0.1  # both really dissipate (J)

    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()
    out, errors = {}, []
    timeout = 60.0

    def run_a():
        try:
            with damping.blasius_damping(ma, ka, dof="slug", energy_act=0):
                a_in.set()
                assert b_in.wait(timeout)
                out["a"] = trajectory(ma, slug_data(ma), n)
        except BaseException as exc:  # reported by the main thread
            errors.append(exc)
        finally:
            a_in.set()
            a_out.set()

    def run_b():
        try:
            assert a_in.wait(timeout)
            with damping.blasius_damping(mb, kb, dof="slug", energy_act=0):
                b_in.set()
                d = slug_data(mb)
                first = trajectory(mb, d, n // 2)
                assert a_out.wait(timeout)
                out["b_after_a"] = damping.registered_models()
                out["b"] = np.vstack([first, trajectory(mb, d, n - n // 2)])
        except BaseException as exc:
            errors.append(exc)
        finally:
            b_in.set()

    threads = [threading.Thread(target=run_a), threading.Thread(target=run_b)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout)
    assert not errors, errors
    assert out["b_after_a"] == [mb._address]
    np.testing.assert_array_equal(out["a"], solo_a)
    np.testing.assert_array_equal(out["b"], solo_b)


def test_survives_compiling_a_model_inside_the_block():
    """MuJoCo calls mjcb_passive while compiling; the native one ignores unknown models."""
    K = 1.2
    m = slug_model()
    d = slug_data(m)
    with damping.blasius_damping(m, K, dof="slug", energy_act=0):
        new = mujoco.MjModel.from_xml_string(SLUG_XML.format(
            integrator="RK4", dt=0.01, ball_damping=0, slug_damping=0))
        spec_compiled = slug_model()
        for other in (new, spec_compiled):
            od = slug_data(other)
            mujoco.mj_forward(other, od)
            assert np.all(od.qfrc_passive == 0.0)  # not registered: no force, exactly
        mujoco.mj_forward(m, d)
        assert d.qfrc_passive[3] == damping.blasius_law(SLUG_QVEL0[3], K)[0]


@pytest.mark.parametrize(("integrator", "ncalls"), [("Euler", 1), ("RK4", 4)])
def test_compiler_calls_the_passive_callback_on_the_new_model_pinned(integrator, ncalls):
    """Pinned engine behaviour (MuJoCo 4.0.1): compiling evaluates one step of the new
    model, so mjcb_passive runs once (four times with RK4), with the very mjModel pointer
    that the returned MjModel then wraps. Registration happens after compiling, so the
    native callback sees an unknown model and adds nothing."""
    calls = []

    @ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
    def counter(m, d):  # a ctypes-wrapped Python function (takes the GIL itself)
        calls.append(m)

    mujoco.set_mjcb_passive(counter)
    try:
        m = mujoco.MjModel.from_xml_string(HINGE_XML.format(
            integrator=integrator, dt=0.01, damping=0, inertia=1))
    finally:
        mujoco.set_mjcb_passive(None)
    assert calls == [m._address] * ncalls


def test_python_callable_makes_compiling_fail_pinned():
    """Pinned engine behaviour (mujoco 4.x bindings): with a Python mjcb_passive installed, any
    compile fails, because the bindings cannot wrap the model still being compiled."""
    m = slug_model()
    with damping.blasius_damping(m, 1.0, dof="slug", native=False):
        with pytest.raises(ValueError, match="Python exception"):
            mujoco.MjModel.from_xml_string(RIGID_XML)
    mujoco.MjModel.from_xml_string(RIGID_XML)  # fine again once removed


def test_removed_after_the_block_and_on_exceptions():
    m = slug_model()
    d = slug_data(m)
    with damping.blasius_damping(m, 1.0, dof="slug", energy_act=0):
        assert damping.registered_models() == [m._address]
        assert mujoco.get_mjcb_passive() is not None
    assert mujoco.get_mjcb_passive() is None and damping.registered_models() == []
    mujoco.mj_forward(m, d)
    assert np.all(d.qfrc_passive == 0.0)

    with pytest.raises(RuntimeError, match="boom"):
        with damping.blasius_damping(m, 1.0, dof="slug", energy_act=0):
            raise RuntimeError("boom")
    assert mujoco.get_mjcb_passive() is None and damping.registered_models() == []

    # A callback installed before is restored, not replaced by None.
    def previous(model, data):
        pass

    mujoco.set_mjcb_passive(previous)
    try:
        with damping.blasius_damping(m, 1.0, dof="slug"):
            assert mujoco.get_mjcb_passive() is not previous
        assert mujoco.get_mjcb_passive() is previous
    finally:
        mujoco.set_mjcb_passive(None)


def test_rejects_bad_arguments():
    m = slug_model()
    with pytest.raises(ValueError, match="K must be"):
        with damping.blasius_damping(m, -1.0, dof="slug"):
            pass
    with pytest.raises(ValueError, match="not a hinge"):
        with damping.blasius_damping(m, 1.0, dof="ball"):
            pass
    with pytest.raises(ValueError, match="out of range"):
        with damping.blasius_damping(m, 1.0, dof=4):
            pass
    motor = mujoco.MjSpec.from_string(SLUG_XML.format(
        integrator="RK4", dt=0.01, ball_damping=0, slug_damping=0))
    motor.add_actuator(name="motor", trntype=mujoco.mjtTrn.mjTRN_JOINT, target="slug")
    mm = motor.compile()
    with pytest.raises(ValueError, match="cannot hold the dissipated energy"):
        with damping.blasius_damping(mm, 1.0, dof="slug", energy_act="motor"):
            pass
    with damping.blasius_damping(m, 1.0, dof="slug"):
        with pytest.raises(ValueError, match="already installed"):
            with damping.blasius_damping(m, 2.0, dof="slug"):
                pass
        assert damping.registered_models() == [m._address]
    assert mujoco.get_mjcb_passive() is None


# ------------------------------------------------------------------ native == Python
@pytest.mark.parametrize("integrator", ["Euler", "RK4"])
def test_native_and_python_give_identical_trajectories(integrator):
    n = 200
    m = slug_model(integrator=integrator, dt=0.01, slug_damping=0.1)
    runs = {}
    for native in (True, False):
        with damping.blasius_damping(m, 0.9, dof="slug", energy_act=0, native=native):
            runs[native] = trajectory(m, slug_data(m), n)
    assert np.any(runs[True][:, -1] > 0.1)  # real dissipation happened
    # The same kernel: the same IEEE operations in the same order (square roots only),
    # bitwise equal.
    np.testing.assert_array_equal(runs[True], runs[False])


# ------------------------------------------------------------------ energy state
def _energy_balance(integrator, dt, t_end=2.0, K=0.5):
    """(T0, T0 - T(t_end) - E(t_end)) on the slug model; T from MuJoCo's energy flag."""
    m = slug_model(integrator=integrator, dt=dt)
    d = slug_data(m)
    mujoco.mj_forward(m, d)
    t0 = d.energy[1]
    with damping.blasius_damping(m, K, dof="slug", energy_act=0) as h:
        mujoco.mj_step(m, d, nstep=round(t_end / dt))
        mujoco.mj_forward(m, d)  # energy after mj_step describes the step's start
        return t0, t0 - d.energy[1] - h.energy(d)


def test_energy_state_is_the_integral_of_the_power_4th_order_with_rk4():
    """T0 - T(t) - E(t) -> 0 at 4th order under step halving: the power is integrated at
    every RK4 stage, i.e. mj_passive runs before mj_fwdActuation forms act_dot = ctrl."""
    errs = [_energy_balance("RK4", dt)[1] for dt in (0.04, 0.02, 0.01)]
    orders = np.log2(np.abs(np.array(errs[:-1]) / np.array(errs[1:])))
    # Observed 4.05, 4.03 (the slug rate crosses zero once in the window); a margin of
    # 0.3 allows the non-smooth |a'|^(7/4) at a' = 0 and stays far from 3 or 5.
    assert np.all(np.abs(orders - 4.0) < 0.3), orders
    t0 = _energy_balance("RK4", 0.01)[0]
    # At dt = 0.01 the observed balance error is 3.6e-10 of T0: 1e-9 leaves a factor 2.7
    # for other platforms' round-off; the order check above is the real test.
    assert abs(errs[-1]) < 1e-9 * t0


def test_energy_balance_is_first_order_with_euler():
    errs = [_energy_balance("Euler", dt)[1] for dt in (0.02, 0.01)]
    order = math.log2(abs(errs[0] / errs[1]))
    # Observed 1.02: Euler (explicit in the callback, gyroscopic terms) is first order.
    assert abs(order - 1.0) < 0.15, order


# ------------------------------------------------------------------ integrators
@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_callback_force_is_explicit_in_every_integrator(integrator):
    """Pinned: MuJoCo never differentiates mjcb_passive forces (MuJoCo issue 2433,
    github.com/google-deepmind/mujoco/issues/2433), so Euler, implicit and implicitfast all
    step it explicitly, while the joint damping c is implicit in all three:
        v1 = v0 + h (Q(v0) - c v0) / (I + h c).
    An implicit treatment of Q would divide by I + h (c + dQ/dv) instead."""
    inertia, c, K, h, v0 = 2.0, 0.4, 3.0, 0.05, 1.5
    m = mujoco.MjModel.from_xml_string(HINGE_XML.format(
        integrator=integrator, dt=h, damping=c, inertia=inertia))
    d = mujoco.MjData(m)
    d.qvel[0] = v0
    with damping.blasius_damping(m, K, dof="rotor"):
        mujoco.mj_step(m, d)
    q0 = damping.blasius_law(v0, K)[0]
    if integrator == "RK4":
        # RK4 treats every force explicitly, joint damping too: the classical RK4 step of
        # I v' = Q(v) - c v (the hinge's inertia is constant).
        def f(v):
            return (damping.blasius_law(v, K)[0] - c * v) / inertia
        k1 = f(v0)
        k2 = f(v0 + 0.5 * h * k1)
        k3 = f(v0 + 0.5 * h * k2)
        k4 = f(v0 + h * k3)
        expected = v0 + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    else:
        expected = v0 + h * (q0 - c * v0) / (inertia + h * c)
        dq_dv = 1.75 * K * v0 ** 0.75
        implicit = v0 + h * (q0 - c * v0) / (inertia + h * (c + dq_dv))
        assert abs(expected - implicit) > 1e-3  # the two treatments are told apart
    # 1e-14 relative: a few roundings in MuJoCo's factorization versus this formula.
    assert d.qvel[0] == pytest.approx(expected, rel=1e-14, abs=0.0)


def test_implicitfast_equals_euler_on_the_slug_model_with_callback():
    """Pinned (MuJoCo issue 3553, github.com/google-deepmind/mujoco/issues/3553):
    implicitfast drops the Coriolis derivatives on a ball body with a jointed child, and
    the callback is explicit in both, so with joint damping present the two integrators
    give the same trajectory."""
    runs = {}
    for integ in ("Euler", "implicitfast"):
        m = slug_model(integrator=integ, ball_damping=0.02, slug_damping=0.1)
        with damping.blasius_damping(m, 0.9, dof="slug", energy_act=0):
            runs[integ] = trajectory(m, slug_data(m), 50)
    # Observed bitwise equal in MuJoCo 4.0.1 (the same linear system M + h D is solved);
    # pinned exactly so a change in either path shows up.
    np.testing.assert_array_equal(runs["Euler"], runs["implicitfast"])
    # implicit keeps the Coriolis derivatives here and differs (observed 5.8e-3).
    m = slug_model(integrator="implicit", ball_damping=0.02, slug_damping=0.1)
    with damping.blasius_damping(m, 0.9, dof="slug", energy_act=0):
        implicit = trajectory(m, slug_data(m), 50)
    assert np.abs(implicit - runs["Euler"]).max() > 1e-4


def test_native_callback_runs_in_multithreaded_rollout():
    """No Python per step: mujoco.rollout steps in C on two threads (a Python callable
    would serialize on the GIL) and reproduces the mj_step trajectory bitwise."""
    from mujoco import rollout

    m = slug_model()
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, slug_data(m), s0, spec)
    # FULLPHYSICS is (time, qpos, qvel, act, ...): columns 1 .. 1+nq+nv+na.
    cols = slice(1, 1 + m.nq + m.nv + m.na)
    with damping.blasius_damping(m, 0.9, dof="slug", energy_act=0):
        ref = trajectory(m, slug_data(m), 40)
        with rollout.Rollout(nthread=2) as r:
            states, _ = r.rollout([m] * 4, [mujoco.MjData(m) for _ in range(2)],
                                  np.stack([s0] * 4), nstep=40)
    for batch in states:
        np.testing.assert_array_equal(batch[:, cols], ref)


def test_a_wrong_layout_is_refused():
    """The safety net: offsets that do not match the live struct raise before any
    native code could write through them."""
    good = dict(_mjstruct.data_offsets())
    size = _mjstruct.data_struct_size()
    _mjstruct.verify_offsets(good, size)
    shifted = dict(good, qvel=good["qvel"] + 8)
    with pytest.raises(_mjstruct.StructLayoutError, match="layout changed"):
        _mjstruct.verify_offsets(shifted, size)
    # Two same-typed neighbours swapped (a reordered header) are caught as well.
    swapped = dict(good, qfrc_passive=good["qfrc_bias"], qfrc_bias=good["qfrc_passive"])
    with pytest.raises(_mjstruct.StructLayoutError, match="layout changed"):
        _mjstruct.verify_offsets(swapped, size)


_CACHE_PROBE = """
import json, mujoco
from amaps_mj import damping
spec = mujoco.MjSpec.from_string('''<mujoco><option gravity="0 0 0"/><worldbody><body>
  <joint name="rotor" type="hinge" axis="0 0 1"/>
  <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>''')
m = spec.compile()
d = mujoco.MjData(m)
d.qvel[0] = -1.3
with damping.blasius_damping(m, 0.7, dof="rotor"):
    mujoco.mj_forward(m, d)
print(json.dumps({"hits": damping.native_callback().cache_hits,
                  "force": d.qfrc_passive[0], "law": damping.blasius_law(-1.3, 0.7)[0]}))
"""


def test_a_fresh_process_loads_the_native_callback_from_the_disk_cache(tmp_path):
    """The compiled callback holds no process-specific address, so a second fresh process
    loads it from numba's cache, and the loaded code finds this process's registry and
    offsets (the force is exactly the law's)."""
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    runs = [json.loads(subprocess.run([sys.executable, "-c", _CACHE_PROBE], env=env,
                                      capture_output=True, text=True, check=True,
                                      cwd=tmp_path).stdout.strip().splitlines()[-1])
            for _ in range(2)]
    assert [r["hits"] for r in runs] == [0, 1]
    for r in runs:
        assert r["force"] == r["law"]

"""The laminar-turbulent friction law (docs/model.md §3.1) in both engines: the energy
identity, the dissipated energy as the integral of -Q a', and the MuJoCo model against
the analytic one before the first crossing. The kernel itself: tests/test_kernels.py.

References are independent of the code under test: the law is written out here from
its two textbook branches (Hagen-Poiseuille and Blasius), and the MuJoCo runs are held
against the analytic engine.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from amaps_mj import damping
from amaps_mj.engines import mujoco_c
from analytic import discrete_model as dm
from analytic import integrate, slug
from analytic.config import case_config

LAW = "laminar-turbulent"
CFG = dataclasses.replace(case_config("K"), friction_law=LAW)


def torque_written_out(adot: float, cfg=CFG) -> float:
    """Q (N m) from f = 64/Rn or 0.316 Rn^(-1/4), whichever applies (docs/model.md §3.1),
    tau0 = (f/4) rho v^2/2 on the wetted area pi D R beta at lever arm R."""
    r, d = cfg.ring_radius_m, cfg.tube_diameter_ratio * cfg.ring_radius_m
    v = r * adot
    rn = abs(v) * d / cfg.viscosity_m2_s
    if rn == 0.0:
        return 0.0
    f = 64.0 / rn if rn < (64.0 / 0.316) ** (4.0 / 3.0) else 0.316 * rn ** -0.25
    tau0 = f / 4.0 * cfg.density_kg_m3 * v * v / 2.0
    return -math.copysign(tau0 * math.pi * d * r * cfg.slug_angle_rad * r, adot)


# ------------------------------------------------------------------ analytic engine
def test_config_carries_the_crossover_rate_to_the_rhs():
    p = dm.params_vector(CFG, "full")
    assert CFG.friction is slug.FRICTION_LAWS[LAW]
    assert p[dm.P_K] == CFG.blasius_K  # the turbulent side is the Blasius K
    rn = float(CFG.reynolds(p[dm.P_AC]))
    assert rn == pytest.approx(slug.LAMINAR_TURBULENT_RN, rel=1e-14)
    assert dm.params_vector(case_config("K"), "full")[dm.P_AC] == 0.0  # Blasius: none


@pytest.mark.parametrize("fidelity", dm.FIDELITIES)
def test_energy_rate_is_the_laws_power_in_both_regimes(fidelity, rng):
    """dT/dt = Q a' (a directional derivative of T, 4th-order central difference) and
    dE/dt = -Q a' at random states whose slug rates lie on both sides of a_c."""
    p = dm.params_vector(CFG, fidelity)
    ac = p[dm.P_AC]
    y0 = dm.initial_state(CFG, fidelity)
    seen = set()
    for rate in np.r_[rng.uniform(0.05, 0.95, 4), rng.uniform(1.05, 300.0, 4)] * ac:
        y = y0.copy()
        y[dm.IDX_ALPHA] = rng.uniform(-math.pi, math.pi)
        _, adot0 = dm.body_rates(y, p)
        y[dm.IDX_P] += CFG.slug_Iz_kg_m2 * (rng.choice([-1.0, 1.0]) * rate - adot0)
        _, adot = dm.body_rates(y, p)
        seen.add(abs(adot) < ac)
        dy = dm.derivative_numpy(0.0, y, p, friction_law=LAW)
        q = torque_written_out(adot)
        # Written-out Q against the kernel: a dozen roundings apart, 1e-13.
        assert dy[dm.IDX_E] == pytest.approx(-q * adot, rel=1e-13)
        eps = 1e-4 / np.max(np.abs(dy[:5]) / np.r_[[CFG.h_mag] * 3, 1.0, CFG.h_mag])

        def energy(s, y=y, dy=dy):
            return dm.kinetic_energy(y + s * dy, p)

        dtdt = (8 * (energy(eps) - energy(-eps)) - (energy(2 * eps) - energy(-2 * eps))) / (
            12 * eps)
        # Truncation O(eps^4) and round-off 1e-16 T / eps, relative to T times the fastest
        # relative rate (as tests/test_discrete_model.py): 1e-8 of that scale. Q a' is
        # 1e-10 of it at the smallest rates, so the check there is on the conservative
        # part only; the dE/dt check above is exact to rounding.
        scale = energy(0.0) * np.max(np.abs(dy[:5]) / np.r_[[CFG.h_mag] * 3, 1.0, CFG.h_mag])
        assert dtdt == pytest.approx(q * adot, abs=1e-8 * scale)
    assert seen == {True, False}


@pytest.fixture(scope="module")
def analytic_runs():
    """Case K with the new law, 300 s, rtol 1e-14 (reference) and 1e-13 (its error)."""
    return {rt: integrate.integrate(CFG, "full", t_end_s=300.0, sample_dt_s=0.05, rtol=rt)
            for rt in (1e-13, 1e-14)}


def test_analytic_energy_balance_and_dissipation_integral(analytic_runs):
    """T + E_diss = T0 to steps x rtol (each step's local error is below rtol, as for
    Blasius in tests/test_discrete_model.py); E_diss(t) = integral of -Q a' dt with Q
    written out, by the trapezoid rule on the samples (its error, estimated from the
    samples at 2 h, is the tolerance); the run passes through both regimes."""
    run = analytic_runs[1e-13]
    s = run.summary()
    assert s["energy_balance_rel"] <= run.steps * 1e-13
    c = run.columns
    t, adot, e = c["t_s"], c["alpha_dot_rad_s"], c["e_diss_J"]
    power = np.array([-torque_written_out(a) * a for a in adot])
    trap = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(t))])
    coarse = np.concatenate([[0.0], np.cumsum(0.5 * (power[2::2] + power[:-2:2])
                                               * np.diff(t[::2]))])
    # Trapezoid error ~ h^2: the h-to-2h difference bounds 4/3 of the h error; 2x it.
    err = 2.0 * abs(coarse[-1] - trap[-1])
    print(f"\nE_diss {e[-1]!r} J, trapezoid {trap[-1]!r} J, bound {err:.2e} J")
    assert abs(trap[-1] - e[-1]) <= err, (trap[-1], e[-1], err)
    assert e[-1] > 10.0  # the slug does dissipate (56 J in 300 s)
    rn = c["reynolds"]
    assert rn.min() < slug.LAMINAR_TURBULENT_RN < rn.max()


# ------------------------------------------------------------------ MuJoCo engine
def test_mujoco_rk4_converges_to_the_analytic_model_with_the_new_law(analytic_runs):
    """T, theta, alpha over 300 s of case K (before the first crossing at 1124 s), MuJoCo
    RK4 at dt = 0.05 and 0.025 s against the analytic reference: e(dt) <= 2 d(dt) + 2 E_ref
    (d the MuJoCo step-halving difference, E_ref the reference's rtol 1e-13 to 1e-14
    difference; the derivation of tests/test_mujoco_vs_analytic.py), and the error shrinks
    with the step. MuJoCo's energy balance, its own activation state against T, below
    1e-8 (the Blasius bound of the same test file)."""
    ref, coarser = analytic_runs[1e-14].columns, analytic_runs[1e-13].columns
    keys = ("T_J", "theta_rad", "alpha_rad")

    def err(a, b, k):
        n = min(a["t_s"].size, b["t_s"].size)
        scale = float(b["T_J"][0]) if k == "T_J" else 1.0
        return float(np.max(np.abs(a[k][:n] - b[k][:n]))) / scale

    mj = {dt: mujoco_c.simulate(CFG, "full", "RK4", dt, t_end_s=300.0, sample_dt_s=0.05)
          for dt in (0.05, 0.025, 0.0125)}
    for run in mj.values():
        assert run.extra_summary["mj_energy_balance_rel"] < 1e-8
    for k in keys:
        e_ref = err(coarser, ref, k)
        e = {dt: err(r.columns, ref, k) for dt, r in mj.items()}
        for dt, half in ((0.05, 0.025), (0.025, 0.0125)):
            d = err(mj[dt].columns, mj[half].columns, k)
            assert e[dt] <= 2.0 * d + 2.0 * e_ref, (k, dt, e[dt], d, e_ref)
        assert e[0.0125] < e[0.05], (k, e)


def test_mujoco_python_twin_gives_the_native_callbacks_run():
    """The native cfunc and its Python twin with the new law: bitwise equal (the same
    kernel source; numba's and Python's pow are the C library's), 30 s of case K."""
    a, b = (mujoco_c.simulate(CFG, "full", t_end_s=30.0, sample_dt_s=0.5,
                              native=native).columns for native in (True, False))
    assert a["e_diss_J"][-1] > 0.0
    for key in a:
        assert np.array_equal(a[key], b[key]), key


SLUG_XML = """
<mujoco>
  <option gravity="0 0 0" integrator="RK4" timestep="{dt}"><flag energy="enable"/></option>
  <worldbody>
    <body name="bus">
      <joint name="ball" type="ball"/>
      <inertial pos="0 0 0" mass="100" diaginertia="5 2 7"/>
      <body name="slug">
        <joint name="slug" type="hinge" axis="0 0 1"/>
        <inertial pos="0.8 0.2 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.mark.usefixtures("no_callback_leak")
def test_energy_state_integrates_the_power_with_the_kink():
    """An inline slug model (tests/test_damping.py's) whose slug rate (2 rad/s at the
    start) passes a_c = 0.5 rad/s many times in 2 s: T0 - T - E -> 0 under step halving,
    at an order between 2 and 4.5 (RK4; steps straddling the kink lose order), and the
    Python twin equals the native callback bitwise."""
    def balance(dt, native=True):
        spec = mujoco.MjSpec.from_string(SLUG_XML.format(dt=dt))
        damping.add_energy_state(spec, joint="slug")
        m = spec.compile()
        d = mujoco.MjData(m)
        d.qvel[:] = (0.3, 1.0, 0.2, 2.0)
        mujoco.mj_forward(m, d)
        t0 = d.energy[1]
        with damping.blasius_damping(m, 0.5, dof="slug", energy_act=0, native=native,
                                     friction_law=LAW, crossover_rate=0.5) as h:
            mujoco.mj_step(m, d, nstep=round(2.0 / dt))
            mujoco.mj_forward(m, d)
            return t0, t0 - d.energy[1] - h.energy(d), h.energy(d), np.array(d.qvel)

    res = {dt: balance(dt) for dt in (0.04, 0.02, 0.01)}
    errs = [abs(res[dt][1]) for dt in (0.04, 0.02, 0.01)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 2.0) & (orders < 4.5)), orders
    assert res[0.01][2] > 0.1 * res[0.01][0]  # a real share of T0 dissipated
    py = balance(0.01, native=False)
    assert py[1] == res[0.01][1] and np.array_equal(py[3], res[0.01][3])


@pytest.mark.usefixtures("no_callback_leak")
@pytest.mark.parametrize("native", [True, False])
def test_callback_force_is_the_law_on_both_sides_of_a_c(native):
    """qfrc_passive on the slug hinge and the power in the energy ctrl at set rates:
    -K a_c^(3/4) a' below a_c, -K sign(a')|a'|^(7/4) above (written out here)."""
    spec = mujoco.MjSpec.from_string(SLUG_XML.format(dt=0.01))
    damping.add_energy_state(spec, joint="slug")
    m = spec.compile()
    d = mujoco.MjData(m)
    k, ac = 0.7, 0.5
    with damping.blasius_damping(m, k, dof="slug", energy_act=0, native=native,
                                 friction_law=LAW, crossover_rate=ac) as h:
        for v in (-1.5, -0.2, 0.0, 0.3, 0.5, 2.0):
            d.qvel[:] = (0.0, 0.0, 0.0, v)
            mujoco.mj_forward(m, d)
            q = -k * ac**0.75 * v if abs(v) < ac else -k * math.copysign(abs(v) ** 1.75, v)
            # A few roundings between the kernel and the written-out branch: 4 ulp.
            assert d.qfrc_passive[3] == pytest.approx(q, rel=1e-15, abs=1e-300)
            assert d.ctrl[0] == pytest.approx(-q * v, rel=1e-15, abs=1e-300)
            assert h.torque(v) == pytest.approx(q, rel=1e-15, abs=1e-300)


_CALLBACK_PROBE = f"""
import json, sys
import mujoco
from amaps_mj import damping
XML = '''{SLUG_XML.format(dt=0.01)}'''
out = {{}}
for law in sys.argv[1:]:
    spec = mujoco.MjSpec.from_string(XML)
    damping.add_energy_state(spec, joint="slug")
    m = spec.compile()
    d = mujoco.MjData(m)
    with damping.blasius_damping(m, 0.7, dof="slug", energy_act=0, friction_law=law,
                                 crossover_rate=0.5):
        d.qvel[:] = (0.0, 0.0, 0.0, 0.2)
        mujoco.mj_forward(m, d)
        out[law] = float(d.qfrc_passive[3])
print(json.dumps(out))
"""


def test_native_callbacks_of_two_laws_from_the_disk_cache(tmp_path):
    """Each law's callback compiled first in a process of its own, then both loaded from
    a shared NUMBA_CACHE_DIR in one process: each applies its own law (laminar at
    a' = 0.2 < a_c = 0.5: -K a_c^(3/4) a'; Blasius: -K a'^(7/4)). A guard: the analytic
    right-hand side did run the other law's code in this situation until the compiled
    copies carried the cache key in their names (analytic._jit; tests/test_kernels.py);
    the callback's law kernels have distinct names of their own."""
    import json
    import os
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"))
    want = {"blasius": -0.7 * 0.2**1.75, LAW: -0.7 * 0.5**0.75 * 0.2}
    for order in (["blasius"], [LAW], ["blasius", LAW], [LAW, "blasius"]):
        got = json.loads(subprocess.run(
            [sys.executable, "-c", _CALLBACK_PROBE, *order], env=env, capture_output=True,
            text=True, check=True, cwd=tmp_path).stdout.strip().splitlines()[-1])
        for law, q in got.items():
            assert q == pytest.approx(want[law], rel=1e-15), (order, law)


@pytest.mark.usefixtures("no_callback_leak")
def test_the_callback_refuses_the_new_law_without_a_crossover_rate():
    spec = mujoco.MjSpec.from_string(SLUG_XML.format(dt=0.01))
    m = spec.compile()
    with pytest.raises(ValueError, match="crossover_rate > 0"):
        with damping.blasius_damping(m, 0.7, dof="slug", friction_law=LAW):
            pass

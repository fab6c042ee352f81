"""The MJX engine (amaps_mj.engines.mjx) against the C engine, stage by stage.

References are independent of the code under test: the C engine (MuJoCo's C library,
its own RK4, the native Blasius callback of amaps_mj.damping) at the same step, and the
C callback's kernel analytic.slug.blasius_law_roots. Skipped when mujoco-mjx or jax is
not installed (`make test-mjx` installs them). The compiled MJX step is cached for the
process (amaps_mj.engines.mjx._block_fn, one compile per model structure and
integrator, about 10 to 40 s on a loaded CPU); the module-scoped fixtures share the runs.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytest.importorskip("jax", reason="the mjx extra is not installed (pip install '.[mjx]')")
pytest.importorskip("mujoco.mjx", reason="the mjx extra is not installed "
                    "(pip install '.[mjx]')")

from amaps_mj.cli import main
from amaps_mj.engines import get_engine, mujoco_c
from amaps_mj.engines import mjx as mjx_engine
from amaps_mj.physics import AmapsPhysics
from analytic import slug
from analytic.config import case_config
from analytic.errors import AmapsError

CFG = case_config("K")
STATE_KEYS = ("qw", "qx", "qy", "qz", "wx_rad_s", "wy_rad_s", "wz_rad_s", "alpha_rad",
              "alpha_dot_rad_s")


def c_undamped(model: str, dt_s: float, t_end_s: float, sample_dt_s: float) -> dict:
    """The C engine's columns with no slug friction (no callback installed)."""
    ph = AmapsPhysics(CFG, joint=mujoco_c.MODEL_JOINTS[model], dt_s=dt_s)
    return mujoco_c.run_loop(ph, t_end_s, round(sample_dt_s / dt_s)).columns


# --------------------------------------------------------------------------- kernel
def test_the_jax_blasius_kernel_is_the_c_callbacks_bitwise(rng):
    # Both take only square roots, products and a sign (correctly rounded in IEEE 754),
    # so the JAX form must equal the callback's kernel exactly, not to a tolerance.
    rates = np.concatenate([[0.0, -0.0, 1.0, -1.0, 1e-300, -3e5],
                            rng.normal(scale=3.0, size=500),
                            10.0 ** rng.uniform(-12, 4, size=200)])
    q, p = mjx_engine.blasius_law_jax(rates, 0.37)
    want = np.array([slug.blasius_law_roots(float(a), 0.37) for a in rates])
    np.testing.assert_array_equal(np.asarray(q), want[:, 0])
    np.testing.assert_array_equal(np.asarray(p), want[:, 1])


# ---------------------------------------------------------------- facts and refusal
def test_put_model_refuses_the_energy_flag_and_implicit():
    # The facts the engine is built on (mujoco-mjx 4.1.0 and 4.2.0): if a release accepts them,
    # the copy with the flag cleared and the refusal of implicit can be reconsidered.
    import copy

    import mujoco

    mjx = mjx_engine._jax()[2]
    m = AmapsPhysics(CFG).model
    with pytest.raises(NotImplementedError, match="ENERGY"):
        mjx.put_model(m)
    m2 = copy.deepcopy(m)
    m2.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_ENERGY)
    mjx.put_model(m2)
    m2.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICIT
    with pytest.raises(NotImplementedError, match="IMPLICIT"):
        mjx.put_model(m2)


def test_implicit_is_refused_in_one_line(capsys, tmp_path):
    with pytest.raises(AmapsError, match="implicit is not available in MJX"):
        get_engine("mjx").run(CFG, "full", t_end_s=1.0, integrator="implicit")
    out = tmp_path / "x.parquet"
    assert main(["simulate", "--engine", "mjx", "--case", "K", "--minutes", "1",
                 "--integrator", "implicit", "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "implicit is not available in MJX" in err
    assert not out.exists()


# ------------------------------------------------------------------ against C
@pytest.fixture(scope="module")
def undamped_full():
    return mjx_engine.simulate(CFG, "full", t_end_s=5.0, sample_dt_s=0.5, damped=False)


def test_undamped_mjx_equals_the_c_engine(undamped_full):
    # Same model, same RK4 (MJX's port of mj_RungeKutta: the same operations in the same
    # order), no friction: the two differ by rounding only. 860 steps at 5.8 ms; measured
    # 1e-15 here; 1e-13 leaves room for a few ulp per step of accumulated rounding.
    r = undamped_full
    assert r.columns["e_diss_J"][-1] == 0.0
    c = c_undamped("full", r.dt_s, 5.0, 0.5)
    for k in STATE_KEYS:
        np.testing.assert_allclose(r.columns[k], c[k], rtol=0, atol=1e-13, err_msg=k)
    np.testing.assert_allclose(r.columns["T_J"], c["T_J"], rtol=1e-13)


@pytest.fixture(scope="module")
def damped_pair():
    t_end = 30.0
    r = mjx_engine.simulate(CFG, "full", t_end_s=t_end, sample_dt_s=1.0)
    c = mujoco_c.simulate(CFG, "full", dt_s=r.dt_s, t_end_s=t_end, sample_dt_s=1.0)
    return r, c


def test_damped_mjx_loses_the_energy_the_c_engine_does(damped_pair):
    # The friction at every RK4 stage, as the C callback applies it: the energy lost over
    # 30 s of case K agrees to rounding (measured: 0 to 2e-16 relative); 1e-9 is the bar
    # the engine is held to, far above rounding and far below the error of a
    # torque held over each step (first order in dt).
    r, c = damped_pair
    e_m, e_c = r.columns["e_diss_J"][-1], c.columns["e_diss_J"][-1]
    assert e_c > 1.0  # the slug does dissipate over the run
    assert abs(e_m - e_c) <= 1e-9 * e_c
    np.testing.assert_allclose(r.columns["T_J"], c.columns["T_J"], rtol=1e-9)
    np.testing.assert_allclose(r.columns["theta_rad"], c.columns["theta_rad"], atol=1e-9)


def balance_error_J(c: dict) -> float:
    """max |T + E - T0| over a run, J: zero for the exact motion, so an error by itself."""
    return float(np.max(np.abs(c["T_J"] + c["e_diss_J"] - c["T_J"][0])))


def test_the_energy_balance_converges_at_rk4s_order():
    # Two steps, Omega dt = 0.4 and 0.2 rad, over 30 s of case K; the error of the energy
    # balance (T + E = T0 holds for the exact motion) gives the order p = log2(e_h /
    # e_h/2). RK4 is 4th order; the Blasius law |a'|^(7/4) is not smooth at a' = 0, which
    # can pull the measured order away from 4 (the C engine's order at the same steps
    # is the reference: measured 4.10 for both), so accept 3 to 4.5. The errors (1e-4 to
    # 1e-6 J) are far above rounding (1e-13 J): p is measured, not noise. The two
    # engines' errors agree to 1e-6 relative (rounding of ~1e-13 J in ~1e-6 J).
    h = 0.4 / AmapsPhysics(CFG).rate_bound
    err_mjx, err_c = [], []
    for n in (1, 2):
        r = mjx_engine.simulate(CFG, "full", dt_s=h / n, t_end_s=30.0, sample_dt_s=h)
        c = mujoco_c.simulate(CFG, "full", dt_s=h / n, t_end_s=30.0, sample_dt_s=h)
        err_mjx.append(balance_error_J(r.columns))
        err_c.append(balance_error_J(c.columns))
    np.testing.assert_allclose(err_mjx, err_c, rtol=1e-6)
    p = math.log2(err_mjx[0] / err_mjx[1])
    assert 3.0 <= p <= 4.5, (p, err_mjx)


@pytest.mark.slow
def test_free_and_euler_match_the_c_engine():
    # The free joint's RK4 (quaternion and translation) and Euler (mjx.euler after the
    # friction of the step's start, as the C callback has it): MJX equals C to rounding.
    # 5 s; tolerances as for the ball joint above, Euler at its own default step.
    r = mjx_engine.simulate(CFG, "free", t_end_s=5.0, sample_dt_s=0.5)
    c = mujoco_c.simulate(CFG, "free", dt_s=r.dt_s, t_end_s=5.0, sample_dt_s=0.5)
    for k in (*STATE_KEYS, "e_diss_J", "com_x_m", "bus_x_m"):
        np.testing.assert_allclose(r.columns[k], c.columns[k], rtol=0, atol=1e-13,
                                   err_msg=k)
    r = mjx_engine.simulate(CFG, "full", integrator="Euler", t_end_s=2.0, sample_dt_s=0.5)
    c = mujoco_c.simulate(CFG, "full", integrator="Euler", dt_s=r.dt_s, t_end_s=2.0,
                          sample_dt_s=0.5)
    for k in (*STATE_KEYS, "e_diss_J"):
        np.testing.assert_allclose(r.columns[k], c.columns[k], rtol=0, atol=1e-12,
                                   err_msg=k)


# ----------------------------------------------------------------------------- CLI
def test_simulate_json_names_the_versions_and_precision(capsys, tmp_path):
    import jax

    assert main(["simulate", "--engine", "mjx", "--case", "K", "--minutes", "0.1",
                 "--json", "--no-progress", "--out", str(tmp_path / "m.parquet")]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["engine"] == "mjx" and res["precision"] == "float64"
    assert res["versions"]["jax"] == jax.__version__ and "mujoco-mjx" in res["versions"]
    assert res["integrator"] == "RK4" and res["dt_s"] > 0.0
    assert res["energy_balance_rel"] < 1e-9  # RK4 at the default step (step_size.py)


# ------------------------------------------------------- the laminar-turbulent law
def test_the_jax_laminar_turbulent_kernel_is_the_analytic_one(rng):
    # The same branch-free operations; the powers are XLA's, not the C library's, so a
    # few ulp apart (4 ulp), and exactly the JAX Blasius kernel's values above a_c up to
    # the pow-vs-roots difference (tests/test_kernels.py: 4 ulp).
    k, ac = 0.37, 2e-3
    rates = np.concatenate([rng.normal(0.0, 1.0, 100), rng.uniform(-3 * ac, 3 * ac, 100),
                            [0.0, ac, -ac]])
    q, p = mjx_engine.laminar_turbulent_law_jax(rates, k, ac)
    qr, pr = slug.laminar_turbulent_law(rates, k, ac)
    np.testing.assert_allclose(np.asarray(q), qr, rtol=1e-15, atol=0)
    np.testing.assert_allclose(np.asarray(p), pr, rtol=1e-15, atol=0)


def test_damped_mjx_with_the_laminar_turbulent_law_matches_the_c_engine():
    # 30 s of case K with the new law (one more MJX compile): the energy lost and T agree
    # to 1e-9 relative, the bar of the Blasius test above (the laws' arithmetic differs
    # by ulps only), and the laminar branch is reached (the slug starts at rest).
    import dataclasses

    cfg = dataclasses.replace(CFG, friction_law="laminar-turbulent")
    r = mjx_engine.simulate(cfg, "full", t_end_s=30.0, sample_dt_s=1.0)
    c = mujoco_c.simulate(cfg, "full", dt_s=r.dt_s, t_end_s=30.0, sample_dt_s=1.0)
    e_m, e_c = r.columns["e_diss_J"][-1], c.columns["e_diss_J"][-1]
    assert e_c > 1.0
    assert abs(e_m - e_c) <= 1e-9 * e_c
    np.testing.assert_allclose(r.columns["T_J"], c.columns["T_J"], rtol=1e-9)
    assert c.columns["reynolds"].min() < slug.LAMINAR_TURBULENT_RN

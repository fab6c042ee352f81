"""The Warp engine (amaps_mj.engines.warp) against the C engine and the C callback's law.

References are independent of the code under test: the C engine (MuJoCo's C library in
float64, its own RK4, the native Blasius callback of amaps_mj.damping) at the same step,
and the friction kernels of analytic.slug. Warp is float32: every tolerance below is a
float32 rounding bound, with its reason. Skipped when mujoco-warp or warp-lang is not
installed (`make test-warp` installs them). The first kernel compile takes 30 s to
minutes (cached in ~/.cache/warp; later processes load it in seconds); a CPU step costs
about 10 ms, so the runs are short (a few hundred steps).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("warp", reason="the warp extra is not installed (pip install '.[warp]')")
pytest.importorskip("mujoco_warp", reason="the warp extra is not installed "
                    "(pip install '.[warp]')")

from amaps_mj.cli import main
from amaps_mj.engines import get_engine, mujoco_c
from amaps_mj.engines import warp as warp_engine
from amaps_mj.physics import AmapsPhysics
from analytic import slug
from analytic.config import case_config
from analytic.errors import AmapsError

CFG = case_config("K")
EPS32 = float(np.finfo(np.float32).eps)  # 1.19e-7
STATE_KEYS = ("qw", "qx", "qy", "qz", "wx_rad_s", "wy_rad_s", "wz_rad_s",
              "alpha_dot_rad_s")


# --------------------------------------------------------------------------- kernel
def test_the_warp_blasius_kernel_is_the_callbacks_arithmetic_in_float32(rng):
    rates = np.concatenate([[0.0, -0.0, 1.0, -1.0, 1e-30, -3e5],
                            rng.normal(scale=3.0, size=500),
                            10.0 ** rng.uniform(-12, 4, size=200)]).astype(np.float32)
    k = 0.37
    q, p = warp_engine.blasius_law_warp(rates, k)
    # 1. analytic.slug.blasius_law_roots's operations (sqrt, products, a sign) done in
    # numpy float32: each is correctly rounded in IEEE 754, so Warp must give the same
    # bits (it would not if it used pow or fused the products).
    a = np.abs(rates)
    r = np.sqrt(a)
    qq = np.float32(k) * (a * (r * np.sqrt(r)))
    np.testing.assert_array_equal(q, np.where(rates < 0, qq, -qq))
    np.testing.assert_array_equal(p, qq * a)
    # 2. The law itself (analytic.slug.blasius_law, float64 pow) at the same float32
    # rates: four or five float32 roundings (K, two sqrt, three products) each of at
    # most eps/2, so 4 eps relative bounds the difference. The rate 1e-30 is left out:
    # its Q (1e-53 N m) is below float32's range and underflows to 0.
    normal = np.abs(rates) != np.float32(1e-30)
    q64, p64 = slug.blasius_law(rates[normal].astype(np.float64), k)
    np.testing.assert_allclose(q[normal], q64, rtol=4 * EPS32, atol=0)
    np.testing.assert_allclose(p[normal], p64, rtol=4 * EPS32, atol=0)


# ---------------------------------------------------------------- facts and refusal
def test_the_passive_callback_runs_at_every_integrator_stage():
    # MuJoCo Warp calls Model.callback.passive inside every forward evaluation: four per
    # RK4 step (the fact the per-stage friction rests on), one per Euler step.
    r = warp_engine.simulate(CFG, "full", t_end_s=0.1, sample_dt_s=0.05)
    assert r.extra_summary["passive_calls_per_step"] == 4.0
    r = warp_engine.simulate(CFG, "full", integrator="Euler", dt_s=0.005, t_end_s=0.05,
                             sample_dt_s=0.05)
    assert r.extra_summary["passive_calls_per_step"] == 1.0
    assert r.extra_summary["precision"] == "float32"


def test_implicit_and_another_friction_law_are_refused_in_one_line(capsys, tmp_path,
                                                                   monkeypatch):
    with pytest.raises(AmapsError, match="implicit is not offered by the warp engine"):
        get_engine("warp").run(CFG, "full", t_end_s=1.0, integrator="implicit")
    # Blasius is the only law of analytic.slug today: a law without a Warp kernel is
    # made by taking Blasius off the engine's list.
    monkeypatch.setattr(warp_engine, "LAWS", ())
    with pytest.raises(AmapsError, match="Blasius law only"):
        warp_engine.simulate(CFG, t_end_s=1.0)
    monkeypatch.undo()
    out = tmp_path / "x.parquet"
    assert main(["simulate", "--engine", "warp", "--case", "K", "--minutes", "1",
                 "--integrator", "implicitfast", "--no-progress", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "implicitfast is not offered" in err
    assert not out.exists()


# ------------------------------------------------------------------ against C
def test_undamped_warp_follows_the_c_engine_to_float32_rounding():
    # Same model and RK4, no friction: the two differ by Warp's float32 arithmetic only.
    # 344 steps at 5.8 ms; a rounding of eps32 (relative) per step, accumulated linearly
    # in the worst case, bounds the gap by N eps32 |x| (|x| <= 1: quaternion, rates in
    # rad/s): 4e-5 (measured 1.3e-6). A model or integrator difference gives 1e-2 here.
    r = warp_engine.simulate(CFG, "full", t_end_s=2.0, sample_dt_s=0.5, damped=False)
    ph = AmapsPhysics(CFG, dt_s=r.dt_s)
    c = mujoco_c.run_loop(ph, 2.0, round(0.5 / r.dt_s)).columns
    assert r.columns["e_diss_J"][-1] == 0.0
    bound = r.steps * EPS32
    for k in STATE_KEYS:
        np.testing.assert_allclose(r.columns[k], c[k], rtol=0, atol=bound, err_msg=k)


def test_damped_warp_loses_the_energy_the_c_engine_does():
    # The friction at every RK4 stage, the dissipated energy integrated by the integrator:
    # the energy lost over 2 s of case K (0.17 J) agrees with C to the float32
    # rounding of the state and of E, N eps32 relative (measured 3e-7). A torque held
    # over the step (first order) would differ by ~1e-4 relative at this step.
    r = warp_engine.simulate(CFG, "full", t_end_s=2.0, sample_dt_s=0.5)
    c = mujoco_c.simulate(CFG, "full", dt_s=r.dt_s, t_end_s=2.0, sample_dt_s=0.5)
    e_w, e_c = r.columns["e_diss_J"][-1], c.columns["e_diss_J"][-1]
    assert e_c > 0.1  # the slug does dissipate
    assert abs(e_w - e_c) <= r.steps * EPS32 * e_c
    np.testing.assert_allclose(r.columns["theta_rad"], c.columns["theta_rad"], rtol=0,
                               atol=r.steps * EPS32)


def test_euler_follows_the_c_engine_to_float32_rounding():
    # Euler at its largest accepted step (Omega dt 0.01), 0.5 s (86 steps), damped: Warp's
    # euler against C's mj_Euler, bound N eps32 as above (measured 1e-9 in alpha-dot).
    # Fails if Warp's implicit-damping solve runs on the unset efc.Ma (contacts and
    # constraints disabled): the slug then does not move at all (energy lost 0).
    r = warp_engine.simulate(CFG, "full", integrator="Euler", dt_s=0.005818, t_end_s=0.5,
                             sample_dt_s=0.1)
    c = mujoco_c.simulate(CFG, "full", integrator="Euler", dt_s=0.005818, t_end_s=0.5,
                          sample_dt_s=0.1)
    for k in (*STATE_KEYS, "e_diss_J"):
        np.testing.assert_allclose(r.columns[k], c.columns[k], rtol=0,
                                   atol=r.steps * EPS32 * max(1.0, np.max(np.abs(
                                       c.columns[k]))), err_msg=k)
    assert c.columns["e_diss_J"][-1] > 5e-4


def test_the_free_model_follows_the_c_engine_to_float32_rounding():
    # The free joint (quaternion and translation of the bus), damped, 1 s (172 steps):
    # bound N eps32 max(1, |x|) as above (measured 3e-7 in the quaternion, 3e-8 m in the
    # mass centre, which C holds at 1e-14 m and float32 positions cannot).
    r = warp_engine.simulate(CFG, "free", t_end_s=1.0, sample_dt_s=0.25)
    c = mujoco_c.simulate(CFG, "free", dt_s=r.dt_s, t_end_s=1.0, sample_dt_s=0.25)
    for k in (*STATE_KEYS, "e_diss_J", "com_x_m", "bus_x_m"):
        np.testing.assert_allclose(r.columns[k], c.columns[k], rtol=0,
                                   atol=r.steps * EPS32 * max(1.0, np.max(np.abs(
                                       c.columns[k]))), err_msg=k)


# ----------------------------------------------------------------------------- CLI
def test_simulate_json_names_the_versions_and_precision(capsys, tmp_path):
    import warp

    assert main(["simulate", "--engine", "warp", "--case", "K", "--minutes", "0.02",
                 "--json", "--no-progress", "--out", str(tmp_path / "w.parquet")]) == 0
    res = json.loads(capsys.readouterr().out)  # stdout is the JSON only (Warp kept quiet)
    assert res["engine"] == "warp" and res["precision"] == "float32"
    assert res["versions"]["warp-lang"] == warp.__version__
    assert "mujoco-warp" in res["versions"] and res["device"] == "cpu"
    assert res["integrator"] == "RK4" and res["dt_s"] > 0.0

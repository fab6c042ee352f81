"""The MuJoCo model of a damper list (one hinge body per ring, docs/model.md §15) against
the analytic N-ring model, and the one callback damping several hinges.

Configuration: case K with a second ring (axis along body x, centre 1.2 m up the spin
axis and 0.3 m along y, R = 0.8 m, D = 5 cm, beta = 3 rad), theta0 = 89 deg, paper
inertia, RK4 with the native callback. Reference: the analytic engine (DOP853) at rtol
1e-14, its own error bounded by its difference from rtol 1e-13 (as in
tests/test_mujoco_vs_analytic.py, whose reasoning this follows). Window: the first 300 s,
well before the first separatrix crossing (checked below), where the RK4 errors are in
their asymptotic regime (measured orders 3.9 and 3.8 in theta).
"""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest

from amaps_mj import damping, geometry
from amaps_mj import model_builder as mb
from amaps_mj.engines import mujoco_c
from amaps_mj.physics import MujocoEngineError, make_physics
from amaps_mj.rings_physics import RingsPhysics
from analytic import integrate
from analytic.config import RingDamper, case_config

BASE = case_config("K")
SECOND = RingDamper(axis=(1.0, 0.0, 0.0), centre_m=(0.0, 0.3, 1.2), ring_radius_m=0.8,
                    tube_diameter_m=0.05, slug_angle_rad=3.0)
CFG = BASE.replace(dampers=(BASE.rings[0], SECOND))
WINDOW_S = 300.0
SAMPLE_DT_S = 0.4
RK4_STEPS = (0.1, 0.05, 0.025)
KEYS = ("T_J", "theta_rad", "alpha_rad")
RK4_ORDER_STATE = (3.5, 5.0)
"""The band of tests/test_mujoco_vs_analytic.py (dt^4 term mixed with the invariants'
fifth-order drift)."""


def max_err(a: dict, b: dict, key: str) -> float:
    n = min(a["t_s"].size, b["t_s"].size)
    scale = float(b["T_J"][0]) if key == "T_J" else 1.0
    return float(np.max(np.abs(a[key][:n] - b[key][:n]))) / scale


@pytest.fixture(scope="module")
def reference():
    ref = integrate.integrate(CFG, "full", t_end_s=WINDOW_S, sample_dt_s=SAMPLE_DT_S,
                              rtol=1e-14)
    coarser = integrate.integrate(CFG, "full", t_end_s=WINDOW_S, sample_dt_s=SAMPLE_DT_S,
                                  rtol=1e-13).columns
    return ref, {k: max_err(coarser, ref.columns, k) for k in KEYS}


def test_one_hinge_body_per_damper_at_its_axis_and_place():
    model = mb.build_spec(CFG).compile()
    for k, d in enumerate(CFG.dampers):
        names = mb.damper_names(k)
        body = model.body(names["body"])
        np.testing.assert_allclose(body.pos, d.centre_m, atol=1e-15)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, body.quat)
        # The hinge's axis (body z) is the ring axis, body x the ring's u.
        u, _, n = d.frame
        np.testing.assert_allclose(rot.reshape(3, 3)[:, 2], n, atol=1e-15)
        np.testing.assert_allclose(rot.reshape(3, 3)[:, 0], u, atol=1e-15)
        assert model.body_mass[body.id] == pytest.approx(d.slug_mass_kg, rel=1e-15)


def test_two_ring_mujoco_converges_to_the_analytic_model(reference):
    """e(dt) <= 2 d(dt) + 2 E_ref (the derivation of tests/test_mujoco_vs_analytic.py):
    a MuJoCo model converging to anything but the analytic N-ring model fails it."""
    ref_run, e_ref = reference
    ref = ref_run.columns
    assert ref_run.summary()["separatrix_time_s"] is None  # the window is before it
    runs = {dt: mujoco_c.simulate(CFG, "full", "RK4", dt, t_end_s=WINDOW_S,
                                  sample_dt_s=SAMPLE_DT_S) for dt in (*RK4_STEPS, 0.0125)}
    errs = {dt: {k: max_err(r.columns, ref, k) for k in KEYS} for dt, r in runs.items()}
    print("\nreference error:", e_ref, "\n", errs)
    for key in ("theta_rad", "alpha_rad"):
        for a, b in itertools.pairwise(RK4_STEPS):
            p = math.log2(errs[a][key] / errs[b][key])
            assert RK4_ORDER_STATE[0] <= p <= RK4_ORDER_STATE[1], (key, a, p)
    for dt, half in itertools.pairwise((*RK4_STEPS, 0.0125)):
        for key in KEYS:
            d = max_err(runs[dt].columns, runs[half].columns, key)
            assert errs[dt][key] <= 2.0 * d + 2.0 * e_ref[key], (dt, key, errs[dt][key], d)
    # MuJoCo's own momentum and energy equal the N-ring formulas on its state: its slug
    # bodies are the analytic slugs (rounding only).
    x = runs[0.025].extra_summary
    assert x["mj_h_vs_formula_max_rel"] < 1e-12
    assert x["mj_T_vs_formula_max_rel"] < 1e-12
    s = runs[0.025].summary()
    assert s["energy_balance_rel"] < 1e-8  # both slugs' energy states, RK4 order


def test_every_hinge_gets_its_own_torque_native_equal_to_python():
    """Both damped hinges through the one callback: the native one and the Python
    reference give bitwise equal states (the same law kernel, the same order)."""
    states = []
    for native in (True, False):
        ph = make_physics(CFG, dt_s=0.01)
        with ph.damping(native=native) as handles:
            assert len(handles) == 2 and handles[0].K != handles[1].K
            assert len(damping.registered_models()) == 2  # one entry per hinge
            ph.step(200)
        states.append(ph.state_vector())
        assert damping.registered_models() == []
        assert ph.energy_dissipated > 0.0
    np.testing.assert_array_equal(states[0], states[1])
    # Undamped, the energy states stay 0 and the slugs keep more energy.
    ph = make_physics(CFG, dt_s=0.01)
    ph.step(200)
    assert ph.energy_dissipated == 0.0


def test_refusals_are_one_line():
    with pytest.raises(MujocoEngineError, match="ball joint only"):
        RingsPhysics(CFG, joint="free")
    with pytest.raises(MujocoEngineError, match="ball joint only"):
        mujoco_c.simulate(CFG, "free", t_end_s=1.0)
    # A ring through the kick motor at the centre cuts it (geometry mode).
    inside = CFG.replace(dampers=(RingDamper(ring_radius_m=0.2, tube_diameter_m=0.02),))
    with pytest.raises(geometry.GeometryError, match=r"ring damper 0 .* cuts part") as exc:
        mb.build_spec(inside, inertia="geometry")
    assert "\n" not in str(exc.value)

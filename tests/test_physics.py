"""The MuJoCo wrapper on a committed MJCF file, and the run loop's stop on a failed run."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from amaps_mj.engines.mujoco_c import check_chunk, run_loop, warning_counts
from amaps_mj.physics import AmapsPhysics
from analytic.config import case_config
from analytic.errors import AmapsError

ROOT = Path(__file__).resolve().parents[1]
CFG = case_config("K")


@pytest.mark.parametrize("joint", ["ball", "free"])
def test_a_committed_mjcf_file_steps_as_the_built_model(joint, no_callback_leak):
    """mjcf/amaps_case_K_<joint>.xml (no energy state in the file) wrapped by from_xml_path
    takes the same steps as the model built in memory. The file writes every number with
    its full repr, so the compiled models are equal and so are the states, bit for bit."""
    built = AmapsPhysics(CFG, joint=joint, dt_s=0.005)
    wrapped = AmapsPhysics.from_xml_path(ROOT / "mjcf" / f"amaps_case_K_{joint}.xml", CFG,
                                         dt_s=0.005)
    assert wrapped.joint == joint and wrapped.has_slug and not wrapped.has_rotor
    np.testing.assert_array_equal(wrapped.mass.params, built.mass.params)
    for ph in (built, wrapped):
        with ph.damping():
            ph.step(200)
    for name in ("qpos", "qvel", "act"):
        np.testing.assert_array_equal(getattr(wrapped.data, name), getattr(built.data, name))
    assert built.energy_dissipated > 0.0  # the damping ran: the comparison means something


def test_a_file_that_is_not_an_amaps_model_is_refused(tmp_path):
    bad = tmp_path / "other.xml"
    bad.write_text("<mujoco><worldbody><body><freejoint/><geom size='1'/></body>"
                   "</worldbody></mujoco>", encoding="utf-8")
    with pytest.raises(AmapsError, match="not an AMAPS model"):
        AmapsPhysics.from_xml_path(bad, CFG)
    with pytest.raises(AmapsError, match="no MJCF file"):
        AmapsPhysics.from_xml_path(tmp_path / "missing.xml", CFG)


def test_a_step_that_blows_up_stops_with_one_error(monkeypatch, tmp_path, no_callback_leak):
    """Euler at Omega dt = 3.4 rad (340 times the limit, set behind the rule's back)
    diverges; MuJoCo then resets the state and carries on. The loop stops instead, with
    the interval it happened in, and no non-finite or restarted sample reaches on_chunk."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes MUJOCO_LOG.TXT into the working directory
    ph = AmapsPhysics(CFG, integrator="Euler")
    ph.model.opt.timestep = 2.0
    seen = []
    with ph.damping(), pytest.raises(AmapsError) as exc:
        run_loop(ph, 3000.0, 1, chunk_s=100.0, on_chunk=lambda c: seen.append(c["t_s"]))
    msg = str(exc.value)
    assert "\n" not in msg and "the MuJoCo run failed between t = " in msg
    assert "mjWARN_BADQACC" in msg and "Euler at dt = 2 s" in msg
    t_seen = np.concatenate(seen)
    assert np.all(np.diff(t_seen) > 0.0) and t_seen[-1] < 3000.0
    lo, hi = (float(x) for x in
              msg.split("between t = ")[1].split(":")[0].replace(" s", "").split(" and "))
    assert lo >= t_seen[-1] - 1e-9 and hi - lo <= 100.0 + 1e-9


def test_a_non_finite_state_stops_with_one_error(monkeypatch, tmp_path, no_callback_leak):
    """A NaN in the energy state makes the damping's control NaN: MuJoCo warns and resets
    in the first step, so no sample shows it; the warning count alone stops the run, over
    the whole first chunk."""
    monkeypatch.chdir(tmp_path)
    ph = AmapsPhysics(CFG, integrator="RK4")
    ph.data.act[:] = np.nan
    with ph.damping(), pytest.raises(AmapsError, match=r"between t = 0 s and 49\.99"):
        run_loop(ph, 100.0, 10, chunk_s=50.0)


def test_non_finite_rows_without_a_warning_are_caught():
    """The finiteness check on its own (a NaN MuJoCo does not look at, here set by hand in
    captured rows): the error names the interval before the first bad sample."""
    ph = AmapsPhysics(CFG, integrator="RK4", dt_s=0.005)
    t = 0.005 * np.arange(1, 5)
    rows = np.tile(ph.state_vector(), (4, 1))
    rows[:, 0] = t
    check_chunk(ph, warning_counts(ph.data), t, rows, 0.0)  # all fine: no error
    rows[2, -1] = np.inf
    with pytest.raises(AmapsError, match=r"between t = 0.01 s and 0.015 s: the state became "
                                         r"non-finite"):
        check_chunk(ph, warning_counts(ph.data), t, rows, 0.0)


def test_the_vectorized_momentum_and_energy_invert_the_models_rates(rng):
    """analytic.discrete_model.pivot_momentum_energy (what the MuJoCo side computes its h
    and T with) is the inverse of the right-hand side's rates: from random full-model
    states, rates by body_rates, back to h = y[0:3] and T = kinetic_energy(y). Tolerance:
    a 2x2 solve and its product, inertia ratios below 10, so a few ulps of |h| and T."""
    from analytic import discrete_model as dm

    p = dm.params_vector(CFG, "full")
    ys = np.array([dm.initial_state(CFG, "full") for _ in range(50)])
    ys[:, 0:3] = rng.normal(size=(50, 3)) * CFG.h_mag
    ys[:, dm.IDX_ALPHA] = rng.uniform(-np.pi, np.pi, 50)
    ys[:, dm.IDX_P] = rng.normal(size=50) * CFG.slug_Iz_kg_m2 * CFG.spin_rate_rad_s
    rates = [dm.body_rates(y, p) for y in ys]
    w = np.array([r[0] for r in rates])
    adot = np.array([r[1] for r in rates])
    h, t = dm.pivot_momentum_energy(p, w, ys[:, dm.IDX_ALPHA], adot)
    scale = np.linalg.norm(ys[:, 0:3], axis=1)[:, None]
    np.testing.assert_allclose(h / scale, ys[:, 0:3] / scale, rtol=0, atol=1e-13)
    np.testing.assert_allclose(t, [dm.kinetic_energy(y, p) for y in ys], rtol=1e-13)
    ix, iy, iz, pxy = dm.slug_terms_array(ys[:, dm.IDX_ALPHA], p)
    ref = CFG.slug_moments(ys[:, dm.IDX_ALPHA])
    for a, b in zip((ix, iy, iz, pxy), ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * CFG.slug_Iz_kg_m2)

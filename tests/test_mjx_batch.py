"""MJX batches (amaps_mj.engines.mjx_batch): N initial states stepped together by
jax.vmap, each run as its single MJX run (amaps_mj.engines.mjx.simulate) would be.

The reference is the single MJX run of each configuration (its own compiled step, no
vmap), chunk by chunk as on_chunk sees it. Skipped when mujoco-mjx or jax is missing
(`make test-mjx` installs them). One compile of the batched step (width 2, RK4, the ball
model) serves every test here; runs are 30 s of case K.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("jax", reason="the mjx extra is not installed (pip install '.[mjx]')")
pytest.importorskip("mujoco.mjx", reason="the mjx extra is not installed "
                    "(pip install '.[mjx]')")

from batch_harness import assert_batch_equals_singles, batch_chunks, single_chunks

from amaps_mj.engines import get_engine, mjx_batch
from amaps_mj.engines.base import batch_path
from analytic.config import case_config
from analytic.errors import AmapsError

CFG = case_config("K")
# Three initial states (nutation angle, its direction, slug angle): their steps differ
# (the step rule gives each initial energy its own step), so the batch's per-slot step
# is exercised too.
CFGS = [CFG.replace(theta0_rad=math.radians(th), tilt_direction_rad=tilt, alpha0_rad=a)
        for th, tilt, a in ((85.0, 0.3, 0.0), (88.0, 2.0, 1.0), (82.0, 4.0, 3.0))]
RUN = {"t_end_s": 30.0, "sample_dt_s": 0.5, "chunk_s": 7.5}
"""60 samples of 0.5 s in chunks of 15: the blocks of 16 samples cut across chunks."""
WIDTH = 2
"""Fewer slots than runs: the third run takes the slot of the first to end."""
def stop_run_1_at_chunk_3(i: int, n_seen: int) -> bool:
    """The on_chunk decision of the test: run 1 ends after its 3rd call, the others run
    to the end (as a sweep's run ends when its sense is decided)."""
    return i == 1 and n_seen == 3


@pytest.fixture(scope="module")
def singles():
    from amaps_mj.engines import mjx

    return single_chunks(mjx.simulate, CFGS, RUN, stop_run_1_at_chunk_3)


@pytest.fixture(scope="module")
def batch():
    return batch_chunks(mjx_batch.run_batch, CFGS, RUN, stop_run_1_at_chunk_3, WIDTH)


def test_a_batch_of_three_equals_three_single_runs(singles, batch):
    # The same samples (times exact: both count steps), the same chunks, the same stop,
    # and states equal to float64 rounding: the vmapped step is the single step's
    # arithmetic, but XLA may order batched sums differently, so not bitwise. About
    # 5100 RK4 steps: measured 5e-15 relative; 1e-13 leaves a few ulp per 100 steps,
    # far below any difference of a wrong step, stage or friction (>1e-6 over 30 s).
    seen, ended, res = batch
    assert res.width == WIDTH
    assert sorted(ended) == [0, 1, 2] and ended[0] == 1  # run 1 stopped first

    def to_rounding(got, want, msg):
        scale = max(1.0, float(np.max(np.abs(want))))
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13 * scale, err_msg=msg)

    assert_batch_equals_singles(singles, seen, res, to_rounding, stopped=1)
    assert len(seen[1]) == 3 and res.runs[1]["t_end_s"] < RUN["t_end_s"]


def batch_block():
    """The jitted batched step of the ball model with RK4 (cached per process)."""
    from amaps_mj import damping
    from amaps_mj.physics import AmapsPhysics

    ph = AmapsPhysics(CFG)
    ctrl = int(ph.model.actuator(damping.ENERGY_ACTUATOR).id)
    return mjx_batch._batch_fns("RK4", int(ph.layout.alpha_dot), ctrl, "blasius")[0]


def test_the_batch_is_compiled_once_for_its_width(batch):
    # Three runs with two different steps through two slots, refilled once: one compile.
    _seen, _ended, res = batch
    assert batch_block()._cache_size() == 1
    assert res.compile_s > 0.0 and res.steps == sum(r["steps"] for r in res.runs)


def test_a_batch_of_different_models_is_refused_in_one_line():
    # Checked before any compile or step: the spin rate builds the model's state and step.
    with pytest.raises(AmapsError, match=r"configuration 1 differs .* in spin_rate_rad_s"):
        mjx_batch.run_batch([CFG, CFG.replace(spin_rate_rad_s=CFG.spin_rate_rad_s * 1.1)],
                            t_end_s=1.0)
    with pytest.raises(AmapsError, match="batch width must be a positive integer"):
        mjx_batch.run_batch([CFG], t_end_s=1.0, width=0)


def test_the_mjx_engine_offers_the_batch_path():
    assert batch_path(get_engine("mjx")) is not None
    assert batch_path(object()) is None  # an engine without run_batch


# ----------------------------------------------------------------- the sweep path
SWEEP = ["--case", "K", "--n", "4", "--vary", "theta0=5:15,tilt-direction",
         "--cap-minutes", "1", "--decide-cycles", "1", "--seed", "3"]
"""Four runs that decide within a minute of motion (small nutation angle, one cycle),
both senses among them."""


def test_an_mjx_sweep_runs_as_batches_with_the_single_runs_records(capsys, tmp_path):
    import json

    from amaps_mj import ambiguity as amb
    from amaps_mj.cli import main

    out = tmp_path / "sweep"
    assert main(["ambiguity", "--engine", "mjx", *SWEEP, "--batch-width", str(WIDTH),
                 "--no-progress", "--json", "--out", str(out)]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["workers"] == f"mjx batches of {WIDTH}" and res["n"] == 4
    got = {r["i"]: r for r in map(json.loads, open(res["results_file"]))}
    spec = amb.SweepSpec(cfg=case_config("K"), engine="mjx",
                         vary=amb.parse_vary("theta0=5:15,tilt-direction"), seed=3,
                         cap_s=60.0, decide_cycles=1)
    assert spec.key() == res["key"]
    senses = set()
    for i in range(4):
        want = amb.run_one(spec, i)  # the single MJX run of the pool path
        assert got[i].keys() == want.keys()
        # Sample times are exact step counts and the states agree to rounding (the test
        # above), so the decision falls on the same sample; the interpolated crossing
        # time inherits the states' rounding (1e-13 of hy over a sample of 0.8 s).
        for k in ("i", "params", "sense", "t_decided_s", "t_run_s", "hz_recrossings"):
            assert got[i][k] == want[k], (i, k)
        assert got[i]["t_sep_s"] == pytest.approx(want["t_sep_s"], abs=1e-9)
        senses.add(want["sense"])
    assert senses == {"+z", "-z"}  # both outcomes occur: the comparison can tell them apart
    assert batch_block()._cache_size() == 1  # the sweep reused the batch's compile

"""Warp batches (amaps_mj.engines.warp_batch): N initial states in the worlds of one
MuJoCo Warp data, each run as its single Warp run (amaps_mj.engines.warp.simulate) would
be.

References: the single Warp run of each configuration (one world), chunk by chunk as
on_chunk sees it, and the C engine (float64, the native Blasius callback) for each
world's dissipated energy. Skipped when mujoco-warp or warp-lang is not installed (`make
test-warp` installs them). A CPU step costs about 5 ms, so the runs are 3.3 s of case K
(about 570 steps).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("warp", reason="the warp extra is not installed (pip install '.[warp]')")
pytest.importorskip("mujoco_warp", reason="the warp extra is not installed "
                    "(pip install '.[warp]')")

from batch_harness import assert_batch_equals_singles, batch_chunks, single_chunks

from amaps_mj.engines import get_engine, mujoco_c, warp, warp_batch
from amaps_mj.engines.base import batch_path
from analytic.config import case_config
from analytic.errors import AmapsError

CFG = case_config("K")
EPS32 = float(np.finfo(np.float32).eps)  # 1.19e-7
# Three initial states (nutation angle, its direction, slug angle). The step rule gives
# runs 0 and 2 a dt of 5.714 ms (35 steps per sample of 0.2 s) and run 1 5.882 ms (34):
# in the batch's two worlds runs 0 and 1 take different steps per sample, so one world
# stands still while the other takes its last step of each sample; run 0's last sample
# is 18 steps (3.3 s is not a whole number of samples) while run 2 takes 35.
CFGS = [CFG.replace(theta0_rad=math.radians(th), tilt_direction_rad=tilt, alpha0_rad=a)
        for th, tilt, a in ((85.0, 0.3, 0.0), (82.0, 4.0, 3.0), (88.0, 2.0, 1.0))]
RUN = {"t_end_s": 3.3, "sample_dt_s": 0.2, "chunk_s": 1.0}
"""17 samples (the last short) in chunks of 5: the blocks of 16 samples cut across chunks,
and a run spans two blocks."""
WIDTH = 2
"""Fewer worlds than runs: run 2 takes the world of run 1 (ended by on_chunk in the first
block) while run 0 is halfway."""
def stop_run_1_at_chunk_2(i: int, n_seen: int) -> bool:
    """The on_chunk decision of the test: run 1 ends after its 2nd call (t = 0, then one
    chunk), the others run to the end (as a sweep's run ends at its decision)."""
    return i == 1 and n_seen == 2


@pytest.fixture(scope="module")
def singles():
    return single_chunks(warp.simulate, CFGS, RUN, stop_run_1_at_chunk_2)


@pytest.fixture(scope="module")
def batch():
    return batch_chunks(warp_batch.run_batch, CFGS, RUN, stop_run_1_at_chunk_2, WIDTH)


def test_a_batch_of_three_equals_three_single_runs_bitwise(singles, batch):
    # Bitwise, not to a tolerance: every MuJoCo Warp kernel and the Blasius kernel work
    # world by world (no sum across worlds), so a world's float32 arithmetic is its
    # single run's, step for step, provided it takes exactly its single run's steps at its
    # own dt; a world taking one step too many or too few, or another world's dt or slug
    # rate, differs by ~1e-3 here.
    seen, ended, res = batch
    assert res.width == WIDTH
    assert ended == [1, 0, 2]  # run 1 stopped first; run 2 took its world
    assert singles[0][1].dt_s == singles[2][1].dt_s != singles[1][1].dt_s
    assert_batch_equals_singles(
        singles, seen, res,
        lambda got, want, msg: np.testing.assert_array_equal(got, want, err_msg=msg),
        stopped=1)
    assert len(seen[1]) == 2 and res.runs[1]["t_end_s"] < RUN["t_end_s"]
    assert res.steps == sum(r["steps"] for r in res.runs)


def test_each_world_dissipates_its_own_energy(batch):
    # The passive kernel runs one thread per world: world w's P = K|a'_w|^(11/4) goes
    # into world w's energy actuator. Against the C engine's run of the same
    # configuration at the same step (float64, the native callback): the energy lost
    # agrees to N eps32 relative, the float32 rounding of the state and of E over N
    # steps (as tests/test_warp_engine.py; measured 6e-7 to 2.5e-6 against a bound of
    # 6.8e-5). Runs 0 and 2 lose 0.95 and 0.49 J, far apart beyond that bound, so P
    # written into another world fails.
    seen, _ended, res = batch
    lost = []
    for i, c in enumerate(CFGS):
        r = res.runs[i]
        ref = mujoco_c.simulate(c, "full", dt_s=r["dt_s"], t_end_s=r["t_end_s"],
                                sample_dt_s=RUN["sample_dt_s"]).columns["e_diss_J"][-1]
        e = float(seen[i][-1]["e_diss_J"][-1])
        assert ref > 1e-3  # the slug does dissipate
        assert abs(e - ref) <= r["steps"] * EPS32 * ref, i
        lost.append((e, r["steps"] * EPS32 * ref))
    (e0, b0), _, (e2, b2) = lost  # runs 0 and 2: same length and step, other states
    assert abs(e0 - e2) > 10 * (b0 + b2)


def test_a_mixed_batch_is_refused_in_one_line():
    # Checked before any model is put on the device or any step: the spin rate builds
    # the model's state and step.
    engine = get_engine("warp")
    with pytest.raises(AmapsError, match=r"a Warp batch runs one model .* configuration 1 "
                                         r"differs .* in spin_rate_rad_s"):
        engine.run_batch([CFG, CFG.replace(spin_rate_rad_s=CFG.spin_rate_rad_s * 1.1)],
                         "full", t_end_s=1.0)
    with pytest.raises(AmapsError, match="batch width must be a positive integer"):
        warp_batch.run_batch([CFG], t_end_s=1.0, width=0)
    with pytest.raises(AmapsError, match="implicit is not offered by the warp engine"):
        engine.run_batch([CFG], "full", t_end_s=1.0, integrator="implicit")
    assert batch_path(engine) is not None


def test_a_warp_sweep_runs_as_batches_with_the_single_runs_records(capsys, tmp_path):
    # Two runs capped at 3 s of motion (undecided): the sweep takes the batch path, and
    # each record is the pool path's single Warp run's (the states are bitwise the
    # single run's: the test above).
    import json

    from amaps_mj import ambiguity as amb
    from amaps_mj.cli import main

    args = ["--case", "K", "--n", "2", "--vary", "theta0=5:15,tilt-direction",
            "--cap-minutes", "0.05", "--decide-cycles", "1", "--seed", "3"]
    assert main(["ambiguity", "--engine", "warp", *args, "--no-progress", "--json",
                 "--out", str(tmp_path / "sweep")]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["workers"] == "warp batches of 2" and res["n"] == 2
    got = {r["i"]: r for r in map(json.loads, open(res["results_file"]))}
    spec = amb.SweepSpec(cfg=case_config("K"), engine="warp",
                         vary=amb.parse_vary("theta0=5:15,tilt-direction"), seed=3,
                         cap_s=3.0, decide_cycles=1)
    assert spec.key() == res["key"]
    for i in range(2):
        want = amb.run_one(spec, i)
        assert got[i].keys() == want.keys()
        for k in ("i", "params", "sense", "t_sep_s", "t_decided_s", "t_run_s",
                  "hz_recrossings"):
            assert got[i][k] == want[k], (i, k)

"""MujocoSideStream against mujoco_side_summary on the whole columns of real MuJoCo runs."""

import pytest

from amaps_mj import mujoco_engine as me
from amaps_mj.mujoco_side_stream import MujocoSideStream
from analytic.config import case_config
from analytic.streaming import StreamingSummary

COLUMN_KEYS = {"mj_h_vs_formula_max_rel", "mj_h_drift_rel", "mj_T_vs_formula_max_rel",
               "mj_energy_balance_rel", "com_excursion_max_m", "bus_translation_max_m",
               "bus_offset_max_m"}


@pytest.mark.parametrize(("model", "seconds"), [("full", 150.0), ("free", 60.0)])
def test_stream_equals_the_whole_run_summary(model, seconds):
    cfg = case_config("K")
    blocks = []
    run = me.simulate(cfg, model=model, t_end_s=seconds, chunk_s=25.0,
                      on_chunk=lambda c: blocks.append(c) and False)
    assert len(blocks) > 3  # t = 0, then several chunks
    ref = run.extra_summary
    stream = MujocoSideStream({})
    summary = StreamingSummary(run.cfg.energy_final_J)
    for c in blocks:
        stream.update(c)
        summary.update(c)
    got = stream.result()
    want = {k: v for k, v in ref.items() if k in COLUMN_KEYS}
    assert want and got == want  # maxima of the same numbers: equal bit for bit
    # The run summary streams too (the engines share the column keys).
    s_ref, s_got = run.summary(), summary.result()
    assert {k: s_got[k] for k in s_ref if k != "blasius_band_time_s"} == \
        {k: s_ref[k] for k in s_ref if k != "blasius_band_time_s"}

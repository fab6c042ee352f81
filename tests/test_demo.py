"""``amaps-mj demo``: a smoke test of the whole command (1 min of motion instead of the
default 30 min: about 4 s; the command is the same code at any length)."""

import numpy as np

from amaps_mj.cli import main
from amaps_mj.output import read_series


def test_demo_writes_the_three_runs_and_the_recording(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may land in the working directory either
    out = tmp_path / "demo"
    assert main(["demo", "--case", "K", "--minutes", "1", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    for run in ("analytic/paper", "analytic/full", "mujoco/full"):
        assert run in text
    assert f"Rerun recording: {out / 'mujoco_full_K.rrd'}" in text
    assert sorted(p.name for p in out.iterdir()) == [
        "analytic_full_K.parquet", "analytic_paper_K.parquet", "mujoco_full_K.parquet",
        "mujoco_full_K.rrd"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo"]
    assert (out / "mujoco_full_K.rrd").read_bytes()[:4] == b"RRF2"  # Rerun's file magic
    an, mj = (read_series(out / f"{e}_full_K.parquet") for e in ("analytic", "mujoco"))
    # Both engines sample the same times, the last at the requested end.
    np.testing.assert_array_equal(mj["t_s"], an["t_s"])
    assert an["t_s"][-1] == 60.0
    # The same model on both engines: the energy at the end agrees to 1e-9 of T0 (MuJoCo's
    # RK4 at its default step errs by ~1e-12 T0 in 600 s, the reference by ~1e-10 T0:
    # docs/model.md §12.3; 1e-9 leaves a margin for a shorter, noisier window).
    assert abs(mj["T_J"][-1] - an["T_J"][-1]) < 1e-9 * an["T_J"][0]
    # The comparison line states the reference's own error, below the digits it prints.
    assert "its own error bound (a run at rtol 1e-15)" in text
    assert "(below the digits shown)" in text
    # Energy only decreases (1e-9 T0: far above the integration noise at rtol 1e-14).
    assert np.all(np.diff(an["T_J"]) <= 1e-9 * an["T_J"][0])

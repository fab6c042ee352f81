"""``amaps-mj demo``: a smoke test of the whole command (1 min of motion instead of the
default 30 min: about 4 s; the command is the same code at any length)."""

import math

import numpy as np
import pytest

from amaps_mj.cli import main
from amaps_mj.commands.demo import demo_runs
from amaps_mj.engines import available_engines, registry
from amaps_mj.output import read_series


def test_demo_runs_each_engines_full_model_or_its_first():
    runs = demo_runs(registry.values())
    assert runs[:2] == [("analytic", "paper"), ("analytic", "full")]
    assert [e for e, _ in runs[1:]] == list(registry)  # every engine, in registry order
    assert all(m in registry[e].models for e, m in runs) and ("mujoco", "full") in runs


def test_demo_writes_the_three_runs_and_the_recording(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # nothing may land in the working directory either
    out = tmp_path / "demo"
    assert main(["demo", "--case", "K", "--minutes", "1", "--out", str(out)]) == 0
    cap = capsys.readouterr()
    text = cap.out
    for run in ("analytic/paper", "analytic/full", "mujoco/full"):
        assert run in text
    assert f"Rerun recording of mujoco/full: {out / 'mujoco_full_K.rrd'}" in text
    # The table has a row per run of every installed engine; the engines it leaves out
    # (not installed) are said on stderr; stdout is the result.
    ran = demo_runs(registry[n] for n in available_engines())
    assert f"{len(ran)} runs ({', '.join(available_engines())} installed)" in text
    for name in set(registry) - set(available_engines()):
        assert f"the {name} engine is not installed, not run" in cap.err
    assert "not installed" not in text
    rows = {ln.split()[0]: ln.split() for ln in text.splitlines()
            if ln.startswith("  ") and ln.split()[0] in {f"{e}/{m}" for e, m in ran}}
    assert sorted(rows) == sorted(f"{e}/{m}" for e, m in ran)
    # The nutation column is the last cycle mean of nu, recomputed here from the file:
    # theta's last two local minima bound the cycle, nu = theta or 180 deg - theta by the
    # side of hz at the end (the sense is undecided after 1 min), trapezoidal mean.
    header = next(ln for ln in text.splitlines() if "engine/model" in ln)
    assert "nu mean" in header and "nu end" not in header
    for run, cells in rows.items():
        s = read_series(out / f"{run.replace('/', '_')}_K.parquet")
        t, th = s["t_s"], s["theta_rad"]
        mins = np.flatnonzero((th[1:-1] < th[:-2]) & (th[1:-1] <= th[2:])) + 1
        i0, i1 = mins[-2], mins[-1]
        nu = th if s["hz_kg_m2_s"][-1] > 0 else math.pi - th
        seg, ts = nu[i0:i1 + 1], t[i0:i1 + 1]
        mean = np.sum(0.5 * (seg[1:] + seg[:-1]) * np.diff(ts)) / (ts[-1] - ts[0])
        shown = float(cells[3].rstrip("°"))
        assert shown == pytest.approx(math.degrees(mean), abs=0.005 + 1e-9), run  # 2 decimals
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


def test_a_second_demo_into_one_folder_needs_force(capsys, tmp_path, monkeypatch):
    """Before, a second demo replaced the first one's files saying "(--force)" though the
    demo had no such option. Now it is refused before any run (the files untouched), and
    --force replaces them, saying so."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "demo"
    args = ["demo", "--case", "K", "--minutes", "0.2", "--out", str(out)]
    assert main(args) == 0
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    capsys.readouterr()
    assert main(args) == 2
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and "exists; give --force to replace it" in err[0]
    assert "analytic/paper" not in cap.out  # no run
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir()} == before
    assert main([*args, "--force"]) == 0
    cap = capsys.readouterr()
    assert "replacing the existing file" in cap.out + cap.err
    assert sorted(p.name for p in out.iterdir()) == sorted(before)  # nothing else left

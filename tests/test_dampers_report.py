"""The dampers study report on a short run of two configurations (no MuJoCo, sweeps of
two runs): it renders
from its JSON, every number traced by key (tests/report_trace.py), and its extrapolation
and principal-axis helpers are right on constructed inputs."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import report_trace as rt

from amaps_mj.reports import common
from amaps_mj.reports import dampers as dr

ROOT = Path(__file__).resolve().parents[1]

LABELS = {"0", "1", "2", "5", "10", "95", "1e-12", "1e-13", "1e-14", "1e-6", "1e5", "2000"}
"""Numbers the render prints as fixed text: damper indices (0, 1), the nu thresholds and
the slug model's validity limits (10, 1, 5 deg) in headers and prose, the tolerances named
in a sentence, the Blasius band's ends in headers (2000, 1e5)."""


def test_short_study_renders_with_every_number_traced(tmp_path):
    folder = tmp_path / "configs"
    folder.mkdir()
    for name in ("axial", "equal_mass_split"):
        shutil.copy(ROOT / "configs" / "dampers" / f"{name}.toml", folder)
    res = dr.compute(quick=True, workers=1, progress=False, directory=folder,
                     settings={"t_end_h": 0.35, "mujoco": False, "sweep_n": 2})
    files = dr.write_report(res, tmp_path / "out")
    loaded = json.loads(files["json"].read_text(encoding="utf-8"))
    assert dr.render(loaded) == files["markdown"].read_text(encoding="utf-8")
    _, untraced, problems = rt.check_trace(dr.render, loaded, [dr, common])
    assert problems == []
    assert {t.text for t in untraced} <= LABELS, [t for t in untraced if t.text not in LABELS]
    runs = loaded["runs"]
    assert set(runs) == {f"{kind}/{name}" for kind in ("analytic", "twin", "sweep")
                         for name in ("axial", "equal_mass_split")}
    assert runs["sweep/axial"]["n"] == 2
    # The split ring reaches 10 deg within the run (0.32 h in the full study), the axial
    # ring does not (24 h at 24 deg): the ranking puts the split first.
    assert loaded["derived"]["ranking"][0]["name"] == "equal_mass_split"
    split = runs["analytic/equal_mass_split"]
    assert split["n_dampers"] == 2 and split["t_nu10_h"] is not None
    shares = [d["dissipated_share_pct"] for d in split["dampers"]]
    assert math.isclose(sum(shares), 100.0, rel_tol=1e-12)
    assert files["figures"][0].read_bytes()[:4] == b"\x89PNG"


def test_extrapolation_of_an_exponential_decay_and_the_floors():
    t = np.linspace(0.0, 24.0, 400)
    nu = 30.0 * np.exp(-t / 20.0)  # 10 deg at 20 ln 3 = 21.97 h
    ex = dr.extrapolate(t[t < 12.0], nu[t < 12.0], 10.0, 0.0)
    assert math.isclose(ex["t_h"], 20.0 * math.log(3.0), rel_tol=1e-9)
    assert math.isclose(ex["lo_h"], ex["t_h"], rel_tol=1e-9)
    assert dr.extrapolate(t, nu, 1.0, 2.0)["t_h"] is None  # a floor above the threshold
    assert dr.extrapolate(t, 30.0 + 0.01 * t, 10.0, 0.0)["t_h"] is None  # rising


def test_principal_offset_of_a_tilted_inertia():
    a = math.radians(3.0)
    rot = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0],
                    [-math.sin(a), 0.0, math.cos(a)]])
    j = rot @ np.diag([2.0, 1.0, 3.0]) @ rot.T
    assert math.isclose(dr.principal_offset_deg(j), 3.0, rel_tol=1e-9)


def test_committed_report_is_its_json_rendered_with_every_number_traced():
    """reports/dampers/README.md is what render gives for its results.json, and its numbers
    are traced by key (a change of render without regenerating the report fails here)."""
    folder = ROOT / "reports" / "dampers"
    res = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    assert dr.render(res) == (folder / "README.md").read_text(encoding="utf-8")
    _, untraced, problems = rt.check_trace(dr.render, res, [dr, common])
    assert problems == []
    assert {t.text for t in untraced} <= LABELS, [t for t in untraced if t.text not in LABELS]
    assert res["mode"] == "full" and res["settings"]["t_end_h"] == 24.0


def test_quick_command_runs_end_to_end(tmp_path):
    """``amaps-mj dampers --quick``: every configuration, 2 h analytic, MuJoCo over the
    first 300 s; the files whole, the Markdown its JSON rendered with every number traced,
    and MuJoCo's window stated (it ends before every first crossing, so no MuJoCo crossing
    is claimed)."""
    from amaps_mj.cli import main

    out = tmp_path / "dampers"
    assert main(["dampers", "--quick", "--out", str(out), "--no-progress"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["README.md", "nu_mean.png",
                                                      "results.json"]
    res = json.loads((out / "results.json").read_text(encoding="utf-8"))
    md = (out / "README.md").read_text(encoding="utf-8")
    assert res["mode"] == "quick" and dr.render(res) == md
    assert rt.whole_png(out / "nu_mean.png")
    _, untraced, problems = rt.check_trace(dr.render, res, [dr, common])
    assert problems == []
    assert {t.text for t in untraced} <= LABELS, [t for t in untraced if t.text not in LABELS]
    names = [n for n, _ in dr.study_configs()]
    window = res["settings"]["mujoco_window_s"]
    for n in names:
        mj = res["runs"][f"mujoco/{n}"]
        assert mj["t_end_s"] == window and mj["t_sep_h"] is None
        assert res["runs"][f"analytic/{n}"]["t_sep_h"] * 3600.0 > window  # before crossing
    assert md.count(f"none in {common.fmt(window, 4)} s") == len(names)
    assert "its first 300 s, before every first crossing" in md

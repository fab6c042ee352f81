"""The committed mjcf/ files: fresh, loadable alone, documented, and exact in their numbers."""

from pathlib import Path

import mujoco
import numpy as np
import pytest

from amaps_mj import model_builder as mb
from amaps_mj.cli import main
from analytic import paper
from analytic.config import case_config

MJCF_DIR = Path(__file__).resolve().parents[1] / "mjcf"


def model_arrays(m) -> dict[str, np.ndarray]:
    """Every array of a compiled MjModel, by attribute name."""
    out = {}
    for name in dir(m):
        if name.startswith("_"):
            continue
        value = getattr(m, name, None)
        if isinstance(value, np.ndarray):
            out[name] = value
    return out


@pytest.fixture(scope="module")
def fresh():
    return mb.mjcf_files()


def test_committed_files_equal_fresh_generation(fresh):
    expected = {f"amaps_case_{c}_{j}.xml" for c in paper.CASES for j in mb.JOINTS}
    expected |= {f"amaps_geometry_{j}.xml" for j in mb.JOINTS}
    assert set(fresh) == expected and len(expected) == 24
    committed = {p.name for p in MJCF_DIR.glob("amaps_*.xml")}
    assert committed == expected, ("mjcf/ is out of date: run `amaps-mj mjcf --force` and "
                                   "commit mjcf/")
    stale = [n for n in sorted(expected)
             if (MJCF_DIR / n).read_text(encoding="utf-8") != fresh[n]]
    assert not stale, (f"mjcf/ differs from a fresh generation in {stale}: run "
                       "`amaps-mj mjcf --force`")


def test_every_file_loads_alone_and_keeps_its_numbers():
    for path in sorted(MJCF_DIR.glob("amaps_*.xml")):
        m = mujoco.MjModel.from_xml_path(str(path))
        name = path.stem
        if name.startswith("amaps_geometry_"):
            cfg, inertia = case_config(mb.GEOMETRY_MODEL_CASE), "geometry"
        else:
            cfg, inertia = case_config(name.split("_")[2]), "paper"
        joint = name.rsplit("_", 1)[1]
        spec = mb.build_spec(cfg, joint=joint, inertia=inertia)
        spec.modelname = name  # as mjcf_files names it (the names table holds it)
        ref = spec.compile()
        # The file's numbers are exact: the model it loads equals the in-memory one in
        # every array (masses, inertias, frames, options, meshes, bounding boxes), bitwise.
        ours, theirs = model_arrays(m), model_arrays(ref)
        assert set(ours) == set(theirs) and len(ours) > 100
        differ = [k for k in sorted(ours) if not np.array_equal(ours[k], theirs[k],
                                                                equal_nan=True)]
        assert not differ, f"{path.name}: {differ}"
        slug = m.body(mb.SLUG_BODY).id
        assert m.body_mass[slug] == cfg.slug_mass_kg
        if inertia == "paper":
            assert list(m.body_inertia[1]) == [cfg.B_kg_m2, cfg.C_kg_m2, cfg.A_kg_m2]
        assert mb.state_layout(m).joint == joint


def test_header_comment_block():
    for path in sorted(MJCF_DIR.glob("amaps_*.xml")):
        text = path.read_text(encoding="utf-8")
        assert text.startswith("<!--\n")
        head = text[: text.index("-->")]
        for phrase in ("AMAPS testbed model", "Units: SI", "Blasius", "UNDAMPED",
                       "passive-force", "callback", "hinge angle IS alpha"):
            assert phrase in head, f"{path.name}: header lacks {phrase!r}"
        if "_case_" in path.name:
            assert f"case {path.stem.split('_')[2]} " in head


def test_cli_writes_then_reports_unchanged(tmp_path, capsys):
    out = tmp_path / "models"
    assert main(["mjcf", "--out", str(out)]) == 0
    first = capsys.readouterr().out
    assert len(list(out.glob("amaps_*.xml"))) == 24
    assert "wrote 24 of 24" in first and str(out.resolve()) in first
    assert main(["mjcf", "--out", str(out)]) == 0
    assert "wrote 0 of 24" in capsys.readouterr().out
    bad = tmp_path / "a_file"
    bad.write_text("x", encoding="utf-8")
    assert main(["mjcf", "--out", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a directory" in err[0]


def test_a_changed_file_is_replaced_only_with_force(tmp_path, capsys):
    out = tmp_path / "models"
    assert main(["mjcf", "--out", str(out)]) == 0
    edited = out / "amaps_case_A_ball.xml"
    edited.write_text("<mujoco/>", encoding="utf-8")
    capsys.readouterr()
    assert main(["mjcf", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "1 file(s) differ from a fresh generation " \
        "(amaps_case_A_ball.xml); give --force" in err[0]
    assert edited.read_text(encoding="utf-8") == "<mujoco/>"
    assert main(["mjcf", "--out", str(out), "--force"]) == 0
    assert "wrote 1 of 24" in capsys.readouterr().out
    assert edited.read_text(encoding="utf-8") == mb.mjcf_files()[edited.name]


def test_a_full_disk_leaves_each_file_whole(tmp_path, monkeypatch, capsys):
    """The disk fills after 4096 bytes of the first changed file (a fake write that
    stops there with ENOSPC): one line, exit 2, the old file as it was (before, it was
    rewritten in place and left a 4096-byte fragment), no temporary file left."""
    import errno

    out = tmp_path / "models"
    assert main(["mjcf", "--out", str(out)]) == 0
    for p in out.glob("amaps_case_*.xml"):
        p.write_text("<mujoco model='old'/>", encoding="utf-8")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real = Path.write_bytes

    def full(self, data):
        real(self, data[:4096])
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", full)
    capsys.readouterr()
    assert main(["mjcf", "--out", str(out), "--force"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the disk is full" in err[0]
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before

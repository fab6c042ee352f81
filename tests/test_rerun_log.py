"""Rerun recordings: written in bulk, read back with the 0.41 reader, verified, replayed."""

from __future__ import annotations

import subprocess
import types
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rerun")

from rerun.chunk import RrdReader

from amaps_mj import rerun_log
from amaps_mj.replay import rerun_cli
from analytic.config import case_config
from analytic.integrate import integrate

T_END_S = 120.0


@pytest.fixture(scope="module")
def runs():
    cfg = case_config("K")
    return {fid: integrate(cfg, fid, t_end_s=T_END_S) for fid in ("paper", "full")}


@pytest.fixture(scope="module")
def recordings(runs, tmp_path_factory):
    out = {}
    for fid, run in runs.items():
        path = tmp_path_factory.mktemp("rrd") / f"analytic_{fid}.rrd"
        rerun_log.write_recording(run, path, {"engine": "analytic", "model": fid, "case": "K"})
        out[fid] = path
    return out


def read(path: Path) -> dict[str, list]:
    """Chunks of the recording by entity path (leading slash removed)."""
    chunks: dict[str, list] = {}
    for ch in RrdReader(path).stream():
        chunks.setdefault(ch.entity_path.lstrip("/"), []).append(ch)
    return chunks


def temporal_column(chunks, component: str):
    """(sim_time seconds, values) of one component over the temporal chunks of an entity."""
    times, values = [], []
    for ch in chunks:
        if ch.is_static:
            continue
        rb = ch.to_record_batch()
        if component not in rb.schema.names:
            continue
        times.append(rb.column("sim_time").cast("int64").to_numpy() * 1e-9)
        values += rb.column(component).to_pylist()
    order = np.argsort(np.concatenate(times), kind="stable")
    return np.concatenate(times)[order], [values[i] for i in order]


def test_entities_and_samples_roundtrip(runs, recordings):
    run = runs["full"]
    chunks = read(recordings["full"])
    for ent in rerun_log.entity_paths():
        assert ent in chunks, ent
    n = run.columns["t_s"].size
    t, quats = temporal_column(chunks["world/bus"], "Transform3D:quaternion")
    assert len(quats) == n
    np.testing.assert_allclose(t, run.columns["t_s"], atol=1e-9)
    q_xyzw = np.array([row[0] for row in quats])
    c = run.columns
    np.testing.assert_allclose(q_xyzw, np.stack([c["qx"], c["qy"], c["qz"], c["qw"]], 1),
                               rtol=0, atol=1e-7)  # Rerun stores float32 quaternions
    t, theta = temporal_column(chunks["plots/nutation/theta_deg"], "Scalars:scalars")
    assert len(theta) == n
    np.testing.assert_allclose(np.array([v[0] for v in theta]), np.degrees(c["theta_rad"]),
                               rtol=1e-14, atol=0)
    _, slug = temporal_column(chunks["world/bus/slug"], "Transform3D:quaternion")
    assert len(slug) == n


def test_versions_recorded(recordings):
    import rerun as rr

    chunks = read(recordings["full"])
    props = [e for e in chunks if e.startswith("__properties")]
    assert any(e.endswith(rerun_log.PROPERTY_NAME) for e in props), props
    prop = chunks[next(e for e in props if e.endswith(rerun_log.PROPERTY_NAME))]
    rb = prop[0].to_record_batch()
    col = next(n for n in rb.schema.names if n.endswith("rerun_sdk_version"))
    assert rb.column(col).to_pylist()[0] == [rr.__version__]
    entry = RrdReader(recordings["full"]).recordings()[0]
    assert entry.application_id == rerun_log.APP_ID


def test_rrd_verify(recordings):
    proc = subprocess.run([*rerun_cli(), "rrd", "verify", str(recordings["full"])],
                          capture_output=True, text=True, timeout=60, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]


def test_two_runs_share_timeline_and_layout(runs, recordings):
    layouts = {}
    for fid, path in recordings.items():
        chunks = read(path)
        layouts[fid] = sorted(e for e in chunks if not e.startswith("__"))
        for ch in chunks["world/bus"]:
            if not ch.is_static:
                assert ch.timeline_names == [rerun_log.TIMELINE]
        t, _ = temporal_column(chunks["world/bus"], "Transform3D:quaternion")
        np.testing.assert_allclose(t, runs[fid].columns["t_s"], atol=1e-9)
    assert layouts["paper"] == layouts["full"]


def test_mujoco_engine_recording(tmp_path):
    mj = pytest.importorskip("amaps_mj.mujoco_engine")
    run = mj.simulate(case_config("K"), model="full", integrator="RK4", dt_s=None,
                      inertia="paper", t_end_s=20.0,
                      sample_dt_s=None, on_chunk=None)
    path = rerun_log.write_recording(run, tmp_path / "mj.rrd",
                                     {"engine": "mujoco", "model": "full", "case": "K"})
    chunks = read(path)
    for ent in rerun_log.entity_paths():
        assert ent in chunks, ent
    _, quats = temporal_column(chunks["world/bus"], "Transform3D:quaternion")
    assert len(quats) == run.columns["t_s"].size


def test_quaternion_order():
    q = np.array([[0.5, 0.1, 0.2, 0.3]])
    np.testing.assert_array_equal(rerun_log.quat_wxyz_to_xyzw(q), [[0.1, 0.2, 0.3, 0.5]])
    # 90 deg about z turns x into y.
    s = np.sqrt(0.5)
    v = rerun_log.rotate_wxyz(np.array([[s, 0, 0, s]]), np.array([[1.0, 0, 0]]))
    np.testing.assert_allclose(v, [[0, 1, 0]], atol=1e-15)


def test_bad_run_is_a_user_error(tmp_path):
    from analytic.errors import AmapsError

    bad = types.SimpleNamespace(cfg=case_config("K"), columns={"t_s": np.zeros(3)})
    with pytest.raises(AmapsError, match="lacks"):
        rerun_log.write_recording(bad, tmp_path / "x.rrd")


@pytest.mark.parametrize("kind", ["missing", "text", "empty", "directory", "truncated"])
def test_replay_errors_exit_2(kind, tmp_path, recordings, capsys):
    from amaps_mj.cli import main

    path = tmp_path / "f.rrd"
    if kind == "text":
        path.write_text("not a recording\n")
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "directory":
        path.mkdir()
    elif kind == "truncated":
        path.write_bytes(recordings["full"].read_bytes()[:40])
    rc = main(["replay", str(path)])
    err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("amaps-mj: error: ")

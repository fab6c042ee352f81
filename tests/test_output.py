"""Output files: round trips, up-front checks, atomic writes under a lock, a full disk."""

import csv
import errno
import json
import os
import subprocess
import sys
import textwrap
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from amaps_mj import output
from amaps_mj.cli import main
from amaps_mj.output import (
    OutputError,
    SeriesWriter,
    prepare_outputs,
    read_metadata,
    read_series,
    safe_name,
)
from analytic.config import case_config

SIM = ["simulate", "--case", "K", "--minutes", "0.5", "--no-progress"]


def blocks(rng, n_blocks=3, n=50):
    """Blocks of columns with full-precision doubles (1/3-like values, tiny and huge)."""
    return [{"t_s": np.arange(k * n, (k + 1) * n, dtype=float) / 3.0,
             "theta_rad": rng.standard_normal(n) * 10.0 ** rng.integers(-300, 300, n)}
            for k in range(n_blocks)]


META = {"engine": "analytic", "config_toml": case_config("K").to_toml(),
        "note": "line one\nA_kg_m2 = 1.0\n# not a comment"}


def leftovers(folder):
    """Files other than the outputs: temporary files and locks (hidden names)."""
    return sorted(p.name for p in folder.rglob(".*"))


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_round_trip_columns_and_metadata_exactly(tmp_path, rng, suffix):
    path = tmp_path / f"run{suffix}"
    bs = blocks(rng)
    with SeriesWriter(path, metadata=META) as w:
        for b in bs:
            w.write(b)
        w.update_metadata({"steps": 123})
    back = read_series(path)
    assert list(back) == ["t_s", "theta_rad"]
    for k in back:  # %.17g and Parquet doubles both round-trip bitwise
        assert np.array_equal(back[k], np.concatenate([b[k] for b in bs]))
    assert read_metadata(path) == {**META, "steps": "123"}
    assert w.rows == 150
    assert leftovers(tmp_path) == []


@pytest.mark.parametrize("values", [
    np.array([1 / 3, np.nan, -np.inf, 5e-324]), np.arange(7, dtype=np.int32),
    np.arange(5, dtype=np.uint8), np.arange(10.0)[::3],
    np.array([True, False, True]), np.arange(3, dtype=np.float32)],
    ids=["f8", "i4", "u1", "strided", "bool", "f4"])
def test_arrow_columns_are_what_pa_array_makes(values):
    # The pandas-free path wraps a numeric array's buffer; pa.array is the reference
    # (NaN stays a value, not a null, as pa.array does for numpy input).
    import pyarrow as pa

    got = output._arrow_column(pa, values)
    want = pa.array(values)
    assert got.type == want.type and got.null_count == want.null_count == 0
    assert got.equals(want) or np.array_equal(got.to_numpy(), want.to_numpy(), equal_nan=True)


def test_arrow_columns_refuse_what_pa_array_refuses():
    import pyarrow as pa

    swapped = np.arange(4.0).astype(">f8")
    for make in (pa.array, lambda v: output._arrow_column(pa, v)):
        with pytest.raises(pa.ArrowNotImplementedError, match="Byte-swapped"):
            make(swapped)


def test_csv_is_plain_csv(tmp_path, rng):
    path = tmp_path / "run.csv"
    bs = blocks(rng)
    with SeriesWriter(path, metadata=META) as w:
        for b in bs:
            w.write(b)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t_s", "theta_rad"]
    data = np.array(rows[1:], dtype=float)  # every row is numbers: no metadata lines
    assert data.shape == (150, 2)
    loaded = np.loadtxt(path, delimiter=",", comments="#", skiprows=1)
    assert np.array_equal(loaded, data)
    assert json.loads(output.sidecar_path(path).read_text())["config_toml"] == \
        META["config_toml"]


def test_nothing_is_visible_until_the_file_is_complete(tmp_path, rng):
    path = tmp_path / "new" / "run.parquet"
    w = SeriesWriter(path)
    assert not path.parent.exists()  # nothing before the first block
    w.write(blocks(rng, 1)[0])
    assert not path.exists() and path.parent.is_dir()
    w.close()
    assert len(read_series(path)["t_s"]) == 50


def test_an_error_removes_the_partial_file_and_the_new_folder(tmp_path, rng):
    path = tmp_path / "a" / "b" / "run.csv"
    with pytest.raises(RuntimeError), SeriesWriter(path) as w:
        w.write(blocks(rng, 1)[0])
        raise RuntimeError("engine failed")
    assert list(tmp_path.iterdir()) == []


def test_an_interrupt_keeps_the_blocks_written(tmp_path, rng):
    path = tmp_path / "run.parquet"
    with pytest.raises(KeyboardInterrupt), SeriesWriter(path) as w:
        w.write(blocks(rng, 1)[0])
        raise KeyboardInterrupt
    assert len(read_series(path)["t_s"]) == w.rows == 50


@pytest.mark.parametrize(("setup", "paths", "force", "message"), [
    (None, {"--out": "x.txt"}, False, "must end in .parquet or .csv"),
    ("dir:d", {"--out": "d"}, False, "is a folder"),
    ("file:f", {"--out": "f/x.csv"}, False, "is not a folder"),
    ("file:x.csv", {"--out": "x.csv"}, False, "exists; give --force"),
    ("file:x.csv.meta.json", {"--out": "x.csv"}, False, "x.csv.meta.json exists"),
    (None, {"--out": "x.parquet", "--rrd": "x.parquet"}, True, "name the same file"),
    (None, {"--out": "r/x.parquet", "--rrd": "r"}, True, "to be a folder"),
])
def test_prepare_outputs_refuses_with_one_line(tmp_path, setup, paths, force, message):
    if setup:
        kind, name = setup.split(":")
        (tmp_path / name).mkdir() if kind == "dir" else (tmp_path / name).write_text("x")
    before = sorted(tmp_path.rglob("*"))
    with pytest.raises(OutputError, match=message) as exc:
        prepare_outputs({k: tmp_path / v for k, v in paths.items()}, force=force,
                        suffixes={"--out": output.SERIES_SUFFIXES})
    assert "\n" not in str(exc.value)
    assert sorted(tmp_path.rglob("*")) == before  # created nothing


def test_prepare_outputs_with_force_names_what_it_replaces(tmp_path):
    (tmp_path / "x.csv").write_text("old")
    plan = prepare_outputs({"--out": tmp_path / "x.csv", "--rrd": None}, force=True)
    assert plan.replaced == (tmp_path / "x.csv",)
    assert "x.csv" in plan.notes()[0]
    assert plan.paths == {"--out": tmp_path / "x.csv"}


@pytest.mark.parametrize(("name", "expected"), [
    ("x/../../../target/escaped", "x_.._.._.._target_escaped"),
    ("../up", "_up"), ("...", "custom"), ("K", "K"), ("-rf", "rf"), ("a b\u00e9", "a_b_"),
])
def test_safe_name(name, expected):
    assert safe_name(name) == expected


# ------------------------------------------------------------------------- the CLI
def test_existing_out_is_refused_unless_force(tmp_path, capsys):
    out = tmp_path / "k.csv"
    assert main([*SIM, "--out", str(out)]) == 0
    first = out.read_bytes()
    capsys.readouterr()
    assert main([*SIM, "--out", str(out), "--theta0", "80"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "exists; give --force" in err and str(out) in err
    assert out.read_bytes() == first
    assert main([*SIM, "--out", str(out), "--theta0", "80", "--force"]) == 0
    assert "replacing the existing file" in capsys.readouterr().err
    assert out.read_bytes() != first


@pytest.mark.parametrize("extra", [
    ["--rtol", "0"],
    ["--sample-dt", "-1"],
    ["--engine", "mujoco", "--dt", "-1"],
    ["--engine", "mujoco", "--integrator", "Verlet"],
    ["--engine", "mujoco", "--inertia", "bogus"],
])
def test_bad_options_leave_nothing(tmp_path, capsys, extra):
    out = tmp_path / "new" / "k.csv"
    assert main([*SIM, "--out", str(out), "--rrd", str(tmp_path / "r" / "k.rrd"),
                 *extra]) == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    assert list(tmp_path.iterdir()) == []


def test_rrd_problems_are_found_before_the_run(tmp_path, capsys):
    out = tmp_path / "k.parquet"
    (tmp_path / "d").mkdir()
    assert main([*SIM, "--minutes", "600", "--out", str(out), "--rrd",
                 str(tmp_path / "d")]) == 2  # 600 min would take a while: refused first
    assert "--rrd" in capsys.readouterr().err
    assert not out.exists()


def test_config_name_cannot_escape_the_output_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    cfg = tmp_path / "c.toml"
    cfg.write_text(case_config("K").to_toml().replace('name = "K"',
                                                      'name = "x/../../../target/escaped"'))
    assert main(["simulate", "--config", str(cfg), "--minutes", "0.2", "--no-progress",
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*.parquet"))
    assert [str(p) for p in written] == [res["out"]]
    assert written[0].parent.name == "out"


def test_an_edited_case_is_not_named_as_the_case(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    text = case_config("K").to_toml()
    (tmp_path / "same.toml").write_text(text)
    r = case_config("K").ring_radius_m
    edited = text.replace(f"ring_radius_m = {r!r}", f"ring_radius_m = {1.1 * r!r}")
    assert edited != text
    (tmp_path / "edited.toml").write_text(edited)
    names = []
    for f in ("same.toml", "edited.toml"):
        assert main(["simulate", "--config", f, "--minutes", "0.2", "--no-progress",
                     "--json"]) == 0
        names.append(json.loads(capsys.readouterr().out)["out"])
    assert names == ["out/simulate_analytic_full_K.parquet",
                     "out/simulate_analytic_full_K-custom.parquet"]


class FullDisk:
    """A file object whose writes after the first (the CSV header) fail with ENOSPC."""

    def __init__(self, fh):
        self.fh, self.calls = fh, 0

    def write(self, text):
        self.calls += 1
        if self.calls > 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        return self.fh.write(text)

    def close(self):
        self.fh.close()


def test_full_disk_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    real_open = open
    monkeypatch.setattr(output, "open", lambda *a, **k: FullDisk(real_open(*a, **k)),
                        raising=False)
    out = tmp_path / "new" / "k.csv"
    assert main([*SIM, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "disk is full" in err and "removed" in err
    assert list(tmp_path.iterdir()) == []


def test_metadata_names_versions_integrator_and_tolerance(tmp_path, capsys):
    import mujoco
    import pyarrow

    out = tmp_path / "k.parquet"
    assert main([*SIM, "--out", str(out), "--rtol", "1e-10", "--json"]) == 0
    meta = read_metadata(out)
    assert "DOP853" in meta["method"] and float(meta["rtol"]) == 1e-10
    assert meta["case"] == "K" and meta["engine"] == "analytic"
    v = json.loads(meta["versions"])
    assert v["mujoco"] == mujoco.__version__ and v["pyarrow"] == pyarrow.__version__
    assert v["amaps_mj"] == metadata.version("amaps-mj")
    assert {"numpy", "scipy", "numba", "CyRK", "python"} <= set(v)
    assert int(meta["steps"]) == json.loads(capsys.readouterr().out)["steps"]


def test_mujoco_metadata_has_the_step(tmp_path, capsys):
    out = tmp_path / "k.csv"
    assert main([*SIM, "--engine", "mujoco", "--minutes", "0.05", "--out", str(out),
                 "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    meta = read_metadata(out)
    assert meta["integrator"] == "RK4" and float(meta["dt_s"]) == res["dt"]
    assert len(read_series(out)["t_s"]) == res["samples"]


# ------------------------------------------------------------ two real processes
HOLDER = textwrap.dedent("""
    import sys
    import numpy as np
    from amaps_mj.output import SeriesWriter
    w = SeriesWriter(sys.argv[1])
    w.write({"t_s": np.arange(10.0)})
    print("holding", flush=True)
    sys.stdin.readline()
    w.write({"t_s": np.arange(10.0, 20.0)})
    w.close()
    print("closed", flush=True)
""")


def test_a_target_another_process_writes_is_refused(tmp_path, capsys):
    out = tmp_path / "k.parquet"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], text=True,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        assert holder.stdout.readline().strip() == "holding"
        assert not out.exists()  # a reader never sees the half-written file
        # The up-front check (CLI) and the lock itself (library) both refuse it.
        assert main([*SIM, "--out", str(out), "--force"]) == 2
        err = capsys.readouterr().err
        assert f"being written by another run (pid {holder.pid})" in err
        with pytest.raises(OutputError, match="being written by another run"):
            SeriesWriter(out).write({"t_s": np.zeros(3)})
        holder.stdin.write("\n")
        holder.stdin.flush()
        assert holder.stdout.readline().strip() == "closed"
    finally:
        holder.stdin.close()
        holder.wait(timeout=30)
    assert np.array_equal(read_series(out)["t_s"], np.arange(20.0))
    assert leftovers(tmp_path) == []


def test_two_runs_at_once_one_wins_and_the_file_is_whole(tmp_path):
    out = tmp_path / "k.parquet"
    cmd = [sys.executable, "-m", "amaps_mj", *SIM, "--minutes", "5", "--out", str(out),
           "--json"]
    procs = [subprocess.Popen(cmd, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for _ in range(2)]
    results = [(p.wait(timeout=300), *p.communicate()) for p in procs]
    assert sorted(r[0] for r in results) == [0, 2]
    win = next(r for r in results if r[0] == 0)
    lose = next(r for r in results if r[0] == 2)
    assert lose[2].strip().count("\n") == 0 and str(out) in lose[2]
    assert len(read_series(out)["t_s"]) == json.loads(win[1])["samples"]
    assert leftovers(tmp_path) == []


def test_version_and_python_m(tmp_path):
    import mujoco

    proc = subprocess.run([sys.executable, "-m", "amaps_mj", "--version"], capture_output=True,
                          text=True, timeout=60, check=False)
    assert proc.returncode == 0
    assert proc.stdout.startswith(f"amaps-mj {metadata.version('amaps-mj')}")
    assert f"MuJoCo {mujoco.__version__}" in proc.stdout
    assert f"CyRK {metadata.version('CyRK')}" in proc.stdout


def test_a_killed_writer_leaves_nothing_the_next_writer_keeps(tmp_path, capsys):
    """kill -9 of a writer holding its lock and temporary file: the OS releases the lock,
    so the next writer of the same output takes it, says what it removes and leaves
    only the output (before, the .part file stayed for good)."""
    import signal

    out = tmp_path / "k.parquet"
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], text=True,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE)
    try:
        assert holder.stdout.readline().strip() == "holding"
    finally:
        os.kill(holder.pid, signal.SIGKILL)
        holder.wait(timeout=30)
    left = leftovers(tmp_path)
    assert len(left) == 2 and ".k.parquet.lock" in left  # the lock file and one .part
    (part,) = [n for n in left if n.endswith(".part")]
    assert main([*SIM, "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "removing 1 temporary file(s) a stopped writer left" in err and part in err
    assert leftovers(tmp_path) == []
    assert read_series(out)["t_s"].size > 1


def test_the_temporaries_of_another_output_are_not_touched(tmp_path):
    """Only ``.NAME.XXXXXXXX.part`` of this output's name counts as its temporary file:
    one of ``k.parquet.x.parquet`` (another output, maybe being written) stays."""
    other = tmp_path / ".k.parquet.x.parquet.abcdefgh.part"
    mine = tmp_path / ".k.parquet.abcdefgh.part"
    for p in (other, mine):
        p.write_bytes(b"x")
    from amaps_mj.output import stale_temporaries

    assert stale_temporaries(tmp_path / "k.parquet") == [mine]
    with SeriesWriter(tmp_path / "k.parquet") as w:
        w.write({"t_s": np.arange(3.0)})
    assert other.exists() and not mine.exists()


@pytest.mark.parametrize("name_bytes", [241, 300])
def test_an_output_name_too_long_for_the_file_system_is_one_line(tmp_path, capsys,
                                                                 name_bytes):
    """A name's temporary file adds 15 bytes to it, so 240 is the longest the 255-byte
    file-name limit allows (before, a 300-byte name gave a traceback)."""
    out = tmp_path / ("a" * (name_bytes - len(".parquet")) + ".parquet")
    assert main([*SIM, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"a file name of {name_bytes} bytes" in err[0]
    assert list(tmp_path.iterdir()) == []
    ok = tmp_path / ("a" * (240 - len(".parquet")) + ".parquet")
    assert main([*SIM, "--out", str(ok)]) == 0
    # A CSV file's sidecar adds ".meta.json" (10 bytes): 230 is its longest name.
    csv_name = "b" * (231 - len(".csv")) + ".csv"
    assert main([*SIM, "--out", str(tmp_path / csv_name)]) == 2
    assert "a file name of 241 bytes" in capsys.readouterr().err


def test_the_windows_lock_is_one_byte_far_past_the_data(tmp_path):
    """The msvcrt branch of amaps_mj.file_lock with a fake msvcrt that records its calls
    (this machine is not Windows): it locks one byte at LOCK_OFFSET, keeps the file
    position, unlocks the same byte, and reads a refusal as 'held'."""
    from amaps_mj import file_lock

    calls = []

    class FakeMsvcrt:
        LK_NBLCK, LK_UNLCK = 2, 0
        held = False

        @classmethod
        def locking(cls, fd, mode, n):
            calls.append((os.lseek(fd, 0, os.SEEK_CUR), mode, n))
            if mode == cls.LK_NBLCK and cls.held:
                raise OSError(36, "Resource deadlock avoided")

    fd = os.open(tmp_path / "x.lock", os.O_RDWR | os.O_CREAT)
    try:
        os.write(fd, b"1234")
        assert file_lock._windows_lock(fd, FakeMsvcrt) is True
        assert os.lseek(fd, 0, os.SEEK_CUR) == 4  # position kept
        assert file_lock._windows_lock(fd, FakeMsvcrt, unlock=True) is True
        FakeMsvcrt.held = True
        assert file_lock._windows_lock(fd, FakeMsvcrt) is False
    finally:
        os.close(fd)
    off = file_lock.LOCK_OFFSET
    assert calls == [(off, 2, 1), (off, 0, 1), (off, 2, 1)]
    assert off < 2**31 and off > 1 << 30  # a 32-bit position, past any lock or store file


def test_a_full_disk_at_the_lock_leaves_no_lock_file(tmp_path, monkeypatch):
    """Found on a full 3 MB tmpfs: the pid could not be written into the lock file, the
    error left the lock file behind. The pid is for the refusal message only: without it
    the file is still written; when the file's own write fails too, nothing is left."""
    from amaps_mj import file_lock

    def no_space(*args):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(file_lock, "write_at", no_space)
    output.write_file(tmp_path / "a.txt", "whole")
    assert (tmp_path / "a.txt").read_text() == "whole" and leftovers(tmp_path) == []
    monkeypatch.setattr(Path, "write_bytes", lambda self, data: no_space())
    with pytest.raises(OutputError, match="the disk is full; the partial file was removed"):
        output.write_file(tmp_path / "b.txt", "never")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]

"""A real signal to a real `amaps-mj simulate` process: it stops, says, exits 130.

Each case starts the CLI on a run far too long to finish, waits until the output's first
block is being written (its lock or temporary file appears in the folder), sends the
signal, and checks the exit status, the one stderr line, the JSON object (``interrupted``
true) and that the summary counts exactly the rows of the file (read back). A signal in
start-up (once numpy is loaded: still importing) must give one line, 130, no file.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from amaps_mj.engines import available_engines
from amaps_mj.output import read_series

START_TIMEOUT_S = 120.0
"""Imports, the numba compile or the MuJoCo model compile, the first sample: about 1.5 s
idle; the bound only separates "slow under load" from "never started"."""
STOP_TIMEOUT_S = 30.0
"""The stop waits for the block being computed: 120 s of MuJoCo motion, about 1 s idle
(0.6 s analytic); 30 s only separates "stops" from "hangs"."""
AFTER_START_S = 0.3
"""Pause between the first sample and the signal, so that the run is inside its loop."""

RUNS = {
    # 360 min of case K with MuJoCo: about 30 s wall; 10^4 analytic minutes: about 60 s.
    "mujoco": ["--engine", "mujoco", "--minutes", "360"],
    "analytic": ["--engine", "analytic", "--minutes", "10000"],
}


def _start(tmp_path, engine, as_json=True):
    cmd = [sys.executable, "-m", "amaps_mj", "simulate", "--case", "K", *RUNS[engine],
           "--no-progress", "--out", "x.parquet"] + (["--json"] if as_json else [])
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=tmp_path, start_new_session=True)


def _wait_for_output(proc, tmp_path):
    t0 = time.monotonic()
    while time.monotonic() - t0 < START_TIMEOUT_S:
        if any(tmp_path.iterdir()):
            return
        if proc.poll() is not None:
            pytest.fail(f"the run ended early: {proc.communicate()}")
        time.sleep(0.02)
    pytest.fail("no output within the start timeout")


def _wait_for_our_code(proc):
    """Wait until the process has loaded numpy: it is then past Python's own start-up
    (where a signal ends the interpreter before any of our code runs) and inside
    ``amaps_mj.cli.main`` (the command modules import numpy), and still well before the
    first sample (numba and MuJoCo load next). Linux: the process's /proc maps."""
    maps = f"/proc/{proc.pid}/maps"
    if not os.path.exists(maps):
        pytest.skip("needs /proc to see the start-up")
    t0 = time.monotonic()
    while time.monotonic() - t0 < START_TIMEOUT_S:
        try:
            with open(maps) as fh:
                if "numpy" in fh.read():
                    return
        except OSError:
            pass
        if proc.poll() is not None:
            pytest.fail(f"the run ended early: {proc.communicate()}")
        time.sleep(0.005)
    pytest.fail("numpy not loaded within the start timeout")


def _stop(proc, signum):
    proc.send_signal(signum)
    try:
        out, err = proc.communicate(timeout=STOP_TIMEOUT_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return out.decode(), err.decode()


def _engines():
    return [e for e in RUNS if e in available_engines()]


@pytest.mark.parametrize("engine, signum", [
    *[(e, signal.SIGINT) for e in _engines()],
    *[(e, signal.SIGTERM) for e in _engines()],
])
def test_signal_stops_the_run_and_the_summary_is_the_file(tmp_path, engine, signum):
    proc = _start(tmp_path, engine)
    _wait_for_output(proc, tmp_path)
    time.sleep(AFTER_START_S)
    out, err = _stop(proc, signum)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # no traceback, one line
    m = re.fullmatch(r"amaps-mj: interrupted at t = (\S+) s, (\d+) samples in (.+)", lines[0])
    assert m and m[3] == "x.parquet", lines[0]
    res = json.loads(out)
    assert res["interrupted"] is True and res["engine"] == engine
    cols = read_series(tmp_path / "x.parquet")
    n = len(cols["t_s"])
    assert res["samples"] == n == int(m[2])
    # The summary is of the file's samples: its end time is the file's last time.
    assert res["t_end_s"] == float(cols["t_s"][-1])
    assert float(m[1]) == pytest.approx(res["t_end_s"], rel=1e-5)  # printed with %.6g
    assert res["t_end_s"] < 60.0 * float(RUNS[engine][-1])  # stopped well before the end
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.parquet"]  # no temp, no lock


def test_interrupted_human_summary_goes_to_stdout(tmp_path):
    proc = _start(tmp_path, "analytic", as_json=False)
    _wait_for_output(proc, tmp_path)
    time.sleep(AFTER_START_S)
    out, err = _stop(proc, signal.SIGINT)
    assert proc.returncode == 130, err
    assert len(err.strip().splitlines()) == 1 and "interrupted at t = " in err
    n = len(read_series(tmp_path / "x.parquet")["t_s"])
    assert "(interrupted)" in out and f"samples ({n}) written to x.parquet" in out


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_signal_in_start_up_gives_one_line_and_130(tmp_path, signum):
    proc = _start(tmp_path, "mujoco" if "mujoco" in _engines() else "analytic")
    _wait_for_our_code(proc)
    if any(tmp_path.iterdir()):
        pytest.skip("the run started within the delay: no start-up left to interrupt")
    out, err = _stop(proc, signum)
    assert proc.returncode == 130, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("amaps-mj: interrupted"), err
    assert out == ""
    assert not any(tmp_path.iterdir())


def _signal_on_chunk(count, signum=signal.SIGINT, chunks=(2,)):
    """A progress callback that signals this process on the given chunk numbers."""

    def progress(_t):
        count[0] += 1
        if count[0] in chunks:
            os.kill(os.getpid(), signum)

    return progress


def test_held_signal_ends_the_run_on_a_written_block(tmp_path):
    """In process: the signal arrives while a block is handled; the run ends on it and
    the summary counts what the file holds (the case that counted unwritten samples)."""
    from amaps_mj.simulation import SimulationOptions, run_simulation
    from analytic.config import case_config

    count = [0]
    old = signal.getsignal(signal.SIGTERM)
    res = run_simulation(case_config("K"), SimulationOptions(
        minutes=600, out=tmp_path / "x.csv"), progress=_signal_on_chunk(count, signal.SIGTERM))
    assert signal.getsignal(signal.SIGTERM) is old  # the handler is restored
    cols = read_series(tmp_path / "x.csv")
    assert res["interrupted"] and count[0] == 2  # the t = 0 sample, then one chunk
    assert res["samples"] == len(cols["t_s"]) and res["t_end_s"] == cols["t_s"][-1]
    assert res["t_end_s"] == pytest.approx(600.0, abs=1.0)  # the analytic chunk: 600 s


def test_second_signal_stops_at_once_keeping_whole_blocks(tmp_path):
    from amaps_mj.simulation import SimulationOptions, run_simulation
    from analytic.config import case_config

    count = [0]

    def progress(t):
        count[0] += 1
        if count[0] == 2:
            os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)

    with pytest.raises(KeyboardInterrupt, match=r"interrupted twice: stopped at once, "
                                                r"(\d+) samples in") as info:
        run_simulation(case_config("K"), SimulationOptions(minutes=600,
                                                           out=tmp_path / "x.parquet"),
                       progress=progress)
    n = int(re.search(r"once, (\d+) samples", str(info.value))[1])
    assert len(read_series(tmp_path / "x.parquet")["t_s"]) == n > 1

"""A real signal to a real `amaps-mj ambiguity` process: it stops, keeps, says, exits 130.

Each case starts the CLI in its own session on a sweep far too long to finish (4000 runs
of case K), waits until the first records are in the store, sends the signal, and checks
the exit status, the one stderr line and that every line of the store is a whole record.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from analytic.config import case_config

N = 4000
START_TIMEOUT_S = 180.0
"""Start-up (imports, the numba compile) plus the first block of 16 runs: 3 s idle, over
60 s seen on the shared 2-core machine under a load of 20; a guard, not a measurement."""
STOP_TIMEOUT_S = 30.0
"""The stop itself took 2.3 s at a load of 23 on 2 cores (0.1 s to terminate the
workers); 30 s only separates "stops" from "hangs" (the defect: it never returned)."""
RECORD_KEYS = {"i", "params", "sense", "t_sep_s", "t_decided_s", "t_run_s",
               "hz_recrossings", "wall_s"}


def _start(out, workers):
    cmd = [sys.executable, "-m", "amaps_mj.cli", "ambiguity", "--case", "K", "--n", str(N),
           "--seed", "1", "--workers", str(workers), "--no-progress", "--out", str(out)]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=out.parent, start_new_session=True)


def _wait_for_records(proc, out):
    t0 = time.monotonic()
    while time.monotonic() - t0 < START_TIMEOUT_S:
        files = list(out.glob("runs-*.jsonl"))
        if files and files[0].stat().st_size > 0:
            return files[0]
        if proc.poll() is not None:
            pytest.fail(f"the sweep ended early: {proc.communicate()}")
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    pytest.fail("no record within the start timeout")


SECOND_AFTER_S = 0.05
"""A second signal this long after the first: within its stop (0.4-1 s measured)."""


@pytest.mark.parametrize("signum, to_group, workers, again", [
    (signal.SIGINT, True, 2, False),    # Ctrl-C: the terminal signals the process group
    (signal.SIGTERM, False, 2, False),  # a batch scheduler or `timeout`: the parent only
    (signal.SIGTERM, False, 1, False),  # in-process runs: a run stopped mid-way not kept
    (signal.SIGTERM, False, 2, True),   # a second SIGTERM during the stop (was exit -15)
])
def test_signal_stops_the_sweep_and_keeps_whole_records(tmp_path, signum, to_group, workers,
                                                        again):
    out = tmp_path / "d"
    proc = _start(out, workers)
    try:
        store = _wait_for_records(proc, out)
        if to_group:
            os.killpg(proc.pid, signum)
        else:
            proc.send_signal(signum)
        t0 = time.monotonic()
        if again:
            time.sleep(SECOND_AFTER_S)
            proc.send_signal(signum)
        _, err = proc.communicate(timeout=STOP_TIMEOUT_S)
        stop_s = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == 130, err.decode()
    assert stop_s < STOP_TIMEOUT_S
    lines = err.decode().strip().splitlines()
    assert len(lines) == 1, err.decode()  # no traceback, one line
    m = re.fullmatch(r"amaps-mj: interrupted: (\d+) of (\d+) runs kept in (.+)", lines[0])
    assert m and int(m[2]) == N and m[3] == str(store)
    text = store.read_text()
    assert text.endswith("\n")
    records = [json.loads(x) for x in text.splitlines()]
    assert len(records) == int(m[1]) and 0 < len(records) < N
    assert all(set(r) == RECORD_KEYS for r in records)
    assert len({r["i"] for r in records}) == len(records)
    # A run cut by the signal is not recorded as a (false) undecided run: the 5 h cap
    # decides every case K run (at about 40 min).
    assert all(r["sense"] in ("+z", "-z") for r in records)
    # A kept record is the record of that run made in one go (here, in this process).
    from amaps_mj import ambiguity as amb

    spec = amb.SweepSpec(cfg=case_config("K"), vary=amb.parse_vary("tilt-direction"), seed=1)
    assert store.name == f"runs-{spec.key()}.jsonl"
    kept = min(records, key=lambda r: r["i"])
    fresh = amb.run_one(spec, kept["i"])
    assert {k: v for k, v in fresh.items() if k != "wall_s"} == {
        k: v for k, v in kept.items() if k != "wall_s"}
    # No worker is left behind: the session holds no process any more.
    with pytest.raises(ProcessLookupError):
        os.killpg(proc.pid, 0)


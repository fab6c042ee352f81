"""A Dask sweep whose cluster goes away ends with one line and the runs kept.

The worker is a real process (``python -m dask worker --no-nanny``: no nanny restarts it)
killed with SIGKILL once the first block of records is in the store; the scheduler is a
LocalCluster in this process (the first test) or a real ``dask scheduler`` process killed
under a real ``amaps-mj ambiguity`` process (the second). Before: the sweep whose only
worker was killed waited forever without a word; killing the scheduler printed 64-81
lines of tracebacks.
"""

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time

import pytest

from amaps_mj import ambiguity as amb
from analytic.config import case_config

distributed = pytest.importorskip("distributed")

N = 400
SPEC = amb.SweepSpec(cfg=case_config("K"), vary=amb.parse_vary("tilt-direction"), seed=1)
START_TIMEOUT_S = 120.0
"""A Dask process's start (imports), the first block (16 case K runs, a few seconds
idle): a guard against "never started", not a measurement."""
NO_WORKER_S = 2.0
"""The sweep's wait for a worker, shortened from its 30 s for the test."""
END_TIMEOUT_S = 60.0
"""The sweep ended 2.4 s (worker, with the 2-s wait) and 1.9 s (scheduler) after the kill
on the loaded 2-core machine; 60 s only separates "ends" from "hangs"."""


def _worker(address: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--no-nanny",
                             "--nthreads", "1", "--no-dashboard"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _kill(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()


def _records(folder) -> list[dict]:
    files = list(folder.glob("runs-*.jsonl"))
    return [json.loads(x) for x in files[0].read_text().splitlines()] if files else []


def test_a_killed_only_worker_ends_the_sweep_with_the_runs_kept(tmp_path, monkeypatch,
                                                                capfd):
    from amaps_mj.ambiguity import scheduling

    monkeypatch.setattr(scheduling, "DASK_NO_WORKER_S", NO_WORKER_S)
    with distributed.LocalCluster(n_workers=0, processes=False, protocol="tcp",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        address = cluster.scheduler_address
        worker = _worker(address)
        try:
            with distributed.Client(address, timeout="10s") as client:
                client.wait_for_workers(1, timeout=START_TIMEOUT_S)
            killed_at = []

            def kill_on_first_record(_rec, done, _total):
                if not killed_at:
                    _kill(worker)
                    killed_at.append(time.monotonic())

            capfd.readouterr()
            with pytest.raises(amb.SweepLost) as info:
                amb.run_sweep(SPEC, N, scheduler=address, out_dir=tmp_path,
                              on_record=kill_on_first_record)
            ended_s = time.monotonic() - killed_at[0]
        finally:
            _kill(worker)
    m = re.fullmatch(rf"the Dask scheduler at {re.escape(address)} has had no worker for "
                     rf"{NO_WORKER_S:g} s: (\d+) of {N} runs kept in (.+)", str(info.value))
    assert m, str(info.value)
    kept = _records(tmp_path)
    assert 0 < len(kept) == int(m[1]) == info.value.kept < N
    assert info.value.summary["lost"] and info.value.summary["complete"] is False
    assert len({r["i"] for r in kept}) == len(kept)
    assert NO_WORKER_S <= ended_s < END_TIMEOUT_S
    assert capfd.readouterr().err == ""  # distributed's own log lines kept quiet


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_listening(port: int, proc: subprocess.Popen) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < START_TIMEOUT_S:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        if proc.poll() is not None:
            pytest.fail("the scheduler ended early")
        time.sleep(0.1)
    pytest.fail("the scheduler did not listen within the start timeout")


def test_a_killed_scheduler_ends_the_command_in_one_line_with_the_runs_kept(tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    sched = subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host",
                              "127.0.0.1", "--port", str(port), "--no-dashboard"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True)
    procs = [sched]
    try:
        _wait_listening(port, sched)
        procs.append(_worker(address))
        out = tmp_path / "d"
        cli = subprocess.Popen([sys.executable, "-m", "amaps_mj", "ambiguity", "--case", "K",
                                "--n", str(N), "--seed", "1", "--no-progress", "--out",
                                str(out), "--scheduler", address],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               start_new_session=True)
        procs.append(cli)
        t0 = time.monotonic()
        while not _records(out):
            if cli.poll() is not None:
                pytest.fail(f"the sweep ended early: {cli.communicate()}")
            if time.monotonic() - t0 > START_TIMEOUT_S:
                pytest.fail("no record within the start timeout")
            time.sleep(0.05)
        _kill(sched)
        t1 = time.monotonic()
        _, err = cli.communicate(timeout=END_TIMEOUT_S)
        ended_s = time.monotonic() - t1
    finally:
        for p in procs:
            _kill(p)
    err = err.decode()
    assert cli.returncode == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # no traceback, no log line of distributed's
    m = re.fullmatch(rf"amaps-mj: error: lost the Dask scheduler at {re.escape(address)}: "
                     rf"(\d+) of {N} runs kept in (.+)", lines[0])
    assert m, lines[0]
    kept = _records(out)
    assert 0 < len(kept) == int(m[1]) < N and m[2] == str(next(out.glob("runs-*.jsonl")))
    assert ended_s < END_TIMEOUT_S

"""A real signal to a real `amaps-mj dampers --quick` process while its worker pool runs:
it stops at once, the workers silently, with one line, exit 130 and nothing written; a
second signal during that stop changes none of it.

Each case starts the CLI in its own session, waits until the pool's two workers exist
and have had a moment to start their tasks, sends the signal(s) and checks the exit
status, that stderr is the one line (no worker traceback), that the output folder was not
created and that no process of the session is left.
"""

import os
import re
import signal
import subprocess
import sys
import time

import pytest

START_TIMEOUT_S = 180.0
"""Imports and the pool's start: about 3 s idle; a guard against "never started" only."""
IN_TASKS_S = 1.0
"""Pause once both workers exist, so that they are inside their first tasks."""
STOP_TIMEOUT_S = 30.0
"""The stop took under 1.1 s on the loaded 2-core machine (workers terminated, not waited
for); 30 s only separates "stops" from "hangs" (a double Ctrl-C hung over 120 s)."""
SECOND_AFTER_S = 0.05
"""The second signal: within the first one's stop (which takes 0.6-1.1 s)."""


def _children(pid: int) -> list[int]:
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(x) for x in fh.read().split()]
    except OSError:
        return []


def _start(tmp_path):
    cmd = [sys.executable, "-m", "amaps_mj", "dampers", "--quick", "--out", "rep",
           "--no-progress", "--workers", "2"]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            cwd=tmp_path, start_new_session=True)


def _wait_for_workers(proc):
    t0 = time.monotonic()
    while time.monotonic() - t0 < START_TIMEOUT_S:
        if len(_children(proc.pid)) >= 2:
            time.sleep(IN_TASKS_S)
            return
        if proc.poll() is not None:
            pytest.fail(f"the report ended early: {proc.communicate()}")
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    pytest.fail("no worker within the start timeout")


@pytest.mark.skipif(not os.path.exists(f"/proc/{os.getpid()}/task"),
                    reason="needs /proc to see the workers")
@pytest.mark.parametrize("signum, to_group, again", [
    (signal.SIGINT, True, False),   # Ctrl-C: the terminal signals parent and workers
    (signal.SIGINT, True, True),    # Ctrl-C twice
    (signal.SIGTERM, False, True),  # `timeout`, then once more: the parent only
])
def test_signal_stops_the_report_silently_and_writes_nothing(tmp_path, signum, to_group,
                                                             again):
    proc = _start(tmp_path)
    try:
        _wait_for_workers(proc)

        def send():
            os.killpg(proc.pid, signum) if to_group else proc.send_signal(signum)

        send()
        t0 = time.monotonic()
        if again:
            time.sleep(SECOND_AFTER_S)
            send()
        _, err = proc.communicate(timeout=STOP_TIMEOUT_S)
        stop_s = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    err = err.decode()
    assert proc.returncode == 130, err
    assert stop_s < STOP_TIMEOUT_S
    lines = err.strip().splitlines()
    assert len(lines) == 1, err  # no worker traceback, one line
    assert re.fullmatch(r"amaps-mj: interrupted: nothing written to rep \(the dampers report "
                        r"is written once all its runs are done\)", lines[0]), lines[0]
    assert not (tmp_path / "rep").exists()
    with pytest.raises(ProcessLookupError):  # no worker left behind
        os.killpg(proc.pid, 0)

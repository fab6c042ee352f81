"""``amaps-mj replay``: the viewer listens on 127.0.0.1 on ports of its own, two replays at
once each serve their own file, taken ports are refused, and the printed address opens
the recording. No browser needed (tests/test_replay_browser.py loads the page).

Every viewer here is on loopback, bounded in time and ended in a ``finally``.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("rerun")

from amaps_mj import replay, rerun_log
from analytic.config import case_config
from analytic.integrate import integrate

DEADLINE_S = 90.0
"""Bound on every wait for a viewer here (the machine may be loaded: 2 shared cores)."""


@pytest.fixture(scope="module")
def two_recordings(tmp_path_factory):
    """Two different runs (60 s and 30 s of case K), each in its own .rrd."""
    out = {}
    for t_end in (60.0, 30.0):
        run = integrate(case_config("K"), "paper", t_end_s=t_end)
        path = tmp_path_factory.mktemp("rrd") / f"K_{t_end:g}s.rrd"
        rerun_log.write_recording(run, path, {"engine": "analytic", "model": "paper",
                                              "case": "K"})
        out[t_end] = path
    return out


def listen_addresses(port: int) -> set[str]:
    """Local addresses (hex, as in /proc/net/tcp*) that listen on ``port``."""
    found = set()
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            addr, hex_port = fields[1].split(":")
            if int(hex_port, 16) == port and fields[3] == "0A":  # 0A: LISTEN
                found.add(addr)
    return found


def received_recording(url: str, out: Path, deadline: float) -> str:
    """Connect a second ``rerun`` to the gRPC server ``url`` as a client that saves what
    it receives to ``out``; the recording id it received (polled until readable)."""
    cmd = [*replay.rerun_cli(), "--save", str(out), "--bind", replay.HOST,
           "--port", str(replay.free_port()), url]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    try:
        while time.monotonic() < deadline:
            if out.exists() and out.stat().st_size > 0:
                try:
                    return replay.recording_id(out)
                except Exception:  # still being written
                    pass
            time.sleep(0.3)
        raise AssertionError(f"nothing received from {url} in time")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)


def test_two_replays_at_once_serve_their_own_files(two_recordings, tmp_path):
    paths = list(two_recordings.values())
    ids = [replay.recording_id(p) for p in paths]
    assert ids[0] != ids[1]
    viewers = []
    try:
        for p in paths:
            viewers.append(replay.start_viewer(p, web=True, timeout_s=DEADLINE_S))
        ports = [port for v in viewers for port in v.ports]
        assert len(set(ports)) == 4, ports
        assert 9876 not in ports  # Rerun's shared default
        for v in viewers:
            assert v.url == (f"http://127.0.0.1:{v.web_port}/?url=rerun%2Bhttp%3A%2F%2F"
                             f"127.0.0.1%3A{v.grpc_port}%2Fproxy")
            query = urllib.parse.parse_qs(urllib.parse.urlparse(v.url).query)
            assert query == {"url": [f"rerun+http://127.0.0.1:{v.grpc_port}/proxy"]}
            if sys.platform.startswith("linux"):
                for port in v.ports:  # 0100007F: 127.0.0.1, never 0.0.0.0 or ::
                    assert listen_addresses(port) == {"0100007F"}, port
            with urllib.request.urlopen(f"http://127.0.0.1:{v.web_port}/", timeout=30) as r:
                assert "<title>Rerun Viewer</title>" in r.read().decode()
        deadline = time.monotonic() + DEADLINE_S
        got = [received_recording(replay.grpc_url(v.grpc_port), tmp_path / f"got{i}.rrd",
                                  deadline) for i, v in enumerate(viewers)]
        assert got == ids
    finally:
        for v in viewers:
            v.stop()
    for v in viewers:
        assert v.process.poll() is not None
        assert not any(replay.listening(port) for port in v.ports)


@pytest.mark.parametrize("mode", [["--web"], []], ids=["web", "native"])
def test_taken_port_is_refused_with_one_line(mode, two_recordings, capsys):
    import socket

    from amaps_mj.cli import main

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        taken = s.getsockname()[1]
        rc = main(["replay", str(two_recordings[30.0]), *mode, "--port", str(taken)])
        err = capsys.readouterr().err
    assert rc == 2
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("amaps-mj: error: ") and str(taken) in err and "in use" in err


def test_cli_prints_the_address_and_stops_the_viewer(two_recordings):
    """What a user sees: one line with the address that opens the recording (the data's
    gRPC address in ``?url=``), and no viewer left once the command ends (SIGTERM)."""
    cmd = [sys.executable, "-m", "amaps_mj.cli", "replay", str(two_recordings[60.0]),
           "--web"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    ports: list[int] = []
    try:
        line = proc.stdout.readline()  # printed once the viewer listens
        m = re.search(r"open (http://127\.0\.0\.1:(\d+)/\?url=rerun%2Bhttp%3A%2F%2F"
                      r"127\.0\.0\.1%3A(\d+)%2Fproxy) ", line)
        assert m, (line, proc.stderr.read() if proc.poll() is not None else "")
        ports = [int(m.group(2)), int(m.group(3))]
        assert all(replay.listening(p) for p in ports)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(30) == 0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    deadline = time.monotonic() + 10
    while any(replay.listening(p) for p in ports) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(replay.listening(p) for p in ports)


def test_a_screenshot_is_checked_before_the_viewer_starts(two_recordings, tmp_path, capsys,
                                                          monkeypatch):
    """An existing PNG without --force, a folder that cannot be written, a name not
    ending in .png: one line, exit 2, before the viewer starts (a fake launch records
    whether it was reached) and nothing changed. With --force the check passes and the
    run reaches the viewer; a viewer that cannot start leaves the old PNG as it was."""
    from amaps_mj.cli import main

    launched = []

    def no_viewer(*args, **kwargs):
        launched.append(args)
        raise replay.AmapsError("no Vulkan here")

    monkeypatch.setattr(replay, "_launch", no_viewer)
    rrd = str(two_recordings[30.0])
    png = tmp_path / "s.png"
    png.write_bytes(b"old picture")
    locked = tmp_path / "ro"
    locked.mkdir()
    real = os.access  # the tests may run as root, for whom every folder is writable
    monkeypatch.setattr(os, "access", lambda p, m: False if Path(p) == locked
                        else real(p, m))
    for target, text in ((png, f"--screenshot {png} exists; give --force"),
                         (locked / "s.png", f"{locked} is not writable"),
                         (tmp_path / "s.txt", "must end in .png")):
        assert main(["replay", rrd, "--screenshot", str(target)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and text in err[0], err
    assert launched == [] and png.read_bytes() == b"old picture"
    assert main(["replay", rrd, "--screenshot", str(png), "--force"]) == 2
    assert "headless viewer could not start" in capsys.readouterr().err
    assert len(launched) == 1 and png.read_bytes() == b"old picture"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ro", "s.png"]

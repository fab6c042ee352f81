"""The web replay as a user sees it: ``amaps-mj replay FILE --web`` prints an address; a
headless Chromium opens exactly that address and the page holds THIS recording.

What the page holds is read from the viewer itself: the bundled page keeps its
``WebHandle`` as ``window._handle``, and ``save_recording()`` encodes the recording the
viewer shows as .rrd bytes (it throws on the welcome page, with no recording). The test
compares that recording's id and its number of nutation samples with the file's. The
page's own address (without ``?url=``) is loaded too, as the control: it must show no
recording (loaded after the first, in the same tab: a page in a background tab gets no
frames and loads nothing). Chromium is driven through the DevTools protocol (``websockets``).

Skipped without Chromium (``make test-browser`` installs Debian's package). Loopback
only, bounded in time, every process ended in a ``finally``.
"""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rerun")
from rerun.chunk import RrdReader

from amaps_mj import replay, rerun_log
from analytic.config import case_config
from analytic.integrate import integrate

ws_client = pytest.importorskip("websockets.sync.client",
                                reason="websockets is needed to drive Chromium")

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
BROWSER = next((p for p in map(shutil.which, BROWSERS) if p), None)
pytestmark = pytest.mark.skipif(
    BROWSER is None, reason="no Chromium installed (make test-browser installs it)")

PAGE_DEADLINE_S = 240.0
"""Bound on loading the page and its data: the wasm viewer (~40 MB) starts on a software
rasterizer here, on 2 shared cores; it showed the recording after 16-30 s."""

CONTROL_S = 30.0
"""How long the control page (no ``?url=``) is watched for a recording, s: longer than
the page with the recording took here to show it (16-30 s)."""

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync",
                  "--window-size=1280,720", "--remote-debugging-port=0",
                  "--remote-debugging-address=127.0.0.1"]

PAGE_RECORDING_JS = """(() => {
  const h = window._handle;
  if (!h) return {state: "starting"};
  let bytes;
  try { bytes = h.save_recording(); } catch (e) { return {state: "no recording: " + e}; }
  let s = "";
  for (let i = 0; i < bytes.length; i += 0x8000)
    s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return {state: "recording", rrd: btoa(s)};
})()"""


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    run = integrate(case_config("K"), "paper", t_end_s=60.0)
    path = tmp_path_factory.mktemp("rrd") / "K_60s.rrd"
    rerun_log.write_recording(run, path, {"engine": "analytic", "model": "paper", "case": "K"})
    return path


def nutation_samples(path: Path) -> int:
    """Number of temporal rows of the nutation series in the .rrd file ``path``."""
    n = 0
    for ch in RrdReader(path).stream():
        if ch.entity_path.lstrip("/") == "plots/nutation/theta_deg" and not ch.is_static:
            n += ch.to_record_batch().num_rows
    return n


class DevTools:
    """A minimal Chrome DevTools Protocol client over one websocket (one page)."""

    def __init__(self, ws_url: str):
        self.ws = ws_client.connect(ws_url, max_size=None, open_timeout=30).__enter__()
        self.next_id = 0
        self.session = None

    def call(self, method: str, params: dict | None = None, timeout_s: float = 60.0):
        self.next_id += 1
        msg = {"id": self.next_id, "method": method, "params": params or {}}
        if self.session:
            msg["sessionId"] = self.session
        self.ws.send(json.dumps(msg))
        deadline = time.monotonic() + timeout_s
        while True:
            reply = json.loads(self.ws.recv(timeout=max(0.1, deadline - time.monotonic())))
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})

    def open_page(self, url: str) -> None:
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        self.session = self.call("Target.attachToTarget",
                                 {"targetId": target, "flatten": True})["sessionId"]
        self.call("Page.enable")
        self.call("Page.navigate", {"url": url})

    def evaluate(self, expression: str):
        result = self.call("Runtime.evaluate", {"expression": expression,
                                                "returnByValue": True})
        return result.get("result", {}).get("value")

    def close(self) -> None:
        self.ws.close()


def start_browser(profile: Path) -> tuple[subprocess.Popen, str]:
    """Headless Chromium with a fresh profile; its DevTools websocket address."""
    proc = subprocess.Popen([BROWSER, *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                             "about:blank"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    active = profile / "DevToolsActivePort"  # Chromium writes its port and path here
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        lines = active.read_text().split() if active.exists() else []
        if len(lines) == 2:
            return proc, f"ws://127.0.0.1:{lines[0]}{lines[1]}"
        time.sleep(0.2)
    kill_group(proc)
    raise AssertionError("Chromium did not start its DevTools server")


def kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(30)


def page_recording(devtools: DevTools, tmp_path: Path, name: str) -> tuple[str, Path | None]:
    """What the page shows now: a state, and the .rrd it holds (or None)."""
    value = devtools.evaluate(PAGE_RECORDING_JS) or {"state": "no answer"}
    if value.get("state") != "recording":
        return value.get("state", "?"), None
    out = tmp_path / name
    out.write_bytes(base64.b64decode(value["rrd"]))
    return "recording", out


def test_printed_address_shows_this_recording(recording, tmp_path, capsys):
    want_id = replay.recording_id(recording)
    want_n = nutation_samples(recording)
    assert want_n > 100
    cli = subprocess.Popen([sys.executable, "-m", "amaps_mj.cli", "replay", str(recording),
                            "--web"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, start_new_session=True)
    browser = None
    devtools = None
    try:
        line = cli.stdout.readline()
        m = re.search(r"open (http://127\.0\.0\.1:\d+/\?url=\S+) ", line)
        assert m, (line, cli.stderr.read() if cli.poll() is not None else "")
        address = m.group(1)
        bare = address.split("?")[0]  # the page alone: Rerun's welcome page
        browser, ws_url = start_browser(tmp_path / "profile")
        devtools = DevTools(ws_url)
        devtools.open_page(address)
        opened = time.monotonic()
        deadline = opened + PAGE_DEADLINE_S
        seen, got = [], None
        while time.monotonic() < deadline:
            state, rrd = page_recording(devtools, tmp_path, "page.rrd")
            if not seen or seen[-1] != state:
                seen.append(state)
            if rrd is not None:
                got = (replay.recording_id(rrd), nutation_samples(rrd))
                if got == (want_id, want_n):
                    break
            time.sleep(1.0)
        took_s = time.monotonic() - opened
        title = devtools.evaluate("document.title")
        # The control: the page's own address, in the same tab, given as long.
        started = time.monotonic()
        devtools.call("Page.navigate", {"url": bare})
        control_seen = []
        while time.monotonic() < started + CONTROL_S:
            state, control_rrd = page_recording(devtools, tmp_path, "bare.rrd")
            if not control_seen or control_seen[-1] != state:
                control_seen.append(state)
            if control_rrd is not None:
                break
            time.sleep(1.0)
        with capsys.disabled():
            print(f"\n  printed: {line.strip()}\n  page title: {title!r}; states seen: "
                  f"{seen}; recording (id, nutation samples): {got}, file: "
                  f"{(want_id, want_n)} after {took_s:.0f} s\n"
                  f"  bare address {bare}: {control_seen}")
        assert got == (want_id, want_n), seen
        assert control_rrd is None, "the page without ?url= showed a recording"
    finally:
        if devtools is not None:
            devtools.close()
        if browser is not None:
            kill_group(browser)
        if cli.poll() is None:
            cli.send_signal(signal.SIGTERM)
            try:
                cli.wait(30)
            except subprocess.TimeoutExpired:
                kill_group(cli)

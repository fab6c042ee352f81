"""Replay a Rerun recording (.rrd) in the viewer bundled with rerun-sdk.

:func:`start_viewer` starts the ``rerun`` CLI of the installed wheel for one file and
returns a :class:`Viewer` once it listens: the native viewer, or (``web=True``) the
bundled web viewer, whose :attr:`Viewer.url` is the address that opens *this* recording
(``http://127.0.0.1:W/?url=rerun+http://127.0.0.1:G/proxy``; the web server's bare
address shows Rerun's welcome page). Both modes bind to 127.0.0.1 only and take free
ports unless given: Rerun's default gRPC port (9876) is shared by every Rerun process on
the machine, and a viewer started on a port another viewer holds streams the file into
that viewer and exits. A port that is taken is refused with one line.

:func:`screenshot` renders a recording headless to a PNG once the viewer has loaded all
of it (needs a Vulkan driver, e.g. Debian's ``mesa-vulkan-drivers``, and
``WGPU_BACKEND=vulkan``).
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.parse
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from analytic.errors import AmapsError

HOST = "127.0.0.1"
"""The viewer listens on the loopback interface only."""

RRD_MAGIC = b"RRF2"
"""The first bytes of an .rrd file (Rerun's encoded stream header)."""

READY_TIMEOUT_S = 60.0
"""How long :func:`start_viewer` waits for the viewer's ports to accept connections, s."""


def rerun_cli() -> list[str]:
    """The command that runs the wheel's ``rerun`` CLI with this interpreter."""
    exe = Path(sys.executable).with_name("rerun")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "rerun"]


def check_recording(path: Path) -> None:
    """Raise AmapsError (one line) unless ``path`` is a readable Rerun recording."""
    path = Path(path)
    if not path.exists():
        raise AmapsError(f"no such recording: {path}")
    if path.is_dir():
        raise AmapsError(f"{path} is a directory, not a Rerun recording (.rrd)")
    try:
        with path.open("rb") as fh:
            head = fh.read(len(RRD_MAGIC))
    except OSError as exc:
        raise AmapsError(f"cannot read {path}: {exc.strerror or exc}") from None
    if head != RRD_MAGIC:
        raise AmapsError(f"{path} is not a Rerun recording (.rrd)")
    try:
        recording_id(path)
    except AmapsError:
        raise
    except Exception as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise AmapsError(f"{path} is not a readable Rerun recording: {msg}") from None


def recording_id(path: Path) -> str:
    """The recording id of the (first) recording in the .rrd file ``path``."""
    from rerun.chunk import RrdReader

    with warnings.catch_warnings():  # a footer-less file is still read by a full scan
        warnings.simplefilter("ignore")
        entries = [e for e in RrdReader(Path(path)).recordings() if e.kind == "recording"]
    if not entries:
        raise AmapsError(f"{path} holds no Rerun recording")
    return entries[0].recording_id


# ------------------------------------------------------------------ ports
def free_port(host: str = HOST) -> int:
    """A TCP port on ``host`` that nothing listens on now (the OS picks it).

    Another process may take it before the viewer binds it; the viewer then fails to
    start and :func:`start_viewer` says so.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def check_port_free(port: int, host: str = HOST, what: str = "port") -> int:
    """Return ``port`` if it can be bound on ``host``, else raise AmapsError (one line)."""
    if not 0 < port < 65536:
        raise AmapsError(f"{what} {port} is not a TCP port (1..65535)")
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((host, port))
        except OSError:
            raise AmapsError(f"{what} {port} on {host} is already in use (another Rerun "
                             "viewer?); choose another or leave it out for a free one"
                             ) from None
    return port


def listening(port: int, host: str = HOST, timeout_s: float = 0.5) -> bool:
    """True if a TCP connection to ``host:port`` is accepted."""
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            return True
    except OSError:
        return False


def grpc_url(port: int, host: str = HOST) -> str:
    """The ``rerun+http://HOST:PORT/proxy`` address of a Rerun gRPC server."""
    return f"rerun+http://{host}:{port}/proxy"


def web_url(web_port: int, grpc_port: int, host: str = HOST) -> str:
    """The web viewer address that opens the data of the gRPC server on ``grpc_port``."""
    query = urllib.parse.urlencode({"url": grpc_url(grpc_port, host)})
    return f"http://{host}:{web_port}/?{query}"


# ------------------------------------------------------------------ the viewer
@dataclass
class Viewer:
    """A running ``rerun`` viewer process serving one recording (see :func:`start_viewer`).

    Use it as a context manager, or call :meth:`stop`, so that the process ends.
    """

    process: subprocess.Popen
    path: Path
    grpc_port: int
    web_port: int | None = None
    host: str = HOST
    command: list[str] = field(default_factory=list)

    @property
    def url(self) -> str:
        """The address that opens the recording: the web viewer page with the data's
        ``?url=`` (web), or the native viewer's gRPC address."""
        if self.web_port is None:
            return grpc_url(self.grpc_port, self.host)
        return web_url(self.web_port, self.grpc_port, self.host)

    @property
    def ports(self) -> tuple[int, ...]:
        """The TCP ports the viewer listens on (gRPC, then the web page if any)."""
        return (self.grpc_port,) if self.web_port is None else (self.grpc_port, self.web_port)

    def wait(self) -> int:
        """Wait for the viewer to exit; its exit status."""
        return self.process.wait()

    def stop(self, timeout_s: float = 10.0) -> None:
        """End the viewer (terminate, then kill after ``timeout_s``).

        The wheel's ``rerun`` script runs the viewer binary as its child: the viewer is
        started in a process group of its own, and the whole group is ended.
        """
        _signal_group(self.process, kill=False)
        try:
            self.process.wait(timeout_s)
        except subprocess.TimeoutExpired:
            pass
        _signal_group(self.process, kill=True)  # whatever is left of the group
        self.process.wait(timeout_s)
        deadline = time.monotonic() + timeout_s
        while _group_alive(self.process) and time.monotonic() < deadline:
            time.sleep(0.05)

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def _signal_group(proc: subprocess.Popen, kill: bool) -> None:
    """Terminate (or kill) the process group of ``proc`` (``proc`` alone off POSIX)."""
    try:
        if hasattr(os, "killpg"):
            os.killpg(proc.pid, signal.SIGKILL if kill else signal.SIGTERM)
        elif proc.poll() is None:
            proc.kill() if kill else proc.terminate()
    except (ProcessLookupError, PermissionError):
        pass


def _group_alive(proc: subprocess.Popen) -> bool:
    """True while a process of the group of ``proc`` exists (POSIX; else False)."""
    if not hasattr(os, "killpg"):
        return False
    try:
        os.killpg(proc.pid, 0)
    except (ProcessLookupError, PermissionError):
        return False
    return True


def _launch(cmd: list[str], path: Path, grpc_port: int, web_port: int | None,
            timeout_s: float, stdout=subprocess.DEVNULL, env: dict | None = None,
            hint: str = "") -> Viewer:
    """Start ``cmd`` in a new process group and wait until it listens on its ports
    (``hint`` ends the error message if it exits first)."""
    try:
        proc = subprocess.Popen(cmd, stdout=stdout, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=env,
                                start_new_session=hasattr(os, "killpg"))
    except OSError as exc:
        raise AmapsError(f"cannot start the Rerun viewer: {exc}") from None
    viewer = Viewer(proc, path, grpc_port, web_port, HOST, cmd)
    deadline = time.monotonic() + timeout_s
    try:
        while not all(listening(p) for p in viewer.ports):
            rc = proc.poll()
            if rc is not None:
                raise AmapsError(f"the Rerun viewer exited with status {rc} before it "
                                 f"listened on {HOST} port(s) "
                                 f"{', '.join(map(str, viewer.ports))}{hint}")
            if time.monotonic() > deadline:
                raise AmapsError(f"the Rerun viewer did not listen within {timeout_s:g} s")
            time.sleep(0.1)
    except BaseException:
        viewer.stop()
        raise
    return viewer


def start_viewer(path, web: bool = False, port: int | None = None,
                 web_port: int | None = None, timeout_s: float = READY_TIMEOUT_S,
                 stdout=subprocess.DEVNULL, env: dict | None = None) -> Viewer:
    """Start the Rerun viewer for the recording ``path`` and return once it listens.

    ``web=False`` starts the native viewer (its gRPC server on ``port``); ``web=True``
    serves the bundled web viewer on ``web_port`` and the recording over gRPC on
    ``port``, without opening a browser: open :attr:`Viewer.url`. Ports left out are
    free ones chosen by the OS; a given port that is taken raises AmapsError (one line)
    before anything starts. Everything binds to 127.0.0.1. The viewer is ready when all
    its ports accept connections (polled every 0.1 s for at most ``timeout_s`` seconds);
    if it exits or times out first, it is stopped and AmapsError is raised.
    ``stdout`` receives the viewer's log (stdout and stderr).
    """
    path = Path(path)
    check_recording(path)
    grpc_port = free_port() if port is None else check_port_free(port, what="gRPC port")
    if web:
        w_port = free_port() if web_port is None else check_port_free(web_port,
                                                                      what="web port")
        if w_port == grpc_port:
            raise AmapsError(f"the web port and the gRPC port must differ (both {w_port})")
        cmd = [*rerun_cli(), "--serve-web", "--bind", HOST, "--port", str(grpc_port),
               "--web-viewer-port", str(w_port), str(path)]
    else:
        w_port = None
        cmd = [*rerun_cli(), "--bind", HOST, "--port", str(grpc_port),
               "--expect-data-soon", str(path)]
    return _launch(cmd, path, grpc_port, w_port, timeout_s, stdout, env,
                   hint="" if web else " (no display? try --web)")


# ------------------------------------------------------------------ screenshots
QUIET_LOG = "warn,re_renderer=error,egui_wgpu=error,re_viewer::headless=warn"
"""``RUST_LOG`` of the headless viewer: the viewer shows its log messages as notification
toasts over the views; this drops the ones a software renderer always raises (software
rasterizer detected, the graphics adapter, the headless window size)."""


def screenshot(path, png, window: str = "1280x720", timeout_s: float = 300.0,
               stdout=subprocess.DEVNULL) -> Path:
    """Render the recording ``path`` headless to ``png``, every plot over the whole run.

    Starts the headless viewer (``rerun --headless``) on a free port and drives it
    through its control API (``rerun.experimental.ViewerClient``): waits until the
    recording is registered (nothing left loading, the ``sim_time`` timeline holds
    data), puts the time cursor at the end of the run, paused, then takes screenshots
    until two in a row are identical (the viewer fetches the plots' data on demand, so
    the first frames show empty plots), all within ``timeout_s`` seconds.
    """
    from amaps_mj import rerun_log

    path, png = Path(path), Path(png)
    if png.suffix.lower() != ".png":
        raise AmapsError(f"--screenshot {png} must end in .png")
    folder = next((a for a in png.absolute().parents if a.exists()), None)
    if folder is None or not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise AmapsError(f"--screenshot {png}: cannot write into {folder}")
    check_recording(path)
    rid = recording_id(path)
    png.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("WGPU_BACKEND", "vulkan")
    env.setdefault("RUST_LOG", QUIET_LOG)
    deadline = time.monotonic() + timeout_s
    with tempfile.TemporaryDirectory() as tmp:
        rbl = Path(tmp) / "screenshot.rbl"
        rerun_log.blueprint(play_state="paused").save(rerun_log.APP_ID, str(rbl))
        port = free_port()
        cmd = [*rerun_cli(), "--headless", "--bind", HOST, "--port", str(port),
               "--window-size", window, "--hide-welcome-screen", str(path), str(rbl)]
        try:
            viewer = _launch(cmd, path, port, None, timeout_s, stdout, env)
        except AmapsError as exc:
            raise AmapsError(f"the headless viewer could not start ({exc}); a Vulkan "
                             "driver such as mesa-vulkan-drivers and WGPU_BACKEND=vulkan "
                             "are needed") from None
        with viewer:
            client = _viewer_client(grpc_url(port), deadline)
            end_ns = _wait_loaded(client, rid, rerun_log.TIMELINE, deadline)
            _call_until(deadline, "set the time cursor", client.set_time,
                        rerun_log.TIMELINE, duration=_ns(end_ns), play_state="paused")
            image = _settled_screenshot(client, deadline)
    png.write_bytes(image)
    return png


def _settled_screenshot(client, deadline: float, pause_s: float = 1.0) -> bytes:
    """Screenshots (PNG bytes) until two in a row are identical; that image."""
    last = None
    while True:
        image = _call_until(deadline, "take a screenshot", client.take_screenshot)
        if image == last:
            return image
        if time.monotonic() > deadline:
            raise AmapsError("the headless viewer's picture did not settle in time (the "
                             "plots were still loading)")
        last = image
        time.sleep(pause_s)


def _ns(t_ns: int):
    import numpy as np

    return np.timedelta64(int(t_ns), "ns")


def _call_until(deadline: float, what: str, fn, *args, **kwargs):
    """Call ``fn`` until it answers (the viewer times out under load) or the deadline."""
    while True:
        try:
            return fn(*args, **kwargs)
        except (TimeoutError, RuntimeError, ConnectionError) as exc:
            if time.monotonic() > deadline:
                msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise AmapsError(f"the headless viewer could not {what} in time: {msg}"
                                 ) from None
            time.sleep(1.0)


def _viewer_client(url: str, deadline: float):
    from rerun.experimental import ViewerClient

    return _call_until(deadline, "answer its control API", ViewerClient, url)


def _wait_loaded(client, rid: str, timeline: str, deadline: float) -> int:
    """Poll the viewer until recording ``rid`` has loaded; the end of ``timeline``, ns."""
    while True:
        state = _call_until(deadline, "report its state", client.get_state)
        recs = [r for r in state.recordings if str(r.store_id).endswith(rid)]
        ends = [t.end for r in recs for t in r.timelines if t.name == timeline]
        if not state.loading and ends and ends[0] is not None:
            return int(ends[0])
        if time.monotonic() > deadline:
            raise AmapsError("the headless viewer did not load the recording in time")
        time.sleep(0.5)

"""``amaps-mj replay``: open a Rerun recording (.rrd) in the viewer bundled with rerun-sdk.

The native viewer by default; ``--web`` serves the bundled web viewer on 127.0.0.1 and
prints its address; ``--screenshot PNG`` renders the recording headless (needs a Vulkan
driver, e.g. Debian's ``mesa-vulkan-drivers``; run with ``WGPU_BACKEND=vulkan``) with
the time cursor at the end of the run, and exits.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Annotated

import typer

from analytic.errors import AmapsError

RRD_MAGIC = b"RRF2"
"""The first bytes of an .rrd file (Rerun's encoded stream header)."""


def rerun_cli() -> list[str]:
    """The command that runs the wheel's ``rerun`` CLI with this interpreter."""
    exe = Path(sys.executable).with_name("rerun")
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "rerun"]


def check_recording(path: Path) -> None:
    """Raise AmapsError (one line) unless ``path`` is a readable Rerun recording."""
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
        from rerun.chunk import RrdReader

        with warnings.catch_warnings():  # a footer-less file is still read by a full scan
            warnings.simplefilter("ignore")
            entries = RrdReader(path).recordings()
        if not entries:
            raise AmapsError(f"{path} holds no Rerun recording")
    except AmapsError:
        raise
    except Exception as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise AmapsError(f"{path} is not a readable Rerun recording: {msg}") from None


def screenshot(path: Path, png: Path, window: str = "1280x720", timeout_s: float = 180.0) -> Path:
    """Render ``path`` headless to ``png`` (cursor at the end of the run)."""
    from amaps_mj import rerun_log

    png.parent.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env.setdefault("WGPU_BACKEND", "vulkan")
    with tempfile.TemporaryDirectory() as tmp:
        rbl = Path(tmp) / "screenshot.rbl"
        rerun_log.blueprint(play_state="following", whole_run_plots=False).save(
            rerun_log.APP_ID, str(rbl))
        cmd = [*rerun_cli(), "--headless", "--bind", "127.0.0.1", "--port", "0",
               "--window-size", window, "--screenshot-to", str(png), str(path), str(rbl)]
        try:
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True,
                                  timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired:
            raise AmapsError(f"the headless viewer did not finish in {timeout_s:g} s") from None
    if proc.returncode != 0 or not png.exists():
        raise AmapsError("the headless viewer could not render (a Vulkan driver such as "
                         "mesa-vulkan-drivers and WGPU_BACKEND=vulkan are needed)")
    return png


def register(app: typer.Typer) -> None:
    @app.command("replay")
    def replay_command(
        file: Annotated[Path, typer.Argument(help="A Rerun recording (.rrd), e.g. from "
                                                  "amaps-mj simulate --rrd FILE.")],
        web: Annotated[bool, typer.Option(
            "--web", help="Serve the bundled web viewer on 127.0.0.1 instead of the native "
                          "viewer, and print its address.")] = False,
        port: Annotated[int, typer.Option(help="Web viewer port (--web).")] = 9090,
        screenshot_png: Annotated[Path | None, typer.Option(
            "--screenshot", help="Render headless to this PNG and exit (needs a Vulkan "
                                 "driver).", show_default=False)] = None,
        window_size: Annotated[str, typer.Option(help="Screenshot size, WxH.")] = "1280x720",
    ):
        """Replay a recording in the Rerun viewer (native, web, or a headless screenshot)."""
        check_recording(file)
        if screenshot_png is not None:
            out = screenshot(file, screenshot_png, window_size)
            typer.echo(f"screenshot written to {out}")
            return
        if web:
            cmd = [*rerun_cli(), "--web-viewer", "--bind", "127.0.0.1",
                   "--web-viewer-port", str(port), str(file)]
            typer.echo(f"serving the Rerun web viewer at http://127.0.0.1:{port} "
                       "(Ctrl-C to stop)")
        else:
            cmd = [*rerun_cli(), str(file)]
        try:
            rc = subprocess.call(cmd)
        except OSError as exc:
            raise AmapsError(f"cannot start the Rerun viewer: {exc}") from None
        if rc not in (0, -2, 130):
            raise AmapsError(f"the Rerun viewer exited with status {rc}")

"""``amaps-mj replay``: open a Rerun recording (.rrd) in the viewer bundled with rerun-sdk.

A thin layer over :mod:`amaps_mj.replay`: the native viewer by default; ``--web`` serves
the bundled web viewer and prints the address that opens the recording; ``--screenshot
PNG`` renders the recording headless and exits (the PNG written whole; an existing one is
replaced only with ``--force``). Everything listens on 127.0.0.1, on free
ports unless ``--port``/``--web-port`` are given.
"""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Annotated

import typer

from analytic.errors import AmapsError


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def register(app: typer.Typer) -> None:
    @app.command("replay")
    def replay_command(
        file: Annotated[Path, typer.Argument(help="A Rerun recording (.rrd), e.g. from "
                                                  "amaps-mj simulate --rrd FILE.")],
        web: Annotated[bool, typer.Option(
            "--web", help="Serve the bundled web viewer on 127.0.0.1 instead of the native "
                          "viewer, and print the address that opens the recording.")] = False,
        port: Annotated[int | None, typer.Option(
            help="The viewer's gRPC port (default: a free one).",
            show_default=False)] = None,
        web_port: Annotated[int | None, typer.Option(
            help="The web viewer's HTTP port, with --web (default: a free one).",
            show_default=False)] = None,
        screenshot_png: Annotated[Path | None, typer.Option(
            "--screenshot", help="Render headless to this PNG and exit (needs a Vulkan "
                                 "driver).", show_default=False)] = None,
        window_size: Annotated[str, typer.Option(help="Screenshot size, WxH.")] = "1280x720",
        force: Annotated[bool, typer.Option(
            "--force", help="Replace an existing --screenshot file (refused "
                            "otherwise).")] = False,
    ):
        """Replay a recording in the Rerun viewer (native, web, or a headless screenshot)."""
        from amaps_mj import replay

        if screenshot_png is not None:  # the PNG is checked first, then the recording
            out = replay.screenshot(file, screenshot_png, window_size, force=force)
            typer.echo(f"screenshot written to {out}")
            return
        replay.check_recording(file)
        if web_port is not None and not web:
            raise AmapsError("--web-port needs --web")
        viewer = replay.start_viewer(file, web=web, port=port, web_port=web_port)
        # The viewer runs in a process group of its own: end it on SIGTERM as on Ctrl-C.
        previous = signal.signal(signal.SIGTERM, _interrupt)
        try:
            if web:
                typer.echo(f"Rerun web viewer ready; open {viewer.url} (Ctrl-C to stop)")
            else:
                typer.echo(f"Rerun viewer ready (gRPC {viewer.url}; Ctrl-C to stop)")
            rc = viewer.wait()
        except KeyboardInterrupt:
            rc = 0
        finally:
            viewer.stop()
            signal.signal(signal.SIGTERM, previous)
        if rc not in (0, -2, -15, 130):
            hint = "" if web else " (no display? try --web)"
            said = viewer.error_line()  # the viewer's own message, kept by stop()
            raise AmapsError(f"the Rerun viewer exited with status {rc}"
                             f"{f': {said}' if said else ''}{hint}")

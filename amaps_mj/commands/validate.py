"""``amaps-mj validate``: the MuJoCo integrator matrix against exact and analytic references.

Writes ``README.md`` (the report), PNG figures and ``results.json`` into ``--out``
(default ``reports/validation``). ``--quick`` runs a reduced matrix (fewer steps, shorter
windows) in well under 2 minutes; the full matrix uses both cores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import console


def register(app: typer.Typer) -> None:
    @app.command("validate")
    def validate_command(
        out: Annotated[Path, typer.Option(help="Folder for README.md, PNGs and JSON.")] = Path(
            "reports/validation"),
        quick: Annotated[bool, typer.Option(
            "--quick", help="A reduced set (for tests and a first look).")] = False,
        workers: Annotated[int | None, typer.Option(
            help="Worker processes (default: 2, both cores).")] = None,
        progress: Annotated[bool, typer.Option(help="Show progress bars.")] = True,
    ):
        """Validate MuJoCo's integrators against exact and analytic references."""
        from amaps_mj.reports import validate
        from analytic.errors import AmapsError

        if workers is not None and workers < 1:
            raise AmapsError(f"--workers must be at least 1, got {workers}")
        res = validate.compute(quick=quick, workers=workers, progress=progress,
                               console=console)
        files = validate.write_report(res, out)
        console.print(f"validate ({res['mode']}): {res['wall_s']:.1f} s; report "
                      f"{files['markdown']}, data {files['json']}, "
                      f"{len(files['figures'])} figures in {out}/", markup=False)

"""``amaps-mj reproduce``: the paper's Table 2, Fig. 7, Fig. 8 and the full transition.

Writes ``README.md`` (the report), PNG figures and ``results.json`` into ``--out``
(default ``reports/paper``). ``--quick`` runs a reduced set (cases A, B, K; 2 h analytic,
82 min MuJoCo) in well under 2 minutes; the full set uses both cores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import console


def register(app: typer.Typer) -> None:
    @app.command("reproduce")
    def reproduce_command(
        out: Annotated[Path, typer.Option(help="Folder for README.md, PNGs and JSON.")] = Path(
            "reports/paper"),
        quick: Annotated[bool, typer.Option(
            "--quick", help="A reduced set (for tests and a first look).")] = False,
        workers: Annotated[int | None, typer.Option(
            help="Worker processes (default: 2, both cores).")] = None,
        progress: Annotated[bool, typer.Option(help="Show progress bars.")] = True,
    ):
        """Reproduce the paper's results with every engine and write the report."""
        from amaps_mj.reports import reproduce
        from analytic.errors import AmapsError

        if workers is not None and workers < 1:
            raise AmapsError(f"--workers must be at least 1, got {workers}")
        res = reproduce.compute(quick=quick, workers=workers, progress=progress,
                                console=console)
        files = reproduce.write_report(res, out)
        console.print(f"reproduce ({res['mode']}): {res['wall_s']:.1f} s; report "
                      f"{files['markdown']}, data {files['json']}, "
                      f"{len(files['figures'])} figures in {out}/", markup=False)

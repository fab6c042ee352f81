"""``amaps-mj reproduce`` and ``amaps-mj validate``: the testbed's two public reports.

reproduce: the paper's Table 2, Fig. 7, Fig. 8 and the full transition (default
``reports/paper``; ``--quick``: cases A, B, K, 2 h analytic, 82 min MuJoCo).
validate: the MuJoCo integrator matrix against exact and analytic references
(default ``reports/validation``; ``--quick``: fewer steps, shorter windows).
Each writes ``README.md`` (the report), PNG figures and ``results.json`` into
``--out``; ``--quick`` runs in well under 2 minutes, the full sets use both cores.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import console
from analytic.errors import AmapsError

REPORTS = {
    # command: (module in amaps_mj.reports, default folder, help)
    "reproduce": ("reproduce", "reports/paper",
                  "Reproduce the paper's results with every engine and write the report."),
    "validate": ("validate", "reports/validation",
                 "Validate MuJoCo's integrators against exact and analytic references."),
}


def _register_report(app: typer.Typer, name: str, module: str, default_out: str,
                     help_text: str) -> None:
    def report_command(
        out: Annotated[Path, typer.Option(help="Folder for README.md, PNGs and JSON.")] = Path(
            default_out),
        quick: Annotated[bool, typer.Option(
            "--quick", help="A reduced set (for tests and a first look).")] = False,
        workers: Annotated[int | None, typer.Option(
            help="Worker processes (default: 2, both cores).")] = None,
        progress: Annotated[bool, typer.Option(help="Show progress bars.")] = True,
    ):
        if workers is not None and workers < 1:
            raise AmapsError(f"--workers must be at least 1, got {workers}")
        report = importlib.import_module(f"amaps_mj.reports.{module}")
        res = report.compute(quick=quick, workers=workers, progress=progress, console=console)
        files = report.write_report(res, out)
        console.print(f"{name} ({res['mode']}): {res['wall_s']:.1f} s; report "
                      f"{files['markdown']}, data {files['json']}, "
                      f"{len(files['figures'])} figures in {out}/", markup=False)

    app.command(name, help=help_text)(report_command)


def register(app: typer.Typer) -> None:
    for name, (module, default_out, help_text) in REPORTS.items():
        _register_report(app, name, module, default_out, help_text)

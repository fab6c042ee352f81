"""``amaps-mj reproduce`` and ``amaps-mj validate``: the testbed's two public reports.

reproduce: the paper's Table 2, Fig. 7, Fig. 8 and the full transition (default
``reports/paper``; ``--quick``: cases A, B, K, 2 h analytic, 82 min MuJoCo).
validate: every available engine's integrators against exact and analytic references
(default ``reports/validation``; ``--quick``: the finest steps of the full grid, the same
windows and thresholds); ``--engine NAME`` (repeatable) restricts it; ``--baseline FILE``
compares every metric with a committed result. Exit status 1 (one line naming them) when a
check fails, a metric regressed against the baseline or the baseline cannot be compared
(metrics without a partner, non-finite values, nothing compared); 2 for bad input (an unreadable
baseline, an unknown engine).
Each writes ``README.md`` (the report), PNG figures and ``results.json`` into
``--out``, each file whole (temporary file, then rename), and refuses, before any run, an
``--out`` that is a file, cannot be written, or already holds its report unless
``--force``; ``--quick`` is a smaller study (minutes, not hours) that says what it cannot
determine (default folder
``out/reports-quick/<folder>``; a committed full-report folder is refused), the full sets
use both cores. ``--json`` prints one summary object on stdout (human lines to stderr).
SIGINT/SIGTERM while the runs go: one line (no report written), exit status 130.
"""

from __future__ import annotations

import contextlib
import importlib
import sys
from pathlib import Path
from typing import Annotated

import typer

from amaps_mj.cli_common import JsonOption, complete_engine, emit_json, out_console
from amaps_mj.reports.common import QUICK_ROOT, REPORT_FILES, json_summary, report_out_dir
from analytic.errors import AmapsError

REPORTS = {
    # command: (module in amaps_mj.reports, default folder, help)
    "reproduce": ("reproduce", "reports/paper",
                  "Reproduce the paper's results with every engine and write the report."),
    "validate": ("validate", "reports/validation",
                 "Validate every engine's integrators against exact and analytic references "
                 "(exit 1 when a check fails or a metric regressed)."),
    "dampers": ("dampers", "reports/dampers",
                "Compare ring-damper configurations (configs/dampers/*.toml) and write the "
                "report."),
    "friction-law": ("friction_law", "reports/paper",
                     "The laminar-turbulent friction law against Blasius: friction-law.md."),
    "benchmarks": ("benchmarks", "reports/benchmarks",
                   "Run every available engine over the closed-form benchmark problems "
                   "(exit 1 when an engine disagrees with a closed form)."),
}
COMMITTED = tuple(folder for _, folder, _ in REPORTS.values())
"""The committed full reports: a --quick run never writes into them."""


@contextlib.contextmanager
def _interrupted_report(name: str, out_dir: Path):
    """SIGINT/SIGTERM while the runs go: one line saying that nothing was kept (a report
    is written once every run is done; the workers are stopped at once, silently), exit
    status 130."""
    try:
        yield
    except KeyboardInterrupt:
        print(f"amaps-mj: interrupted: nothing written to {out_dir} (the {name} report is "
              "written once all its runs are done)", file=sys.stderr)
        raise typer.Exit(130) from None


def _out_option(default_out: str):
    """The --out option of a report command (its default and its --quick folder)."""
    quick_out = QUICK_ROOT / Path(default_out).name
    return typer.Option(
        None, help=f"Folder for README.md, PNGs and JSON (default {default_out}; with --quick "
             f"{quick_out}: a committed report folder is refused).", show_default=False)


def _register_report(app: typer.Typer, name: str, module: str, default_out: str,
                     help_text: str) -> None:
    out_option = _out_option(default_out)

    def report_command(
        out: Path | None = out_option,
        quick: Annotated[bool, typer.Option(
            "--quick", help="A reduced set (for tests and a first look).")] = False,
        workers: Annotated[int | None, typer.Option(
            help="Worker processes (default: 2, both cores).")] = None,
        progress: Annotated[bool, typer.Option(help="Show progress bars.")] = True,
        force: Annotated[bool, typer.Option(
            "--force", help="Replace the report an --out folder already holds (refused "
                            "otherwise).")] = False,
        as_json: JsonOption = False,
    ):
        if workers is not None and workers < 1:
            raise AmapsError(f"--workers must be at least 1, got {workers}")
        report = importlib.import_module(f"amaps_mj.reports.{module}")
        out_dir = report_out_dir(out, quick, default_out, COMMITTED, force,
                                 getattr(report, "REPORT_FILES", REPORT_FILES))
        con = out_console(as_json)
        with _interrupted_report(name, out_dir):
            res = report.compute(quick=quick, workers=workers, progress=progress,
                                 console=con)
        files = report.write_report(res, out_dir)
        con.print(f"{name} ({res['mode']}): {res['wall_s']:.1f} s; report "
                  f"{files['markdown']}, data {files['json']}, "
                  f"{len(files['figures'])} figures in {out_dir}/", markup=False)
        if as_json:
            emit_json(json_summary(name, res, files, report.key_results(res)))
        failures = getattr(report, "failures", None)  # a report with verdicts declares them
        found = failures(res) if failures is not None else []
        if found:
            print(f"amaps-mj: {name}: {len(found)} verdict(s) failed: {', '.join(found)}",
                  file=sys.stderr)
            raise typer.Exit(1)

    app.command(name, help=help_text)(report_command)


def _validated_engines() -> str:
    """The registered engines with a validation plan (the others are references)."""
    from amaps_mj.engines import registry

    return ", ".join(n for n, e in registry.items()
                     if getattr(e, "validation", None) is not None)


def _register_validate(app: typer.Typer, default_out: str, help_text: str) -> None:
    out_option = _out_option(default_out)

    def validate_command(
        out: Path | None = out_option,
        quick: Annotated[bool, typer.Option(
            "--quick", help="The finest steps of the full grid (same windows and "
                            "thresholds).")] = False,
        engine: Annotated[list[str] | None, typer.Option(
            "--engine", help=f"An engine to validate: {_validated_engines()} (repeatable; "
                             "default: every available one).", show_default=False,
            autocompletion=complete_engine)] = None,
        baseline: Annotated[Path | None, typer.Option(
            "--baseline", help="A validate results.json to compare every metric with "
                               "(e.g. reports/validation/results.json); exit 1 on a "
                               "regression or when it cannot be compared (metrics "
                               "without a partner, non-finite values).",
            show_default=False)] = None,
        workers: Annotated[int | None, typer.Option(
            help="Worker processes (default: 2, both cores).")] = None,
        progress: Annotated[bool, typer.Option(help="Show progress bars.")] = True,
        force: Annotated[bool, typer.Option(
            "--force", help="Replace the report an --out folder already holds (refused "
                            "otherwise).")] = False,
        as_json: JsonOption = False,
    ):
        from amaps_mj.reports import baseline as bl
        from amaps_mj.reports import validate as va

        if workers is not None and workers < 1:
            raise AmapsError(f"--workers must be at least 1, got {workers}")
        base = bl.load(baseline) if baseline is not None else None  # before any run
        va.engines_under_test(engine)  # an unknown or unavailable engine: one line
        out_dir = report_out_dir(out, quick, default_out, COMMITTED, force)
        con = out_console(as_json)
        with _interrupted_report("validate", out_dir):
            res = va.compute(quick=quick, workers=workers, progress=progress, console=con,
                             engines=engine)
        files = va.write_report(res, out_dir)
        con.print(f"validate ({res['mode']}): {res['wall_s']:.1f} s; report "
                  f"{files['markdown']}, data {files['json']}, "
                  f"{len(files['figures'])} figures in {out_dir}/", markup=False)
        key = va.key_results(res)
        cmp = None
        if base is not None:
            cmp = bl.compare(res, base)
            for line in bl.lines(cmp, baseline):
                con.print(line, markup=False)
            key["baseline"] = {"file": str(baseline), **cmp}
        if as_json:
            emit_json(json_summary("validate", res, files, key))
        failed = va.failed_checks(res)
        problems = []
        if failed:
            problems.append(f"{len(failed)} check(s) failed: {', '.join(failed)}")
        if cmp is not None and cmp["regressions"]:
            problems.append(f"{len(cmp['regressions'])} regression(s) against {baseline}: "
                            f"{', '.join(cmp['regressions'])}")
        if cmp is not None and cmp["cannot_compare"]:
            problems.append(f"the baseline {baseline} cannot be compared "
                            f"({cmp['compared']} metrics compared): "
                            f"{'; '.join(cmp['cannot_compare'])}")
        if problems:
            print(f"amaps-mj: validate: {'; '.join(problems)}", file=sys.stderr)
            raise typer.Exit(1)

    app.command("validate", help=help_text)(validate_command)


def register(app: typer.Typer) -> None:
    for name, (module, default_out, help_text) in REPORTS.items():
        if name == "validate":
            _register_validate(app, default_out, help_text)
        else:
            _register_report(app, name, module, default_out, help_text)

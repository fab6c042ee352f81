"""One look for every progress bar of the testbed: what is done, elapsed time and ETA.

Bars are drawn on stderr, so that stdout carries only a command's result (a summary, a
table, one JSON object) and can be piped or redirected as it is.
"""

from __future__ import annotations

import sys


def bar_console(console=None):
    """The console a bar is drawn on: ``console`` unless it writes to stdout (or is None),
    else a console of stderr (a bar never goes to stdout)."""
    if console is not None and console.file is not sys.stdout:
        return console
    from rich.console import Console

    return Console(stderr=True, highlight=False)


def progress_bar(console, count: str, *, enabled: bool = True, transient: bool = True,
                 description: str = "[bold]{task.description}"):
    """A rich ``Progress`` on stderr (:func:`bar_console` of ``console``): description,
    bar, ``count`` (a rich column or a format text such as
    ``"{task.completed:.0f}/{task.total:.0f} s of motion"``), elapsed time and the
    estimated time remaining. ``enabled=False`` shows nothing.

    While the bar is shown, lines written to stdout are printed above it only when stdout
    is the same terminal; stdout piped elsewhere is left alone (rich would otherwise send
    them to the bar's stream)."""
    from rich.progress import (
        BarColumn,
        Progress,
        ProgressColumn,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    count_column = count if isinstance(count, ProgressColumn) else TextColumn(count)
    return Progress(TextColumn(description), BarColumn(), count_column, TimeElapsedColumn(),
                    TextColumn("ETA"), TimeRemainingColumn(), console=bar_console(console),
                    disable=not enabled, transient=transient,
                    redirect_stdout=_isatty(sys.stdout))


def _isatty(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # closed or not a file
        return False

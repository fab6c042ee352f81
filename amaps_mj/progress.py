"""One look for every progress bar of the testbed: what is done, elapsed time and ETA."""

from __future__ import annotations


def progress_bar(console, count: str, *, enabled: bool = True, transient: bool = True,
                 description: str = "[bold]{task.description}"):
    """A rich ``Progress``: description, bar, ``count`` (a rich column or a format text
    such as ``"{task.completed:.0f}/{task.total:.0f} s of motion"``), elapsed time and the
    estimated time remaining. ``enabled=False`` shows nothing."""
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
                    TextColumn("ETA"), TimeRemainingColumn(), console=console,
                    disable=not enabled, transient=transient)

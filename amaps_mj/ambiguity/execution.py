"""How a sweep is run from a command or a report: workers, scheduler, store, progress bar."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from amaps_mj.ambiguity.scheduling import run_sweep
from amaps_mj.ambiguity.spec import SweepSpec


@dataclass(frozen=True)
class Execution:
    """Where the runs go and how progress shows (shared by sweeps, maps and comparisons).

    ``workers``: local processes (None: all cores); ``scheduler``: a Dask scheduler
    address instead; ``out_dir``: the folder of the streamed results (None: memory only);
    ``console``: a rich Console for the progress bar (None: rich's default);
    ``progress``: show the bar; ``threads``: MuJoCo runs on ``workers`` rollout threads
    in this process (:mod:`amaps_mj.ambiguity.threads`) instead of processes;
    ``batch_width``: runs stepped together on an engine with a batch path (None: the
    engine's default)."""

    workers: int | None = None
    scheduler: str | None = None
    out_dir: Path | None = None
    console: object | None = None
    progress: bool = True
    threads: bool = False
    batch_width: int | None = None

    def __post_init__(self):
        # The counts' stated domains (analytic.domain), before any folder or file.
        from analytic import domain
        from analytic.errors import AmapsError

        if self.workers is not None:
            domain.check("workers", self.workers, "workers (--workers)", AmapsError)
        if self.batch_width is not None:
            domain.check("batch_width", self.batch_width, "batch_width (--batch-width)",
                         AmapsError)


def _progress(console, label: str, enabled: bool):
    from rich.progress import MofNCompleteColumn

    from amaps_mj.progress import progress_bar

    safe = label.replace("{", "(").replace("}", ")").replace("[", "(").replace("]", ")")
    return progress_bar(console, MofNCompleteColumn(), enabled=enabled,
                        description=f"[bold]{safe}")


def sweep_with_progress(spec: SweepSpec, n: int, run: Execution, label: str) -> dict:
    """:func:`run_sweep` of runs 0..n-1 with a progress bar labelled ``label``."""
    with _progress(run.console, label, run.progress) as bar:
        task = bar.add_task(label, total=n)

        def on_record(_r, done, total):
            bar.update(task, completed=done, total=total)

        return run_sweep(spec, n, workers=run.workers, scheduler=run.scheduler,
                         out_dir=run.out_dir, on_record=on_record, threads=run.threads,
                         batch_width=run.batch_width)

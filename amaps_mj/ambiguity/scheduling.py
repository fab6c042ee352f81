"""Where the runs of a sweep execute: this process, a local process pool, MuJoCo's rollout
threads in this process (:mod:`amaps_mj.ambiguity.threads`), Dask, or the engine's batch
path (:mod:`amaps_mj.ambiguity.batch`: the MJX engine steps ``batch_width`` runs together
in this process; asked of the engine, not chosen by its name).

:func:`run_sweep` checks everything first (N, workers, the spec and its engine options,
the output folder, the scheduler), then runs the missing indices in blocks and appends
each finished run to the store as it arrives.

Interrupts: while a sweep runs, SIGINT and SIGTERM (in the main thread) stop it. The
parent stops submitting, cancels the blocks not started, keeps every finished run (also
the blocks that finished but were not yet collected), terminates the pool's workers and
raises :class:`SweepInterrupted` (a KeyboardInterrupt) saying how many runs the store
holds; started again, the sweep resumes from them. Local workers ignore SIGINT (a Ctrl-C
reaches the whole process group; only the parent acts on it). A run is never cut
half-way into the store: the signal is held while a block of records is written.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
import time
from collections.abc import Callable
from pathlib import Path

from amaps_mj.ambiguity.batch import has_batch_path, run_as_batches
from amaps_mj.ambiguity.runner import prepare_workers, run_block
from amaps_mj.ambiguity.spec import SweepSpec
from amaps_mj.ambiguity.stats import summarize
from amaps_mj.ambiguity.store import RunStore, check_out_dir
from amaps_mj.interrupts import note_stopping
from amaps_mj.pool import stop_workers, worker_init
from analytic.errors import AmapsError

DASK_POLL_S = 1.0
"""How often a Dask sweep without a finished block looks at its cluster, s."""
DASK_NO_WORKER_S = 30.0
"""How long a Dask sweep waits while its scheduler has no worker, s (a worker restarted by
its nanny is back within seconds; a worker that is gone for good ends the sweep)."""


class SweepLost(AmapsError):
    """A Dask sweep whose cluster went away (the scheduler, or every worker); the store
    keeps its finished runs. ``summary``: the sweep's result over them (``lost``)."""

    def __init__(self, reason: str, kept: int, total: int, path: Path | None,
                 summary: dict):
        where = f"kept in {path}" if path else "finished (not kept: no --out)"
        super().__init__(f"{reason}: {kept} of {total} runs {where}")
        self.kept, self.total, self.path, self.summary = kept, total, path, summary


class SweepInterrupted(KeyboardInterrupt):
    """A sweep stopped by SIGINT or SIGTERM; the store keeps its finished runs.

    ``summary`` is :func:`run_sweep`'s result over the runs kept (with ``interrupted``)."""

    def __init__(self, kept: int, total: int, path: Path | None, signum: int | None,
                 summary: dict):
        where = f"kept in {path}" if path else "finished (not kept: no --out)"
        super().__init__(f"interrupted: {kept} of {total} runs {where}")
        self.kept, self.total, self.path, self.signum = kept, total, path, signum
        self.summary = summary


class _Interrupts:
    """SIGINT/SIGTERM to KeyboardInterrupt for the duration of a sweep (main thread only).

    Only the first signal raises; :meth:`hold` defers it past a critical section (the
    writing of a block of records), so a record is written whole or not at all."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.signum: int | None = None
        self._raised = False
        self._held = 0
        self._old: dict = {}

    def __enter__(self):
        import multiprocessing as mp

        # Not in a worker process (a report's pool runs sweeps): the parent stops it.
        if (threading.current_thread() is threading.main_thread()
                and mp.parent_process() is None):
            for s in self.SIGNALS:
                if signal.getsignal(s) is not signal.SIG_IGN:  # a pool worker's SIGINT,
                    self._old[s] = signal.signal(s, self._handle)  # nohup: stay ignored
        return self

    def __exit__(self, *exc):
        for s, old in self._old.items():
            signal.signal(s, signal.SIG_DFL if old is None else old)
        self._old.clear()

    def _handle(self, signum, _frame):
        if self.signum is None:
            self.signum = signum
            note_stopping()  # the command line ignores the signals that follow
            if not self._held:
                self._raised = True
                raise KeyboardInterrupt

    @contextlib.contextmanager
    def hold(self):
        self._held += 1
        try:
            yield
        finally:
            self._held -= 1
        if not self._held and self.signum is not None and not self._raised:
            self._raised = True
            raise KeyboardInterrupt


def _blocks(indices: list[int], n_workers: int) -> list[list[int]]:
    """Split into tasks: small enough to balance and stream, big enough to amortize."""
    size = max(1, min(16, len(indices) // (8 * max(1, n_workers)) or 1))
    return [indices[k:k + size] for k in range(0, len(indices), size)]


def _connect(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise AmapsError("--scheduler needs Dask: pip install 'amaps-mj[dask]'") from None
    try:
        return Client(address, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise AmapsError(f"cannot reach the Dask scheduler at {address}: {msg}") from None


def _collect_finished(futs, taken: set, take) -> None:
    """Keep the blocks that finished but were not collected yet."""
    for f in futs:
        if f not in taken and f.done() and not f.cancelled() and f.exception() is None:
            taken.add(f)
            take(f.result())


def _run_local(spec: SweepSpec, todo: list[int], nw: int, take) -> None:
    if nw == 1 or len(todo) <= 1:
        for b in _blocks(todo, 1):
            take(run_block(spec, b))
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    prepare_workers(spec)
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
    pool = ProcessPoolExecutor(max_workers=nw, mp_context=ctx, initializer=worker_init)
    futs, taken = [], set()
    try:
        futs = [pool.submit(run_block, spec, b) for b in _blocks(todo, nw)]
        for fut in as_completed(futs):
            taken.add(fut)
            take(fut.result())
    except BaseException:
        _collect_finished(futs, taken, take)
        # Not f.cancel(): the executor fails its pending futures itself once its workers
        # are gone (cancelling them first makes its manager thread raise in Python 3.11).
        stop_workers(pool)
        _collect_finished(futs, taken, take)  # a block that ended meanwhile
        raise
    pool.shutdown(wait=True)


class _Lost(Exception):
    """The Dask cluster stopped serving the sweep (the reason, without the counts)."""


@contextlib.contextmanager
def _dask_quiet():
    """distributed's own log lines off for the duration (a lost connection logs tracebacks
    from its background tasks); the sweep says in one line what happened instead. After a
    lost cluster they stay off: the closed client's reconnect task still logs its end when
    the event loop stops, after the sweep has returned."""
    import logging

    names = ["distributed"] + [n for n in logging.root.manager.loggerDict
                               if n.startswith("distributed.")]
    old = {n: logging.getLogger(n).level for n in names}
    for n in names:
        logging.getLogger(n).setLevel(logging.CRITICAL + 1)
    lost = False
    try:
        yield
    except _Lost:
        lost = True
        raise
    finally:
        if not lost:
            for n, level in old.items():
                logging.getLogger(n).setLevel(level)


def _dask_health(client, address: str, no_worker_since: float | None) -> float | None:
    """Raise :class:`_Lost` when the scheduler is gone or has had no worker for
    :data:`DASK_NO_WORKER_S`; return when the scheduler last had none (None: it has)."""
    if client.status != "running":
        raise _Lost(f"lost the Dask scheduler at {address}")
    try:
        n = len(client.scheduler_info().get("workers", {}))
    except (OSError, TimeoutError) as exc:
        raise _Lost(f"lost the Dask scheduler at {address}") from exc
    if n:
        return None
    now = time.monotonic()
    if no_worker_since is None:
        return now
    if now - no_worker_since > DASK_NO_WORKER_S:
        raise _Lost(f"the Dask scheduler at {address} has had no worker for "
                    f"{DASK_NO_WORKER_S:g} s")
    return no_worker_since


def _run_dask(client, spec: SweepSpec, todo: list[int], take, address: str) -> None:
    """The blocks on the Dask cluster, each kept as it finishes. A bounded wait: every
    :data:`DASK_POLL_S` without a finished block, the scheduler is asked for its workers
    (:func:`_dask_health`); a worker lost while running a block makes Dask run it again
    elsewhere, until ``distributed.scheduler.allowed-failures`` such losses mark the block
    KilledWorker, which ends the sweep like a lost cluster."""
    from distributed import CancelledError, KilledWorker, wait

    futs, taken = [], set()
    try:
        nw = max(1, len(client.scheduler_info().get("workers", {})))
        futs = [client.submit(run_block, spec, b, pure=False) for b in _blocks(todo, nw)]
        pending, no_worker_since = set(futs), None
        while pending:
            try:
                done, _ = wait(list(pending), timeout=DASK_POLL_S,
                               return_when="FIRST_COMPLETED")
            except TimeoutError:
                done = set()
            except CancelledError as exc:  # the client cancels them when the scheduler goes
                raise _Lost(f"lost the Dask scheduler at {address}"
                            if client.status != "running" else
                            f"the Dask scheduler at {address} cancelled the sweep") from exc
            for f in done:
                pending.discard(f)
                if f.status == "finished":
                    taken.add(f.key)
                    take(f.result())
                elif f.status == "error" and not isinstance(f.exception(), KilledWorker):
                    f.result()  # the run's own error: raised as it is
                else:  # cancelled (the scheduler went away), lost, or KilledWorker
                    raise _Lost(f"lost the Dask scheduler at {address}"
                                if f.status != "error" else
                                f"Dask workers died running a block of runs ({address})")
            if not done:
                no_worker_since = _dask_health(client, address, no_worker_since)
    except BaseException:
        for f in futs:  # finished but not collected yet: keep them
            if f.key not in taken and f.status == "finished":
                taken.add(f.key)
                with contextlib.suppress(Exception):  # its data may be gone with a worker
                    take(f.result(timeout=DASK_POLL_S))
        with contextlib.suppress(Exception):  # nothing to cancel on a lost scheduler
            client.cancel(futs)
        raise
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=DASK_POLL_S)


def run_sweep(spec: SweepSpec, n: int, workers: int | None = None,
              scheduler: str | None = None, out_dir: Path | None = None,
              on_record: Callable[[dict, int, int], None] | None = None,
              stop_after: int | None = None, threads: bool = False,
              batch_width: int | None = None) -> dict:
    """Run (or resume) runs 0..n-1 of ``spec``; returns the summary with wall time.

    ``workers``: local processes (default all cores; 1 runs in this process).
    ``threads``: MuJoCo runs in this process on ``workers`` of MuJoCo's rollout threads
    instead (:mod:`amaps_mj.ambiguity.threads`). An engine with a batch path runs in this
    process instead, ``batch_width`` runs at a time (None: the engine's default;
    ``workers`` does not apply).
    ``scheduler``: the address of a Dask distributed scheduler instead. ``stop_after``
    stops after that many new runs (to test resume). Raises :class:`SweepInterrupted`
    on SIGINT/SIGTERM (the finished runs kept).
    """
    from analytic import domain

    n = domain.check("n", n, "n (--n)", AmapsError)
    if spec.grid and n > spec.grid_size():
        raise AmapsError(f"the grid has {spec.grid_size()} points, asked for {n}")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise AmapsError(f"--workers must be at least 1, got {workers!r}")
    if batch_width is not None and (isinstance(batch_width, bool)
                                    or not isinstance(batch_width, int) or batch_width < 1):
        raise AmapsError(f"--batch-width must be at least 1, got {batch_width!r}")
    spec.validate()
    if batch_width is not None and not has_batch_path(spec):
        raise AmapsError(f"--batch-width applies to an engine with a batch path (mjx, warp); "
                         f"the {spec.engine} engine runs one run per worker: use --workers")
    if threads:
        from amaps_mj.ambiguity.threads import check_threads

        check_threads(spec)
        if scheduler:
            raise AmapsError("give --threads or --scheduler, not both")
    if out_dir is not None:
        check_out_dir(out_dir)
    client = _connect(scheduler) if scheduler else None  # fail fast, before any run
    try:
        store = RunStore(out_dir, spec)
    except BaseException:
        if client is not None:
            client.close()
        raise
    resumed = sum(1 for i in store.records if i < n)
    todo = [i for i in range(n) if i not in store.records]
    if stop_after is not None:
        todo = todo[:stop_after]
    wall0 = time.perf_counter()
    done = 0
    interrupts = _Interrupts()

    def take(recs):
        nonlocal done
        with interrupts.hold():
            for r in recs:
                store.add(r)
                done += 1
                if on_record is not None:
                    on_record(r, done + resumed, n)

    interrupted, lost = False, None
    try:
        with interrupts:
            try:
                if client is not None:
                    used = f"dask:{scheduler}"
                    with _dask_quiet():
                        _run_dask(client, spec, todo, take, scheduler)
                elif threads:
                    from amaps_mj.ambiguity.threads import run_threads

                    nw = (os.cpu_count() or 1) if workers is None else workers
                    used = f"threads:{nw}"
                    run_threads(spec, todo, nw, take)
                elif has_batch_path(spec):
                    info: dict = {}
                    used = f"{spec.engine} batches"
                    run_as_batches(spec, todo, width=batch_width, take=take, info=info)
                    if info:
                        used = f"{spec.engine} batches of {info['width']}"
                else:
                    nw = (os.cpu_count() or 1) if workers is None else workers
                    used = f"local:{nw}"
                    _run_local(spec, todo, nw, take)
            except KeyboardInterrupt:
                interrupted = True
            except _Lost as exc:
                lost = str(exc)
            except Exception:
                if interrupts.signum is None:
                    raise
                interrupted = True  # a worker ended by the same signal (process group)
    finally:
        store.close()
    wall = time.perf_counter() - wall0
    records = [store.records[i] for i in range(n) if i in store.records]
    out = summarize(records)
    out.update({"wall_s": wall, "new_runs": done, "resumed_runs": resumed,
                "complete": len(records) == n, "workers": used,
                "results_file": str(store.path) if store.path else None,
                "spec": spec.describe() | {"config_toml": None}, "key": spec.key()})
    if store.notes:
        out["notes"] = list(store.notes)
    out["records"] = records
    if interrupted:
        out["interrupted"] = True
        raise SweepInterrupted(len(records), n, store.path, interrupts.signum, out)
    if lost is not None:
        out["lost"] = lost
        raise SweepLost(lost, len(records), n, store.path, out)
    return out

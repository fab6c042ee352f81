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
from analytic.errors import AmapsError

STOP_WORKERS_WAIT_S = 2.0
"""How long terminated workers get to exit before they are killed, s."""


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
        if threading.current_thread() is threading.main_thread():
            for s in self.SIGNALS:
                self._old[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc):
        for s, old in self._old.items():
            signal.signal(s, signal.SIG_DFL if old is None else old)
        self._old.clear()

    def _handle(self, signum, _frame):
        if self.signum is None:
            self.signum = signum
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


def _worker_init() -> None:
    """Pool workers: SIGINT is the parent's business; SIGTERM ends the worker (the
    parent's handler, inherited by fork, is reset)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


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


def _stop_workers(pool) -> None:
    """Terminate a ProcessPoolExecutor's workers now (cancelling is not enough: a block
    already started runs to its end)."""
    stop = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if stop is not None:
        stop()
    else:  # no public API before 3.14: the executor's own table of its processes
        procs = list((getattr(pool, "_processes", None) or {}).values())
        for p in procs:
            if p.is_alive():
                p.terminate()
        deadline = time.monotonic() + STOP_WORKERS_WAIT_S
        for p in procs:
            p.join(max(0.0, deadline - time.monotonic()))
            if p.is_alive():
                p.kill()
                p.join(1.0)
    # Wait for the executor's manager thread: it sees the dead workers, fails the pending
    # futures and closes its pipes. Not waiting races its cleanup against the one at
    # interpreter exit (a traceback seen once on a loaded machine).
    pool.shutdown(wait=True)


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
    pool = ProcessPoolExecutor(max_workers=nw, mp_context=ctx, initializer=_worker_init)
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
        _stop_workers(pool)
        _collect_finished(futs, taken, take)  # a block that ended meanwhile
        raise
    pool.shutdown(wait=True)


def _run_dask(client, spec: SweepSpec, todo: list[int], take) -> None:
    from distributed import as_completed

    futs, taken = [], set()
    try:
        nw = max(1, len(client.scheduler_info().get("workers", {})))
        futs = [client.submit(run_block, spec, b, pure=False) for b in _blocks(todo, nw)]
        for fut in as_completed(futs):
            taken.add(fut.key)
            take(fut.result())
    except BaseException:
        for f in futs:  # finished but not collected yet: keep them
            if f.key not in taken and f.status == "finished":
                taken.add(f.key)
                take(f.result())
        client.cancel(futs)
        raise
    finally:
        client.close()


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

    interrupted = False
    try:
        with interrupts:
            try:
                if client is not None:
                    used = f"dask:{scheduler}"
                    _run_dask(client, spec, todo, take)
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
    return out

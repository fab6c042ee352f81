"""Local process pools that stop on SIGINT/SIGTERM without a worker's word.

A Ctrl-C from a terminal reaches the whole process group: the parent and every worker.
Workers started here ignore SIGINT (:func:`worker_init`; the parent alone decides what an
interrupt does) and end silently on SIGTERM, the signal the parent stops them with
(:func:`stop_workers`: terminate, wait at most :data:`STOP_WORKERS_WAIT_S`, then kill).
So an interrupted pool prints no worker traceback, and its shutdown takes a bounded time
whatever the workers were running (a running task is not waited for).

:func:`process_pool` is the pool of the reports (:func:`amaps_mj.reports.common.run_tasks`)
and of the local sweeps (:mod:`amaps_mj.ambiguity.scheduling`).
"""

from __future__ import annotations

import contextlib
import signal
import time

STOP_WORKERS_WAIT_S = 2.0
"""How long terminated workers get to exit before they are killed, s."""


def worker_init() -> None:
    """Pool workers: SIGINT is the parent's business; SIGTERM ends the worker (a handler
    of the parent's, inherited by fork, is reset)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def stop_workers(pool) -> None:
    """Terminate a ProcessPoolExecutor's workers now (cancelling is not enough: a task
    already started runs to its end), then shut the executor down."""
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


@contextlib.contextmanager
def process_pool(max_workers: int, mp_context=None):
    """A ProcessPoolExecutor of :func:`worker_init` workers. Leaving the block by an
    exception (an interrupt) stops the workers at once (:func:`stop_workers`); the caller
    collects what finished before that. Leaving it normally waits for the pool."""
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(max_workers=max_workers, mp_context=mp_context,
                               initializer=worker_init)
    try:
        yield pool
    except BaseException:
        stop_workers(pool)
        raise
    pool.shutdown(wait=True)

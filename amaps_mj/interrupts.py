"""SIGINT and SIGTERM for long runs: a stop between blocks of output, never inside one.

Three pieces, all acting only in the main thread (elsewhere they do nothing) and leaving
an ignored signal ignored (``nohup``, a shell's background job):

- :func:`terminate_as_interrupt` (the command line's entry): SIGTERM, what a batch
  scheduler or ``timeout`` sends, raises KeyboardInterrupt as SIGINT does, so both end a
  command the same way (exit status 130). Only the first signal raises: once a command
  has taken its interrupt (here, or in :class:`HeldInterrupts` or a sweep's handler, each
  of which calls :func:`note_stopping`) it is stopping, in a bounded time, and a later
  signal must not cut that stop short (its line saying what was kept, exit 130). The
  previous handlers are restored after, except in a process the command line owns that
  is stopping: there they stay ignored until the interpreter has exited.
- :func:`ignored`: no SIGINT/SIGTERM for the duration of a bounded stop (workers being
  terminated), also from the Python API.
- :class:`HeldInterrupts` (a run that streams samples to a file): while held, the first
  SIGINT/SIGTERM only sets :attr:`HeldInterrupts.signum`; the run checks it after writing
  each whole block and stops there, so that the file, and the summary computed from the
  same blocks, hold exactly the samples written. A second signal stops at once: it raises
  :class:`InterruptedAgain`, which is not a KeyboardInterrupt, so that no engine takes it
  for the first one and counts samples the file does not hold.
"""

from __future__ import annotations

import contextlib
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class InterruptedAgain(BaseException):
    """A second SIGINT/SIGTERM while the first was held: stop now (no summary)."""


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


_stopping = False
"""True once the running command has taken an interrupt (:func:`note_stopping`)."""


def note_stopping() -> None:
    """Record that this process has taken its interrupt and is stopping: the command
    line's handler ignores the signals that follow (module docstring)."""
    global _stopping
    _stopping = True


def stopping() -> bool:
    """Whether an interrupt has been taken since the command line's handler was set."""
    return _stopping


def _raise_interrupt(signum, _frame):
    """The command line's handler: the first signal raises KeyboardInterrupt; once the
    command is stopping, a signal is ignored."""
    if _stopping:
        return
    note_stopping()
    raise KeyboardInterrupt


@contextlib.contextmanager
def terminate_as_interrupt(own_process: bool = False):
    """SIGINT and SIGTERM raise KeyboardInterrupt for the duration, the first one only
    (main thread only; an ignored signal stays ignored). ``own_process``: the caller is
    the process's entry point, which ends after the block: a process that is stopping
    keeps ignoring the signals to the end (a signal during the interpreter's exit would
    otherwise end it by that signal, not with its exit status)."""
    global _stopping
    if not _main_thread():
        yield
        return
    _stopping = False
    old = {s: signal.signal(s, _raise_interrupt) for s in SIGNALS
           if signal.getsignal(s) is not signal.SIG_IGN}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, signal.SIG_IGN if own_process and _stopping
                          else signal.SIG_DFL if h is None else h)


@contextlib.contextmanager
def ignored():
    """SIGINT and SIGTERM ignored for the duration (main thread only): for a stop that
    is bounded in time, which a second signal must not cut short."""
    if not _main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.SIG_IGN) for s in SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, signal.SIG_DFL if h is None else h)


def forget_unhandled_interrupt() -> None:
    """Clear CPython's record of an unhandled KeyboardInterrupt once it has been handled.

    A KeyboardInterrupt that ends code run by the C API (``PyRun_String``, used while some
    extension modules load) sets ``_Py_UnhandledKeyboardInterrupt``; under ``python -m``
    the interpreter then ends by killing itself with SIGINT, whatever the exit status it
    was given. CPython 3.11 exports the flag; elsewhere this does nothing."""
    import ctypes

    try:
        ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt").value = 0
    except (ValueError, AttributeError, OSError):
        pass


class HeldInterrupts:
    """Hold SIGINT/SIGTERM from :meth:`hold` until the ``with`` block ends (module docstring).

    Before :meth:`hold` a signal behaves as it did (SIGINT raises KeyboardInterrupt: a
    start-up that has written nothing stops at once)."""

    def __init__(self):
        self.signum: int | None = None
        """The first signal received while held (None: none)."""
        self._old: dict = {}

    def __enter__(self):
        return self

    def hold(self) -> None:
        """Start holding signals (idempotent)."""
        if self._old or not _main_thread():
            return
        for s in SIGNALS:
            if signal.getsignal(s) is not signal.SIG_IGN:  # an ignored signal stays so
                self._old[s] = signal.signal(s, self._handle)

    def _handle(self, signum, _frame):
        if self.signum is None:
            self.signum = signum
            note_stopping()
            return
        raise InterruptedAgain

    def __exit__(self, *exc):
        for s, old in self._old.items():
            signal.signal(s, signal.SIG_DFL if old is None else old)
        self._old.clear()
        return False

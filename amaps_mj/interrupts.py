"""SIGINT and SIGTERM for long runs: a stop between blocks of output, never inside one.

Two pieces, both acting only in the main thread (elsewhere they do nothing) and leaving
an ignored signal ignored (``nohup``, a shell's background job):

- :func:`terminate_as_interrupt` (the command line's entry): SIGTERM, what a batch
  scheduler or ``timeout`` sends, raises KeyboardInterrupt as SIGINT does, so both end a
  command the same way (exit status 130). The previous handler is restored after.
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


def _raise_interrupt(signum, _frame):
    raise KeyboardInterrupt


@contextlib.contextmanager
def terminate_as_interrupt():
    """SIGTERM raises KeyboardInterrupt for the duration (main thread only)."""
    if not _main_thread() or signal.getsignal(signal.SIGTERM) is signal.SIG_IGN:
        yield
        return
    old = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if old is None else old)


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
            return
        raise InterruptedAgain

    def __exit__(self, *exc):
        for s, old in self._old.items():
            signal.signal(s, signal.SIG_DFL if old is None else old)
        self._old.clear()
        return False

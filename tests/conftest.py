"""Shared fixtures. Numba compiles the analytic right-hand side once per process."""

import os
import signal
import threading
from pathlib import Path

import numpy as np
import pytest


@pytest.fixture
def rng():
    """A seeded generator: random test states are reproducible."""
    return np.random.default_rng(20261214)


@pytest.fixture
def no_callback_leak():
    """No MuJoCo passive callback and no registered damping model before and after the
    test (the callback is process-global: a leak would change other tests' physics)."""
    import mujoco

    from amaps_mj import damping

    assert mujoco.get_mjcb_passive() is None
    yield
    assert mujoco.get_mjcb_passive() is None
    assert damping.registered_models() == []


REPO = Path(__file__).resolve().parents[1]
WATCHED = (REPO, REPO / "reports", REPO / "tests", REPO / "mjcf", REPO / "docs")
IGNORED = {"__pycache__", ".pytest_cache", ".ruff_cache", ".coverage"}


def _entries(dirs) -> set[Path]:
    return {d / n for d in dirs if d.is_dir() for n in os.listdir(d) if n not in IGNORED}


@pytest.fixture(autouse=True)
def writes_only_under_tmp_path():
    """Fail a test that creates a file or folder in the repository (its top level,
    reports/, tests/, mjcf/, docs/) or in the working directory: tests write only under
    tmp_path. One listdir of each folder before and after (cheap). Under xdist a file
    made by a test on the other worker may be reported here too; the name tells which."""
    dirs = {*WATCHED, Path.cwd()}  # the working directory as the test starts
    before = _entries(dirs)
    yield
    new = sorted(str(p) for p in _entries(dirs) - before)
    assert not new, f"the test wrote outside tmp_path: {', '.join(new)}"


@pytest.fixture(autouse=True)
def sigint_as_from_a_terminal():
    """SIGINT with its default handling (KeyboardInterrupt) during each test, as when the
    suite runs from a terminal. A shell's background job (``make test &``) inherits SIGINT
    ignored, which the program keeps ignoring (amaps_mj/interrupts.py: an ignored signal
    stays so); the Ctrl-C tests, in this process and in the processes they start (exec
    resets a handled signal to its default), are about the default case."""
    if threading.current_thread() is not threading.main_thread() or (
            signal.getsignal(signal.SIGINT) is not signal.SIG_IGN):
        yield
        return
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)

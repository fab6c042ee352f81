"""An exclusive, non-blocking lock on an open file, on every platform MuJoCo supports.

* POSIX (Linux, macOS): ``fcntl.flock`` on the whole file.
* Windows: ``msvcrt.locking`` of one byte at :data:`LOCK_OFFSET`, far past any data the
  file holds, so that the lock (mandatory on Windows) never blocks a reader of the
  file's contents (the holder's pid in a lock file, the records of a sweep store).

Both are the operating system's own locks on an open file: released when the holder
closes it or dies (``kill -9`` included), so the file of a writer that was killed is not
held, and the next writer takes it over. That is why a lock *file* made with
``O_EXCL`` is not used: it would stay "held" after a kill until a person removes it, or
need a guess from a pid that may have been reused. The ``filelock`` package wraps the
same two calls; it is not used because the lock file here also carries the holder's pid
(:mod:`amaps_mj.output` names it in its refusal), which its API does not expose.
"""

from __future__ import annotations

import os

LOCK_OFFSET = 2**31 - 2
"""Where the Windows lock byte lies: past the data of any lock or store file (the C
runtime's ``_locking`` takes a 32-bit position)."""

if os.name == "nt":  # Windows (tests run this branch with a fake msvcrt)
    import msvcrt as _msvcrt
    _fcntl = None
else:
    import fcntl as _fcntl
    _msvcrt = None


def _windows_lock(fd: int, msvcrt, unlock: bool = False) -> bool:
    """Lock (or unlock) the byte at LOCK_OFFSET with ``msvcrt.locking``; keep the file
    position. True when locked (or unlocked), False when another process holds it."""
    pos = os.lseek(fd, 0, os.SEEK_CUR)
    os.lseek(fd, LOCK_OFFSET, os.SEEK_SET)
    try:
        msvcrt.locking(fd, msvcrt.LK_UNLCK if unlock else msvcrt.LK_NBLCK, 1)
        return True
    except OSError:
        if unlock:
            raise
        return False
    finally:
        os.lseek(fd, pos, os.SEEK_SET)


def try_lock(fd: int) -> bool:
    """Take the exclusive lock of the open file ``fd`` without waiting: True if taken,
    False if another process holds it. Other OS errors propagate."""
    if _msvcrt is not None:
        return _windows_lock(fd, _msvcrt)
    try:
        _fcntl.flock(fd, _fcntl.LOCK_EX | _fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    return True


def unlock(fd: int) -> None:
    """Release the lock :func:`try_lock` took on ``fd`` (closing ``fd`` releases it too)."""
    if _msvcrt is not None:
        _windows_lock(fd, _msvcrt, unlock=True)
        return
    _fcntl.flock(fd, _fcntl.LOCK_UN)


def read_at(fd: int, n: int, offset: int = 0) -> bytes:
    """Up to ``n`` bytes at ``offset`` (``os.pread`` where it exists; Windows has none)."""
    if hasattr(os, "pread"):
        return os.pread(fd, n, offset)
    os.lseek(fd, offset, os.SEEK_SET)
    return os.read(fd, n)


def write_at(fd: int, data: bytes, offset: int = 0) -> None:
    """Write ``data`` at ``offset`` (``os.pwrite`` where it exists)."""
    if hasattr(os, "pwrite"):
        os.pwrite(fd, data, offset)
        return
    os.lseek(fd, offset, os.SEEK_SET)
    os.write(fd, data)

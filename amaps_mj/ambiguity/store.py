"""The JSON-lines store of a sweep's finished runs: append whole lines, resume, lock.

``DIR/runs-<key>.jsonl`` holds one JSON object per finished run, each written whole by
one ``write`` on a file opened for appending without a buffer, so that a kill leaves at
most one cut-off last line. On resume a cut-off last line is dropped from the file (that
run is redone) and said in :attr:`RunStore.notes`. ``DIR/sweep-<key>.json`` describes the
sweep. While a sweep runs it holds an exclusive lock on its store (:mod:`amaps_mj.file_lock`,
on POSIX and Windows), so a second sweep on the same store is refused instead of
interleaving.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

from amaps_mj import file_lock
from amaps_mj.ambiguity.spec import SweepSpec
from analytic.errors import AmapsError


def check_out_dir(out_dir: Path) -> None:
    """Refuse an output folder that cannot be created or written, before anything is."""
    p = Path(out_dir)
    if p.exists():
        if not p.is_dir():
            raise AmapsError(f"--out {p} exists and is not a directory")
        target = p
    else:
        target = next((a for a in p.absolute().parents if a.exists()), None)
        if target is None or not target.is_dir():
            raise AmapsError(f"cannot create {p}: {target} is not a directory")
    if not os.access(target, os.W_OK | os.X_OK):
        raise AmapsError(f"cannot write results to {p}: {target} is not writable")


SENSES = ("+z", "-z", None)
"""The values of a record's ``sense`` (None: undecided at the cap)."""


def _time_or_none(x) -> bool:
    return x is None or (isinstance(x, int | float) and not isinstance(x, bool)
                         and math.isfinite(x) and x >= 0.0)


def well_formed(r) -> bool:
    """True for a record as :func:`amaps_mj.ambiguity.runner.record` writes it: run index
    i >= 0, params a mapping of finite numbers, sense in :data:`SENSES`, the times None
    or finite and >= 0, hz_recrossings a count, wall_s a finite number. Anything else
    (``"sense": "sideways"``, a missing key) is malformed and never counted."""
    if not isinstance(r, dict):
        return False
    i = r.get("i")
    if isinstance(i, bool) or not isinstance(i, int) or i < 0:
        return False
    params = r.get("params")
    if not isinstance(params, dict) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            for v in params.values()):
        return False
    if "sense" not in r or r["sense"] not in SENSES:
        return False
    if not all(_time_or_none(r.get(k, "missing")) for k in ("t_sep_s", "t_decided_s",
                                                              "t_run_s")):
        return False
    n = r.get("hz_recrossings")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 0):
        return False
    return _time_or_none(r.get("wall_s", "missing")) and r.get("wall_s") is not None


def _error(out_dir, exc: OSError) -> AmapsError:
    return AmapsError(f"cannot write results to {out_dir}: {exc.strerror or exc}")


class RunStore:
    """The finished runs of one sweep, in memory and (with ``out_dir``) on disk."""

    def __init__(self, out_dir: Path | None, spec: SweepSpec):
        self.path = None if out_dir is None else Path(out_dir) / f"runs-{spec.key()}.jsonl"
        self.records: dict[int, dict] = {}
        self.notes: list[str] = []
        self._fd: int | None = None
        if self.path is None:
            return
        check_out_dir(out_dir)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            meta = self.path.with_name(f"sweep-{spec.key()}.json")
            if not meta.exists():
                tmp = meta.with_name(meta.name + f".{os.getpid()}.tmp")
                tmp.write_text(json.dumps(spec.describe(), indent=2) + "\n")
                os.replace(tmp, meta)
            self._fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        except OSError as exc:
            raise _error(out_dir, exc) from None
        try:
            locked = file_lock.try_lock(self._fd)
        except OSError:
            locked = False
        if not locked:
            self.close()
            raise AmapsError(f"another sweep is writing {self.path}; wait for it or "
                             "use another --out") from None
        try:
            self._load()
        except OSError as exc:
            self.close()
            raise _error(out_dir, exc) from None

    def _load(self) -> None:
        data = self.path.read_bytes()
        whole = data.rfind(b"\n") + 1  # the end of the last complete line
        bad = 0
        for line in data[:whole].splitlines():
            if not line.strip():
                continue
            try:
                r = json.loads(line)
            except ValueError:
                bad += 1
                continue
            if well_formed(r):
                self.records[r["i"]] = r
            else:
                bad += 1
        if bad:
            self.notes.append(f"ignored {bad} unreadable or malformed line(s) in {self.path} "
                              "(those runs are redone)")
        if whole < len(data):
            # A line cut off by a kill: drop it, so the file holds complete records only.
            os.truncate(self.path, whole)
            self.notes.append(f"dropped a cut-off last line of {self.path} (that run is "
                              "redone)")

    def add(self, rec: dict) -> None:
        """Keep a finished run; on disk one whole line, written by one call."""
        if self._fd is not None:
            line = (json.dumps(rec) + "\n").encode("utf-8")
            try:
                view = memoryview(line)
                while view:  # a regular file takes it in one write; loop if it did not
                    view = view[os.write(self._fd, view):]
            except OSError as exc:
                raise _error(self.path.parent, exc) from None
        self.records[rec["i"]] = rec

    def close(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # also releases the lock
            self._fd = None

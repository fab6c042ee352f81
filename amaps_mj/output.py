"""Output files: checked before a run, written whole or not at all.

Three parts:

- :func:`prepare_outputs` checks every output path of a command before the first step
  (suffix, not a folder, a writable folder, not held by another run, not an existing file
  unless ``force``) and creates nothing, so a command that fails later leaves nothing.
- :class:`AtomicTarget` writes one file the safe way: under a lock (``fcntl.flock`` on
  ``.NAME.lock`` next to it) into a temporary file in the same folder, renamed into place
  (``os.replace``, atomic on one file system) when complete. A reader never sees a torn
  file, and two runs writing the same target cannot both succeed: the second is refused.
  On an error the temporary file (and any folder it created) is removed.
- :class:`SeriesWriter` streams sampled time series through an :class:`AtomicTarget`
  to Parquet (default) or CSV. A run's samples arrive in blocks
  (:class:`analytic.integrate.SampleBlock` columns); each is appended as it comes, so a
  long run never holds its output twice, and an interrupted run (Ctrl-C) keeps the blocks
  it wrote. Column names carry their SI unit.

Metadata (string keys and values): Parquet keeps it in the file (the schema metadata
written when the file is opened, plus the file's key-value metadata added when it is
closed); a CSV file is plain CSV (one header line of column names, then rows, no
comments) and its metadata goes to a JSON sidecar ``FILE.csv.meta.json``.
:func:`read_series` and :func:`read_metadata` read both back.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import io
import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from analytic.errors import AmapsError

SERIES_SUFFIXES = (".parquet", ".csv")
SIDECAR_SUFFIX = ".meta.json"


class OutputError(AmapsError):
    """An output file cannot be written (one-line message)."""


# ---------------------------------------------------------------------- file names
def safe_name(name: str, fallback: str = "custom", max_len: int = 80) -> str:
    """``name`` as a safe file-name part: letters, digits, ``.``, ``_``, ``-`` only.

    Path separators and every other character become ``_``; leading dots and dashes are
    dropped (no hidden files, no option look-alikes); an empty result becomes ``fallback``.
    ``"x/../../target"`` -> ``"x_.._.._target"``, which stays inside its folder.
    """
    out = "".join(c if (c.isascii() and (c.isalnum() or c in "._-")) else "_"
                  for c in str(name))
    out = out.lstrip(".-")[:max_len].rstrip(".")
    return out or fallback


def sidecar_path(path: str | Path) -> Path:
    """The JSON metadata file next to a CSV series file: ``FILE.csv.meta.json``."""
    p = Path(path)
    return p.with_name(p.name + SIDECAR_SUFFIX)


def lock_path(path: str | Path) -> Path:
    """The lock file of an output file: ``.NAME.lock`` in the same folder."""
    p = Path(path)
    return p.with_name(f".{p.name}.lock")


def companions(path: Path) -> list[Path]:
    """The files written for one output path (a CSV file also writes its sidecar)."""
    return [path, sidecar_path(path)] if path.suffix.lower() == ".csv" else [path]


def _lock_holder(path: Path) -> str | None:
    """Who holds the lock of ``path`` (``"pid N"``), or None when it is free. Creates nothing."""
    lp = lock_path(path)
    try:
        fd = os.open(lp, os.O_RDONLY)
    except OSError:
        return None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            pid = os.read(fd, 32).decode(errors="replace").strip()
            return f"pid {pid}" if pid else "another process"
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def _check_folder(path: Path, label: str) -> None:
    """The folder of ``path`` exists and is writable, or can be created (nothing is)."""
    folder = path.parent if str(path.parent) else Path(".")
    anc = folder
    while not anc.exists():
        if anc == anc.parent:
            break
        anc = anc.parent
    if not anc.is_dir():
        raise OutputError(f"{label} {path}: {anc} is not a folder")
    if not os.access(anc, os.W_OK | os.X_OK):
        what = "folder" if anc == folder else "folder (to create its sub-folders)"
        raise OutputError(f"{label} {path}: {what} {anc} is not writable")


@dataclass(frozen=True)
class OutputPlan:
    """The checked output paths of one command (see :func:`prepare_outputs`)."""

    paths: dict[str, Path]
    """Option label (``"--out"``) -> path, for every path given."""
    replaced: tuple[Path, ...]
    """Existing files the command will replace (only with ``force``)."""

    def notes(self) -> list[str]:
        """One line per file that will be replaced."""
        return [f"replacing the existing file {p} (--force)" for p in self.replaced]


NAME_MAX_BYTES = 255
"""The longest file name (one path component) of the common file systems, bytes."""
TEMP_NAME_EXTRA_BYTES = 16
"""What the temporary and lock names add to an output's name (``.NAME.XXXXXXXX.part``,
``.NAME.lock``), bytes."""


def _check_name_lengths(p: Path, label: str) -> None:
    """Refuse a path whose file name (with its temporary-name extra) or any folder name is
    longer than :data:`NAME_MAX_BYTES`, before the file system is asked about it."""
    parts = [os.fsencode(x) for x in p.parts]
    if parts and len(parts[-1]) + TEMP_NAME_EXTRA_BYTES > NAME_MAX_BYTES:
        raise OutputError(f"{label}: the file name is {len(parts[-1])} bytes; at most "
                          f"{NAME_MAX_BYTES - TEMP_NAME_EXTRA_BYTES} (the file system's "
                          f"{NAME_MAX_BYTES} less the temporary name's extra)")
    for part in parts[:-1]:
        if len(part) > NAME_MAX_BYTES:
            raise OutputError(f"{label}: a folder name of {len(part)} bytes; at most "
                              f"{NAME_MAX_BYTES}")


def prepare_outputs(paths: Mapping[str, str | Path | None], force: bool = False,
                    suffixes: Mapping[str, tuple[str, ...]] | None = None) -> OutputPlan:
    """Check every output path before the first step; create nothing.

    ``paths``: option label -> path (None: not written). ``suffixes``: label -> allowed
    suffixes. Refused with one :class:`OutputError` line: a wrong suffix, a folder, a
    folder that cannot be written or created, two labels naming one file, a target
    another run is writing, and an existing file unless ``force`` (the message says
    which file and how to replace it).
    """
    checked: dict[str, Path] = {}
    replaced: list[Path] = []
    seen: dict[Path, str] = {}
    for label, raw in paths.items():
        if raw is None:
            continue
        p = Path(raw)
        for q in companions(p):  # the CSV sidecar's name is longer than the file's
            _check_name_lengths(q, label)
        if p.is_dir():
            raise OutputError(f"{label} {p} is a folder; give a file name")
        allowed = (suffixes or {}).get(label)
        if allowed and p.suffix.lower() not in allowed:
            raise OutputError(f"{label} {p} must end in {' or '.join(allowed)}")
        for q in companions(p):
            key = Path(os.path.abspath(q))
            if key in seen:
                raise OutputError(f"{label} {p} and {seen[key]} name the same file")
            seen[key] = label
        _check_folder(p, label)
        holder = _lock_holder(p)
        if holder is not None:
            raise OutputError(f"{label} {p} is being written by another run ({holder})")
        existing = [q for q in companions(p) if q.exists() or q.is_symlink()]
        for q in existing:
            if q.is_dir():
                raise OutputError(f"{label} {p}: {q} is a folder")
        if existing and not force:
            raise OutputError(f"{label} {existing[0]} exists; give --force to replace it, "
                              f"or another {label}")
        replaced += existing
        checked[label] = p
    for label, p in checked.items():
        for anc in Path(os.path.abspath(p)).parents:
            if anc in seen:
                raise OutputError(f"{label} {p} would need {seen[anc]} "
                                  f"{paths[seen[anc]]} to be a folder")
    return OutputPlan(paths=checked, replaced=tuple(replaced))


# ------------------------------------------------------------------ atomic writing
def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


class AtomicTarget:
    """Write ``path`` (and its companions) via temporary files, under a lock.

    :meth:`begin` creates the missing folders, takes the lock (refusing a target another
    run holds) and returns nothing; :meth:`temp` gives the temporary name of one file;
    :meth:`commit` renames every temporary file into place; :meth:`abort` removes them
    and the folders :meth:`begin` created. ``overwrite=False`` refuses an existing target.
    """

    def __init__(self, path: str | Path, overwrite: bool = True):
        self.path = Path(path)
        self.overwrite = overwrite
        self._lock_fd: int | None = None
        self._temps: dict[Path, Path] = {}
        self._created: list[Path] = []
        self.active = False

    def begin(self) -> None:
        if self.active:
            return
        folder = self.path.parent
        missing = []
        anc = folder
        while not anc.exists() and anc != anc.parent:
            missing.append(anc)
            anc = anc.parent
        try:
            for d in reversed(missing):
                d.mkdir()
                self._created.append(d)
        except OSError as exc:
            self._remove_folders()
            raise OutputError(f"cannot create folder {folder}: "
                              f"{exc.strerror or exc}") from None
        try:
            self._lock()
            if not self.overwrite:  # checked under the lock: another run may have finished
                for q in companions(self.path):
                    if q.exists():
                        raise OutputError(f"{q} exists; give --force to replace it")
        except BaseException:
            self._unlock()
            self._remove_folders()
            raise
        self.active = True

    def _lock(self) -> None:
        lp = lock_path(self.path)
        for _ in range(5):
            try:
                fd = os.open(lp, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = os.pread(fd, 32, 0).decode(errors="replace").strip()
                os.close(fd)
                raise OutputError(f"{self.path} is being written by another run"
                                  + (f" (pid {pid})" if pid else "")) from None
            # The holder before us may have removed the lock file after we opened it:
            # then our lock is on a stale inode; open the path again.
            try:
                same = os.stat(lp).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                os.ftruncate(fd, 0)
                os.pwrite(fd, str(os.getpid()).encode(), 0)
                self._lock_fd = fd
                return
            os.close(fd)
        raise OutputError(f"cannot lock {self.path}: its lock file keeps changing")

    def _unlock(self) -> None:
        if self._lock_fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(lock_path(self.path))
        fcntl.flock(self._lock_fd, fcntl.LOCK_UN)
        os.close(self._lock_fd)
        self._lock_fd = None

    def temp(self, final: Path | None = None) -> Path:
        """A new temporary file in the target's folder for ``final`` (default the target)."""
        self.begin()
        final = self.path if final is None else Path(final)
        if final not in self._temps:
            fd, name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".part",
                                        dir=final.parent)
            os.close(fd)
            os.chmod(name, 0o666 & ~_umask())  # mkstemp makes 0600; a plain open would not
            self._temps[final] = Path(name)
        return self._temps[final]

    def commit(self) -> None:
        """Rename the temporary files into place (the target last) and release the lock."""
        try:
            order = sorted(self._temps, key=lambda f: f == self.path)
            for final in order:
                os.replace(self._temps[final], final)
                del self._temps[final]
        except OSError as exc:
            self.abort()
            raise OutputError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self._created = []
        self._unlock()
        self.active = False

    def abort(self) -> None:
        """Remove the temporary files and the folders :meth:`begin` created; unlock."""
        for tmp in self._temps.values():
            with contextlib.suppress(OSError):
                tmp.unlink()
        self._temps = {}
        self._unlock()
        self._remove_folders()
        self.active = False

    def _remove_folders(self) -> None:
        for d in reversed(self._created):
            with contextlib.suppress(OSError):
                d.rmdir()  # only if empty
        self._created = []


@contextlib.contextmanager
def atomic_path(path: str | Path, overwrite: bool = True) -> Iterator[Path]:
    """A temporary path to write ``path`` to; renamed into place if the block succeeds,
    removed if it raises."""
    target = AtomicTarget(path, overwrite=overwrite)
    tmp = target.temp()
    try:
        yield tmp
    except BaseException:
        target.abort()
        raise
    target.commit()


def _write_error(path: Path, exc: OSError) -> OutputError:
    why = "the disk is full" if exc.errno == errno.ENOSPC else (exc.strerror or str(exc))
    return OutputError(f"cannot write {path}: {why}; the partial file was removed")


# ---------------------------------------------------------------------- series files
def _arrow_column(pa, values):
    """One column as an Arrow array, the same as ``pa.array(np.asarray(values))``.

    A 1-D numeric array is wrapped without a copy through its buffer: ``pa.array`` would
    first import pandas (about 0.3 s of a fresh process) to ask whether the array is a
    pandas one. Anything else (booleans, strings, other byte orders) goes to ``pa.array``.
    """
    a = np.asarray(values)
    if a.ndim == 1 and a.dtype.kind in "iuf" and a.dtype.isnative:
        a = np.ascontiguousarray(a)
        return pa.Array.from_buffers(pa.from_numpy_dtype(a.dtype), len(a),
                                     [None, pa.py_buffer(a)])
    return pa.array(a)


class SeriesWriter:
    """Append blocks of equal-length named columns to a .parquet or .csv file.

    Nothing is created before the first block; the file appears (renamed into place)
    when the writer is closed, with :attr:`rows` rows. Leaving the ``with`` block on an
    error removes what was written; on Ctrl-C (KeyboardInterrupt, SystemExit) the
    blocks written so far are kept. A write error (a full disk) raises one
    :class:`OutputError` line and removes the partial file.
    """

    def __init__(self, path: str | Path, metadata: Mapping[str, object] | None = None,
                 overwrite: bool = True):
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in SERIES_SUFFIXES:
            raise OutputError(f"output file {self.path} must end in .parquet or .csv")
        self._csv = suffix == ".csv"
        self._metadata = {str(k): str(v) for k, v in (metadata or {}).items()}
        self._late: dict[str, str] = {}
        self._target = AtomicTarget(self.path, overwrite=overwrite)
        self._writer = None
        self._fh = None
        self._names: list[str] | None = None
        self.rows = 0
        """Rows written so far (what the file holds once closed)."""
        self.written: Path | None = None
        """The file's path once it has been renamed into place."""

    def update_metadata(self, metadata: Mapping[str, object]) -> None:
        """Add or change metadata; takes effect when the file is closed."""
        items = {str(k): str(v) for k, v in metadata.items()}
        if self._writer is None:
            self._metadata.update(items)
        else:  # Parquet schema metadata is fixed once the file is open
            self._late.update(items)

    def write(self, columns: Mapping[str, np.ndarray]) -> None:
        """Append one block (all columns the same length)."""
        n = len(next(iter(columns.values())))
        if n == 0:
            return
        try:
            if self._csv:
                self._write_csv(columns)
            else:
                self._write_parquet(columns)
        except OSError as exc:
            self.abort()
            raise _write_error(self.path, exc) from None
        self.rows += n

    def _write_parquet(self, columns):
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_arrays([_arrow_column(pa, v) for v in columns.values()],
                                     names=list(columns))
        if self._writer is None:
            schema = table.schema.with_metadata(self._metadata)
            self._writer = pq.ParquetWriter(self._target.temp(), schema)
        if not table.schema.equals(self._writer.schema, check_metadata=False):
            table = table.cast(self._writer.schema)  # loads pyarrow.compute: only if needed
        self._writer.write_table(table)

    def _write_csv(self, columns):
        if self._fh is None:
            self._names = list(columns)
            self._fh = open(self._target.temp(), "w", encoding="utf-8", newline="")
            self._fh.write(",".join(self._names) + "\n")
        if list(columns) != self._names:
            raise OutputError(f"{self.path}: a block's columns differ from the first block's")
        data = np.column_stack([np.asarray(columns[k], dtype=float) for k in self._names])
        buf = io.StringIO()
        np.savetxt(buf, data, delimiter=",", fmt="%.17g")
        self._fh.write(buf.getvalue())  # one write per block

    def close(self) -> None:
        """Finish the file and rename it (and a CSV file's sidecar) into place."""
        if not self._target.active:
            return
        try:
            if self._writer is not None:
                if self._late:
                    self._writer.add_key_value_metadata(self._late)
                self._writer.close()
                self._writer = None
            if self._fh is not None:
                self._fh.close()
                self._fh = None
                meta = {**self._metadata, **self._late}
                side = self._target.temp(sidecar_path(self.path))
                side.write_text(json.dumps(meta, indent=1, sort_keys=True) + "\n",
                                encoding="utf-8")
        except OSError as exc:
            self.abort()
            raise _write_error(self.path, exc) from None
        self._target.commit()
        self.written = self.path

    def abort(self) -> None:
        """Discard what was written (the temporary files) and release the lock."""
        with contextlib.suppress(Exception):
            if self._writer is not None:
                self._writer.close()
        self._writer = None
        with contextlib.suppress(Exception):
            if self._fh is not None:
                self._fh.close()
        self._fh = None
        self._target.abort()

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None or not issubclass(exc_type, Exception):
            self.close()  # success, or an interrupt: keep the blocks written
        else:
            self.abort()


def read_series(path: str | Path) -> dict[str, np.ndarray]:
    """Read a file written by :class:`SeriesWriter` back into named columns."""
    p = Path(path)
    if not p.is_file():
        raise AmapsError(f"no such file: {p}")
    if p.suffix.lower() == ".csv":
        with open(p, encoding="utf-8") as fh:
            lines = [ln for ln in fh if not ln.startswith("#")]  # older files had comments
        if not lines:
            raise AmapsError(f"{p} is empty")
        names = lines[0].strip().split(",")
        try:
            data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
        except ValueError as exc:
            raise AmapsError(f"{p} is not a readable CSV series file: {exc}") from None
        data = data.reshape(-1, len(names))
        return {k: data[:, i] for i, k in enumerate(names)}
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(p)
    except Exception as exc:  # pyarrow raises several types for a bad file
        raise AmapsError(f"{p} is not a readable Parquet file: {exc}") from None
    return {k: table.column(k).to_numpy() for k in table.column_names}


def read_metadata(path: str | Path) -> dict[str, str]:
    """The metadata a :class:`SeriesWriter` wrote with ``path`` (CSV: from its sidecar)."""
    p = Path(path)
    if p.suffix.lower() == ".csv":
        side = sidecar_path(p)
        try:
            return json.loads(side.read_text(encoding="utf-8"))
        except OSError as exc:
            raise AmapsError(f"cannot read {side}: {exc.strerror or exc}") from None
        except json.JSONDecodeError as exc:
            raise AmapsError(f"{side} is not valid JSON: {exc}") from None
    import pyarrow.parquet as pq

    try:
        raw = pq.read_metadata(p).metadata or {}
    except Exception as exc:
        raise AmapsError(f"{p} is not a readable Parquet file: {exc}") from None
    return {k.decode(): v.decode() for k, v in raw.items() if k != b"ARROW:schema"}


def run_name(cfg) -> str:
    """A configuration's name as a file-name part (:func:`safe_name`).

    A configuration named after a Table 1 case (``K``) that differs from that case (an
    edited TOML file, another tilt) is not that case: it becomes ``K-custom``, so it
    never takes the case's default output name.
    """
    from analytic.config import case_label

    return safe_name(case_label(cfg))

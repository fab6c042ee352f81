"""How large a run's time-series file will be, and whether it fits on the disk.

Upper bounds, so that a run refused here would really not fit and a run accepted has
its size said before the first step:

- Parquet (:class:`amaps_mj.output.SeriesWriter`): float64 columns, 8 bytes a value in
  plain encoding, but pyarrow dictionary-encodes by default: each row group (one chunk of
  the run) stores its distinct values (8 bytes each, all distinct here) plus one index per
  value of ceil(log2 rows) bits, until the dictionary passes 1 MiB and it falls back to
  plain. So at most 8 + 2 bytes a value for row groups up to 65536 rows; measured 9.3
  (analytic engine, 1911-row chunks) and 9.6 (MuJoCo, 382-row chunks). Snappy
  compression does not shrink float64 samples. Plus the file's metadata (schema, the
  configuration text, row-group statistics): a fixed allowance below.
- CSV: ``%.17g`` writes at most 24 characters a value ("-1.2345678901234567e-308"),
  plus its comma or newline: 25 bytes a value, plus the ``#`` header lines.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from analytic.errors import AmapsError

BYTES_PER_VALUE = {"parquet": 10, "csv": 25}
"""Upper bound of bytes per sample value in each format (module docstring)."""

METADATA_ALLOWANCE_BYTES = 1 << 20
"""Schema, metadata and header lines: 1 MiB covers the configuration text and the
per-chunk statistics of a day-long run."""


def output_format(path: str | Path) -> str:
    """'parquet' or 'csv' from the file name (the writer's rule)."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in BYTES_PER_VALUE:
        raise AmapsError(f"output file {path} must end in .parquet or .csv")
    return suffix


def estimated_output_bytes(n_samples: int, n_columns: int, fmt: str) -> int:
    """Upper bound of the size of a file of n_samples rows of n_columns values, bytes.

    fmt: "parquet" or "csv" (or a file name ending in one of them).
    """
    key = fmt.lower().lstrip(".")
    if key not in BYTES_PER_VALUE:
        key = output_format(fmt)
    if n_samples < 0 or n_columns < 0:
        raise ValueError("sample and column counts must be non-negative")
    return int(n_samples) * int(n_columns) * BYTES_PER_VALUE[key] + METADATA_ALLOWANCE_BYTES


def human_bytes(n: float) -> str:
    """'1.23 GB', '456 MB', '12.3 kB' (powers of 1000)."""
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} B"


def _existing_folder(path: Path) -> Path:
    """The nearest existing folder at or above path's folder (the output folder may not
    have been created yet)."""
    folder = path.parent.resolve() if not path.is_dir() else path.resolve()
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return folder


def check_disk_space(path: str | Path, n_bytes: int) -> int:
    """Refuse (AmapsError, one line) an output of n_bytes that would not fit where path is
    to be written; return the free space there, bytes.

    The bytes of an existing file at path are not counted as free: the file is written
    beside it and renamed over it when complete.
    """
    folder = _existing_folder(Path(path))
    try:
        free = shutil.disk_usage(folder).free
    except OSError as exc:
        raise AmapsError(f"cannot check the free space on {folder}: {exc.strerror}") from None
    if n_bytes > free:
        raise AmapsError(f"the output would take about {human_bytes(n_bytes)}; only "
                         f"{human_bytes(free)} free on {folder}")
    return free

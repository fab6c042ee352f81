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
- Rerun recording (``--rrd``, :func:`amaps_mj.rerun_log.write_recording`): the same
  entities whatever the engine, so a size per sample plus the static scene. Measured with
  Rerun 0.41 on case K: 782 513 bytes for 10 min (1911 samples), 2 454 009 for 40 min
  (7641): 292 bytes a sample (the difference) and 225 kB of scene (meshes, text); the
  MuJoCo engine's 10 min, 782 443 bytes. Bounded by RRD_BYTES_PER_SAMPLE and
  RRD_FIXED_BYTES.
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


RRD_BYTES_PER_SAMPLE = 400
"""Upper bound of a recording's bytes per sample (292 measured; module docstring)."""

RRD_FIXED_BYTES = 1 << 20
"""A recording's static scene and properties: 1 MiB (225 kB measured)."""


def estimated_recording_bytes(n_samples: int) -> int:
    """Upper bound of the size of a Rerun recording of n_samples samples, bytes."""
    if n_samples < 0:
        raise ValueError("the sample count must be non-negative")
    return int(n_samples) * RRD_BYTES_PER_SAMPLE + RRD_FIXED_BYTES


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


def check_disk_space(path: str | Path, n_bytes: int, what: str = "the output") -> int:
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
        raise AmapsError(f"{what} would take about {human_bytes(n_bytes)}; only "
                         f"{human_bytes(free)} free on {folder}")
    return free


def check_disk_space_all(sizes: dict[Path, int]) -> None:
    """:func:`check_disk_space` for several outputs of one command: the bytes of the
    outputs on one file system are added up before they are held against its free space
    (an output that fits alone may not fit beside another)."""
    by_device: dict[int, tuple[Path, int]] = {}
    count: dict[int, int] = {}
    for path, n in sizes.items():
        folder = _existing_folder(Path(path))
        try:
            dev = folder.stat().st_dev
        except OSError:
            dev = -len(by_device) - 1  # unknown: checked on its own
        first, total = by_device.get(dev, (Path(path), 0))
        by_device[dev] = (first, total + int(n))
        count[dev] = count.get(dev, 0) + 1
    for dev, (first, total) in by_device.items():
        check_disk_space(first, total, "the output" if count[dev] == 1 else
                         f"the {count[dev]} outputs together")

"""Streaming writers for sampled time series (Parquet by default, CSV on request).

A run's samples arrive in blocks (:class:`analytic.integrate.SampleBlock`
columns); each block is appended as it comes, so a long run never holds its
output twice and an interrupted run keeps what it wrote. Parquet needs no new
dependency (pyarrow comes with rerun-sdk); column names carry their SI unit.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from analytic.errors import AmapsError


class SeriesWriter:
    """Append blocks of equal-length named columns to a .parquet or .csv file."""

    def __init__(self, path: str | Path, metadata: dict[str, str] | None = None):
        self.path = Path(path)
        suffix = self.path.suffix.lower()
        if suffix not in (".parquet", ".csv"):
            raise AmapsError(f"output file {self.path} must end in .parquet or .csv")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise AmapsError(f"cannot create folder {self.path.parent}: {exc.strerror}") from None
        self._csv = suffix == ".csv"
        self._metadata = {str(k): str(v) for k, v in (metadata or {}).items()}
        self._writer = None
        self._fh = None
        self.rows = 0

    def write(self, columns: dict[str, np.ndarray]) -> None:
        """Append one block (all columns the same length)."""
        n = len(next(iter(columns.values())))
        if n == 0:
            return
        if self._csv:
            self._write_csv(columns)
        else:
            self._write_parquet(columns)
        self.rows += n

    def _write_parquet(self, columns):
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.table({k: np.asarray(v) for k, v in columns.items()})
        if self._writer is None:
            schema = table.schema.with_metadata(self._metadata)
            try:
                self._writer = pq.ParquetWriter(self.path, schema)
            except OSError as exc:
                raise AmapsError(f"cannot write {self.path}: {exc}") from None
        self._writer.write_table(table.cast(self._writer.schema))

    def _write_csv(self, columns):
        names = list(columns)
        if self._fh is None:
            try:
                self._fh = open(self.path, "w", encoding="utf-8")
            except OSError as exc:
                raise AmapsError(f"cannot write {self.path}: {exc.strerror}") from None
            for k, v in self._metadata.items():
                self._fh.write(f"# {k}: {v}\n")
            self._fh.write(",".join(names) + "\n")
        data = np.column_stack([np.asarray(columns[k], dtype=float) for k in names])
        np.savetxt(self._fh, data, delimiter=",", fmt="%.17g")

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_series(path: str | Path) -> dict[str, np.ndarray]:
    """Read a file written by :class:`SeriesWriter` back into named columns."""
    p = Path(path)
    if not p.is_file():
        raise AmapsError(f"no such file: {p}")
    if p.suffix.lower() == ".csv":
        with open(p, encoding="utf-8") as fh:
            lines = [ln for ln in fh if not ln.startswith("#")]
        names = lines[0].strip().split(",")
        data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
        return {k: data[:, i] for i, k in enumerate(names)}
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(p)
    except Exception as exc:  # pyarrow raises several types for a bad file
        raise AmapsError(f"{p} is not a readable Parquet file: {exc}") from None
    return {k: table.column(k).to_numpy() for k in table.column_names}

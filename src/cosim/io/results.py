"""Run outputs: ``results.csv`` written as the run goes, ``summary.json`` atomically.

A run that fails keeps every accepted step on disk: rows are buffered in
blocks and flushed, and the file is closed (never truncated) on error.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

N_BEARINGS = 4


def result_columns() -> list[str]:
    """Column names of ``results.csv`` (DESIGN §6)."""
    cols = ["time"]
    for b in range(1, N_BEARINGS + 1):
        cols += [f"b{b}_{q}" for q in ("x", "y", "vx", "vy", "Fx", "Fy")]
    return cols + ["mesh_force", "transmission_error"]


class ResultsWriter:
    """Append rows of floats to a CSV file, flushing every ``flush_every`` rows.

    Args:
        path: the CSV file (created or replaced when the writer opens).
        columns: header names.
        flush_every: rows kept in memory between writes.
    """

    def __init__(self, path: Path, columns: list[str], flush_every: int = 512) -> None:
        self.path = Path(path)
        self.columns = columns
        self.flush_every = flush_every
        self._rows: list[np.ndarray] = []
        self.rows_written = 0
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", encoding="ascii", newline="")  # noqa: SIM115
        self._file.write(",".join(columns) + "\n")

    def append(self, row: np.ndarray) -> None:
        """Queue one row (len(columns) floats)."""
        self._rows.append(np.asarray(row, dtype=float))
        if len(self._rows) >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Write the queued rows and flush them to disk."""
        if self._rows:
            np.savetxt(self._file, np.vstack(self._rows), delimiter=",", fmt="%.12g")
            self.rows_written += len(self._rows)
            self._rows.clear()
        self._file.flush()
        os.fsync(self._file.fileno())

    def close(self) -> None:
        """Flush and close (safe to call twice)."""
        if not self._file.closed:
            self.flush()
            self._file.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _clean(value):
    """JSON-safe copy: numpy to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_clean(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def write_json_atomic(path: Path, data: dict) -> None:
    """Write ``data`` as JSON to ``path`` via a temporary file and an atomic rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(_clean(data), f, indent=2)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_results(path: Path) -> dict[str, np.ndarray]:
    """Read a ``results.csv`` into a dict of column arrays."""
    path = Path(path)
    with open(path, encoding="ascii") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return {name: data[:, i] for i, name in enumerate(header)}

"""timeseries.csv (one row per sample, appended and flushed) and grains.csv (one row per grain,
rewritten whole at every frame and at the end through a temporary file, so it is always complete)."""
from __future__ import annotations

import csv
import os
from pathlib import Path


class SeriesCSV:
    """Appends rows with a fixed set of columns to ``path``; the header names the units."""

    def __init__(self, path, columns: list[str]):
        self.path = Path(path)
        self.columns = list(columns)
        with open(self.path, "w", newline="") as fh:
            csv.writer(fh).writerow(self.columns)

    def append(self, row: dict) -> None:
        with open(self.path, "a", newline="") as fh:
            csv.writer(fh).writerow([_fmt(row[c]) for c in self.columns])


def _fmt(v) -> str:
    if isinstance(v, (int,)) or (hasattr(v, "dtype") and v.dtype.kind in "iu"):
        return str(int(v))
    return f"{float(v):.9g}"


def write_table(path, columns: list[str], rows) -> None:
    """Write ``rows`` (sequences in ``columns`` order) to ``path`` atomically."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        for r in rows:
            w.writerow([v if isinstance(v, str) else _fmt(v) for v in r])
    os.replace(tmp, path)


def read_csv(path) -> tuple[list[str], list[list[str]]]:
    """(header, rows) of a CSV file."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], rows[1:]

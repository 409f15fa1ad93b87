"""The piston drive table of ``[piston]``: inline ``table`` rows or a two-column CSV ``file``.

Rows are (time [s], value): a force [N], a pressure [Pa] or a velocity [m/s] by ``piston.drive``;
times increase strictly from >= 0, and a force or pressure is >= 0 (it pushes the piston down).
"""
from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .errors import ScenarioError, cut
from .schema import MAX_FORCE, MAX_MODULUS, MAX_TIME, Scenario

MAX_FILE_BYTES = 64 * 2 ** 20
#: Largest |value| of the drive table and its unit, by piston.drive.
MAX_DRIVE = {"force": (MAX_FORCE, "N"), "pressure": (MAX_MODULUS, "Pa"), "velocity": (1.0e4, "m/s")}


def read_load_table(scn: Scenario, problems: list | None) -> tuple[np.ndarray, np.ndarray]:
    """The piston table from ``piston.table`` or the CSV ``piston.file`` (relative to the file)."""

    def fail(key, value, rule):
        if problems is None:
            raise ScenarioError([(key, value, rule)], scn.source)
        problems.append((key, value, rule))
        return np.zeros(1), np.zeros(1)

    p = scn.piston
    if (p.table is None) == (p.file is None):
        return fail("piston", {k for k in ("table", "file") if getattr(p, k) is not None},
                    "give exactly one of piston.table ([[t, value], ...]) or piston.file (CSV)")
    if p.table is not None:
        key = "piston.table"
        rows = p.table
        for k, row in enumerate(rows):
            if len(row) != 2:
                return fail(f"{key}[{k}]", row, "each row must be [time s, value]")
    else:
        key = "piston.file"
        base = scn.source.parent if scn.source is not None else Path.cwd()
        path = (base / p.file) if not Path(p.file).is_absolute() else Path(p.file)
        try:
            size = path.stat().st_size
            if size > MAX_FILE_BYTES:
                return fail(key, p.file, f"{size} bytes: a load table of at most "
                                         f"{MAX_FILE_BYTES // 2 ** 20} MiB is read")
            with open(path, newline="", encoding="utf-8") as fh:
                lines = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
        except OSError as exc:
            return fail(key, p.file, f"cannot read {cut(str(path))}: {exc.strerror or exc}")
        except UnicodeDecodeError as exc:
            return fail(key, p.file, f"not UTF-8 text (offset {exc.start}): save it as UTF-8")
        except csv.Error as exc:
            return fail(key, p.file, f"not a CSV file ({exc})")
        rows = []
        for k, r in enumerate(lines):
            try:
                if len(r) != 2:
                    raise ValueError
                rows.append([float(r[0]), float(r[1])])
            except ValueError:
                if k == 0 and not rows:  # a header line
                    continue
                return fail(key, p.file, f"line {k + 1} ({cut(','.join(r))!r}) is not two numeric "
                                         "columns: time [s], value")
    if len(rows) < 1:
        return fail(key, p.file if p.file else rows, "needs at least one row [time s, value]")
    a = np.array(rows, dtype=float)
    if not np.all(np.isfinite(a)):
        return fail(key, p.file or rows, "all entries must be finite numbers")
    if np.any(np.diff(a[:, 0]) <= 0):
        k = int(np.flatnonzero(np.diff(a[:, 0]) <= 0)[0]) + 1
        return fail(key, p.file or rows, f"times must increase strictly (row {k}: t = {a[k, 0]:g} s "
                                         f"after {a[k - 1, 0]:g} s)")
    if a[0, 0] < 0:
        return fail(key, p.file or rows, "times must be >= 0 s")
    if a[-1, 0] > MAX_TIME:
        return fail(key, p.file or rows, f"times must be <= {MAX_TIME:g} s")
    bound = MAX_DRIVE[p.drive]
    if np.any(np.abs(a[:, 1]) > bound[0]):
        return fail(key, p.file or rows, f"a {p.drive} must lie within +-{bound[0]:g} {bound[1]}")
    if p.drive != "velocity" and np.any(a[:, 1] < 0):
        return fail(key, p.file or rows, f"a {p.drive} must be >= 0 (it pushes the piston down)")
    return a[:, 0].copy(), a[:, 1].copy()

"""Reading a run's output files back, shared by the tests (importable as ``outputs``)."""
from __future__ import annotations

import h5py
import numpy as np

from granfrag.io.csv import read_csv


def h5_datasets(path) -> dict:
    """Every dataset of the results.h5 ``path`` by its full name, as numpy values (the rows
    written in full), and the file's status under "status": two runs' files are equal when these
    dicts are (granfrag.io.results_read.read_all).  A file whose run ended (its status is no longer
    "running") holds no row past those: checked here."""
    from granfrag.io.results_read import read_all
    from granfrag.io.swmr import status_flags

    out = read_all(path)
    if status_flags(path) == 0 and out["status"] != "running":
        with h5py.File(path) as f:
            f.visititems(lambda name, obj: _same_extent(name, obj, out))
    return out


def _same_extent(name, obj, read) -> None:
    if isinstance(obj, h5py.Dataset) and name in read:
        assert obj.shape == np.shape(read[name]), (name, obj.shape)


def csv_columns(path) -> dict[str, np.ndarray]:
    """The columns of the numeric CSV file ``path`` (timeseries.csv, say) by name, as floats."""
    header, rows = read_csv(path)
    return {name: np.array([float(row[k]) for row in rows]) for k, name in enumerate(header)}

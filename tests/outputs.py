"""Reading a run's output files back, shared by the tests (importable as ``outputs``)."""
from __future__ import annotations

import h5py
import numpy as np

from granfrag.io.csv import read_csv


def h5_datasets(path) -> dict:
    """Every dataset of the HDF5 file ``path`` by its full name, as numpy values, and the file's
    ``status`` attribute under "status": two runs' files are equal when these dicts are."""
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()])
                     if isinstance(obj, h5py.Dataset) else None)
        out["status"] = f.attrs["status"]
    return out


def csv_columns(path) -> dict[str, np.ndarray]:
    """The columns of the numeric CSV file ``path`` (timeseries.csv, say) by name, as floats."""
    header, rows = read_csv(path)
    return {name: np.array([float(row[k]) for row in rows]) for k, name in enumerate(header)}

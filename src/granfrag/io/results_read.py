"""Reading a run's results.h5 back (the layout is in :mod:`granfrag.io.hdf5`).

Every reader of results.h5 outside the writer goes through these functions, so that the file's
layout is known in two places only: the writer and here.  Arrays are returned in SI units, as
stored.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np


@dataclass(frozen=True)
class Frame:
    """One frame: the time [s], element positions x (n,3) [m] and velocities v (n,3) [m/s], each
    element's fragment id and its count of intact bonds."""

    time: float
    x: np.ndarray
    v: np.ndarray
    fragment: np.ndarray
    intact_bonds: np.ndarray


def frame_keys(f: h5py.File) -> list[str]:
    """The frames' group names in time order."""
    return sorted(f["frames"], key=int)


def frame_count(path) -> int:
    """How many frames results.h5 holds."""
    with h5py.File(path, "r") as f:
        return len(f["frames"])


def frame_times(path) -> np.ndarray:
    """The frames' times [s], in order."""
    with h5py.File(path, "r") as f:
        return np.array([f["frames"][k].attrs["time"] for k in frame_keys(f)], dtype=np.float64)


def read_frame(path, k: int) -> Frame:
    """Frame number ``k`` (0 is the first) of results.h5 at ``path``."""
    with h5py.File(path, "r") as f:
        keys = frame_keys(f)
        if not 0 <= k < len(keys):
            raise IndexError(f"{path}: frame {k} asked for, the file holds {len(keys)}")
        g = f["frames"][keys[k]]
        return Frame(float(g.attrs["time"]), g["x"][:], g["v"][:], g["fragment"][:],
                     g["intact_bonds"][:])


def read_geometry(path) -> dict:
    """The set-up's geometry: the datasets of /geometry as arrays and its attributes
    (grain_radius, cylinder_radius, piston_start, packing_fraction) as floats."""
    with h5py.File(path, "r") as f:
        g = f["geometry"]
        out = {name: ds[()] for name, ds in g.items()}
        out.update({name: float(value) for name, value in g.attrs.items()})
        return out


def read_series(path) -> dict[str, np.ndarray]:
    """Every time-series column by name (the columns of timeseries.csv)."""
    with h5py.File(path, "r") as f:
        return {name: ds[()] for name, ds in f["series"].items()}


def read_attributes(path) -> dict:
    """The file's status, granfrag version and scenario (the TOML tables, as a dict)."""
    with h5py.File(path, "r") as f:
        return {"status": str(f.attrs["status"]), "granfrag_version": str(f.attrs["granfrag_version"]),
                "scenario": json.loads(f.attrs["scenario"])}

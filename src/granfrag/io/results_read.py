"""Reading a run's results.h5 back (the layout is in :mod:`granfrag.io.hdf5`).

Every reader of results.h5 outside the writer goes through these functions, so that the file's
layout is known in two places only: the writer and here.  Arrays are returned in SI units, as
stored.  The file is opened in HDF5's SWMR mode (:func:`granfrag.io.swmr.open_read`), so it reads
while a run writes it and after a run was killed; only the samples and frames counted in
``/committed`` are returned (those of an interrupted flush are not).
"""
from __future__ import annotations

import json
from dataclasses import dataclass

import h5py
import numpy as np

from .swmr import open_read


@dataclass(frozen=True)
class Frame:
    """One frame: the time [s], element positions x (n,3) [m] and velocities v (n,3) [m/s], each
    element's fragment id and its count of intact bonds."""

    time: float
    x: np.ndarray
    v: np.ndarray
    fragment: np.ndarray
    intact_bonds: np.ndarray


def committed(f: h5py.File) -> tuple[int, int]:
    """(samples, frames) written in full in the open results.h5 ``f``."""
    samples, frames = (int(v) for v in f["committed"][()])
    return samples, frames


def frame_count(path) -> int:
    """How many frames results.h5 holds."""
    with open_read(path) as f:
        return committed(f)[1]


def frame_times(path) -> np.ndarray:
    """The frames' times [s], in order."""
    with open_read(path) as f:
        return np.array(f["frames/time"][: committed(f)[1]], dtype=np.float64)


def read_frame(path, k: int) -> Frame:
    """Frame number ``k`` (0 is the first) of results.h5 at ``path``."""
    with open_read(path) as f:
        count = committed(f)[1]
        if not 0 <= k < count:
            raise IndexError(f"{path}: frame {k} asked for, the file holds {count}")
        g = f["frames"]
        return Frame(float(g["time"][k]), g["x"][k], g["v"][k], g["fragment"][k],
                     g["intact_bonds"][k])


def read_geometry(path) -> dict:
    """The set-up's geometry: the datasets of /geometry as arrays and its attributes
    (grain_radius, cylinder_radius, piston_start, packing_fraction) as floats."""
    with open_read(path) as f:
        g = f["geometry"]
        out = {name: ds[()] for name, ds in g.items()}
        out.update({name: float(value) for name, value in g.attrs.items()})
        return out


def read_series(path) -> dict[str, np.ndarray]:
    """Every time-series column by name (the columns of timeseries.csv)."""
    with open_read(path) as f:
        samples = committed(f)[0]
        return {name: ds[:samples] for name, ds in f["series"].items()}


def read_grains(path) -> dict[str, np.ndarray]:
    """The per-grain histories by name: time (T,) and (T, g) intact_fraction, fragment_count,
    largest_fraction, detached."""
    with open_read(path) as f:
        samples = committed(f)[0]
        return {name: ds[:samples] for name, ds in f["grains"].items()}


def read_fragment_sizes(path) -> dict[str, np.ndarray]:
    """The fragment size distribution (io/reporters/fragment_sizes.py): time (T,), count_<scope>
    and mass_<scope> (T, K) [kg] for the scopes bed, bottom, middle, top, and elements (K,: the
    sizes 1..K, written at the end); empty for a run without it."""
    with open_read(path) as f:
        if "fragment_sizes" not in f:
            return {}
        samples = committed(f)[0]
        return {name: ds[()] if name == "elements" else ds[:samples]
                for name, ds in f["fragment_sizes"].items()}


def read_fragment_fits(path) -> list[dict]:
    """The fits of the fragment sizes at the end of the run, a dict a scope (the columns of
    fragment_fits.csv; NaN where a fit has no value); empty before the end."""
    with open_read(path) as f:
        if "fragment_fits" not in f:
            return []
        columns = {name: ds[()] for name, ds in f["fragment_fits"].items()}
    rows = len(columns.get("scope", ()))
    return [{name: (v[k].decode("ascii") if isinstance(v[k], bytes) else v[k].item())
             for name, v in columns.items()} for k in range(rows)]


def read_breaks(path) -> dict[str, np.ndarray]:
    """The bond failures (written at the end of the run; empty before)."""
    with open_read(path) as f:
        return {name: ds[()] for name, ds in f["breaks"].items()}


def read_attributes(path) -> dict:
    """The file's status, granfrag version and scenario (the TOML tables, as a dict)."""
    with open_read(path) as f:
        status = f.attrs["status"]
        status = status.decode("ascii") if isinstance(status, bytes) else str(status)
        return {"status": status, "granfrag_version": str(f.attrs["granfrag_version"]),
                "scenario": json.loads(f.attrs["scenario"])}


def read_all(path) -> dict:
    """Every dataset of results.h5 by its full name ("series/time", "frames/x", ...), cut to the
    rows written in full, and the status under "status" (two runs' files are equal when these
    dicts are)."""
    out = {}
    with open_read(path) as f:
        samples, frames = committed(f)
        for group in ("geometry", "series", "grains", "frames", "breaks", "fragment_sizes",
                      "fragment_fits"):
            for name, ds in f.get(group, {}).items():
                rows = {"series": samples, "grains": samples, "frames": frames,
                        "fragment_sizes": None if name == "elements" else samples}.get(group)
                out[f"{group}/{name}"] = ds[()] if rows is None else ds[:rows]
    out["status"] = read_attributes(path)["status"]
    return out

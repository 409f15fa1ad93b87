"""results.h5: the configuration, time series, per-grain histories, frames and bond failures of a run.

Layout (SI units; every dataset's ``unit`` attribute says which)::

    /                       attrs: scenario (JSON of the TOML tables), granfrag_version, status
    /geometry               grain_centres (g,3), grain_ids (g,), element_grain (n,), element_radius (n,),
                            element_mass (n,), bond_i (b,), bond_j (b,)
    /series/<column>        (T,) one value per sample (the columns of timeseries.csv)
    /grains/<measure>       (T, g) intact_fraction, fragment_count, largest_fraction, detached
    /frames/<k>             attrs time; x (n,3), v (n,3), fragment (n,), intact_bonds (n,)
    /breaks/<field>         bond, i, j, grain, time, mode (tension 1, compression 2, shear 3), fn, fs

The file is opened, appended to and closed at every write, so a run stopped at any moment leaves
every earlier sample readable.
"""
from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np


def _append(group, name: str, values: np.ndarray, unit: str = "") -> None:
    values = np.asarray(values)
    if name not in group:
        ds = group.create_dataset(name, shape=(0,) + values.shape, maxshape=(None,) + values.shape,
                                  dtype=values.dtype if values.dtype != np.float16 else np.float64,
                                  chunks=True)
        if unit:
            ds.attrs["unit"] = unit
    ds = group[name]
    ds.resize(ds.shape[0] + 1, axis=0)
    ds[-1] = values


class HDF5Writer:
    """Writes results.h5 for a :class:`~granfrag.scenario.Setup` (see the module docstring)."""

    def __init__(self, path, setup, version: str):
        self.path = Path(path)
        sim = setup.simulation
        with h5py.File(self.path, "w") as f:
            f.attrs["scenario"] = json.dumps(setup.scenario.raw)
            f.attrs["granfrag_version"] = version
            f.attrs["status"] = "running"
            g = f.create_group("geometry")
            g["grain_centres"] = setup.packing.centres
            g["grain_centres"].attrs["unit"] = "m"
            g["grain_ids"] = setup.grains.grain_ids
            g["element_grain"] = sim.elements.grain
            g["element_radius"] = sim.elements.radius
            g["element_radius"].attrs["unit"] = "m"
            g["element_mass"] = sim.elements.mass
            g["element_mass"].attrs["unit"] = "kg"
            g["bond_i"] = sim.bonds.i
            g["bond_j"] = sim.bonds.j
            g.attrs["grain_radius"] = setup.grains.grain_radius
            g.attrs["cylinder_radius"] = setup.scenario.container.diameter / 2.0
            g.attrs["piston_start"] = setup.piston_start
            g.attrs["packing_fraction"] = setup.packing.fraction
            f.create_group("series")
            f.create_group("grains")
            f.create_group("frames")

    def sample(self, row: dict, units: dict, report) -> None:
        """Append one time-series row and the per-grain measures of ``report``."""
        with h5py.File(self.path, "a") as f:
            s = f["series"]
            for k, v in row.items():
                _append(s, k, np.asarray(v, dtype=np.float64), units.get(k, ""))
            g = f["grains"]
            _append(g, "time", np.asarray(row["time"]), "s")
            _append(g, "intact_fraction", report.intact_fraction)
            _append(g, "fragment_count", report.fragment_count)
            _append(g, "largest_fraction", report.largest_fraction)
            _append(g, "detached", report.detached)

    def frame(self, k: int, sim, report, intact_bonds: np.ndarray) -> None:
        with h5py.File(self.path, "a") as f:
            g = f["frames"].create_group(f"{k:05d}")
            g.attrs["time"] = sim.time
            g["x"] = sim.elements.x
            g["v"] = sim.elements.v
            g["fragment"] = report.element_fragment
            g["intact_bonds"] = intact_bonds

    def finish(self, sim, status: str) -> None:
        b = sim.broken_bonds()
        with h5py.File(self.path, "a") as f:
            if "breaks" in f:
                del f["breaks"]
            g = f.create_group("breaks")
            for k in ("bond", "i", "j", "grain", "time", "fn", "fs"):
                g[k] = np.asarray(b[k])
            g["mode"] = sim.bonds.break_mode[b["bond"]].astype(np.int8)
            g.attrs["modes"] = "1 tension, 2 compression, 3 shear"
            f.attrs["status"] = status

"""results.h5: the configuration, time series, per-grain histories, frames and bond failures of a run.

Layout (SI units; every dataset's ``unit`` attribute says which)::

    /                       attrs: scenario (JSON of the TOML tables), granfrag_version, status
    /geometry               grain_centres (g,3), grain_ids (g,), element_grain (n,), element_radius (n,),
                            element_mass (n,), bond_i (b,), bond_j (b,)
    /series/<column>        (T,) one value per sample (the columns of timeseries.csv)
    /grains/<measure>       (T, g) intact_fraction, fragment_count, largest_fraction, detached
    /frames/<k>             attrs time; x (n,3), v (n,3), fragment (n,), intact_bonds (n,)
    /breaks/<field>         bond, i, j, grain, time, mode (tension 1, compression 2, shear 3), fn, fs

Every write is atomic: the file is copied to a temporary name, appended to there and renamed over
the old one, so a run killed at any moment (kill -9 included) leaves the previous complete file or
the new one, never a damaged one.  Samples are buffered and written in batches (at each frame, every
``FLUSH_EVERY`` samples, at each checkpoint and at the end), which keeps the copies few.
"""
from __future__ import annotations

import json
import shutil
from contextlib import contextmanager
from pathlib import Path

import h5py
import numpy as np

from ..atomic import replacing


FLUSH_EVERY = 10


def _append(group, name: str, rows: np.ndarray, unit: str = "") -> None:
    """Append ``rows`` (k, ...) along the first axis of dataset ``name``, creating it if needed."""
    rows = np.asarray(rows)
    if name not in group:
        ds = group.create_dataset(name, shape=(0,) + rows.shape[1:], maxshape=(None,) + rows.shape[1:],
                                  dtype=rows.dtype, chunks=True)
        if unit:
            ds.attrs["unit"] = unit
    ds = group[name]
    start = ds.shape[0]
    ds.resize(start + rows.shape[0], axis=0)
    ds[start:] = rows


@contextmanager
def atomic_update(path):
    """An h5py file open for appending whose changes replace ``path`` only once all are made."""
    path = Path(path)
    with replacing(path) as tmp:
        shutil.copyfile(path, tmp)
        with h5py.File(tmp, "a") as f:
            yield f


class HDF5Writer:
    """Writes results.h5 for a :class:`~granfrag.scenario.Setup` (see the module docstring)."""

    def __init__(self, path, setup, version: str):
        self.path = Path(path)
        self._rows: list[dict] = []
        self._grains: list[tuple] = []
        self._units: dict = {}
        if setup is None:  # reopen: see :meth:`reopen`
            return
        sim = setup.simulation
        with replacing(self.path) as tmp, h5py.File(tmp, "w") as f:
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

    @classmethod
    def reopen(cls, path, samples: int, frames: int, columns: dict | None = None) -> "HDF5Writer":
        """Continue the results.h5 of a checkpointed run: keep its first ``samples`` samples and
        ``frames`` frames (those the checkpoint knows), drop later ones and the breaks table.
        A series of ``columns`` ({name: unit}) that the file lacks (a column added since it was
        written) is created with ``samples`` NaN rows, so that every series keeps one row a
        sample."""
        self = cls(path, None, "")
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: the run's results.h5 is missing")
        with atomic_update(self.path) as f:
            for group in ("series", "grains"):
                for ds in f[group].values():
                    if ds.shape[0] > samples:
                        ds.resize(samples, axis=0)
            if samples:
                for name, unit in (columns or {}).items():
                    if name not in f["series"]:
                        _append(f["series"], name, np.full(samples, np.nan), unit)
            for key in list(f["frames"]):
                if int(key) >= frames:
                    del f["frames"][key]
            if "breaks" in f:
                del f["breaks"]
            f.attrs["status"] = "running"
        return self

    @property
    def buffered(self) -> int:
        """Samples not yet written."""
        return len(self._rows)

    def sample(self, row: dict, units: dict, report) -> None:
        """Buffer one time-series row and the per-grain measures of ``report``."""
        self._units = units
        self._rows.append({k: float(v) for k, v in row.items()})
        self._grains.append((row["time"], report.intact_fraction.copy(),
                             report.fragment_count.copy(), report.largest_fraction.copy(),
                             report.detached.copy()))
        if len(self._rows) >= FLUSH_EVERY:
            self.flush()

    def flush(self) -> None:
        """Write the buffered samples."""
        if not self._rows:
            return
        with atomic_update(self.path) as f:
            self._write_buffered(f)
        self._clear()

    def _write_buffered(self, f) -> None:
        """Append the buffered samples to the open file ``f`` (the caller clears the buffer once
        the file has been replaced)."""
        if not self._rows:
            return
        s = f["series"]
        for k in self._rows[0]:
            _append(s, k, np.array([r[k] for r in self._rows], dtype=np.float64),
                    self._units.get(k, ""))
        g = f["grains"]
        columns = list(zip(*self._grains))
        _append(g, "time", np.array(columns[0], dtype=np.float64), "s")
        for name, values in zip(("intact_fraction", "fragment_count", "largest_fraction",
                                 "detached"), columns[1:]):
            _append(g, name, np.stack(values))

    def _clear(self) -> None:
        self._rows.clear()
        self._grains.clear()

    def frame(self, k: int, sim, report, intact_bonds: np.ndarray) -> None:
        with atomic_update(self.path) as f:
            self._write_buffered(f)
            g = f["frames"].create_group(f"{k:05d}")
            g.attrs["time"] = sim.time
            g["x"] = sim.elements.x
            g["v"] = sim.elements.v
            g["fragment"] = report.element_fragment
            g["intact_bonds"] = intact_bonds
        self._clear()

    def finish(self, sim, status: str, breaks: bool = True) -> None:
        """Write the buffered samples, the bond failures (``breaks``: the state is finite) and
        the run's status."""
        b = sim.broken_bonds()
        with atomic_update(self.path) as f:
            self._write_buffered(f)
            f.attrs["status"] = status
            if breaks:
                if "breaks" in f:
                    del f["breaks"]
                g = f.create_group("breaks")
                for k in ("bond", "i", "j", "grain", "time", "fn", "fs"):
                    g[k] = np.asarray(b[k])
                g["mode"] = sim.bonds.break_mode[b["bond"]].astype(np.int8)
                g.attrs["modes"] = "1 tension, 2 compression, 3 shear"
        self._clear()

    def write_group(self, name: str, datasets: dict, attrs: dict | None = None) -> None:
        """Replace the group ``name`` by ``datasets`` ({name: (array, unit)}) and ``attrs``
        (a reporter's own data: e.g. ``/fragment_sizes``); the samples stay buffered."""
        with atomic_update(self.path) as f:
            if name in f:
                del f[name]
            g = f.create_group(name)
            for key, (values, unit) in datasets.items():
                g[key] = np.asarray(values)
                if unit:
                    g[key].attrs["unit"] = unit
            for key, value in (attrs or {}).items():
                g.attrs[key] = value

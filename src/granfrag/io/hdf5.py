"""results.h5: the configuration, time series, per-grain histories, frames and bond failures of a run.

Layout (SI units; every dataset's ``unit`` attribute says which)::

    /                       attrs: scenario (JSON of the TOML tables), granfrag_version, status
                            (fixed-length ASCII: running, finished, interrupted, terminated,
                            failed, disk full)
    /committed              (2,) int64: the samples and frames written in full (read no further)
    /geometry               grain_centres (g,3), grain_ids (g,), element_grain (n,), element_radius (n,),
                            element_mass (n,), bond_i (b,), bond_j (b,)
    /series/<column>        (T,) one value per sample (the columns of timeseries.csv)
    /grains/<measure>       (T, g) intact_fraction, fragment_count, largest_fraction, detached; time (T,)
    /frames/<field>         time (F,), x (F,n,3), v (F,n,3), fragment (F,n), intact_bonds (F,n)
    /breaks/<field>         bond, i, j, grain, time, mode (tension 1, compression 2, shear 3), fn, fs
                            (filled at the end of the run)

Every dataset is chunked with HDF5's Fletcher-32 checksum, so a damaged chunk is refused when read.

The file grows in place (DECISION, issue 29; docs/architecture.md): it is created whole, with
every dataset at length 0 (a temporary file renamed over the target), then each flush (at each
frame, every :data:`FLUSH_EVERY` samples, before each checkpoint, at the end) opens it in HDF5's
single-writer/multiple-reader mode (:mod:`granfrag.io.swmr`), appends the buffered rows to the
resizable datasets, flushes them, only then raises ``/committed``, and closes it.  A run killed at
any moment leaves a file that opens and holds every sample and frame up to its last flush (the
rows past ``/committed`` of an interrupted flush are ignored by :mod:`granfrag.io.results_read`
and cut by a resume).  Between flushes the file is closed, so any HDF5 reader opens it.  Nothing
is ever copied: an output costs the bytes it adds.  A dataset added by name that the file does
not have yet (:meth:`HDF5Writer.append`) is the one exception: adding an object is not allowed
under SWMR, so the file is then copied once with the new dataset and renamed over itself.
"""
from __future__ import annotations

import json
import shutil
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from ..atomic import replacing
from ..diskspace import sync_file, writing
from ..engine.checkpoint import new_h5_file
from .swmr import clear_status_flags, open_write

FLUSH_EVERY = 10
#: Size of the fixed-length status attribute [bytes] (rewritten in place under SWMR).
STATUS_BYTES = 16
GRAIN_MEASURES = ("intact_fraction", "fragment_count", "largest_fraction", "detached")
FRAME_FIELDS = ("x", "v", "fragment", "intact_bonds")
BREAK_FIELDS = ("bond", "i", "j", "grain", "time", "mode", "fn", "fs")
#: A chunk holds at most about CHUNK_BYTES (a frame of many elements is split along them) and
#: at most CHUNK_ROWS rows, about CHUNK_TARGET bytes when rows are small (Fletcher-32 is computed a
#: chunk at a time; a small run's file stays small).
CHUNK_BYTES, CHUNK_TARGET, CHUNK_ROWS = 1 << 20, 1 << 14, 1024


def _chunks(shape: tuple, itemsize: int) -> tuple:
    """Chunk shape for a dataset growing along axis 0 with rows of ``shape[1:]``."""
    row = int(np.prod(shape[1:], dtype=np.int64)) * itemsize or itemsize
    if row > CHUNK_BYTES:  # a frame of many elements: split along them
        per = max(1, CHUNK_BYTES // (itemsize * int(np.prod(shape[2:], dtype=np.int64) or 1)))
        return (1, min(shape[1], per)) + tuple(shape[2:])
    return (max(1, min(CHUNK_ROWS, CHUNK_TARGET // row)),) + tuple(shape[1:])


def status_value(status: str) -> np.ndarray:
    """``status`` as the fixed-length attribute value."""
    return np.array(status.encode("ascii")[:STATUS_BYTES], dtype=f"S{STATUS_BYTES}")


def create_growing(group, name: str, row_shape: tuple, dtype, unit: str = ""):
    """An empty dataset of rows ``row_shape`` growing along its first axis (checksummed)."""
    dtype = np.dtype(dtype)
    shape = (0,) + tuple(row_shape)
    ds = group.create_dataset(name, shape=shape, maxshape=(None,) + tuple(row_shape), dtype=dtype,
                              chunks=_chunks((1,) + tuple(row_shape), dtype.itemsize),
                              fletcher32=True)
    if unit:
        ds.attrs["unit"] = unit
    return ds


def create_fixed(group, name: str, data, unit: str = ""):
    """A dataset written once (checksummed where HDF5 allows: non-empty arrays)."""
    data = np.asarray(data)
    kw = {"chunks": True, "fletcher32": True} if data.ndim and data.size else {}
    ds = group.create_dataset(name, data=data, **kw)
    if unit:
        ds.attrs["unit"] = unit
    return ds


@dataclass(frozen=True)
class Declared:
    """A reporter's dataset ``group/name`` of rows ``row_shape`` and ``dtype``: one row a sample
    (``per_sample``) or rows written at the end of the run only."""

    group: str
    name: str
    row_shape: tuple
    dtype: object
    unit: str = ""
    per_sample: bool = True


def _grow(ds, rows: np.ndarray) -> None:
    start = ds.shape[0]
    ds.resize(start + rows.shape[0], axis=0)
    ds[start:] = rows
    ds.flush()


@contextmanager
def atomic_update(path):
    """An h5py file open for any change, which replaces ``path`` only once all are made (a copy:
    for the rare changes SWMR does not allow, see the module doc)."""
    path = Path(path)
    clear_status_flags(path)
    with replacing(path, needed=path.stat().st_size) as tmp:
        shutil.copyfile(path, tmp)
        with h5py.File(tmp, "a", libver="latest") as f:
            yield f


#: HDF5 objects of files whose writes failed, kept alive until the process ends (see _session).
_ABANDONED: list = []


class _Tracked:
    """An open file whose groups and datasets, once taken, are remembered in ``opened``."""

    def __init__(self, f, opened: list):
        self.f, self.opened = f, opened

    def __getitem__(self, name):
        obj = self.f[name]
        self.opened.append(obj)
        return _Tracked(obj, self.opened) if isinstance(obj, h5py.Group) else obj

    def values(self):
        out = list(self.f.values())
        self.opened.extend(out)
        return out

    @property
    def attrs(self):
        return self.f.attrs


class HDF5Writer:
    """Writes results.h5 for a :class:`~granfrag.scenario.Setup` (see the module docstring);
    ``columns`` ({name: unit}) are the time-series columns created with the file, ``datasets``
    the other reporters' own datasets (:class:`Declared`), created with it at length 0 so that
    appending them never copies the file."""

    def __init__(self, path, setup, version: str, columns: dict | None = None,
                 datasets: tuple = ()):
        self.path = Path(path)
        self.declared = tuple(datasets)
        self._rows: list[dict] = []
        self._grains: list[tuple] = []
        self._extra: dict[tuple, list] = {}
        self._units: dict = dict(columns or {})
        self.samples = self.frames = 0
        self.broken = False  # a write failed: the file is left as it is
        if setup is None:  # reopen: see :meth:`reopen`
            return
        sim = setup.simulation
        n, g = sim.elements.count, setup.grains.count
        with replacing(self.path, needed=self._geometry_bytes(setup)) as tmp, \
                new_h5_file(tmp) as f:
            f.attrs["scenario"] = json.dumps(setup.scenario.raw)
            f.attrs["granfrag_version"] = version
            f.attrs["status"] = status_value("running")
            f.create_dataset("committed", data=np.zeros(2, dtype=np.int64))
            geo = f.create_group("geometry")
            create_fixed(geo, "grain_centres", setup.packing.centres, "m")
            create_fixed(geo, "grain_ids", setup.grains.grain_ids)
            create_fixed(geo, "element_grain", sim.elements.grain)
            create_fixed(geo, "element_radius", sim.elements.radius, "m")
            create_fixed(geo, "element_mass", sim.elements.mass, "kg")
            create_fixed(geo, "bond_i", sim.bonds.i)
            create_fixed(geo, "bond_j", sim.bonds.j)
            geo.attrs["grain_radius"] = setup.grains.grain_radius
            geo.attrs["cylinder_radius"] = setup.scenario.container.diameter / 2.0
            geo.attrs["piston_start"] = setup.piston_start
            geo.attrs["packing_fraction"] = setup.packing.fraction
            s = f.create_group("series")
            for name, unit in self._units.items():
                create_growing(s, name, (), np.float64, unit)
            gr = f.create_group("grains")
            create_growing(gr, "time", (), np.float64, "s")
            for name, dtype in zip(GRAIN_MEASURES, (np.float64, np.int64, np.float64, np.int64)):
                create_growing(gr, name, (g,), dtype)
            fr = f.create_group("frames")
            create_growing(fr, "time", (), np.float64, "s")
            create_growing(fr, "x", (n, 3), sim.elements.x.dtype, "m")
            create_growing(fr, "v", (n, 3), sim.elements.v.dtype, "m/s")
            create_growing(fr, "fragment", (n,), np.int64)
            create_growing(fr, "intact_bonds", (n,), np.int64)
            for d in self.declared:
                create_growing(f.require_group(d.group), d.name, d.row_shape, d.dtype, d.unit)
            br = f.create_group("breaks")
            br.attrs["modes"] = "1 tension, 2 compression, 3 shear"
            b = sim.bonds
            for name, dtype, unit in (("bond", np.int64, ""), ("i", b.i.dtype, ""),
                                      ("j", b.j.dtype, ""), ("grain", sim.elements.grain.dtype, ""),
                                      ("time", b.break_time.dtype, "s"), ("mode", np.int8, ""),
                                      ("fn", b.break_fn.dtype, "N"), ("fs", b.break_fs.dtype, "N")):
                create_growing(br, name, (), dtype, unit)

    @staticmethod
    def _geometry_bytes(setup) -> int:
        sim = setup.simulation
        return int(sim.elements.count * 24 + sim.bonds.count * 16 + setup.grains.count * 32
                   + len(json.dumps(setup.scenario.raw)) + 65536)

    @classmethod
    def reopen(cls, path, samples: int, frames: int, columns: dict | None = None,
               datasets: tuple = ()) -> "HDF5Writer":
        """Continue the results.h5 of a checkpointed run: keep its first ``samples`` samples and
        ``frames`` frames (those the checkpoint knows), drop later ones and the breaks table.
        A series of ``columns`` ({name: unit}) that the file lacks (a column added since it was
        written) is created with ``samples`` NaN rows, so that every series keeps one row a
        sample.  A file its writer left open (killed) is made whole first.  Of the ``datasets``
        declared, those of one row a sample keep ``samples`` rows and those written at the end
        none."""
        self = cls(path, None, "", columns, datasets)
        if not self.path.is_file():
            raise FileNotFoundError(f"{self.path}: the run's results.h5 is missing")
        clear_status_flags(self.path)
        with h5py.File(self.path, "r", locking=False) as f:
            if "committed" not in f:
                raise FileNotFoundError(f"{self.path}: written by a granfrag before issue 29 (frames "
                                        "as groups); finish the run with the granfrag that started it")
            missing = [k for k in (columns or {}) if k not in f["series"]]
        if missing:
            with atomic_update(self.path) as f:
                for name in missing:
                    create_growing(f["series"], name, (), np.float64, columns[name])
                    if samples:
                        _grow(f["series"][name], np.full(samples, np.nan))
        with self._session(0) as f:
            for group in ("series", "grains"):
                for ds in f[group].values():
                    ds.resize(min(ds.shape[0], samples), axis=0)
            for ds in f["frames"].values():
                ds.resize(min(ds.shape[0], frames), axis=0)
            for ds in f["breaks"].values():
                ds.resize(0, axis=0)
            for d in self.declared:
                ds = f[d.group][d.name]
                ds.resize(min(ds.shape[0], samples) if d.per_sample else 0, axis=0)
            f["committed"][:] = [samples, frames]
            f.attrs.modify("status", status_value("running"))
        self.samples, self.frames = samples, frames
        return self

    @contextmanager
    def _session(self, needed: int):
        """The file open for appending (SWMR) for one flush.  After a failure the file is never
        touched again by this process: its HDF5 objects are kept open, not closed (HDF5 cannot
        close a file whose writes failed: closing it, or letting Python free its objects, retries
        the writes and may crash the process), until the process ends (``os._exit``)."""
        if self.broken:
            raise OSError(f"{self.path}: an earlier write failed; not written again")
        opened: list = []
        try:
            with writing(self.path, needed):
                f = open_write(self.path)
                opened.append(f)
                try:
                    yield _Tracked(f, opened)
                except BaseException:
                    _ABANDONED.extend(opened)
                    raise
                f.close()
        except BaseException:
            self.broken = True
            raise

    @property
    def buffered(self) -> int:
        """Samples not yet written."""
        return len(self._rows)

    def sample(self, row: dict, units: dict, report) -> None:
        """Buffer one time-series row (columns by name) and the per-grain measures of ``report``."""
        self._units.update({k: units.get(k, "") for k in row if k not in self._units})
        self._rows.append({k: float(v) for k, v in row.items()})
        self._grains.append((row["time"],) + tuple(getattr(report, k).copy()
                                                     for k in GRAIN_MEASURES))
        if len(self._rows) >= FLUSH_EVERY:
            self.flush()

    def append(self, group: str, name: str, rows, unit: str = "") -> None:
        """Buffer ``rows`` (k, ...) for the dataset ``group/name``, written at the next flush; a
        dataset the file lacks is created then (a copy of the file: module doc)."""
        self._extra.setdefault((group, name, unit), []).append(np.asarray(rows))

    def _pending(self) -> tuple[dict, int]:
        """{(group, name): rows} of everything buffered, and its size [bytes]."""
        out = {}
        if self._rows:
            for k in self._rows[0]:
                out[("series", k)] = np.array([r[k] for r in self._rows], dtype=np.float64)
            columns = list(zip(*self._grains))
            out[("grains", "time")] = np.array(columns[0], dtype=np.float64)
            for name, values in zip(GRAIN_MEASURES, columns[1:]):
                out[("grains", name)] = np.stack(values)
        for (group, name, _), parts in self._extra.items():
            out[(group, name)] = np.concatenate(parts)
        return out, sum(a.nbytes for a in out.values())

    def _create_missing(self, pending: dict) -> None:
        with h5py.File(self.path, "r", locking=False) as f:
            missing = [key for key in pending if key[1] not in f.get(key[0], {})]
        if not missing:
            return
        units = {(g, n): u for (g, n, u) in self._extra} | {("series", k): u
                                                           for k, u in self._units.items()}
        with atomic_update(self.path) as f:
            for group, name in missing:
                rows = pending[(group, name)]
                grp = f.require_group(group)
                ds = create_growing(grp, name, rows.shape[1:], rows.dtype, units.get((group, name), ""))
                if group == "series" and self.samples:  # one row a sample in every column
                    _grow(ds, np.full(self.samples, np.nan))

    def flush(self, durable: bool = False) -> None:
        """Write the buffered samples (``durable``: and make them reach the disk, before a
        checkpoint that counts them)."""
        self._write(frame=None)
        if durable and not self.broken:
            sync_file(self.path)

    @staticmethod
    def _room(arrays, rows_axis: bool = True) -> int:
        """Bytes to have free before appending ``arrays``: their own, a whole new chunk of each
        (HDF5 allocates chunks whole) and 64 kB for metadata; HDF5 must never meet a full disk
        itself, which it does not survive cleanly (the library's state of that file is lost)."""
        total = 65536
        for a in arrays:
            a = np.asarray(a)
            row = a.shape[1:] if rows_axis else a.shape
            total += a.nbytes + int(np.prod(_chunks((1,) + row, a.dtype.itemsize))) * a.dtype.itemsize
        return total

    def _write(self, frame: dict | None, status: str | None = None, breaks: dict | None = None):
        pending, _ = self._pending()
        size = self._room(pending.values())
        if frame is not None:
            size += self._room(frame.values(), rows_axis=False)
        if breaks is not None:
            size += self._room(breaks.values())
        if not pending and frame is None and status is None:
            return
        if pending:
            self._create_missing(pending)
        samples = self.samples + len(self._rows)
        frames = self.frames + (frame is not None)
        with self._session(size) as f:
            for (group, name), rows in pending.items():
                _grow(f[group][name], rows)
            if frame is not None:
                for name, value in frame.items():
                    _grow(f["frames"][name], np.asarray(value)[None])
            if breaks is not None:
                for name, value in breaks.items():
                    _grow(f["breaks"][name], np.asarray(value))
            f["committed"][:] = [samples, frames]  # only once the rows are written
            f["committed"].flush()
            if status is not None:
                f.attrs.modify("status", status_value(status))
        self.samples, self.frames = samples, frames
        self._rows.clear()
        self._grains.clear()
        self._extra.clear()

    def frame(self, k: int, sim, report, intact_bonds: np.ndarray) -> None:
        """Write frame ``k`` (the buffered samples with it)."""
        if k != self.frames:
            raise ValueError(f"{self.path}: frame {k} written after {self.frames} frames")
        self._write({"x": sim.elements.x, "v": sim.elements.v, "fragment": report.element_fragment,
                     "intact_bonds": intact_bonds, "time": np.float64(sim.time)})

    def finish(self, sim, status: str, breaks: bool = True) -> None:
        """Write the buffered samples, the bond failures (``breaks``: the state is finite) and
        the run's status."""
        if self.broken:
            return
        table = None
        if breaks:
            b = sim.broken_bonds()
            table = {k: np.asarray(b[k]) for k in BREAK_FIELDS if k != "mode"}
            table["mode"] = sim.bonds.break_mode[b["bond"]].astype(np.int8)
        self._write(None, status=status, breaks=table)

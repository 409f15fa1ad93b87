"""Checkpoints: the whole state of a :class:`~granfrag.engine.simulation.Simulation` in one HDF5
file with a fixed schema, so a loaded simulation continues bit for bit where the saved one stopped.

Layout (format ``granfrag-checkpoint``, :data:`FORMAT_VERSION`)::

    /                     attrs: format, format_version, granfrag_version, versions, saved_utc
    /simulation           attrs: scalars (JSON: time, dt, step_count, ...); datasets: gravity, ...
    /simulation/<part>    one group a component (:data:`COMPONENTS`): its array fields as
                          datasets (exact dtype and shape, Fletcher-32 checksums), its other
                          fields in the attribute ``scalars`` (JSON; float text round-trips)
    /simulation/materials/<k>, /simulation/bond_laws/<k>   the law records, in order
    /extra                what the caller adds: plain data (dicts, lists, arrays, scalars)

Every name is fixed here: :data:`SIMULATION_SCALARS`, :data:`SIMULATION_ARRAYS` and the fields of
each component's dataclass; the type of each group is known from its name, so nothing is imported
or constructed by a name read from the file.  A simulation attribute the schema does not know
stops :func:`save_checkpoint` with its name (state added to the engine must be added here, with
the version raised and tests/physics/test_checkpoint.py's pinned key set updated); a file whose
groups do not match this granfrag's fields is refused by :func:`load_checkpoint` with what
differs.  A file of format version 1 (granfrag before issue 28, which stored the attributes by
walking them) is refused with a message to finish the run with the granfrag that started it.

The file is written atomically (:func:`granfrag.atomic.replacing`, durable), so an old checkpoint
is replaced only by a complete new one; the free space is checked first against the state's size
(:func:`state_bytes`; :class:`granfrag.diskspace.DiskFull` when it does not fit).

Damage is detected (issue 29): the file is written in HDF5's latest format, whose metadata
(superblock, object headers, indices) carries checksums, every non-empty array has HDF5's
Fletcher-32 checksum, and the root attribute ``content_sha256`` is the SHA-256 of everything the
loader reads (every attribute and every dataset's type, shape and bytes, in name order), so a
change anywhere, a scalar or a JSON attribute included, is refused by :func:`load_checkpoint`
with :class:`DamagedCheckpoint` naming the file and what is damaged, never loaded silently.
"""
from __future__ import annotations

import copy
import dataclasses
import hashlib
from contextlib import contextmanager
import json
import time
from pathlib import Path

import h5py
import numpy as np

from ..atomic import replacing
from ..physics.bonds import BondLaw
from ..physics.contact import ContactLaw
from ..physics.materials import Material
from .clusters import Clusters
from .neighbours import PairList
from .state import Bonds, Elements, Piston, Walls
from .timestep import TimeStepLimits

FORMAT = "granfrag-checkpoint"
#: 2: the fixed schema of this module (issue 28); 1: attributes walked by name (refused).
FORMAT_VERSION = 2

#: Components of a Simulation stored as one group each: attribute -> dataclass.
COMPONENTS = {"elements": Elements, "bonds": Bonds, "walls": Walls, "piston": Piston,
              "pairs": PairList, "clusters": Clusters, "limits": TimeStepLimits,
              "contact_law": ContactLaw}
#: Lists of law records: attribute -> dataclass of each item.
RECORD_LISTS = {"materials": Material, "bond_laws": BondLaw}
#: Simulation attributes that are numbers, flags or None.
SIMULATION_SCALARS = ("time", "dt", "step_count", "skin", "broken_bond_count", "local_damping",
                      "max_overlap", "serial_below", "_pending")
#: Simulation attributes that are arrays (``bounds`` may be None), or tuples of arrays.
SIMULATION_ARRAYS = ("gravity", "bounds", "_counters", "_piston_io")
SIMULATION_TUPLES = ("contact_tables", "_bond_lookup")
#: Attributes that measure wall time and never change a result: not stored, rebuilt on demand.
TRANSIENT = ("_governor",)
STORED = (set(COMPONENTS) | set(RECORD_LISTS) | set(SIMULATION_SCALARS) | set(SIMULATION_ARRAYS)
          | set(SIMULATION_TUPLES))


class CheckpointError(ValueError):
    """A checkpoint that cannot be written or read back (the message says why)."""


class DamagedCheckpoint(CheckpointError):
    """A checkpoint whose bytes changed after it was written (a checksum does not match, or its
    structure cannot be read)."""


#: Root attribute holding the SHA-256 of the checkpoint's content (module doc).
DIGEST = "content_sha256"


def _versions() -> dict:
    import numba

    from .._version import __version__

    return {"granfrag": __version__, "numpy": np.__version__, "numba": numba.__version__,
            "h5py": h5py.__version__}


def _json_scalar(value, where: str):
    if value is None or isinstance(value, (bool, str, int, float)):
        return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, tuple) and all(isinstance(v, (int, float)) for v in value):
        return list(value)
    raise CheckpointError(f"cannot checkpoint {where}: {type(value).__name__} is not a number, "
                          "flag or string")


def _dataset(group: h5py.Group, name: str, value: np.ndarray, where: str) -> None:
    value = np.asarray(value)
    if value.dtype.hasobject:
        raise CheckpointError(f"cannot checkpoint {where}: an object array")
    kw = {"fletcher32": True, "chunks": True} if value.size and value.ndim else {}
    group.create_dataset(name, data=value, **kw)


# --- components ---------------------------------------------------------------------------------
def write_record(group: h5py.Group, record, where: str) -> None:
    """A dataclass ``record``: its array fields as datasets, the others in ``scalars``."""
    scalars = {}
    for f in dataclasses.fields(record):
        value = getattr(record, f.name)
        if isinstance(value, np.ndarray):
            _dataset(group, f.name, value, f"{where}.{f.name}")
        else:
            scalars[f.name] = _json_scalar(value, f"{where}.{f.name}")
    group.attrs["scalars"] = json.dumps(scalars)


def read_record(group: h5py.Group, cls):
    """The ``cls`` instance stored by :func:`write_record`; its fields must be this version's."""
    fields = {f.name: f for f in dataclasses.fields(cls)}
    items = json.loads(group.attrs["scalars"])
    for name in group:
        items[name] = np.array(group[name][()])
    if set(items) != set(fields):
        raise CheckpointError(
            f"{group.name}: the fields of {cls.__name__} differ from this granfrag's (unknown "
            f"{sorted(set(items) - set(fields))}, missing {sorted(set(fields) - set(items))})")
    for name, value in items.items():
        if isinstance(value, list) and "tuple" in str(fields[name].type):
            items[name] = tuple(value)
    obj = cls(**{k: v for k, v in items.items() if fields[k].init})
    for k, v in items.items():
        if not fields[k].init:
            object.__setattr__(obj, k, v)
    return obj


def _write_simulation(group: h5py.Group, sim) -> None:
    unknown = sorted(set(vars(sim)) - STORED - set(TRANSIENT))
    if unknown:
        raise CheckpointError(f"cannot checkpoint the simulation: no place in the schema for "
                              f"{unknown} (engine/checkpoint.py)")
    group.attrs["scalars"] = json.dumps({k: _json_scalar(getattr(sim, k), f"sim.{k}")
                                         for k in SIMULATION_SCALARS})
    for k in SIMULATION_ARRAYS:
        if getattr(sim, k) is not None:
            _dataset(group, k, getattr(sim, k), f"sim.{k}")
    for k in SIMULATION_TUPLES:
        g = group.create_group(k)
        for q, a in enumerate(getattr(sim, k)):
            _dataset(g, str(q), a, f"sim.{k}[{q}]")
    for k in COMPONENTS:
        write_record(group.create_group(k), getattr(sim, k), f"sim.{k}")
    for k in RECORD_LISTS:
        g = group.create_group(k)
        for q, record in enumerate(getattr(sim, k)):
            write_record(g.create_group(str(q)), record, f"sim.{k}[{q}]")


def _read_simulation(group: h5py.Group, cls):
    sim = cls.__new__(cls)
    state = json.loads(group.attrs["scalars"])
    if set(state) != set(SIMULATION_SCALARS):
        raise CheckpointError(f"{group.name}: scalars {sorted(state)} are not this granfrag's")
    for k in SIMULATION_ARRAYS:
        state[k] = np.array(group[k][()]) if k in group else None
    for k in SIMULATION_TUPLES:
        g = group[k]
        state[k] = tuple(np.array(g[str(q)][()]) for q in range(len(g)))
    for k, part in COMPONENTS.items():
        state[k] = read_record(group[k], part)
    for k, item in RECORD_LISTS.items():
        g = group[k]
        state[k] = [read_record(g[str(q)], item) for q in range(len(g))]
    for k in TRANSIENT:
        state[k] = None
    vars(sim).update(state)
    return sim


def copy_simulation(sim):
    """A copy of ``sim`` in memory that steps on to the same bits as ``sim`` (and as a checkpoint
    of it, loaded): every attribute the checkpoint stores, deep-copied (no array shared), the
    transient ones (:data:`TRANSIENT`) rebuilt on demand.  An attribute the schema does not know
    stops it, as it stops :func:`save_checkpoint`.  For a protocol that goes on from one state in
    several ways (the capacity's crushes from one seated plate)."""
    unknown = sorted(set(vars(sim)) - STORED - set(TRANSIENT))
    if unknown:
        raise CheckpointError(f"cannot copy the simulation: no place in the schema for "
                              f"{unknown} (engine/checkpoint.py)")
    other = type(sim).__new__(type(sim))
    state = copy.deepcopy({k: v for k, v in vars(sim).items() if k not in TRANSIENT})
    vars(other).update(state, **{k: None for k in TRANSIENT})
    return other


# --- plain data (/extra) --------------------------------------------------------------------------
def write_tree(group: h5py.Group, data: dict, where: str = "extra") -> None:
    """Nested dicts (str keys) and lists of arrays and scalars: arrays as datasets, scalars in the
    group's ``scalars`` attribute, dicts and lists as groups (a list's ``length`` attribute)."""
    scalars = {}
    for key, value in data.items():
        if not isinstance(key, str) or "/" in key or not key:
            raise CheckpointError(f"cannot checkpoint {where}.{key}: the name is not storable")
        if isinstance(value, np.ndarray):
            _dataset(group, key, value, f"{where}.{key}")
        elif isinstance(value, dict):
            write_tree(group.create_group(key), value, f"{where}.{key}")
        elif isinstance(value, list):
            g = group.create_group(key)
            g.attrs["length"] = len(value)
            write_tree(g, {str(q): v for q, v in enumerate(value)}, f"{where}.{key}")
        else:
            scalars[key] = _json_scalar(value, f"{where}.{key}")
    group.attrs["scalars"] = json.dumps(scalars)


def read_tree(group: h5py.Group):
    """What :func:`write_tree` wrote (a list for a group with a ``length``)."""
    out = dict(json.loads(group.attrs.get("scalars", "{}")))
    for key, node in group.items():
        out[key] = np.array(node[()]) if isinstance(node, h5py.Dataset) else read_tree(node)
    if "length" in group.attrs:
        return [out[str(q)] for q in range(int(group.attrs["length"]))]
    return out


# --- files ----------------------------------------------------------------------------------------
def _arrays_bytes(value) -> int:
    if isinstance(value, np.ndarray):
        return value.nbytes
    if isinstance(value, dict):
        return sum(_arrays_bytes(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return sum(_arrays_bytes(v) for v in value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return sum(_arrays_bytes(getattr(value, f.name)) for f in dataclasses.fields(value))
    return 0


def state_bytes(sim, extra: dict | None = None) -> int:
    """About the size of the checkpoint of ``sim`` and ``extra`` [bytes], on the large side: its
    arrays and 15 % (chunks, checksums; 6 % measured on examples/quick.toml), plus 128 kB of
    HDF5's headers."""
    arrays = _arrays_bytes([getattr(sim, k, None) for k in STORED]) + _arrays_bytes(extra or {})
    return int(1.15 * arrays) + 131072


def _attr_bytes(value) -> bytes:
    if isinstance(value, str):
        return value.encode("utf-8", "surrogatepass")
    if isinstance(value, bytes):
        return value
    return np.asarray(value).tobytes()


def content_digest(f: h5py.File) -> str:
    """SHA-256 (hex) of every attribute (but :data:`DIGEST`) and every dataset's type, shape and
    bytes of the open file ``f``, in name order (module doc)."""
    h = hashlib.sha256()
    names = [""]
    f.visit(names.append)
    for name in sorted(names):
        obj = f[name] if name else f
        h.update(b"\0obj\0" + name.encode())
        for key in sorted(obj.attrs):
            if name == "" and key == DIGEST:
                continue
            h.update(b"\0attr\0" + key.encode() + b"\0" + _attr_bytes(obj.attrs[key]))
        if isinstance(obj, h5py.Dataset):
            value = np.ascontiguousarray(obj[()])
            h.update(f"\0data\0{value.dtype.str}{value.shape}".encode() + value.tobytes())
    return h.hexdigest()


#: h5py files whose writes failed (a full disk): kept open until the process ends, since closing
#: them, or letting Python free them, makes HDF5 retry the writes and may crash the process.
_ABANDONED: list = []


@contextmanager
def new_h5_file(path):
    """A new HDF5 file (latest format: checksummed metadata) at ``path``, closed after the block,
    or kept open (:data:`_ABANDONED`) when a write in it failed."""
    f = h5py.File(path, "w", libver="latest")
    try:
        yield f
    except (OSError, RuntimeError):
        _ABANDONED.append(f)
        raise
    except BaseException:
        f.close()
        raise
    f.close()


def save_checkpoint(sim, path, extra: dict | None = None) -> Path:
    """Write the whole state of ``sim`` (and ``extra``, plain data for the layers above the
    engine) to ``path`` atomically; returns the path."""
    path = Path(path)
    needed = state_bytes(sim, extra)
    with replacing(path, durable=True, needed=needed) as tmp, new_h5_file(tmp) as f:
        f.attrs["format"] = FORMAT
        f.attrs["format_version"] = FORMAT_VERSION
        versions = _versions()
        f.attrs["granfrag_version"] = versions["granfrag"]
        f.attrs["versions"] = json.dumps(versions)
        f.attrs["saved_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        _write_simulation(f.create_group("simulation"), sim)
        write_tree(f.create_group("extra"), extra or {})
        f.flush()
        f.attrs[DIGEST] = content_digest(f)
    return path


def _open(path) -> h5py.File:
    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such checkpoint") from None
    except OSError as exc:
        raise CheckpointError(f"{path}: not a readable HDF5 checkpoint ({exc})") from None
    try:
        fmt = f.attrs.get("format")
        version = f.attrs.get("format_version")
    except Exception as exc:  # noqa: BLE001 - damaged headers raise many kinds of error
        f.close()
        raise DamagedCheckpoint(f"{path}: damaged checkpoint (its root attributes cannot be "
                                f"read: {exc})") from None
    if fmt != FORMAT:
        f.close()
        raise CheckpointError(f"{path}: not a granfrag checkpoint (format {fmt!r})")
    if version != FORMAT_VERSION:
        writer = f.attrs.get("granfrag_version", "?")
        f.close()
        hint = (" (its layout named the state by attribute, before the fixed schema of issue 28): "
                "finish the run with the granfrag that wrote it" if version == 1 else "")
        raise CheckpointError(
            f"{path}: checkpoint format version {version} (written by granfrag {writer}); this "
            f"granfrag reads version {FORMAT_VERSION} only{hint}")
    return f


def load_checkpoint(path, cls):
    """(simulation, extra dict) from a file written by :func:`save_checkpoint`; ``cls`` is the
    :class:`~granfrag.engine.simulation.Simulation` class to build.

    Raises :class:`CheckpointError` for a file that is not a checkpoint, of another format
    version, damaged, or whose state does not match this granfrag's schema."""
    with _open(path) as f:
        try:  # the checksum first: a damaged file is called damaged, not of another schema
            stored = f.attrs.get(DIGEST)
            if stored is not None and stored != content_digest(f):
                raise DamagedCheckpoint(
                    f"{path}: damaged checkpoint (its content differs from the SHA-256 written "
                    "with it: a byte changed since it was saved)")
            sim = _read_simulation(f["simulation"], cls)
            extra = read_tree(f["extra"])
        except DamagedCheckpoint:
            raise
        except CheckpointError as exc:
            raise CheckpointError(f"{path}: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - a damaged file raises many kinds of error
            raise DamagedCheckpoint(f"{path}: damaged checkpoint ({_what(exc)})") from None
    return sim, extra


def _what(exc: Exception) -> str:
    text = " ".join(str(exc).split())
    if "filter returned failure" in text or "checksum" in text.lower():
        return f"a checksum does not match: {text[:200]}"
    return f"{type(exc).__name__}: {text[:200]}"


def checkpoint_keys(path) -> list[str]:
    """Every group and dataset path in the checkpoint ``path`` (for the schema test)."""
    keys: list[str] = []
    with _open(path) as f:
        f.visit(keys.append)
    return sorted(keys)


def checkpoint_info(path) -> dict:
    """The root attributes of a checkpoint (format, versions, time saved), after the version check."""
    with _open(path) as f:
        info = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    info["versions"] = json.loads(info.get("versions", "{}"))
    return info

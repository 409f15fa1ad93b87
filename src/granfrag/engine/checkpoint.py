"""Checkpoints: the whole state of a :class:`~granfrag.engine.simulation.Simulation` in one HDF5 file.

A checkpoint holds every attribute of the simulation as it is in memory, so a loaded simulation
continues bit for bit where the saved one stopped: the element, bond, wall and piston arrays, the
bond springs and failure records, the neighbour list with its contact histories, reference
positions and pending-rebuild flag (restored, not rebuilt), the clusters, the laws and material
records, the time, step, counters and any random generator.  Nothing is listed by hand: the
attributes of the simulation and the fields of each dataclass it holds are walked, so state added
to the engine later is carried without a change here (an attribute of a type this module cannot
store stops :func:`save` with a message naming it).  Only the attributes the class names in
``CHECKPOINT_TRANSIENT`` (wall-clock helpers such as the thread governor, which never change a
result) are stored as None and rebuilt on demand.

Layout (format ``granfrag-checkpoint``, :data:`FORMAT_VERSION`)::

    /                 attrs: format, format_version, granfrag_version, versions (JSON), saved_utc
    /simulation       the Simulation: one node per attribute
    /extra            what the caller adds (``extra=``: nested dicts of arrays and scalars)

A node is a dataset (a numpy array, exact dtype and shape) or a group with ``__kind__``:
"object"/"dataclass" (``__type__`` = "module:qualname", only granfrag.engine and granfrag.physics
types are loaded), "list", "tuple", "dict" or "rng" (a numpy Generator, its bit generator's state).
Scalars (None, bool, int, float, str) sit in the group's ``__scalars__`` attribute as JSON, whose
float text round-trips exactly; an object met twice is written once and linked (``__links__``),
so arrays shared between attributes stay shared.

The file is written to a temporary name beside the target, flushed to disk and renamed over it, so
an old checkpoint is replaced only by a complete new one.
"""
from __future__ import annotations

import dataclasses
import importlib
import json
import os
import time
from pathlib import Path

import h5py
import numpy as np

FORMAT = "granfrag-checkpoint"
#: Raised whenever the layout changes; a file of another version is refused.
FORMAT_VERSION = 1
#: Modules whose classes a checkpoint may name (nothing else is imported on load).
_TRUSTED = ("granfrag.engine.", "granfrag.physics.")


class CheckpointError(ValueError):
    """A checkpoint that cannot be written or read back (the message says why)."""


def _versions() -> dict:
    import numba

    from .._version import __version__

    return {"granfrag": __version__, "numpy": np.__version__, "numba": numba.__version__,
            "h5py": h5py.__version__}


# --- writing ------------------------------------------------------------------------------------
def _scalar(value):
    """``value`` as a JSON scalar, or a sentinel when it is not one."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return _NOT_SCALAR


_NOT_SCALAR = object()


class _Writer:
    def __init__(self):
        self.memo: dict[int, str] = {}
        self.keep: list = []  # holds the objects memoised, so their ids stay unique

    def group(self, parent: h5py.Group, name: str, kind: str, items, type_name: str = "",
              where: str = "") -> None:
        g = parent.create_group(name)
        g.attrs["__kind__"] = kind
        if type_name:
            g.attrs["__type__"] = type_name
        scalars, links = {}, {}
        for key, value in items:
            key = str(key)
            if "/" in key or key.startswith("__") or key in (".", ""):
                raise CheckpointError(f"cannot checkpoint {where}.{key}: the name is not storable")
            self.node(g, key, value, scalars, links, f"{where}.{key}")
        g.attrs["__scalars__"] = json.dumps(scalars)
        if links:
            g.attrs["__links__"] = json.dumps(links)

    def node(self, g: h5py.Group, key: str, value, scalars: dict, links: dict, where: str) -> None:
        s = _scalar(value)
        if s is not _NOT_SCALAR:
            scalars[key] = s
            return
        if id(value) in self.memo:
            links[key] = self.memo[id(value)]
            return
        path = f"{g.name}/{key}"
        if isinstance(value, np.ndarray):
            if value.dtype.hasobject:
                raise CheckpointError(f"cannot checkpoint {where}: an object array")
            kw = {"fletcher32": True, "chunks": True} if value.size and value.ndim else {}
            g.create_dataset(key, data=value, **kw)
        elif dataclasses.is_dataclass(value) and not isinstance(value, type):
            items = [(f.name, getattr(value, f.name)) for f in dataclasses.fields(value)]
            self.group(g, key, "dataclass", items, _type_name(value, where), where)
        elif isinstance(value, np.random.Generator):
            sub = g.create_group(key)
            sub.attrs["__kind__"] = "rng"
            sub.attrs["__type__"] = type(value.bit_generator).__name__
            sub.attrs["state"] = json.dumps(value.bit_generator.state)
        elif isinstance(value, (list, tuple)):
            self.group(g, key, "list" if isinstance(value, list) else "tuple",
                       [(str(k), v) for k, v in enumerate(value)], where=where)
            g[key].attrs["__len__"] = len(value)
        elif isinstance(value, dict):
            if not all(isinstance(k, str) for k in value):
                raise CheckpointError(f"cannot checkpoint {where}: a dict with keys that are not str")
            self.group(g, key, "dict", value.items(), where=where)
        else:
            raise CheckpointError(f"cannot checkpoint {where}: {type(value).__name__} is not a "
                                  "storable state type (array, scalar, dataclass, list, dict)")
        self.memo[id(value)] = path
        self.keep.append(value)


def _type_name(obj, where: str) -> str:
    cls = type(obj)
    name = f"{cls.__module__}:{cls.__qualname__}"
    if not cls.__module__.startswith(_TRUSTED):
        raise CheckpointError(f"cannot checkpoint {where}: {name} is not an engine or physics type")
    return name


def save_checkpoint(sim, path, extra: dict | None = None) -> Path:
    """Write the whole state of ``sim`` (and ``extra``) to ``path`` atomically; returns the path.

    ``extra`` is stored under /extra: nested dicts (str keys) of arrays, scalars and lists, for
    the layers above the engine (a run's scenario and outputs)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    writer = _Writer()
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = FORMAT
            f.attrs["format_version"] = FORMAT_VERSION
            versions = _versions()
            f.attrs["granfrag_version"] = versions["granfrag"]
            f.attrs["versions"] = json.dumps(versions)
            f.attrs["saved_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
            transient = set(getattr(type(sim), "CHECKPOINT_TRANSIENT", ()))
            items = [(k, None if k in transient else v) for k, v in vars(sim).items()]
            writer.group(f, "simulation", "object", items, _type_name(sim, "sim"), "sim")
            writer.group(f, "extra", "dict", (extra or {}).items(), where="extra")
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    try:  # the rename itself reaches the disk
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass
    return path


# --- reading ------------------------------------------------------------------------------------
class _Reader:
    def __init__(self, f: h5py.File):
        self.f = f
        self.memo: dict[str, object] = {}

    def group_items(self, g: h5py.Group) -> dict:
        out = dict(json.loads(g.attrs.get("__scalars__", "{}")))
        for key, target in json.loads(g.attrs.get("__links__", "{}")).items():
            out[key] = self.load(self.f[target])
        for key in g:
            out[key] = self.load(g[key])
        return out

    def load(self, node):
        if node.name in self.memo:
            return self.memo[node.name]
        if isinstance(node, h5py.Dataset):
            value = node[()]
            value = np.array(value) if not isinstance(value, np.ndarray) else value
        else:
            kind = node.attrs["__kind__"]
            if kind == "rng":
                bitgen = getattr(np.random, node.attrs["__type__"])()
                bitgen.state = json.loads(node.attrs["state"])
                value = np.random.Generator(bitgen)
            elif kind in ("list", "tuple"):
                items = self.group_items(node)
                seq = [items[str(k)] for k in range(int(node.attrs["__len__"]))]
                value = seq if kind == "list" else tuple(seq)
            elif kind == "dict":
                value = self.group_items(node)
            elif kind in ("dataclass", "object"):
                value = self.instance(node, kind)
            else:
                raise CheckpointError(f"{node.name}: unknown node kind {kind!r}")
        self.memo[node.name] = value
        return value

    def instance(self, node: h5py.Group, kind: str):
        name = node.attrs["__type__"]
        module, _, qualname = name.partition(":")
        if not module.startswith(_TRUSTED):
            raise CheckpointError(f"{node.name}: type {name} is not an engine or physics type")
        try:
            cls = importlib.import_module(module)
            for part in qualname.split("."):
                cls = getattr(cls, part)
        except (ImportError, AttributeError):
            raise CheckpointError(f"{node.name}: type {name} no longer exists in this granfrag; "
                                  "the checkpoint was written by another version") from None
        items = self.group_items(node)
        if kind == "object":
            obj = cls.__new__(cls)
            obj.__dict__.update(items)
            return obj
        fields = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(items) - set(fields))
        missing = sorted(k for k, f in fields.items() if k not in items
                         and f.default is dataclasses.MISSING
                         and f.default_factory is dataclasses.MISSING)
        if unknown or missing:
            raise CheckpointError(
                f"{node.name}: the fields of {qualname} differ from this granfrag's "
                f"(unknown {unknown}, missing {missing}); the checkpoint was written by another "
                "version")
        obj = cls(**{k: v for k, v in items.items() if fields[k].init})
        for k, v in items.items():
            if not fields[k].init:
                object.__setattr__(obj, k, v)
        return obj


def _open(path) -> h5py.File:
    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such checkpoint") from None
    except OSError as exc:
        raise CheckpointError(f"{path}: not a readable HDF5 checkpoint ({exc})") from None
    fmt = f.attrs.get("format")
    version = f.attrs.get("format_version")
    if fmt != FORMAT:
        f.close()
        raise CheckpointError(f"{path}: not a granfrag checkpoint (format {fmt!r})")
    if version != FORMAT_VERSION:
        writer = f.attrs.get("granfrag_version", "?")
        f.close()
        raise CheckpointError(
            f"{path}: checkpoint format version {version} (written by granfrag {writer}); this "
            f"granfrag reads version {FORMAT_VERSION} only")
    return f


def load_checkpoint(path):
    """(simulation, extra dict) from a file written by :func:`save_checkpoint`.

    Raises :class:`CheckpointError` for a file that is not a checkpoint, of another format
    version, or whose state no longer matches this granfrag's classes."""
    with _open(path) as f:
        reader = _Reader(f)
        try:
            sim = reader.load(f["simulation"])
            extra = reader.load(f["extra"])
        except (KeyError, OSError, json.JSONDecodeError) as exc:
            raise CheckpointError(f"{path}: damaged checkpoint ({exc})") from None
    return sim, extra


def checkpoint_info(path) -> dict:
    """The root attributes of a checkpoint (format, versions, time saved), after the version check."""
    with _open(path) as f:
        info = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()}
    info["versions"] = json.loads(info.get("versions", "{}"))
    return info

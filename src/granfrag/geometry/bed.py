"""A prepared bed as data, and its file: everything a loaded run needs to start from a settled bed.

A :class:`Bed` holds the element state (positions, velocities, angular velocities, grain ids), the
lattice orientation of each grain, the bonds' rest lengths and shear springs (in the order
:func:`~granfrag.geometry.grains.add_grains` creates them: grain by grain, template pair by pair),
the tangential springs of the contacts between elements and with the walls, the scenario keys the
bed depends on (``key``, a JSON-able dict) and the statistics of its preparation.

The file is HDF5 (``format = "granfrag-bed"``, ``version`` = :data:`BED_VERSION`), written to a
temporary file beside the target and renamed over it only when complete, so a bed file is never
half written.  Arrays are stored exactly (float64), so a bed read back is the same bits.  Damage is
detected as in a checkpoint (issue 29): HDF5's latest format (checksummed metadata), Fletcher-32 on
every non-empty array and the SHA-256 of the whole content in the attribute ``content_sha256``
(:func:`granfrag.engine.checkpoint.content_digest`); a damaged file is refused with
:class:`BedFileError` naming it and what is damaged.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from ..atomic import replacing
from ..engine.checkpoint import DIGEST, content_digest, new_h5_file

BED_FORMAT = "granfrag-bed"
BED_VERSION = 2

#: Array fields of :class:`Bed`, in the order they are stored.
ARRAYS = ("x", "v", "w", "grain", "rotations", "rest_length", "bond_shear", "bond_mode", "pair_i",
          "pair_j", "pair_history", "wall_history", "wall_touching", "piston_z")


class BedFileError(ValueError):
    """A bed file that cannot be used: unreadable, another format or version, or another scenario."""


@dataclass
class Bed:
    """A settled bed of bonded grains (SI units).

    Attributes
    ----------
    x, v, w : (n, 3) float64
        Element centres [m], velocities [m/s], angular velocities [rad/s], grain-major.
    grain : (n,) int64
        Grain id of each element.
    rotations : (g, 3, 3) float64
        Lattice orientation of each grain.
    rest_length : (b,) float64
        Bond rest lengths d0 [m], in add_grains order.
    bond_shear : (b, 3) float64
        Bond shear spring forces [N], same order.
    bond_mode : (b,) int8
        0 for an intact bond, else how the bed's own weight broke it (the engine's failure mode),
        same order.
    pair_i, pair_j : (p,) int64; pair_history : (p, 3) float64
        Element contacts with a tangential spring [m] (i < j).
    wall_history : (n, k, 3) float64; wall_touching : (n,) int64
        Element-wall tangential springs [m] and the bitmask of walls each element touches, for the
        bed's k = 3 walls (floor, cylinder, piston plate).
    piston_z : (1,) float64
        Height of the piston plate resting on the bed under its own weight [m].
    key : dict
        The scenario keys the bed was made from (see ``granfrag.scenario.bed.bed_key``).
    statistics : dict
        :func:`~granfrag.geometry.statistics.bed_statistics` of the settled bed, and how it was made.
    """

    x: np.ndarray
    v: np.ndarray
    w: np.ndarray
    grain: np.ndarray
    rotations: np.ndarray
    rest_length: np.ndarray
    bond_shear: np.ndarray
    bond_mode: np.ndarray
    pair_i: np.ndarray
    pair_j: np.ndarray
    pair_history: np.ndarray
    wall_history: np.ndarray
    wall_touching: np.ndarray
    piston_z: np.ndarray
    key: dict = field(default_factory=dict)
    statistics: dict = field(default_factory=dict)

    @property
    def element_count(self) -> int:
        return len(self.x)

    @property
    def grain_count(self) -> int:
        return len(self.rotations)

    @property
    def top(self) -> float:
        """z of the highest element's centre [m] (add the radius for its top)."""
        return float(self.x[:, 2].max())

    def same_bits(self, other: "Bed") -> bool:
        """True when every array and the key are identical."""
        return self.key == other.key and all(
            np.array_equal(getattr(self, a), getattr(other, a)) for a in ARRAYS)


def write_bed(bed: Bed, path: str | Path) -> Path:
    """Write ``bed`` to ``path`` atomically (a temporary file renamed over the target)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    needed = sum(np.asarray(getattr(bed, a)).nbytes for a in ARRAYS) + 65536
    with replacing(path, durable=True, needed=needed) as tmp:
        with new_h5_file(tmp) as h5:
            h5.attrs["format"] = BED_FORMAT
            h5.attrs["version"] = BED_VERSION
            h5.attrs["key"] = json.dumps(bed.key, sort_keys=True)
            h5.attrs["statistics"] = json.dumps(bed.statistics, sort_keys=True)
            for name in ARRAYS:
                data = np.asarray(getattr(bed, name))
                kw = {"chunks": True, "fletcher32": True} if data.ndim and data.size else {}
                h5.create_dataset(name, data=data, **kw)
            h5.flush()
            h5.attrs[DIGEST] = content_digest(h5)
    return path


def read_bed(path: str | Path) -> Bed:
    """Read a bed file; :class:`BedFileError` if it is not a granfrag bed of a known version."""
    path = Path(path)
    try:
        h5 = h5py.File(path, "r")
    except OSError as exc:
        raise BedFileError(f"bed file {path}: cannot be read as HDF5 ({exc})") from None
    with h5:
        try:
            return _read(h5, path)
        except BedFileError:
            raise
        except Exception as exc:  # noqa: BLE001 - a damaged file raises many kinds of error
            text = " ".join(str(exc).split())[:200]
            what = ("a checksum does not match" if "filter returned failure" in text
                    else type(exc).__name__)
            raise BedFileError(f"bed file {path}: damaged ({what}: {text}); prepare the bed "
                               "again (granfrag prepare)") from None


def _read(h5: h5py.File, path: Path) -> Bed:
    if h5.attrs.get("format") != BED_FORMAT:
        raise BedFileError(f"bed file {path}: not a granfrag bed (format "
                           f"{h5.attrs.get('format')!r})")
    version = int(h5.attrs.get("version", -1))
    if version != BED_VERSION:
        raise BedFileError(f"bed file {path}: version {version}, this granfrag reads version "
                           f"{BED_VERSION}; prepare the bed again (granfrag prepare)")
    missing = [a for a in ARRAYS if a not in h5]
    if missing:
        raise BedFileError(f"bed file {path}: incomplete (no {', '.join(missing)})")
    arrays = {a: h5[a][()] for a in ARRAYS}
    bed = Bed(**arrays, key=json.loads(h5.attrs["key"]),
              statistics=json.loads(h5.attrs["statistics"]))
    stored = h5.attrs.get(DIGEST)
    if stored is not None and stored != content_digest(h5):
        raise BedFileError(f"bed file {path}: damaged (its content differs from the SHA-256 "
                           "written with it); prepare the bed again (granfrag prepare)")
    return bed


def key_differences(expected: dict, found: dict, prefix: str = "") -> list[str]:
    """Dotted keys whose values differ between two nested dicts (a key missing on one side counts)."""
    out = []
    for k in sorted(set(expected) | set(found)):
        a, b = expected.get(k, "<absent>"), found.get(k, "<absent>")
        name = f"{prefix}{k}"
        if isinstance(a, dict) and isinstance(b, dict):
            out += key_differences(a, b, name + ".")
        elif a != b:
            out.append(f"{name} = {b!r} in the bed file, {a!r} in the scenario")
    return out


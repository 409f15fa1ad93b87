"""The viewer's data, read from results.h5 (through :mod:`granfrag.io.results_read` only) and
packed compactly for a web page.

A frame is one little-endian byte string, its fields at the offsets of :func:`frame_layout`
(each aligned to 4 bytes):

* ``fragment`` (n,) uint16 or uint32: the element's fragment index + 1 (0: an element of no grain);
* ``position`` (n, 3) uint16: the element centre quantised in the run's box,
  x = lo + q / 65535 (hi - lo) [m], so the step is (hi - lo) / 65535 (1.4 um in the paper's
  90 mm cylinder, 1/800 of an element radius);
* ``damage`` (n,) uint8: round(255 d), d the share of the element's bonds broken
  (:mod:`granfrag.analysis.damage`);
* ``speed`` (n,) uint8: round(255 min(|v| / v_s, 1)), v_s the run's speed scale [m/s]
  (:func:`speed_scale`).

The page decodes the same bytes whether they are embedded (base64, in the HTML) or served
(``granfrag view --serve``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...analysis.damage import element_bond_counts, element_damage
from ...io import results_read as rr
from ..style import DAMAGE_CMAP

QUANTA = 65535
#: The speed scale is this percentile of the elements' speeds over the frames shown: a few
#: elements flung out fast do not darken the rest.
SPEED_PERCENTILE = 99.5
#: The curves beside the view keep at most this many points (every k-th sample).
MAX_CURVE_POINTS = 4000
#: (series column, label, unit) of the curves: the drive's load, the bed's reaction on the piston,
#: the floor's push on the bed (docs/outputs.md, timeseries.csv), the broken bonds, the piston's
#: travel.
CURVES = [("load", "load", "N"), ("reaction", "reaction", "N"),
          ("floor", "floor", "N"), ("broken_bonds", "broken bonds", ""),
          ("piston_displacement", "piston displacement", "m")]


@dataclass
class ViewerData:
    """What the page needs besides the frames: the run's description (``meta``, JSON-ready) and
    what encoding a frame needs (the box, the bonds per element, the speed scale)."""

    path: object
    frames: list[int]  # the frame numbers of results.h5 shown
    meta: dict
    box_lo: np.ndarray
    box_hi: np.ndarray
    bond_counts: np.ndarray
    speed_scale: float
    fragment_dtype: str
    layout: dict
    grain: np.ndarray  # (n,) the elements' grain ids
    radius: np.ndarray  # (n,) float32 the elements' radii [m]


def frame_layout(n: int, fragment_dtype: str) -> dict[str, list]:
    """{field: [byte offset, numpy dtype, values]} of one encoded frame, and its total size."""
    out, offset = {}, 0
    for name, dtype, count in (("fragment", fragment_dtype, n), ("position", "<u2", 3 * n),
                               ("damage", "u1", n), ("speed", "u1", n)):
        out[name] = [offset, dtype, count]
        offset += -(-count * np.dtype(dtype).itemsize // 4) * 4
    out["bytes"] = offset
    return out


def shown_frames(count: int, every: int) -> list[int]:
    """Every ``every``-th frame of ``count``, and always the last (the bed as the run left it)."""
    if every < 1:
        raise ValueError(f"--every = {every}: must be a whole number >= 1")
    keep = list(range(0, count, every))
    if count and keep[-1] != count - 1:
        keep.append(count - 1)
    return keep


def every_for_size(path, max_bytes: float) -> int:
    """The least K for which every K-th frame of the run at ``path`` (and the last) embeds in
    about ``max_bytes`` of page (base64: 4/3 of a frame's bytes each); at least the first and the
    last frame are kept whatever their size."""
    n = len(rr.read_geometry(path)["element_radius"])
    count = rr.frame_count(path)
    per_frame = 4 / 3 * frame_layout(n, "<u2" if n < QUANTA else "<u4")["bytes"]
    fit = max(int(max_bytes // per_frame) - 1, 1)  # frames that fit, the last one aside
    return max(1, math.ceil(max(count - 1, 1) / fit))


def speed_scale(path, frames: list[int]) -> float:
    """v_s [m/s]: the :data:`SPEED_PERCENTILE` percentile of the elements' speeds over
    ``frames`` (1 m/s where they are all at rest)."""
    speeds = [np.linalg.norm(rr.read_frame(path, k).v, axis=1) for k in frames]
    s = np.concatenate(speeds) if speeds else np.zeros(0)
    s = s[np.isfinite(s)]
    v = float(np.percentile(s, SPEED_PERCENTILE)) if len(s) else 0.0
    return v if v > 0 else 1.0


def _box(geometry: dict, first, last) -> tuple[np.ndarray, np.ndarray]:
    """The quantisation box [m]: the cylinder from the floor to its top, grown to hold the first
    and the last frame's elements (an element outside it is drawn at its edge)."""
    big_r, top = geometry["cylinder_radius"], geometry["piston_start"] * 1.2
    lo, hi = np.array([-big_r, -big_r, 0.0]), np.array([big_r, big_r, top])
    for x in (first, last):
        ok = np.isfinite(x).all(axis=1)
        if ok.any():
            lo = np.minimum(lo, x[ok].min(axis=0))
            hi = np.maximum(hi, x[ok].max(axis=0))
    r = float(np.max(geometry["element_radius"], initial=0.0))
    return lo - r, hi + r


def _curves(series: dict, times: np.ndarray) -> dict:
    t = np.asarray(series.get("time", []), float)
    stride = max(1, math.ceil(len(t) / MAX_CURVE_POINTS))
    pick = np.arange(0, len(t), stride)
    if len(t) and pick[-1] != len(t) - 1:
        pick = np.append(pick, len(t) - 1)

    def clean(a):
        return [None if not math.isfinite(v) else float(v) for v in np.asarray(a, float)[pick]]

    out = {"time": clean(t), "columns": []}
    for key, label, unit in CURVES:
        if key in series and np.isfinite(np.asarray(series[key], float)).any():
            out["columns"].append({"key": key, "label": label, "unit": unit,
                                   "values": clean(series[key])})
    return out


def _lut(cmap) -> list[int]:
    """256 RGB triples (0-255, flattened) of a matplotlib colour map."""
    rgb = np.asarray(cmap(np.linspace(0.0, 1.0, 256)))[:, :3]
    return np.round(rgb * 255).astype(int).reshape(-1).tolist()


def read_viewer_data(path, every: int = 1, colour: str = "damage") -> ViewerData:
    """Read the run at results.h5 ``path``: geometry, series, frame times, box and speed scale."""
    import matplotlib

    geometry, series, attrs = rr.read_geometry(path), rr.read_series(path), rr.read_attributes(path)
    count = rr.frame_count(path)
    if count == 0:
        raise ValueError(f"{path}: no frames to show (the run wrote none)")
    frames = shown_frames(count, every)
    times = rr.frame_times(path)[frames]
    n = len(geometry["element_radius"])
    first, last = rr.read_frame(path, frames[0]).x, rr.read_frame(path, frames[-1]).x
    lo, hi = _box(geometry, first, last)
    vs = speed_scale(path, frames)
    fragment_dtype = "<u2" if n < QUANTA else "<u4"
    layout = frame_layout(n, fragment_dtype)
    grain = np.asarray(geometry["element_grain"], np.int64)
    radius = np.asarray(geometry["element_radius"], np.float32)
    st = np.asarray(series.get("time", []), float)
    pz = np.asarray(series.get("piston_z", []), float)
    ok = np.isfinite(pz)
    piston = (np.interp(times, st[ok], pz[ok]) if ok.any()
              else np.full(len(times), geometry["piston_start"]))
    scenario = attrs["scenario"]
    meta = {
        "title": scenario.get("title", "") or "granfrag run", "status": attrs["status"],
        "version": attrs["granfrag_version"], "elements": n, "grains": int(len(np.unique(grain))),
        "grain_ids": np.unique(grain).tolist(),  # the grain id of each rank in the grain blob
        "bonds": int(len(geometry.get("bond_i", []))),
        "times": times.tolist(), "frame_numbers": frames, "frames_in_run": count,
        "box": {"lo": lo.tolist(), "hi": hi.tolist()}, "layout": layout,
        "cylinder_radius": geometry["cylinder_radius"], "piston_start": geometry["piston_start"],
        "grain_radius": geometry["grain_radius"], "piston_z": piston.tolist(),
        "speed_scale": vs, "colour": colour, "curves": _curves(series, times),
        "damage_lut": _lut(DAMAGE_CMAP), "speed_lut": _lut(matplotlib.colormaps["viridis"]),
        "radius": float(radius[0]) if n and np.all(radius == radius[0]) else None,
    }
    bonds = element_bond_counts(geometry.get("bond_i", []), geometry.get("bond_j", []), n)
    return ViewerData(path, frames, meta, lo, hi, bonds, vs, fragment_dtype, layout, grain, radius)


def static_arrays(data: ViewerData) -> dict[str, bytes]:
    """What every frame shares: the elements' radii (float32 [m], when they differ) and grain
    ids (uint16 or uint32, numbered 0.. in the order of their ids)."""
    _, grain_rank = np.unique(data.grain, return_inverse=True)
    out = {"grain": grain_rank.astype(data.fragment_dtype).tobytes()}
    if data.meta["radius"] is None:
        out["radius"] = data.radius.astype("<f4").tobytes()
    return out


def encode_frame(data: ViewerData, index: int) -> bytes:
    """The bytes of the ``index``-th frame shown (module doc)."""
    f = rr.read_frame(data.path, data.frames[index])
    n = len(f.x)
    buf = bytearray(data.layout["bytes"])

    def put(name, values):
        offset, dtype, count = data.layout[name]
        a = np.ascontiguousarray(values, dtype=dtype).reshape(-1)
        assert len(a) == count, (name, len(a), count)
        buf[offset:offset + a.nbytes] = a.tobytes()

    put("fragment", np.asarray(f.fragment, np.int64) + 1)
    span = np.where(data.box_hi > data.box_lo, data.box_hi - data.box_lo, 1.0)
    q = np.nan_to_num((f.x - data.box_lo) / span, nan=0.0)
    put("position", np.round(np.clip(q, 0.0, 1.0) * QUANTA))
    put("damage", np.round(255.0 * element_damage(f.intact_bonds, data.bond_counts)))
    speed = np.nan_to_num(np.linalg.norm(f.v, axis=1), nan=0.0) / data.speed_scale
    put("speed", np.round(255.0 * np.clip(speed, 0.0, 1.0)))
    assert n == data.meta["elements"]
    return bytes(buf)

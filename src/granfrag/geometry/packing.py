"""Packings of equal spherical grains in a vertical cylinder (axis z through the origin, floor z = 0).

Three kinds, each reproducible from a seed:

* ``lattice``: ordered layers.  Each layer is a triangular lattice of spacing s = 2R + gap inside the
  disc of radius R_c - R; alternate layers are shifted by (s/2, s/(2 sqrt 3)) as in close packing,
  and each layer sits as low as the one below allows (dz = sqrt(s^2 - h_min^2), h_min the least
  horizontal distance between the two layers' sites).  The lowest layers are filled first, each
  from its centre outwards.
* ``random``: random sequential addition (Widom 1966; Feder 1980): uniform trial centres in the
  cylinder of height H are accepted when they keep a clearance ``gap`` to every grain placed; it jams
  near a fraction of 0.38 in bulk, less against walls.  H is ``packing.height`` or, by default, the
  height at which the grains fill ``packing.fraction`` of the cylinder.
* ``poured``: a loose random packing (random sequential addition at a fraction of 0.15) dropped
  under gravity as single spheres of the grain's radius, material
  and contact law, settled by the engine with Cundall local damping until their root-mean-square
  speed is below ``settle_speed`` (the pouring protocol, :func:`granfrag.protocols.pour.pour`);
  the grains are then filled with elements by the caller.

Each function takes plain numbers; :func:`granfrag.scenario.packing.grain_centres` turns a
scenario's ``[packing]`` table into the call.

The packing fraction reported is N (4/3 pi R^3) / (pi R_c^2 z_top), z_top the top of the highest
grain.  A packing that cannot hold the grains raises :class:`PackingError` naming the key to change.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .rsa import CellGrid, accept_trials

POURED_FRACTION = 0.15      # fraction of the loose column the grains are dropped from
RSA_TRIALS_PER_GRAIN = 4000  # random sequential addition gives up after count x this many trials
RSA_MAX_FRACTION = 0.45     # ... and at once when asked for more (it jams near 0.38 in bulk)


class PackingError(ValueError):
    """The requested grains do not fit; ``key``, ``value`` and ``rule`` say which setting to change."""

    def __init__(self, key: str, value, rule: str):
        self.key, self.value, self.rule = key, value, rule
        super().__init__(f"{key} = {value!r}: {rule}")


@dataclass(frozen=True)
class Packing:
    """Grain centres in the cylinder.

    Attributes
    ----------
    centres : (g, 3) float64
        Grain centres [m], floor at z = 0.
    radius : float
        Grain radius R [m].
    cylinder_radius : float
        R_c [m].
    kind : str
        "lattice", "random" or "poured".
    seed : int
    fraction : float
        Packing fraction of the bed up to the top of its highest grain.
    height : float
        z of the top of the highest grain [m].
    note : str
        How it was made (trials, settling time).
    """

    centres: np.ndarray
    radius: float
    cylinder_radius: float
    kind: str
    seed: int
    fraction: float
    height: float
    note: str = ""

    @property
    def count(self) -> int:
        return len(self.centres)

    def min_clearance(self) -> float:
        """Least gap between two grains and between a grain and the walls [m] (< 0: overlap)."""
        c = self.centres
        walls = min(float(np.min(self.cylinder_radius - np.hypot(c[:, 0], c[:, 1]) - self.radius)),
                    float(np.min(c[:, 2] - self.radius)))
        if len(c) < 2:
            return walls
        d = np.sqrt(((c[:, None, :] - c[None, :, :]) ** 2).sum(-1))
        d[np.diag_indices(len(c))] = np.inf
        return min(walls, float(d.min() - 2.0 * self.radius))


def packing_fraction(centres, radius: float, cylinder_radius: float) -> tuple[float, float]:
    """(fraction, top height [m]) of grains of ``radius`` [m] at ``centres`` in the cylinder."""
    top = float(np.max(centres[:, 2])) + radius
    solid = len(centres) * 4.0 / 3.0 * math.pi * radius ** 3
    return solid / (math.pi * cylinder_radius ** 2 * top), top


def _disc_sites(reach: float, spacing: float, shift: tuple[float, float]) -> np.ndarray:
    """Triangular-lattice sites within ``reach`` of the axis, sorted from the centre out."""
    n = int(math.ceil(reach / spacing)) + 2
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    x = (i + 0.5 * j).ravel() * spacing + shift[0]
    y = (j * math.sqrt(3.0) / 2.0).ravel() * spacing + shift[1]
    rr = np.hypot(x, y)
    keep = rr <= reach * (1.0 + 1e-12)
    order = np.lexsort((np.arctan2(y[keep], x[keep]), np.round(rr[keep], 12)))
    return np.column_stack([x[keep], y[keep]])[order]


def lattice_packing(count: int, radius: float, cylinder_radius: float, gap: float = 0.0) -> Packing:
    """Ordered layers of ``count`` grains (see the module docstring)."""
    s = 2.0 * radius + gap
    reach = cylinder_radius - radius
    if reach < 0:
        raise PackingError("container.diameter", 2 * cylinder_radius,
                           f"must exceed a grain's diameter {2 * radius:g} m")
    layer_a = _disc_sites(reach, s, (0.0, 0.0))
    layer_b = _disc_sites(reach, s, (s / 2.0, s / (2.0 * math.sqrt(3.0))))
    if len(layer_b) == 0:
        layer_b = layer_a
    centres, z, prev, k = [], radius, None, 0
    while sum(len(c) for c in centres) < count:
        layer = layer_a if k % 2 == 0 else layer_b
        if prev is not None:
            h2 = ((layer[:, None, :] - prev[None, :, :]) ** 2).sum(-1).min()
            z += math.sqrt(max(s * s - h2, 0.0))
        take = layer[: count - sum(len(c) for c in centres)]
        centres.append(np.column_stack([take, np.full(len(take), z)]))
        prev, k = layer, k + 1
    c = np.concatenate(centres)
    frac, top = packing_fraction(c, radius, cylinder_radius)
    return Packing(c, radius, cylinder_radius, "lattice", 0, frac, top, f"{k} layers")


def default_height(count: int, radius: float, cylinder_radius: float, fraction: float) -> float:
    """Height [m] of the cylinder that ``count`` grains fill to ``fraction``."""
    solid = count * 4.0 / 3.0 * math.pi * radius ** 3
    return max(solid / (fraction * math.pi * cylinder_radius ** 2), 2.0 * radius)


def random_packing(count: int, radius: float, cylinder_radius: float, height: float,
                   gap: float = 0.0, seed: int = 0, key: str = "packing.height") -> Packing:
    """Random sequential addition of ``count`` grains in a cylinder of ``height`` [m]."""
    reach = cylinder_radius - radius
    if reach < 0:
        raise PackingError("container.diameter", 2 * cylinder_radius,
                           f"must exceed a grain's diameter {2 * radius:g} m")
    if height < 2.0 * radius:
        raise PackingError(key, height, f"must be at least a grain's diameter {2 * radius:g} m")
    wanted = count * 4.0 / 3.0 * math.pi * radius ** 3 / (math.pi * cylinder_radius ** 2 * height)
    if wanted > RSA_MAX_FRACTION:
        raise PackingError(key, height, (
            f"grains.count = {count} grains would fill {wanted:.3g} of a cylinder {height:g} m "
            f"high; random sequential addition jams near 0.38 (it gives up above "
            f"{RSA_MAX_FRACTION:g}): raise packing.height (or lower packing.fraction), widen "
            "container.diameter or use fewer grains"))
    rng = np.random.default_rng(seed)
    s = 2.0 * radius + gap
    grid = CellGrid((-reach, -reach, radius), (reach, reach, height - radius), s, count)
    placed = np.empty((count, 3))
    n, trials, limit = 0, 0, RSA_TRIALS_PER_GRAIN * count
    while n < count and trials < limit:
        batch = 512
        rr = reach * np.sqrt(rng.random(batch))
        th = 2.0 * math.pi * rng.random(batch)
        zz = radius + (height - 2.0 * radius) * rng.random(batch)
        cand = np.column_stack([rr * np.cos(th), rr * np.sin(th), zz])
        n, used = accept_trials(cand, placed, n, count, s * s, grid.low, grid.cell, grid.cells,
                                grid.head, grid.link)
        trials += used
    if n < count:
        frac = n * 4.0 / 3.0 * math.pi * radius ** 3 / (math.pi * cylinder_radius ** 2 * height)
        raise PackingError(key, height, (
            f"random sequential addition fits only {n} of grains.count = {count} grains in a "
            f"cylinder {height:g} m high after {trials} trials (a fraction of {frac:.3f}); raise "
            "packing.height (or lower packing.fraction), widen container.diameter or use fewer "
            "grains"))
    frac, top = packing_fraction(placed, radius, cylinder_radius)
    return Packing(placed, radius, cylinder_radius, "random", int(seed), frac, top,
                   f"{trials} trials in a region {height:g} m high")


"""Settling a bed of bonded clusters under gravity until they rest on each other and on the floor.

A grain packed as a sphere of radius R and then filled with its cluster floats inside that sphere:
the outer elements of an hcp cluster reach only max|c| + r <= R, and between its facets the surface
lies up to a few tenths of R further in.  A bed made that way has no contact at all.  The
preparation here (docs/physics.md section 5) therefore

1. packs spheres of the cluster's real extent R_ext = max|c| + r (:func:`cluster_extent`);
2. lets each cluster fall straight down, lowest first, until one of its elements touches an
   element of a cluster already placed or the floor (:func:`drop_clusters`): pure geometry, which
   closes the gaps between facets without a long free fall;
3. settles the bonded clusters dynamically under gravity at the largest stable time step, with
   Cundall local damping and kinetic damping (dynamic relaxation), until every element stays slower
   than a threshold (:func:`settle_until_at_rest`): the clusters topple, roll and slide onto stable
   supports, and contacts take up the weight.

Step 3 is the ordinary engine with the scenario's bonds and contacts, so what it leaves is a
static equilibrium of the model itself (bonds slightly strained by the weight they carry, contacts
with their tangential springs); only the damping, absent in the loaded run, is a device of the
preparation, and it shapes the path to equilibrium, not the forces there.
:func:`bed_statistics` reports what a bed is: contacts per grain, packing fraction, floor force
against the weight, residual kinetic energy, largest overlap and the largest bond load relative to
its quasi-static strength.
"""
from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..engine.energies import kinetic_energy
from ..engine.state import BOND_TAN_PHI


def cluster_extent(template: np.ndarray, element_radius: float) -> float:
    """Radius [m] of the smallest sphere about the grain centre holding every element:
    R_ext = max |c_k| + r over the element offsets c_k."""
    return float(np.max(np.linalg.norm(template, axis=1))) + float(element_radius)


def drop_clusters(x: np.ndarray, first: np.ndarray, count: np.ndarray, element_radius: float,
                  floor: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Move each cluster straight down until it touches a cluster below it or the floor.

    Clusters are taken by the height of their lowest element, lowest first.  An element at p falls
    onto an element at q below it (horizontal distance h < 2r) after a drop of
    p_z - q_z - sqrt(4 r^2 - h^2), and onto the floor after p_z - r - floor; a cluster drops by the
    least of these over its elements.  Clusters never overlap after the move if they did not before.

    Parameters
    ----------
    x : (n, 3) float64
        Element centres [m], grain-major: cluster q is ``first[q] : first[q] + count[q]``.
    first, count : (g,) int64
    element_radius : float
        r [m] (equal elements).
    floor : float
        z of the floor plane [m].

    Returns
    -------
    (x, drops)
        The moved centres (a copy) and each cluster's drop [m].
    """
    x = np.array(x, dtype=float, copy=True)
    r = float(element_radius)
    four_r2 = 4.0 * r * r
    lows = np.array([x[f:f + c, 2].min() for f, c in zip(first, count)])
    order = np.argsort(lows, kind="stable")
    drops = np.zeros(len(first))
    placed = np.zeros(len(x), dtype=bool)
    for q in order:
        sl = slice(first[q], first[q] + count[q])
        p = x[sl]
        drop = float(p[:, 2].min()) - r - floor
        if placed.any():
            lo = p[:, :2].min(axis=0) - 2.0 * r
            hi = p[:, :2].max(axis=0) + 2.0 * r
            cand = np.flatnonzero(placed)
            qx = x[cand]
            near = np.all((qx[:, :2] >= lo) & (qx[:, :2] <= hi), axis=1) & (qx[:, 2] < p[:, 2].max())
            qx = qx[near]
            if len(qx):
                h2 = ((p[:, None, :2] - qx[None, :, :2]) ** 2).sum(-1)
                below = (h2 < four_r2) & (qx[None, :, 2] < p[:, None, 2])
                if below.any():
                    gap = p[:, None, 2] - qx[None, :, 2] - np.sqrt(np.maximum(four_r2 - h2, 0.0))
                    drop = min(drop, float(gap[below].min()))
        drop = max(drop, 0.0)
        x[sl, 2] -= drop
        drops[q] = drop
        placed[sl] = True
    return x, drops


@dataclass
class SettleResult:
    """How a settle ended: simulated time [s], steps, the fastest element [m/s] over the last
    quiet window, velocity resets by kinetic damping, wall time [s], whether it came to rest."""

    time: float
    steps: int
    max_speed: float
    resets: int
    wall_time: float
    converged: bool


def settle_until_at_rest(sim, speed: float, max_time: float, min_time: float = 0.0,
                         quiet_time: float = 2.0e-3, check_steps: int = 25,
                         progress: Optional[Callable[[object, float, float], None]] = None
                         ) -> SettleResult:
    """Step ``sim`` to static equilibrium by dynamic relaxation with kinetic damping.

    Every ``check_steps`` steps the kinetic energy is compared with the previous check; when it has
    fallen, the system has just passed a peak of kinetic energy and every velocity and spin is set
    to zero (Cundall's kinetic damping, as in dynamic relaxation: Cundall 1976; Underwood 1983),
    which drains the energy of the slow rigid motions of whole clusters (toppling, rocking) that
    Cundall's local damping, proportional to the unbalanced force, barely touches.  The bed is at
    rest once every element has stayed slower than ``speed`` [m/s] at every check over the last
    ``quiet_time`` [s] (an unbalanced cluster starting from rest exceeds it well within that time),
    after at least ``min_time`` [s]; at the latest at ``max_time`` [s].  ``progress(sim, time,
    max_time)`` is called about every 0.2 ms of simulated time.

    (Zeroing per grain, when that grain's energy falls, was tried: it stops grains while their
    neighbours still push them, and neither a 10-grain nor a 30-grain bed on frictionless walls
    settled faster.)"""
    t0 = wallclock.perf_counter()
    el = sim.elements
    previous = sum(kinetic_energy(el))
    quiet_since, resets, window_max, vmax = sim.time, 0, 0.0, math.inf
    next_report = sim.time
    while sim.time < max_time:
        sim.step(check_steps)
        vmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", el.v, el.v))))
        if vmax >= speed:
            quiet_since, window_max = sim.time, 0.0
        else:
            window_max = max(window_max, vmax)
        energy = sum(kinetic_energy(el))
        if energy < previous:
            el.v[:] = 0.0
            el.w[:] = 0.0
            resets += 1
            energy = 0.0
        previous = energy
        if progress is not None and sim.time >= next_report:
            progress(sim, sim.time, max_time)
            next_report = sim.time + 2.0e-4
        if sim.time >= min_time and sim.time - quiet_since >= quiet_time:
            return SettleResult(sim.time, sim.step_count, window_max, resets,
                                wallclock.perf_counter() - t0, True)
    return SettleResult(sim.time, sim.step_count, vmax, resets, wallclock.perf_counter() - t0,
                        False)


def grain_contacts(sim) -> tuple[np.ndarray, np.ndarray]:
    """(pairs, wall_touch): the distinct touching grain pairs (m, 2) and, per grain, a bitmask of
    the walls that any of its elements touches (elements of grain -1 are ignored)."""
    i, j, _ = sim.contact_forces()
    gi, gj = sim.elements.grain[i], sim.elements.grain[j]
    keep = (gi != gj) & (gi >= 0) & (gj >= 0)
    pairs = np.unique(np.sort(np.column_stack([gi[keep], gj[keep]]), axis=1), axis=0)
    grains = int(sim.elements.grain.max()) + 1
    wall_touch = np.zeros(grains, dtype=np.int64)
    own = sim.elements.grain >= 0
    np.bitwise_or.at(wall_touch, sim.elements.grain[own], sim.walls.touching[own])
    return pairs.reshape(-1, 2), wall_touch


def bond_load_ratio(sim) -> float:
    """Largest load of an intact bond relative to its quasi-static strength (the eq. 8 floors):
    max over bonds of F_n / F_t, -F_n / F_c and |F_s| / (F_coh + tan(phi_b) max(-F_n, 0)), with
    F_n = k_n (d - d0); 1 would break it."""
    b, x = sim.bonds, sim.elements.x
    keep = b.intact == 1
    if not np.any(keep):
        return 0.0
    d = np.linalg.norm(x[b.j[keep]] - x[b.i[keep]], axis=1)
    fn = b.kn[keep] * (d - b.rest_length[keep])
    fs = np.linalg.norm(b.shear[keep], axis=1)
    constants = b.constants[b.kind[keep]]
    floors = constants[:, -3:]  # the quasi-static strengths F_t, F_c, F_coh [N]
    tension = fn / floors[:, 0]
    compression = -fn / floors[:, 1]
    shear = fs / (floors[:, 2] + constants[:, BOND_TAN_PHI] * np.maximum(-fn, 0.0))
    return float(max(tension.max(), compression.max(), shear.max()))


def bed_statistics(sim, grain_radius: float, cylinder_radius: float, floor_wall: int = 0) -> dict:
    """What a settled bed is, in numbers (SI).

    ``coordination``: mean number of other grains each grain touches; ``wall_contacts``: grains
    touching a wall; ``loose_grains``: grains touching neither; ``packing_fraction``:
    g 4/3 pi R^3 / (pi R_c^2 z_top), z_top the top of the highest element; ``floor_force_ratio``:
    the floor's vertical force over the bed's weight (1 when the contacts carry the weight at rest);
    ``kinetic_energy`` [J]; ``max_speed`` [m/s]; ``max_overlap`` (over r); ``bond_load_ratio``.
    """
    el = sim.elements
    pairs, wall_touch = grain_contacts(sim)
    g = len(wall_touch)
    per_grain = np.bincount(pairs.ravel(), minlength=g) if len(pairs) else np.zeros(g, np.int64)
    loose = int(np.count_nonzero((per_grain == 0) & (wall_touch == 0)))
    top = float(np.max(el.x[:, 2] + el.radius))
    weight = float(el.mass.sum() * np.linalg.norm(sim.gravity))
    floor = float(sim.walls.force[:, floor_wall, 2].sum())
    return {
        "grains": g,
        "coordination": float(per_grain.mean()) if g else 0.0,
        "wall_contacts": int(np.count_nonzero(wall_touch)),
        "loose_grains": loose,
        "packing_fraction": g * 4.0 / 3.0 * math.pi * grain_radius ** 3
        / (math.pi * cylinder_radius ** 2 * top),
        "bed_top": top,
        "floor_force_ratio": floor / weight if weight > 0 else math.nan,
        "kinetic_energy": sum(kinetic_energy(el)),
        "max_speed": float(np.sqrt(np.max(np.einsum("ij,ij->i", el.v, el.v)))),
        "max_overlap": sim.largest_overlap()[0],
        "bond_load_ratio": bond_load_ratio(sim),
        "broken_bonds": int(np.count_nonzero(sim.bonds.intact == 0)),
    }


"""Settling a bed of bonded clusters under gravity until they rest on each other and on the floor.

A grain packed as a sphere of radius R and then filled with its cluster floats inside that sphere:
the outer elements of an hcp cluster reach only max|c| + r <= R, and between its facets the surface
lies up to a few tenths of R further in.  The preparation of docs/physics.md section 5
(:func:`granfrag.scenario.bed.prepare_bed`) therefore places the clusters by geometry
(:mod:`granfrag.geometry.separate`, :func:`drop_clusters`), then settles them dynamically with the
ordinary engine: :func:`compact_softened` lets the loose bed collapse with softened springs
(:class:`Softening`, bonds held by :class:`BondHold`) and stiffens it back, and
:func:`settle_until_at_rest` settles it with the model itself until its root-mean-square speed
stays below a threshold.  What it leaves is a static equilibrium of the model (bonds strained by
the weight they carry, contacts with their tangential springs); the softening, the damping and the
held bonds shape only the path to it.  :func:`bed_statistics` reports what a bed is: contacts per
grain, packing fraction, floor force against the weight, residual kinetic energy, largest overlap
and the largest bond load relative to its quasi-static strength.
"""
from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..engine.energies import kinetic_energy
from ..engine.state import (BOND_CN, BOND_COHESION, BOND_COHESION_FLOOR, BOND_COMPRESSIVE,
                            BOND_COMPRESSIVE_FLOOR, BOND_CS, BOND_KN, BOND_KS, BOND_TAN_PHI,
                            BOND_TENSILE, BOND_TENSILE_FLOOR)
from ..engine.timestep import SAFE_FRACTION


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
    """How a settle ended: simulated time [s], its steps, the largest root-mean-square speed [m/s]
    over the last quiet window, velocity resets by kinetic damping, wall time [s], whether it
    came to rest."""

    time: float
    steps: int
    max_speed: float
    resets: int
    wall_time: float
    converged: bool


def _motion_energy(sim) -> float:
    """Kinetic energy [J] of the elements and of a force-driven piston plate, if any."""
    energy = sum(kinetic_energy(sim.elements))
    piston = sim.piston
    if piston is not None and piston.wall >= 0:
        v = sim.walls.velocity[piston.wall]
        energy += 0.5 * piston.mass * float(v @ v)
    return energy


def _stop_everything(sim) -> None:
    """Zero every velocity and spin, the piston plate's too (a kinetic-damping reset)."""
    sim.elements.v[:] = 0.0
    sim.elements.w[:] = 0.0
    sim.walls.velocity[:] = 0.0


def rms_speed(el, piston=None, plate_speed: float = 0.0) -> float:
    """Root-mean-square speed [m/s] sqrt(2 T / M) of the elements (T their kinetic energy,
    translation and spin, M their mass), with a piston plate of ``piston.mass`` moving at
    ``plate_speed`` [m/s] counted in T and M when given."""
    energy, mass = sum(kinetic_energy(el)), float(el.mass.sum())
    if piston is not None and piston.wall >= 0:
        energy += 0.5 * piston.mass * plate_speed ** 2
        mass += piston.mass
    return math.sqrt(2.0 * energy / mass)


def _rms_speed(sim) -> float:
    piston = sim.piston
    v = (float(np.linalg.norm(sim.walls.velocity[piston.wall]))
         if piston is not None and piston.wall >= 0 else 0.0)
    return rms_speed(sim.elements, piston, v)


def settle_until_at_rest(sim, speed: float, max_time: float, min_time: float = 0.0,
                         quiet_time: float = 2.0e-3, check_steps: int = 25,
                         kinetic_damping: bool = False,
                         progress: Optional[Callable[[object, float, float], None]] = None
                         ) -> SettleResult:
    """Step ``sim`` until the bed is at rest: its root-mean-square speed (:func:`rms_speed`) has
    stayed below ``speed`` [m/s] at every check (every ``check_steps`` steps) over the last
    ``quiet_time`` [s], after at least ``min_time`` [s]; at the latest at ``max_time`` [s].
    ``progress(sim, time, max_time)`` is called about every 0.2 ms of simulated time.

    The criterion is on the energy of the whole bed, not on its fastest element: a bed whose
    kinetic energy is below (1/2) M speed^2 cannot move its mass by more than speed x quiet_time
    over the window, while a lone grain rolling off the free surface (which, with a Coulomb
    friction of 0.1, takes tens of ms to find its pocket) would hold back a criterion on the
    fastest element long after the bed that carries the load is still.  The fastest element is
    reported (:func:`bed_statistics`).

    ``kinetic_damping``: while the bed is not quiet, every velocity and spin is zeroed whenever
    the kinetic energy fell since the previous check (Cundall's kinetic damping for dynamic
    relaxation: Cundall 1976; Underwood 1983), which drains the bed's elastic oscillations in a
    few quarter periods where local damping takes many periods.  No reset happens once the speed
    is below ``speed``, so the quiet window is one the bed keeps by itself."""
    t0 = wallclock.perf_counter()
    first_step = sim.step_count
    previous = _motion_energy(sim)
    quiet_since, resets, window_max, rms = sim.time, 0, 0.0, math.inf
    next_report = sim.time
    while sim.time < max_time:
        sim.step(check_steps)
        energy = _motion_energy(sim)
        rms = _rms_speed(sim)
        if rms >= speed:
            quiet_since, window_max = sim.time, 0.0
        else:
            window_max = max(window_max, rms)
        if kinetic_damping and energy < previous and rms >= speed:
            _stop_everything(sim)
            resets += 1
            energy = 0.0
        previous = energy
        if progress is not None and sim.time >= next_report:
            progress(sim, sim.time, max_time)
            next_report = sim.time + 2.0e-4
        if sim.time >= min_time and sim.time - quiet_since >= quiet_time:
            return SettleResult(sim.time, sim.step_count - first_step, window_max, resets,
                                wallclock.perf_counter() - t0, True)
    return SettleResult(sim.time, sim.step_count - first_step, rms, resets,
                        wallclock.perf_counter() - t0, False)


class BondHold:
    """Hold every bond of a simulation unbreakable (its strengths and their floors times 1e12) until
    :meth:`release`, which puts the exact strengths back.

    A bed is settled with its bonds held, as a bonded-particle model installs its bonds only once
    the assembly is at rest (Potyondy & Cundall 2004): the fast path to rest (softened springs
    stiffened again, velocities zeroed) has transients that a bed set down gently would not have.
    What is kept is judged at rest with the real strengths (:func:`bond_load_ratio`)."""

    COLUMNS = (BOND_TENSILE, BOND_COMPRESSIVE, BOND_COHESION, BOND_TENSILE_FLOOR,
               BOND_COMPRESSIVE_FLOOR, BOND_COHESION_FLOOR)

    def __init__(self, sim):
        self.sim = sim
        self.strengths = sim.bonds.constants[:, self.COLUMNS].copy()
        sim.bonds.constants[:, self.COLUMNS] = self.strengths * 1.0e12

    def release(self) -> None:
        self.sim.bonds.constants[:, self.COLUMNS] = self.strengths


class Softening:
    """Soften a simulation's springs in place for a preparation, and put back its exact values.

    ``set(factor, gravity_factor)`` divides the Hertz-Mindlin moduli E*, G* of every element pair
    and wall by ``factor`` and the bond springs and dashpots by the bond factor
    S = max(1, factor (dt_R / dt_b)^2), which keeps the bonds' period above the softened contacts'
    Rayleigh time, so that dt = SAFE_FRACTION dt_R sqrt(factor) is stable; gravity is multiplied
    by ``gravity_factor``.  The ratio of the settling time under gravity to the contact time grows
    as sqrt(stiffness), so a bed softened 10 times settles in sqrt(10) times fewer steps; the
    static equilibrium of the real model is then reached from the softened one by
    :meth:`restore` and a final settle (docs/physics.md section 5).  ``restore()`` puts back the
    moduli, bond constants, gravity and dt bit for bit."""

    def __init__(self, sim):
        self.sim = sim
        self.e_star, self.g_star = (t.copy() for t in sim.contact_tables)
        self.wall_e, self.wall_g = sim.walls.e_star.copy(), sim.walls.g_star.copy()
        self.bond_constants = sim.bonds.constants.copy()
        self.gravity, self.dt = sim.gravity.copy(), sim.dt
        limits = sim.limits
        self.ratio = (limits.rayleigh / limits.bond) ** 2 if math.isfinite(limits.bond) else 0.0

    def bond_factor(self, factor: float) -> float:
        """The bond factor S that goes with a contact factor (class docstring)."""
        return max(1.0, float(factor) * self.ratio)

    def set(self, factor: float, gravity_factor: float = 1.0,
            bond_factor: Optional[float] = None) -> None:
        """Soften contacts by ``factor`` and bonds by ``bond_factor`` (default
        :meth:`bond_factor`), gravity times ``gravity_factor``; dt the stable one for them."""
        sim, factor = self.sim, float(factor)
        e_star, g_star = sim.contact_tables
        e_star[...] = self.e_star / factor
        g_star[...] = self.g_star / factor
        sim.walls.e_star[...] = self.wall_e / factor
        sim.walls.g_star[...] = self.wall_g / factor
        bond_factor = self.bond_factor(factor) if bond_factor is None else float(bond_factor)
        for column in (BOND_KN, BOND_KS, BOND_CN, BOND_CS):
            sim.bonds.constants[:, column] = self.bond_constants[:, column] / bond_factor
        sim.gravity = self.gravity * float(gravity_factor)
        limits = sim.limits
        sim.dt = SAFE_FRACTION * min(limits.rayleigh * math.sqrt(factor),
                                     limits.bond * math.sqrt(bond_factor))

    def restore(self) -> None:
        sim = self.sim
        e_star, g_star = sim.contact_tables
        e_star[...], g_star[...] = self.e_star, self.g_star
        sim.walls.e_star[...], sim.walls.g_star[...] = self.wall_e, self.wall_g
        sim.bonds.constants[...] = self.bond_constants
        sim.gravity, sim.dt = self.gravity.copy(), self.dt


def _kinetic_damping_steps(sim, steps: int, previous: float, check_steps: int) -> tuple[float, int]:
    """Step ``steps`` steps, zeroing every velocity at each check where the kinetic energy fell
    (a peak just passed); returns the last energy and the number of resets."""
    resets, done = 0, 0
    while done < steps:
        k = min(check_steps, steps - done)
        sim.step(k)
        done += k
        energy = _motion_energy(sim)
        if energy < previous:
            _stop_everything(sim)
            resets += 1
            energy = 0.0
        previous = energy
    return previous, resets


@dataclass
class CompactionResult:
    """How the softened compaction ended: simulated time [s], steps, resets, the sinking of the
    bed's centre of mass over the last window [m], wall time [s], and whether it stopped sinking."""

    time: float
    steps: int
    resets: int
    sinking: float
    wall_time: float
    converged: bool


def compact_softened(sim, softening: Softening, factor: float, gravity_factor: float,
                     max_time: float, min_time: float = 1.0e-2, window: float = 5.0e-3,
                     sink: float = 5.0e-3, ramp_stages: int = 10, ramp_time: float = 2.0e-3,
                     check_steps: int = 25,
                     progress: Optional[Callable[[object, float, float], None]] = None
                     ) -> CompactionResult:
    """Let a bed compact under ``gravity_factor`` g with springs softened by ``factor``
    (:class:`Softening`), no local damping and kinetic damping, until its centre of mass moves less
    than ``sink`` element radii over each of two windows of ``window`` [s] in a row (after
    ``min_time``; at the latest at ``max_time``); then bring stiffness and gravity back to the model's in ``ramp_stages``
    geometric stages of ``ramp_time`` each (with the simulation's local damping), and restore the
    exact values.  The fastest settling is the loose bed's collapse, a fall of millimetres driven
    by gravity: softening makes its steps larger, more gravity makes it shorter, and neither is
    left in the bed once restored.  ``progress(sim, time, max_time)`` is called about every ms."""
    t0 = wallclock.perf_counter()
    el, r = sim.elements, float(np.min(sim.elements.radius))
    local = sim.local_damping
    mass = el.mass / el.mass.sum()
    start = sim.time
    softening.set(factor, gravity_factor)
    sim.local_damping = 0.0
    heights = [(sim.time, float(mass @ el.x[:, 2]))]
    energy, resets, converged = _motion_energy(sim), 0, False
    sinking = math.inf
    chunk = max(check_steps, int(round(1.0e-3 / sim.dt / check_steps)) * check_steps)
    while sim.time - start < max_time:
        energy, n = _kinetic_damping_steps(sim, chunk, energy, check_steps)
        resets += n
        heights.append((sim.time, float(mass @ el.x[:, 2])))
        if progress is not None:
            progress(sim, sim.time - start, max_time)
        past = [z for t, z in heights if t <= sim.time - window]
        older = [z for t, z in heights if t <= sim.time - 2.0 * window]
        if older and sim.time - start >= min_time:
            sinking = past[-1] - heights[-1][1]
            if max(abs(sinking), abs(older[-1] - past[-1])) < sink * r:
                converged = True  # two windows in a row, so a rebound is not taken for rest
                break
    sim.local_damping = local
    bond_factor = softening.bond_factor(factor)
    for stage in range(1, ramp_stages + 1):
        left = 1.0 - stage / ramp_stages  # geometric in the stiffness, linear in gravity
        softening.set(factor ** left, 1.0 + (gravity_factor - 1.0) * left, bond_factor ** left)
        energy, n = _kinetic_damping_steps(sim, max(1, int(ramp_time / sim.dt)), energy,
                                           check_steps)
        resets += n
    softening.restore()
    return CompactionResult(sim.time - start, sim.step_count, resets, sinking,
                            wallclock.perf_counter() - t0, converged)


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
    the floor's vertical force over the weight of the bed and of a piston plate resting on it (1
    when the contacts carry the weight at rest);
    ``kinetic_energy`` [J]; ``max_speed`` (the fastest element) and ``rms_speed`` [m/s]; ``max_overlap`` (over r); ``bond_load_ratio``.
    """
    el = sim.elements
    pairs, wall_touch = grain_contacts(sim)
    g = len(wall_touch)
    per_grain = np.bincount(pairs.ravel(), minlength=g) if len(pairs) else np.zeros(g, np.int64)
    loose = int(np.count_nonzero((per_grain == 0) & (wall_touch == 0)))
    top = float(np.max(el.x[:, 2] + el.radius))
    mass = float(el.mass.sum())
    if sim.piston is not None and sim.piston.wall >= 0:
        mass += sim.piston.mass  # a plate resting on the bed
    weight = mass * float(np.linalg.norm(sim.gravity))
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
        "rms_speed": _rms_speed(sim),
        "max_overlap": sim.largest_overlap()[0],
        "bond_load_ratio": bond_load_ratio(sim),
        "broken_bonds": int(np.count_nonzero(sim.bonds.intact == 0)),
    }


"""Pouring: single spheres dropped under gravity into the cylinder and settled by the engine.

The ``poured`` packing of :mod:`granfrag.geometry.packing`: a loose random packing of spheres of
the grain's radius, material and contact law, dropped onto the floor of the container and settled
with Cundall local damping on the one loop (:func:`~granfrag.engine.loop.step_until`), at the
largest time step the engine accepts (0.25 of the critical one,
:attr:`~granfrag.engine.timestep.TimeStepLimits.stable_limit`), until the spheres' root-mean-square
speed sqrt(2 T / M) is below a threshold and their centre of mass no longer sinks.  The grains
are then filled with elements by the caller (:func:`granfrag.scenario.packing.grain_centres`).

**DECISION** (issue 31): the stop test is on the whole pour, not on its fastest sphere.  Once the
spheres have landed, a frictionless pour creeps: here and there a sphere drops into a hollow at a
few cm/s while the bed around it is still, so the fastest speed stays near 0.1 m/s for most of a
second of simulated time, and the more spheres, the more such events at any one time (a pour of
17,554 grains was still running after 20 minutes).  The pour is settled once the spheres'
root-mean-square speed is below ``speed`` and their centre of mass has sunk by less than
:data:`SINK_FRACTION` of its height over the last :data:`SINK_WINDOW`: averages, the same for a
bed of any size, and the second one keeps the pour going while the bed still compacts (on the
paper's bed, over three packing seeds, the spheres' centre of mass ends at 27.72 mm against
27.70 mm with the fastest-sphere test, a difference well within the seeds' own, up to 0.23 mm).
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from ..engine.builder import SystemBuilder
from ..engine.loop import step_until
from ..geometry.packing import PackingError
from ..physics.contact import ContactLaw
from ..physics.materials import Material

#: Simulated time between the checks of a pour [s].
CHECK_TIME = 0.005
#: The window over which the centre of mass must have stopped sinking [s] ...
SINK_WINDOW = 0.05
#: ... by less than this fraction of its height above the floor.
SINK_FRACTION = 2.0e-4


@dataclass(frozen=True)
class WallSpec:
    """A container wall's material and contact coefficients, for :func:`pour`."""

    material: Material
    friction: float = 0.0
    restitution: float = 0.5


def pour(centres: np.ndarray, radius: float, cylinder_radius: float, *, material: Material,
         contact: ContactLaw, gravity, bottom: WallSpec, cylinder: WallSpec, max_time: float,
         damping: float, speed: float, progress=None) -> tuple[np.ndarray, str]:
    """Drop single spheres of ``radius`` [m] from ``centres`` under ``gravity`` [m/s^2] and settle them.

    Uses the engine with the grains' ``material``, the ``contact`` law, a bottom plane and the
    cylinder wall, Cundall local damping ``damping`` and the stable time step (0.25 of the
    critical one); checks every :data:`CHECK_TIME` of simulated time and stops when the spheres'
    root-mean-square speed sqrt(sum |v|^2 / n) is below ``speed`` [m/s] and their centre of mass
    has sunk by less than :data:`SINK_FRACTION` of its height over the last :data:`SINK_WINDOW`
    (after half the time a grain at the top needs to fall to the floor), or at ``max_time`` [s],
    which raises
    :class:`~granfrag.geometry.packing.PackingError`.  Returns the centres and a note (with the
    fastest sphere's speed at the end).  ``progress(sim, done, total)``, if given, is called at
    every check: simulated seconds done and ``max_time``."""
    b = SystemBuilder(gravity=tuple(gravity), contact=contact)
    mat = b.add_material(material)
    b.add_elements(centres, radius, material=mat)
    b.add_plane((0, 0, 0), (0, 0, 1), bottom.material, bottom.friction, bottom.restitution)
    b.add_cylinder(cylinder_radius, cylinder.material, friction=cylinder.friction,
                   restitution=cylinder.restitution)
    sim = b.build(dt="auto", local_damping=damping)
    sim.dt = sim.limits.stable_limit  # the largest step the engine accepts
    g = float(np.linalg.norm(gravity))
    fall = math.sqrt(2.0 * float(np.max(centres[:, 2])) / g)
    rms = [math.inf]
    times: list[float] = []  # each check's time [s] ...
    heights: list[float] = []  # ... and the spheres' centre of mass then [m]

    def settled(sim) -> bool:
        rms[0] = translation_rms_speed(sim.elements.v)
        times.append(sim.time)
        heights.append(float(np.mean(sim.elements.x[:, 2])))
        back = bisect.bisect_right(times, sim.time - SINK_WINDOW) - 1  # a window ago
        if sim.time <= 0.5 * fall or rms[0] >= speed or back < 0:
            return False
        return heights[back] - heights[-1] < SINK_FRACTION * heights[-1]

    result = step_until(sim, every=max(1, int(CHECK_TIME / sim.dt)), stop=settled,
                        max_time=max_time, progress=progress)
    if not result.converged:
        raise PackingError("packing.settle_time", max_time,
                           f"the poured grains still move at a root-mean-square speed of "
                           f"{rms[0]:.3g} m/s >= packing.settle_speed = {speed:g} m/s; raise "
                           "packing.settle_time or packing.settle_damping")
    vmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", sim.elements.v, sim.elements.v))))
    return sim.elements.x.copy(), (f"settled in {sim.time:.4g} s ({sim.step_count} steps of "
                                   f"{sim.dt:.3g} s), rms speed {rms[0]:.2g} m/s, max speed "
                                   f"{vmax:.2g} m/s")


def translation_rms_speed(v: np.ndarray) -> float:
    """Root-mean-square speed sqrt(sum |v_i|^2 / n) [m/s] of the velocities ``v`` (n, 3) [m/s]
    (of equal spheres: sqrt(2 T / M) of their translation alone; the settle's
    :func:`granfrag.geometry.statistics.rms_speed` weighs by mass and counts the spin too)."""
    return float(np.sqrt(np.einsum("ij,ij->", v, v) / max(len(v), 1)))


def pour_fields(settle_speed: float):
    """The progress fields of a pour, ``fields(sim)``: its spheres' root-mean-square speed
    (:func:`translation_rms_speed`) against the stop test's ``settle_speed`` [m/s]."""
    def fields(sim) -> dict:
        return {"rms speed": f"{translation_rms_speed(sim.elements.v):.3g} m/s (settled below "
                             f"{settle_speed:g})"}
    return fields


__all__ = ["CHECK_TIME", "SINK_FRACTION", "SINK_WINDOW", "WallSpec", "pour", "pour_fields",
           "translation_rms_speed"]

"""Pouring: single spheres dropped under gravity into the cylinder and settled by the engine.

The ``poured`` packing of :mod:`granfrag.geometry.packing`: a loose random packing of spheres of
the grain's radius, material and contact law, dropped onto the floor of the container and settled
with Cundall local damping on the one loop (:func:`~granfrag.engine.loop.step_until`) until every
speed is below a threshold.  The grains are then filled with elements by the caller
(:func:`granfrag.scenario.packing.grain_centres`).
"""
from __future__ import annotations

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
    cylinder wall, Cundall local damping ``damping`` and dt = "auto"; checks every
    :data:`CHECK_TIME` of simulated time and stops when every speed is below ``speed`` [m/s] (after
    half the time a grain at the top needs to fall to the floor) or at ``max_time`` [s], which
    raises :class:`~granfrag.geometry.packing.PackingError`.  Returns the centres and a note.
    ``progress(sim, done, total)``, if given, is called at every check: simulated seconds done and
    ``max_time``."""
    b = SystemBuilder(gravity=tuple(gravity), contact=contact)
    mat = b.add_material(material)
    b.add_elements(centres, radius, material=mat)
    b.add_plane((0, 0, 0), (0, 0, 1), bottom.material, bottom.friction, bottom.restitution)
    b.add_cylinder(cylinder_radius, cylinder.material, friction=cylinder.friction,
                   restitution=cylinder.restitution)
    sim = b.build(dt="auto", local_damping=damping)
    g = float(np.linalg.norm(gravity))
    fall = math.sqrt(2.0 * float(np.max(centres[:, 2])) / g)
    fastest = [math.inf]

    def settled(sim) -> bool:
        fastest[0] = float(np.max(np.linalg.norm(sim.elements.v, axis=1)))
        return sim.time > 0.5 * fall and fastest[0] < speed

    result = step_until(sim, every=max(1, int(CHECK_TIME / sim.dt)), stop=settled,
                        max_time=max_time, progress=progress)
    vmax = fastest[0]
    if not result.converged:
        raise PackingError("packing.settle_time", max_time,
                           f"the poured grains still move at {vmax:.3g} m/s > packing.settle_speed "
                           f"= {speed:g} m/s; raise packing.settle_time or packing.settle_damping")
    return sim.elements.x.copy(), (f"settled in {sim.time:.4g} s ({sim.step_count} steps), max "
                                   f"speed {vmax:.2g} m/s")


__all__ = ["CHECK_TIME", "WallSpec", "pour"]

"""The packing a scenario's ``[packing]`` table asks for: lattice, random or poured grain centres.

The packings themselves are in :mod:`granfrag.geometry.packing` (the pouring in
:mod:`granfrag.protocols.pour`); this module reads the keys and reports a packing that cannot be
made as a :class:`~granfrag.geometry.packing.PackingError` naming the key to change.
"""
from __future__ import annotations

from ..geometry.packing import (POURED_FRACTION, Packing, PackingError, default_height,
                                lattice_packing, packing_fraction, random_packing)
from ..protocols.pour import WallSpec, pour
from . import records
from .schema import Scenario


def grain_centres(scn: Scenario, dry: bool = False, progress=None,
                  radius: float | None = None) -> Packing:
    """The packing a scenario asks for, of spheres of the grain radius or of ``radius`` [m] (the
    bed preparation packs the clusters' real extent).

    ``dry=True`` only checks that it can be made (for ``poured``: the loose column it is dropped
    from), without running the engine.  ``progress`` is handed to the settling of a poured
    packing (:func:`~granfrag.protocols.pour.pour`)."""
    p, g = scn.packing, scn.grains
    if radius is not None:
        g = g.model_copy(update={"radius": float(radius)})
    rc = scn.container.diameter / 2.0
    seed = scn.packing_seed
    if p.kind == "lattice":
        return lattice_packing(g.count, g.radius, rc, p.gap)
    if p.kind == "random":
        height = p.height or default_height(g.count, g.radius, rc, p.fraction)
        key = "packing.height" if p.height else "packing.fraction"
        try:
            return random_packing(g.count, g.radius, rc, height, p.gap, seed, key)
        except PackingError as exc:
            if key == "packing.fraction":
                raise PackingError(key, p.fraction, exc.rule) from None
            raise
    # poured: a loose column (its height is never the limit), then settle
    loose = loose_column(g.count, g.radius, rc, max(p.gap, 0.05 * g.radius), seed)
    if dry:
        return loose
    c = scn.container
    x, note = pour(loose.centres, g.radius, rc, material=records.material_record(scn),
                   contact=records.contact_law(scn), gravity=scn.run.gravity,
                   bottom=WallSpec(records.wall_material(scn, "bottom"), c.bottom.friction,
                                   c.bottom.restitution),
                   cylinder=WallSpec(records.wall_material(scn, "cylinder"), c.cylinder.friction,
                                     c.cylinder.restitution),
                   max_time=p.settle_time, damping=p.settle_damping, speed=p.settle_speed,
                   progress=progress)
    frac, top = packing_fraction(x, g.radius, rc)
    return Packing(x, g.radius, rc, "poured", int(seed), frac, top, note)


def loose_column(count: int, radius: float, cylinder_radius: float, gap: float,
                 seed: int) -> Packing:
    """The column a pour drops: random sequential addition at the fraction POURED_FRACTION (0.15).

    A denser column (0.25-0.3, tried for issue 31) falls a shorter way but packs looser, 0.485-0.51
    against 0.53 for the paper's bed: the impact of the falling column is what compacts the bed."""
    return random_packing(count, radius, cylinder_radius,
                          default_height(count, radius, cylinder_radius, POURED_FRACTION), gap,
                          seed, "packing.kind")

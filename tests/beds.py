"""Small breaking beds built with the low-level builder, shared by the physics tests."""
from __future__ import annotations

import numpy as np

import granfrag as gf
from granfrag.geometry import add_grains
from granfrag.geometry.packing import lattice_packing
from granfrag.geometry.statistics import grain_contacts


def breaking_bed(drive: str = "velocity", lanes: bool = True, grains: int = 8,
                 element_radius: float = 0.4e-3):
    """``grains`` grains of 57 elements (R = 2 mm, r = 0.4 mm) with weak bonds (F_t0 = 2 N) in
    ordered layers in a 13 mm steel cylinder, under a piston 2 mm above the highest grain centre:
    driven down at 5 m/s (``drive = "velocity"``) or by a load rising to 200 N over 0.1 ms
    (``"force"``).  ``max_overlap`` is 1 r: these beds check bookkeeping, not contact validity.
    ``lanes``: see ``SystemBuilder.build`` (8 grains are one lane item, 19 two and one of 3
    grains).  ``element_radius`` [m]: 0.25 mm gives grains of 257 elements (R/r = 8), with the
    strengths scaled as r^2 (per area) so that the bonds fail at the same strain."""
    s = (element_radius / 0.4e-3) ** 2
    law = gf.BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                     tensile_strength=2.0 * s, compressive_strength=6.0 * s, cohesion=3.0 * s)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81),
                         contact=gf.ContactLaw(restitution=0.5, friction=0.1))
    mat = b.add_material(gf.Material(1e9, 0.2, 2500.0))
    packing = lattice_packing(grains, 2e-3, 6.5e-3)
    add_grains(b, packing.centres, 2e-3, element_radius, mat, law, seed=7)
    steel = gf.Material(200e9, 0.3, 7800.0)
    b.add_plane((0, 0, 0), (0, 0, 1), steel)
    b.add_cylinder(6.5e-3, steel, friction=0.2)
    top = b.add_plane((0, 0, packing.centres[:, 2].max() + 2e-3), (0, 0, -1), steel)
    if drive == "velocity":
        b.set_piston(top, 0.01, [0.0], [5.0], mode="velocity")
    else:  # a load rising to 200 N over 0.1 ms
        b.set_piston(top, 0.01, [0.0, 1e-4], [0.0, 200.0], mode="force")
    return b.build(dt="auto", max_overlap=1.0, lanes=lanes)


def assert_every_grain_touches(scn, bed) -> None:
    """Every grain of the prepared ``bed`` of ``scn`` has an element touching another grain's
    element or a wall at t = 0 (docs/physics.md section 7, "a prepared bed is a bed"), by the
    contacts of the simulation built from it, and the bed's own statistics agree."""
    sim = gf.build_simulation(scn, bed=bed).simulation
    pairs, walls = grain_contacts(sim)
    touching = np.zeros(scn.grains.count, dtype=bool)
    touching[pairs.ravel()] = True
    assert np.all(touching | (walls != 0)), bed.statistics
    assert bed.statistics["loose_grains"] == 0

"""The energy balance closes on a breaking bed (docs/physics.md sections 5 and 7; issue 12 point 4).

    kinetic + elastic (bonds, contacts) + gravitational + piston + dissipated + released
        - work of the load - work of walls at a prescribed velocity = constant

(engine.energies).  Eight weak 57-element grains in a cylinder under gravity, crushed by a
piston, 5000 steps at dt = "auto", until hundreds of bonds have broken: the change of that total
stays within 1 % of the work done at every check (measured: below 0.3 % with the velocity drive,
below 0.5 % with the force drive).  Leaving out any term opens it by far more: the energy released
by the broken bonds is 17 % (velocity) and 21 % (force) of the work, the dissipation 25 % and 54 %.
"""
from __future__ import annotations

import numpy as np
import pytest

import granfrag as gf
from granfrag.geometry import add_grains
from granfrag.geometry.packing import lattice_packing


def _bed(drive):
    law = gf.BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                     tensile_strength=2.0, compressive_strength=6.0, cohesion=3.0)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81),
                         contact=gf.ContactLaw(restitution=0.5, friction=0.1))
    mat = b.add_material(gf.Material(1e9, 0.2, 2500.0))
    packing = lattice_packing(8, 2e-3, 6.5e-3)
    add_grains(b, packing.centres, 2e-3, 0.4e-3, mat, law, seed=7)
    steel = gf.Material(200e9, 0.3, 7800.0)
    b.add_plane((0, 0, 0), (0, 0, 1), steel)
    b.add_cylinder(6.5e-3, steel, friction=0.2)
    top = b.add_plane((0, 0, packing.centres[:, 2].max() + 2e-3), (0, 0, -1), steel)
    if drive == "velocity":
        b.set_piston(top, 0.01, [0.0], [5.0], mode="velocity")
    else:  # a load rising to 200 N over 0.1 ms
        b.set_piston(top, 0.01, [0.0, 1e-4], [0.0, 200.0], mode="force")
    return b.build(dt="auto", max_overlap=1.0)


@pytest.mark.parametrize("drive", ["velocity", "force"])
def test_energy_balance_closes_on_a_breaking_bed(drive):
    sim = _bed(drive)
    e0 = sim.energies()
    assert e0["work"] == 0.0
    worst = 0.0
    for _ in range(10):
        sim.step(500)
        e = sim.energies()
        assert e["work"] > 0.0
        worst = max(worst, abs(e["total"] - e0["total"]) / e["work"])
    assert sim.broken_bond_count > 300
    assert e["released"] > 0.1 * e["work"] and e["dissipated"] > 0.1 * e["work"]
    key = "wall_work" if drive == "velocity" else "load_work"
    assert e[key] == e["work"]
    assert worst < 0.01

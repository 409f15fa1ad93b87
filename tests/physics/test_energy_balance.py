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

import pytest

from beds import breaking_bed


def _bed(drive):
    return breaking_bed(drive)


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

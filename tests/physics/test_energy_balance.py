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


@pytest.mark.parametrize("drive", ["velocity", "force"])
def test_work_and_motion_energies_evaluated_independently(drive):
    """The work and the energies of motion of the balance above, evaluated by the test itself.

    Every step for 2000 steps the test reads the piston plate's velocity and position and the
    walls' forces, and integrates the work by the trapezoid rule over the steps: with the velocity
    drive the work the moving plate does on the elements, W = sum over steps of dt (F_k + F_k+1) / 2
    . v (v = 5 m/s down, F the plate's force on the elements); with the force drive the load's work
    on the plate, W = sum dt (L(t_k) u_k + L(t_k+1) u_k+1) / 2 with L(t) = 200 N t / 0.1 ms and u
    the plate's downward speed.  Both agree with the engine's work within 1e-4 (the engine
    integrates the work over each step by the same rule, so only round-off and the load's
    evaluation time differ: measured 0 and 1e-7).  The kinetic energy
    1/2 sum m |v|^2 + 1/5 sum m r^2 |w|^2 and the gravitational energy -sum m g . x, from the state,
    agree with the engine's terms to round-off."""
    sim = _bed(drive)
    top, dt = 2, sim.dt
    walls = sim.walls
    down = np.array([0.0, 0.0, -1.0])

    def power():
        if drive == "velocity":
            return float(sim.wall_forces()[top] @ walls.velocity[top])
        return 200.0 * min(sim.time / 1e-4, 1.0) * float(walls.velocity[top] @ down)

    work, previous = 0.0, power()
    for _ in range(2000):
        sim.step(1)
        now = power()
        work += 0.5 * dt * (previous + now)
        previous = now
    e = sim.energies()
    assert e["work"] > 0.0
    assert work == pytest.approx(e["work"], rel=1e-4)
    el = sim.elements
    kinetic = 0.5 * float(np.sum(el.mass * np.sum(el.v**2, axis=1)))
    spin = 0.5 * float(np.sum(0.4 * el.mass * el.radius**2 * np.sum(el.w**2, axis=1)))
    assert e["kinetic_translational"] == pytest.approx(kinetic, rel=1e-12)
    assert e["kinetic_rotational"] == pytest.approx(spin, rel=1e-12)
    assert e["gravitational"] == pytest.approx(float(np.sum(el.mass * 9.81 * el.x[:, 2])), rel=1e-12)

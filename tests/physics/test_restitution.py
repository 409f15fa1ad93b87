"""Coefficient of restitution of the Tsuji-damped Hertz contact (docs/physics.md sections 4 and 7).

With F_n = max(K delta^1.5 + alpha(e) sqrt(m* K) delta^0.25 d(delta)/dt, 0) the restitution
e = -v_n' / v_n depends on alpha only, not on the impact speed v_n, the masses or the stiffness
(Tsuji et al. 1992; the scaling argument is in granfrag.physics.restitution).  Measured here from
the normal velocities before and after one collision, sphere-sphere and sphere-plane, at two impact
speeds a factor 10 apart; each within 1 % of the target.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from reference import hertz_contact_time, reduced

GLASS = gf.Material(48e9, 0.20, 2800.0)
RADIUS = 0.005
STEPS_PER_CONTACT = 1000  # dt = (elastic Hertz contact time) / 1000


def _run_until_apart(sim, overlap, max_steps):
    touched = False
    while sim.step_count < max_steps:
        sim.step(10)
        touched = touched or overlap() > 0.0
        if touched and overlap() < 0.0:
            return
    raise AssertionError("the bodies did not separate")


@pytest.mark.parametrize("speed", [0.2, 2.0])
@pytest.mark.parametrize("target", [0.2, 0.5, 0.9])
def test_restitution_sphere_sphere(target, speed):
    """Two equal glass spheres (R 5 mm) meet head-on at relative speed v in {0.2, 2} m/s, no gravity,
    no friction: e = (v_1' - v_0') / (v_0 - v_1) along the line of centres within 0.2 % of the
    ContactLaw's e in {0.2, 0.5, 0.9} (docs/physics.md asks 1 %; the alpha(e) mapping is solved to
    far better and 1000 steps per contact integrate it to 5e-6, measured, so 0.2 % is what a wrong
    mapping or dashpot could hide behind); momentum is unchanged to round-off, and the kinetic energy
    lost, (1 - e^2) m* v^2 / 2, is booked as dissipated, within 1e-4 relative, and so is
    energies()["total"].  That bookkeeping takes the dashpot power at the overlap rate predicted
    at the time of the force (issue 12): measured 5e-5 at e = 0.2 and 2e-5 at e = 0.5, halving
    when dt halves (at the half-step velocity it was 1.8e-3 at e = 0.2)."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0),
                         contact=gf.ContactLaw(restitution=target, friction=0.0))
    m = b.add_material(GLASS)
    b.add_elements([[0.0, 0.0, 0.0], [2.0 * RADIUS, 0.0, 0.0]], radii=RADIUS, material=m,
                   velocities=[[0.5 * speed, 0.0, 0.0], [-0.5 * speed, 0.0, 0.0]])
    mass = GLASS.density * 4.0 / 3.0 * math.pi * RADIUS**3
    e_star = GLASS.young_modulus / (2.0 * (1.0 - GLASS.poisson_ratio**2))
    t_c = hertz_contact_time(reduced(mass, mass), speed, e_star, reduced(RADIUS, RADIUS))
    sim = b.build(dt=t_c / STEPS_PER_CONTACT)
    x, v = sim.elements.x, sim.elements.v
    e0 = sim.energies()["total"]
    _run_until_apart(sim, lambda: 2.0 * RADIUS - float(np.linalg.norm(x[1] - x[0])),
                     max_steps=2 * STEPS_PER_CONTACT)
    measured = (v[1, 0] - v[0, 0]) / speed
    assert measured == pytest.approx(target, rel=2e-3)
    assert sim.momentum == pytest.approx(np.zeros(3), abs=1e-15 * mass * speed)
    energies = sim.energies()
    assert energies["dissipated"] == pytest.approx(
        (1.0 - measured**2) * 0.25 * mass * speed**2, rel=1e-4)
    assert energies["total"] == pytest.approx(e0, rel=1e-4)


@pytest.mark.parametrize("speed", [0.2, 2.0])
@pytest.mark.parametrize("target", [0.2, 0.5, 0.9])
def test_restitution_sphere_plane(target, speed):
    """A glass sphere (R 5 mm) hits a rigid plane (restitution e set on the plane) at v in
    {0.2, 2} m/s, no gravity, no friction: e = v_z' / v within 0.2 % of e in {0.2, 0.5, 0.9}
    (measured: 4.2e-4 at e = 0.2, 1.5e-4 at 0.5, 2e-5 at 0.9, the same at both speeds)."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=gf.ContactLaw(restitution=1.0, friction=0.0))
    m = b.add_material(GLASS)
    b.add_elements([[0.0, 0.0, RADIUS]], radii=RADIUS, material=m, velocities=[[0.0, 0.0, -speed]])
    b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material=gf.Material(math.inf, 0.3),
                friction=0.0, restitution=target)
    mass = GLASS.density * 4.0 / 3.0 * math.pi * RADIUS**3
    e_star = GLASS.young_modulus / (1.0 - GLASS.poisson_ratio**2)
    sim = b.build(dt=hertz_contact_time(mass, speed, e_star, RADIUS) / STEPS_PER_CONTACT)
    x, v = sim.elements.x, sim.elements.v
    _run_until_apart(sim, lambda: RADIUS - float(x[0, 2]), max_steps=2 * STEPS_PER_CONTACT)
    assert v[0, 2] / speed == pytest.approx(target, rel=2e-3)


IRON = gf.Material(110e9, 0.26, 7200.0)  # cast iron


def _rebound_at_auto_step(target, phase, radius=2.5e-3, speed=3.9):
    """Rebound ratio v_z' / v of a cast-iron sphere on a rigid plane at dt = "auto", the first
    touch falling ``phase`` (0 <= phase < 1) of a step after a step; and the elastic Hertz contact
    time in steps."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=gf.ContactLaw(restitution=1.0, friction=0.0))
    m = b.add_material(IRON)
    b.add_elements([[0.0, 0.0, radius]], radii=radius, material=m, velocities=[[0.0, 0.0, -speed]])
    b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material=gf.Material(math.inf, 0.3),
                friction=0.0, restitution=target)
    sim = b.build(dt="auto")
    x, v = sim.elements.x, sim.elements.v
    x[0, 2] = radius + speed * sim.dt * (3.0 + phase)  # touches between steps 3 and 4
    mass = sim.elements.mass[0]
    t_c = hertz_contact_time(mass, speed, IRON.young_modulus / (1 - IRON.poisson_ratio**2), radius)
    touched = False
    while sim.step_count < 1000:
        sim.step(1)
        touched = touched or radius - x[0, 2] > 0.0
        if touched and radius - x[0, 2] < 0.0:
            return v[0, 2] / speed, t_c / sim.dt
    raise AssertionError("the sphere did not rebound")


@pytest.mark.parametrize("target", [0.1, 0.3, 0.9, 0.95])
def test_restitution_at_the_automatic_step_whatever_the_phase(target):
    """Issue 12 point 2: a 2.5 mm cast-iron sphere (E 110 GPa, nu 0.26, rho 7200) hits a rigid
    plane at 3.9 m/s at dt = "auto" (36 steps a contact); over 20 phases of the first touch within
    a step the rebound is within 1 % of e.  Before the predicted-velocity, impulse-form dashpot
    (physics.contact) the same runs gave -8.3 % to -1.8 % at e = 0.1 and -2.6 % to +0.1 % at
    e = 0.3; now -0.8 % to -0.2 % and -0.1 % to 0.0 % (within 0.03 % at e = 0.9 and 0.95)."""
    results = [_rebound_at_auto_step(target, phase) for phase in np.arange(20) / 20]
    measured = np.array([r[0] for r in results])
    steps = [r[1] for r in results]
    assert 30 <= steps[0] <= 45
    assert np.all(np.abs(measured / target - 1.0) < 0.01), measured / target - 1.0

"""Wall contact bookkeeping: the per-element contact bitmask, wall forces and their reset.

These guard every array the parallel gather writes (numba 0.68 can silently drop writes to 1-D
arrays unpacked from a tuple inside a prange loop, so the kernels take their arrays one by one).
"""
import numpy as np

import granfrag as gf


def _sphere_on_floor(height):
    b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81), contact=gf.ContactLaw(restitution=0.5))
    m = b.add_material(gf.Material(1e7, 0.3, 2500.0))
    b.add_elements([[0.0, 0.0, height]], radii=0.01, material=m)
    steel = gf.Material(200e9, 0.3, 7800.0)
    b.add_plane((0, 0, 0), (0, 0, 1), steel)
    b.add_plane((0, 0, 1.0), (0, 0, -1), steel)
    return b.build(dt="auto")


def test_touching_bit_and_force_of_a_sphere_pressed_on_the_floor():
    """A sphere 1 um into the floor: bit 0 set, bit 1 (the far ceiling) clear; the floor force is
    the Hertz force 4/3 E* sqrt(r) delta^1.5 to 1e-9 relative (at rest, no dashpot; delta = r - gap
    loses ~eps r / delta = 2e-12 to cancellation)."""
    delta = 1e-6
    sim = _sphere_on_floor(0.01 - delta)
    assert sim.walls.touching[0] == 1
    e_star = 1.0 / ((1 - 0.3**2) / 1e7 + (1 - 0.3**2) / 200e9)
    expected = 4.0 / 3.0 * e_star * np.sqrt(0.01) * delta**1.5
    np.testing.assert_allclose(sim.wall_forces()[0], [0.0, 0.0, expected], rtol=1e-9, atol=0)
    np.testing.assert_array_equal(sim.wall_forces()[1], 0.0)


def test_contact_bookkeeping_cleared_when_the_sphere_leaves():
    """A sphere launched off the floor: once apart the bit, the force and the tangential history
    are all zero again, and the energy it dissipated while in contact stays recorded (> 0)."""
    sim = _sphere_on_floor(0.01 - 1e-5)
    sim.elements.v[0] = [0.1, 0.0, 0.5]  # sliding off and up: friction-free wall, so no spin
    sim.step(2000)
    assert sim.elements.x[0, 2] > 0.0101
    assert sim.walls.touching[0] == 0
    np.testing.assert_array_equal(sim.walls.force, 0.0)
    np.testing.assert_array_equal(sim.walls.history, 0.0)
    assert sim.elements.dissipated[0] > 0.0


def test_a_contact_outside_the_marks_is_followed_until_it_opens():
    """A contact that began while its wall counted as moved (so the element is not marked within
    reach) is still evaluated while its bit is set: with the mark cleared by hand and the floor
    taken far away from the sphere (a plane moved away counts as unmoved), the next step finds the
    contact open and clears its bit, force and history."""
    sim = _sphere_on_floor(0.01 - 1e-6)
    sim.step(5)
    assert sim.walls.touching[0] == 1 and sim.walls.force[0, 0, 2] > 0.0
    sim.walls.near[0] = 0
    sim.walls.point[0, 2] = -1.0
    sim.step(1)
    assert sim.walls.touching[0] == 0
    np.testing.assert_array_equal(sim.walls.force, 0.0)
    np.testing.assert_array_equal(sim.walls.history, 0.0)

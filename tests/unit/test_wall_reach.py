"""The elements marked within reach of each wall, and the walls counted as moved.

A sphere of radius r at gap g from a cylinder's inner surface is marked for it when g <= skin,
from a plane when g <= 2 skin (or when it touches the wall), and the wall's geometry is
recorded; a wall whose normal or radius changes afterwards, a cylinder whose axis moves, a plane
that moves towards the elements by more than the skin, or a wall whose record is still NaN,
counts as moved.
"""
import numpy as np

from granfrag.engine.state import WALL_CYLINDER, WALL_PLANE
from granfrag.engine.wall_reach import mark_near_walls, moved_walls

R = 1e-3  # element radius [m]
SKIN = 2e-4  # [m]
GAPS = np.array([-1e-4, 0.0, 1e-4, 1.99e-4, 2.01e-4, 3.99e-4, 4.01e-4, 1e-2])  # [m]


def _walls():
    """A floor z = 0 (normal +z) and a cylinder of radius 10 mm about the z axis."""
    kind = np.array([WALL_PLANE, WALL_CYLINDER], dtype=np.int64)
    point = np.zeros((2, 3))
    normal = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    radius = np.array([0.0, 10e-3])
    return kind, point, normal, radius


def _mark(x, touching=None):
    n = len(x)
    near = np.zeros(n, dtype=np.int64)
    geometry = np.full((2, 8), np.nan)
    touching = np.zeros(n, dtype=np.int64) if touching is None else touching
    mark_near_walls(x, np.full(n, R), SKIN, *_walls(), touching, near, geometry)
    return near, geometry


def test_spheres_within_two_skins_of_a_plane_are_marked():
    """Spheres above the floor at the gaps GAPS, far from the cylinder: the first six (gap <=
    2 skin) carry bit 0, none bit 1."""
    x = np.column_stack([np.zeros(len(GAPS)), np.zeros(len(GAPS)), R + GAPS])
    near, _ = _mark(x)
    np.testing.assert_array_equal(near, [1, 1, 1, 1, 1, 1, 0, 0])


def test_spheres_within_the_skin_of_a_cylinder_are_marked():
    """Spheres at distance 10 mm - r - g from the axis, in several directions, high above the
    floor: the first four carry bit 1, none bit 0."""
    angles = np.linspace(0.0, 2.0 * np.pi, len(GAPS), endpoint=False)
    rho = 10e-3 - R - GAPS
    x = np.column_stack([rho * np.cos(angles), rho * np.sin(angles), np.full(len(GAPS), 0.05)])
    near, _ = _mark(x)
    np.testing.assert_array_equal(near, [2, 2, 2, 2, 0, 0, 0, 0])


def test_a_touching_element_is_marked_wherever_it_is():
    """The contact bits are kept: an element the last evaluation found touching is evaluated
    until the evaluation finds it apart."""
    x = np.array([[0.0, 0.0, 0.05]])
    near, _ = _mark(x, touching=np.array([3], dtype=np.int64))
    assert near[0] == 3


def test_walls_count_as_moved_until_marked_and_after_a_change_that_matters():
    kind, point, normal, radius = _walls()
    moved = lambda g: moved_walls(kind, point, normal, radius, g, SKIN)  # noqa: E731
    assert moved(np.full((2, 8), np.nan)) == 0b11
    _, geometry = _mark(np.array([[0.0, 0.0, 0.05]]))
    np.testing.assert_array_equal(geometry[1], [0, 0, 0, 0, 0, 1, 10e-3, WALL_CYLINDER])
    assert moved(geometry) == 0
    point[0] = [3e-3, -2e-3, 0.99 * SKIN]  # the floor slides along itself and rises by 0.99 skin
    assert moved(geometry) == 0
    point[0, 2] = 1.01 * SKIN  # ... by 1.01 skin: more than the 2-skin band allows
    assert moved(geometry) == 0b01
    point[0, 2] = -1.0  # far down, away from the elements
    assert moved(geometry) == 0
    point[0] = 0.0
    point[1, 0] = 1e-9  # the cylinder's axis shifts by 1 nm
    assert moved(geometry) == 0b10
    point[1, 0] = 0.0
    radius[1] = 9.9e-3  # the cylinder narrows
    assert moved(geometry) == 0b10
    radius[1] = 10e-3
    normal[0] = [0.0, 1e-3, 1.0] / np.sqrt(1.0 + 1e-6)  # the floor tilts
    assert moved(geometry) == 0b01

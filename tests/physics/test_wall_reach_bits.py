"""Evaluating a fixed wall only for the elements within its reach changes no contact.

The gather evaluates a wall only for the elements that were within its reach at the last
neighbour build (:mod:`granfrag.engine.wall_reach`): the floor, the cylinder, and the piston as
long as it has not moved down by more than the skin since.  Through the breaking bed's crush (grains pressed into the floor and the cylinder,
bonds failing, neighbour lists rebuilt) the run must agree to the last bit with one that
evaluates every wall for every element at every step."""
import numpy as np

from beds import breaking_bed
from granfrag.engine.wall_reach import moved_walls

STEPS = 7000


def _crush(every_wall_everywhere):
    sim = breaking_bed("velocity", grains=8)
    sim.serial_below = 0
    if every_wall_everywhere:  # no marks: every wall counts as moved at every evaluation
        sim._mark_near_walls = lambda: sim.walls.near_geometry.fill(np.nan)
        sim.walls.near_geometry.fill(np.nan)
    w = sim.walls
    contacts = np.zeros(w.count, dtype=np.int64)
    masked = np.zeros(w.count, dtype=np.int64)  # samples in which a wall was evaluated within reach
    for _ in range(STEPS // 100):
        sim.step(100)
        moved = moved_walls(w.kind, w.point, w.normal, w.radius, w.near_geometry, sim.skin)
        for wall in range(w.count):
            contacts[wall] += np.count_nonzero(w.touching & (1 << wall))
            masked[wall] += not moved & (1 << wall)
    return sim, contacts, masked


def test_walls_evaluated_within_reach_give_the_bits_of_every_wall_everywhere():
    marked, contacts, masked = _crush(False)
    everywhere, contacts_everywhere, _ = _crush(True)
    floor, cylinder, piston = 0, 1, 2
    n = marked.elements.count
    # the marks did leave elements out: most of the bed is out of each wall's reach, and the
    # moving piston was evaluated within reach most of the time
    for wall in (floor, cylinder, piston):
        assert np.count_nonzero(marked.walls.near & (1 << wall)) < 0.6 * n
    assert masked[floor] == masked[cylinder] == STEPS // 100
    assert masked[piston] > STEPS // 200
    assert marked.pairs.builds > 3  # and were made anew at every neighbour build
    assert min(contacts[floor], contacts[cylinder], contacts[piston]) > 0  # every wall was hit
    np.testing.assert_array_equal(contacts, contacts_everywhere)
    assert marked.broken_bond_count > 10
    assert marked.broken_bond_count == everywhere.broken_bond_count
    for name in ("x", "v", "w", "f", "t", "v_pred", "w_pred", "dissipated"):
        np.testing.assert_array_equal(getattr(marked.elements, name),
                                      getattr(everywhere.elements, name), err_msg=name)
    for name in ("force", "history", "touching", "work"):
        np.testing.assert_array_equal(getattr(marked.walls, name), getattr(everywhere.walls, name),
                                      err_msg=name)

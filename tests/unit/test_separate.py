"""Rigid clusters pushed apart (geometry/separate.py) and springs softened and restored
(geometry/settle.Softening): numbers from geometry, bits from the originals."""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest
from scenarios import TINY_BED

import granfrag as gf
from granfrag.geometry.separate import separate_clusters
from granfrag.geometry.settle import Softening
from granfrag.scenario import parse_scenario


TINY = TINY_BED + """
[piston]
mass = 0.01
table = [[0.0, 0.0], [2e-4, 200.0]]
[run]
duration = 2e-4
"""


def test_two_overlapping_elements_are_pushed_apart_symmetrically_to_contact():
    """Two single-element clusters 1.5 r apart (overlap 0.5 r) end 2 r apart, each moved 0.25 r
    along the line of centres; nothing touches the floor or the wall."""
    r = 1.0
    x = np.array([[0.0, 0.0, 5.0], [1.5, 0.0, 5.0]])
    moved, sep = separate_clusters(x, np.array([0, 1]), np.array([1, 1]), r, cylinder_radius=10.0,
                                   tolerance=1e-9)
    assert sep.converged and sep.max_overlap <= 1e-9
    assert np.linalg.norm(moved[1] - moved[0]) == pytest.approx(2.0 * r, rel=1e-8)
    assert moved[:, 0].tolist() == pytest.approx([-0.25, 1.75], abs=1e-8)
    assert np.allclose(moved[:, 1:], x[:, 1:], rtol=0.0, atol=1e-12)
    assert sep.mean_move == pytest.approx(0.25, rel=1e-7)


def test_a_cluster_moves_as_a_rigid_body_out_of_the_floor_and_the_wall():
    """A two-element cluster sunk 0.3 r into the floor and 0.2 r into the cylinder comes out by
    exactly that, keeping its shape."""
    r, rc = 1.0, 10.0
    x = np.array([[rc - r + 0.2, 0.0, 0.7], [rc - r + 0.2 - 2.0, 0.0, 0.7 + 1.0]])
    moved, sep = separate_clusters(x, np.array([0]), np.array([2]), r, rc, tolerance=1e-9)
    assert sep.converged
    assert moved[0, 2] == pytest.approx(r, abs=1e-8)
    assert math.hypot(*moved[0, :2]) == pytest.approx(rc - r, abs=1e-8)
    assert np.allclose(moved[1] - moved[0], x[1] - x[0], rtol=0.0, atol=1e-12)


def test_a_separation_cut_short_is_reported_not_converged():
    """Three nearly coincident elements of different clusters in a narrow tube, given only 50
    passes: the separation says it did not converge, and its max_overlap describes the returned
    positions."""
    r = 1.0
    x = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0 + 1e-3], [0.1, 0.0, 1.0]])
    moved, sep = separate_clusters(x, np.arange(3), np.ones(3, dtype=np.int64), r,
                                   cylinder_radius=1.5, max_iterations=50)
    assert not sep.converged and sep.max_overlap > 0.1
    d = np.linalg.norm(moved[:, None] - moved[None], axis=2)[np.triu_indices(3, 1)]
    floor = max(r - moved[:, 2].min(), 0.0)
    wall = max(np.hypot(moved[:, 0], moved[:, 1]).max() + r - 1.5, 0.0)
    assert sep.max_overlap == pytest.approx(max(2.0 * r - d.min(), floor, wall) / r, rel=1e-12)


def test_softening_scales_the_springs_and_restores_them_bit_for_bit():
    sim = gf.build_simulation(parse_scenario(tomllib.loads(TINY))).simulation
    before = (sim.contact_tables[0].copy(), sim.contact_tables[1].copy(), sim.walls.e_star.copy(),
              sim.bonds.constants.copy(), sim.gravity.copy(), sim.dt)
    soft = Softening(sim)
    soft.set(10.0, 3.0)
    assert sim.contact_tables[0] == pytest.approx(before[0] / 10.0)
    assert sim.walls.e_star == pytest.approx(before[2] / 10.0)
    assert sim.gravity == pytest.approx(3.0 * before[4])
    bond_factor = max(1.0, 10.0 * (sim.limits.rayleigh / sim.limits.bond) ** 2)
    assert sim.bonds.kn == pytest.approx(before[3][sim.bonds.kind, 0] / bond_factor)
    assert sim.dt == pytest.approx(0.25 * math.sqrt(10.0) * sim.limits.rayleigh, rel=1e-12)
    soft.restore()
    after = (sim.contact_tables[0], sim.contact_tables[1], sim.walls.e_star, sim.bonds.constants,
             sim.gravity, sim.dt)
    for old, new in zip(before, after):
        assert np.array_equal(old, new)


def test_held_bonds_do_not_break_and_get_their_exact_strengths_back():
    """Bonds held by BondHold survive a pull far beyond their strength; released, their strengths
    are the originals bit for bit, and the same pull breaks them."""
    from granfrag.geometry.settle import BondHold

    sim = gf.build_simulation(parse_scenario(tomllib.loads(TINY))).simulation
    before = sim.bonds.constants.copy()
    hold = BondHold(sim)
    first = sim.elements.grain == 0
    sim.elements.v[first, 0] = 50.0 * np.sign(sim.elements.x[first, 0] - sim.elements.x[first, 0].mean())
    sim.step(200)
    assert sim.broken_bond_count == 0
    hold.release()
    assert np.array_equal(sim.bonds.constants, before)
    sim.step(1)
    assert sim.broken_bond_count > 0

"""Rigid clusters pushed apart (geometry/separate.py): numbers from geometry.  (Springs softened
and restored, once here, are tests/unit/test_overrides.py.)"""
from __future__ import annotations

import math

import numpy as np
import pytest

from granfrag.geometry.separate import separate_clusters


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


def test_a_cluster_drops_onto_the_one_below_by_the_contact_formula():
    """A one-element cluster above another, 1.2 r off its axis, falls until the two touch:
    by p_z - q_z - sqrt(4 r^2 - h^2) = 10 - 1 - 1.6 = 7.4 r; one beside them (h = 5 r > 2 r)
    falls to the floor (z = r); the lowest is already on the floor and does not move."""
    from granfrag.geometry.separate import drop_clusters

    r = 1.0
    x = np.array([[0.0, 0.0, 1.0], [1.2, 0.0, 11.0], [5.0, 0.0, 6.0]])
    moved, drops = drop_clusters(x, np.arange(3), np.ones(3, dtype=np.int64), r)
    assert drops.tolist() == pytest.approx([0.0, 11.0 - 1.0 - 1.6, 5.0], abs=1e-12)
    assert np.linalg.norm(moved[1] - moved[0]) == pytest.approx(2.0 * r, abs=1e-12)
    assert moved[2, 2] == pytest.approx(r, abs=1e-12)

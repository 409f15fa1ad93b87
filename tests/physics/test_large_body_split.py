"""A bonded body too large for one thread is cut into slabs (issue 13, point 4): the work units of
each phase touch disjoint elements, and a breaking block gives the same bits with 1 and 2 threads
and the same motion as the uncut layout to rounding."""
import math

import numba
import numpy as np
import pytest

import granfrag as gf
from granfrag.engine import clusters
from granfrag.geometry.lattice import touching_pairs

R = 0.5e-3


def _fcc_block(cubes):
    idx = np.arange(2 * cubes + 1)
    i, j, k = (g.ravel() for g in np.meshgrid(idx, idx, idx, indexing="ij"))
    keep = (i + j + k) % 2 == 0
    return np.column_stack([i[keep], j[keep], k[keep]]) * 2 * R / math.sqrt(2)


def _block_sim(threads, block, steps=1500):
    """A 666-element fcc block with weak bonds, spinning and falling onto a floor, so that
    bonds break and broken bonds become contacts."""
    numba.set_num_threads(threads)
    old = clusters.BLOCK_ELEMENTS
    clusters.BLOCK_ELEMENTS = block
    try:
        x = _fcc_block(5) + np.array([0.0, 0.0, 2 * R])
        b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81),
                             contact=gf.ContactLaw(restitution=0.5, friction=0.3))
        mat = b.add_material(gf.Material(1e9, 0.2, 2500.0))
        centre = x.mean(axis=0)
        spin = np.cross([0.0, 300.0, 100.0], x - centre)  # rigid rotation, 300 rad/s
        b.add_elements(x, R, material=mat, velocities=spin + np.array([0.0, 0.0, -2.0]))
        law = gf.BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                         tensile_strength=0.3, compressive_strength=0.9, cohesion=0.45)
        b.add_bonds(touching_pairs(x, R), law)
        b.add_plane((0, 0, 0), (0, 0, 1), gf.Material(200e9, 0.3, 7800.0))
        sim = b.build(dt="auto", max_overlap=1.0)
        sim.serial_below = 0
        sim.run(steps=steps)
        return sim
    finally:
        clusters.BLOCK_ELEMENTS = old
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


@pytest.mark.parametrize("shuffled", [False, True])
def test_units_of_a_phase_touch_disjoint_elements(shuffled):
    """Row-by-row numbering gives slabs of consecutive indices; a shuffled numbering (bonds far
    apart in index order) gives breadth-first slabs.  Either way every element is owned by one
    slab and no two units of a phase touch the same element."""
    x = _fcc_block(5)
    pairs = touching_pairs(x, R)
    if shuffled:
        new = np.random.default_rng(3).permutation(len(x))
        pairs = np.sort(new[pairs], axis=1)
    i, j = pairs[:, 0], pairs[:, 1]
    order = clusters.bond_order(len(x), i, j, block=100)
    i, j = i[order], j[order]
    c = clusters.cluster_layout(len(x), i, j, block=100)
    assert c.count == 1 and len(c.phase_start) == 4          # one body, three phases
    units = len(c.element_start) - 1
    slabs = c.phase_start[1]
    assert slabs >= 4 and units - slabs == slabs - 1        # k slabs, k - 1 boundaries
    sizes = np.diff(c.element_start[:slabs + 1])
    assert sizes.min() >= 50 and sizes.sum() == len(x)       # at least block / 2 each
    if not shuffled:                                          # consecutive index ranges
        assert all(np.array_equal(np.sort(c.element_index[c.element_start[u]:c.element_start[u + 1]]),
                                  np.arange(100 * u, 100 * u + sizes[u])) for u in range(slabs))
    owned = np.concatenate([c.element_index[c.element_start[u]:c.element_start[u + 1]]
                            for u in range(slabs)])
    assert np.array_equal(np.sort(owned), np.arange(len(x)))  # every element owned once
    assert np.all(np.diff(c.element_start[slabs:]) == 0)      # boundary units own none
    assert c.bond_start[-1] == len(i)
    for p in range(3):
        seen = np.zeros(len(x), dtype=int)
        for u in range(c.phase_start[p], c.phase_start[p + 1]):
            touched = set(i[c.bond_start[u]:c.bond_start[u + 1]]) | set(
                j[c.bond_start[u]:c.bond_start[u + 1]])
            touched |= set(c.element_index[c.element_start[u]:c.element_start[u + 1]])
            seen[list(touched)] += 1
        assert seen.max() == 1, f"phase {p}: an element touched by two units"
    unsplit = clusters.cluster_layout(len(x), i[np.lexsort((j, i))], j[np.lexsort((j, i))])
    assert len(unsplit.phase_start) == 2 and len(unsplit.element_start) == 2


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_split_body_same_bits_with_one_and_two_threads():
    one = _block_sim(1, block=100)
    two = _block_sim(2, block=100)
    whole = _block_sim(2, block=10**9)
    assert len(one.clusters.phase_start) == 4 and len(whole.clusters.phase_start) == 2
    assert one.broken_bond_count > 20  # the block breaks
    assert one.broken_bond_count == two.broken_bond_count
    for a, b in ((one.elements.x, two.elements.x), (one.elements.w, two.elements.w),
                 (one.elements.v, two.elements.v), (one.bonds.shear, two.bonds.shear),
                 (one.elements.dissipated, two.elements.dissipated)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(one.bonds.intact, two.bonds.intact)
    # the cut changes only the order of each element's sum: the same motion to rounding
    # (compared before chaotic divergence could grow: the elements' paths differ by < 1e-9 m)
    assert np.abs(one.elements.x - whole.elements.x).max() < 1e-9

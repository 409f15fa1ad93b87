"""The Verlet-list build against a brute-force search, including rows longer than the first pass's
capacity (a large sphere among small ones) and bonded pairs left out."""
import numpy as np

from granfrag.engine.neighbours import ROW_CAPACITY, bond_partners, build_pair_list


def brute_force(x, radius, skin, bonded):
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    reach = radius[:, None] + radius[None] + skin
    i, j = np.nonzero(np.triu(d < reach, 1))
    keep = [(a, b) not in bonded for a, b in zip(i, j)]
    return set(zip(i[keep].tolist(), j[keep].tolist()))


def test_build_matches_brute_force_with_a_long_row_and_bonds():
    """Element 0 (radius 10 mm) has ~150 small neighbours within reach (> ROW_CAPACITY), and
    bonded pairs never appear: the list equals the brute-force set, rows sorted by (i, j)."""
    rng = np.random.default_rng(3)
    small = rng.uniform(-0.016, 0.016, size=(400, 3))
    x = np.vstack([[0.0, 0.0, 0.0], small])
    radius = np.r_[0.01, np.full(400, 0.001)]
    bond_i = np.arange(1, 41, dtype=np.int64)
    bond_j = bond_i + 1
    bonded = set(zip(bond_i.tolist(), bond_j.tolist()))
    lookup = bond_partners(len(radius), bond_i, bond_j)
    pairs = build_pair_list(x, radius, 0.0005, lookup)
    listed = set(zip(pairs.i.tolist(), pairs.j.tolist()))
    assert listed == brute_force(x, radius, 0.0005, bonded)
    assert np.count_nonzero(pairs.i == 0) > ROW_CAPACITY
    order = np.lexsort((pairs.j, pairs.i))
    np.testing.assert_array_equal(order, np.arange(pairs.count))
    np.testing.assert_array_equal(np.diff(pairs.row_start), np.bincount(pairs.i, minlength=len(x)))

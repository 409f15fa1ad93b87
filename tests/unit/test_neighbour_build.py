"""The Verlet-list build against a brute-force search, including rows longer than the first pass's
capacity (a large sphere among small ones) and bonded pairs left out."""
import numpy as np
import pytest

from granfrag.engine.neighbours import ROW_CAPACITY, bond_partners, build_pair_list


def brute_force(x, radius, skin, bonded, block=512):
    """Every pair i < j closer than r_i + r_j + skin, those in ``bonded`` left out (the distances
    in blocks of ``block`` rows, so that a few thousand elements fit in memory)."""
    found = set()
    for lo in range(0, len(x), block):
        d = np.linalg.norm(x[lo:lo + block, None] - x[None], axis=2)
        reach = radius[lo:lo + block, None] + radius[None] + skin
        i, j = np.nonzero(d < reach)
        i = i + lo
        found.update((a, b) for a, b in zip(i.tolist(), j.tolist()) if a < b)
    return found - bonded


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


def _random_bonds(rng, n, count):
    """``count`` random distinct pairs, each given in a random order (i < j or i > j)."""
    a = rng.integers(0, n, size=3 * count)
    b = rng.integers(0, n, size=3 * count)
    pairs = {(min(p, q), max(p, q)) for p, q in zip(a.tolist(), b.tolist()) if p != q}
    pairs = sorted(pairs)[:count]
    flip = rng.random(len(pairs)) < 0.5
    bi = np.array([q if f else p for (p, q), f in zip(pairs, flip)], dtype=np.int64)
    bj = np.array([p if f else q for (p, q), f in zip(pairs, flip)], dtype=np.int64)
    return bi, bj, set(pairs)


@pytest.mark.parametrize("shape", ["cloud", "line_x", "line_z", "plane_xy", "coincident"])
def test_forward_cell_search_matches_brute_force_on_degenerate_grids(shape):
    """The search visits each pair from the element first in cell order against its 13 forward
    cells; on grids of one cell across in one or two directions (a line, a plane), on elements
    sharing a position and on a dense cloud of unequal radii it finds exactly the brute-force set,
    bonded pairs (given in either order) left out."""
    rng = np.random.default_rng(7)
    n = 300
    x = rng.uniform(-0.005, 0.005, size=(n, 3))
    if shape == "line_x":
        x[:, 1:] = 0.0
    elif shape == "line_z":
        x[:, :2] = 1e-4 * rng.random((n, 2))
    elif shape == "plane_xy":
        x[:, 2] = 0.0
    elif shape == "coincident":
        x[n // 2:] = x[: n - n // 2]
    radius = rng.uniform(0.0002, 0.0008, size=n)
    bi, bj, bonded = _random_bonds(rng, n, 200)
    pairs = build_pair_list(x, radius, 0.0003, bond_partners(n, bi, bj))
    listed = set(zip(pairs.i.tolist(), pairs.j.tolist()))
    assert listed == brute_force(x, radius, 0.0003, bonded)
    assert len(listed) > 100
    order = np.lexsort((pairs.j, pairs.i))
    np.testing.assert_array_equal(order, np.arange(pairs.count))


def test_search_matches_brute_force_past_its_collection_buffer_and_across_tasks():
    """With a skin of ten radii, elements have more partners within reach in their forward cells
    than the search collects before checking bonds (``_NEAR``): they are tested again one by one.
    Over several tasks of ``_CHUNK`` elements the list is still the brute-force set, bonded
    pairs left out."""
    from granfrag.engine import neighbours

    rng = np.random.default_rng(11)
    n = 3 * neighbours._CHUNK + 17
    x = rng.uniform(-0.021, 0.021, size=(n, 3))
    radius = np.full(n, 0.001)
    skin = 0.01
    bi, bj, bonded = _random_bonds(rng, n, 2000)
    pairs = build_pair_list(x, radius, skin, bond_partners(n, bi, bj))
    listed = set(zip(pairs.i.tolist(), pairs.j.tolist()))
    within = brute_force(x, radius, skin, set())  # bonded pairs included
    assert listed == within - bonded
    assert len(bonded & within) > 100  # bonds within reach were left out
    # partners within reach that each element meets in its forward cells (bonded ones included):
    # those with a later position in cell order; some elements must exceed the buffer
    lo_corner, dims, size = neighbours._cell_grid(x, 2 * 0.001 + skin, max(8 * n, 64))
    _, members, _ = neighbours._bin(x, lo_corner, dims, size)
    position = np.empty(n, dtype=np.int64)
    position[members] = np.arange(n)
    a, b = np.array(sorted(within)).T
    first = np.where(position[a] < position[b], a, b)
    assert np.bincount(first, minlength=n).max() >= neighbours._NEAR

"""Fragment analysis: connected components over intact bonds, per-grain measures, sieve, t_n."""
import time

import numpy as np
import pytest

from granfrag.analysis.fragments import analyse_fragments
from granfrag.geometry.lattice import sphere_lattice, touching_pairs


def _components_reference(k, pairs):
    """Plain breadth-first search: the slow, obvious reference."""
    adj = [[] for _ in range(k)]
    for a, b in pairs:
        adj[a].append(b)
        adj[b].append(a)
    seen = [-1] * k
    sizes = []
    for s in range(k):
        if seen[s] >= 0:
            continue
        seen[s] = len(sizes)
        stack, size = [s], 0
        while stack:
            u = stack.pop()
            size += 1
            for w in adj[u]:
                if seen[w] < 0:
                    seen[w] = len(sizes)
                    stack.append(w)
        sizes.append(size)
    return sorted(sizes)


def test_hand_cut_chain_and_ring():
    """Chain 0-1-2-3-4 (grain 0) cut between 1 and 2: fragments {0,1}, {2,3,4}: largest 3/5.
    Ring 5..8 (grain 3) cut once: still 1 fragment; bond fraction 3/4.  Element 9 has no grain."""
    grain = np.array([0, 0, 0, 0, 0, 3, 3, 3, 3, -1])
    mass = np.ones(10)
    bi = np.array([0, 1, 2, 3, 5, 6, 7, 5])
    bj = np.array([1, 2, 3, 4, 6, 7, 8, 8])
    intact = np.array([1, 0, 1, 1, 1, 0, 1, 1], dtype=np.uint8)
    rep = analyse_fragments(grain, mass, bi, bj, intact)
    assert list(rep.grain_ids) == [0, 3]
    assert list(rep.fragment_count) == [2, 1]
    assert list(rep.detached) == [0, 0]
    assert np.allclose(rep.largest_fraction, [3 / 5, 1.0])
    assert np.allclose(rep.intact_fraction, [3 / 4, 3 / 4])
    assert list(rep.bond_count) == [4, 4] and list(rep.intact_bonds) == [3, 3]
    assert list(rep.fragment_elements) == [2, 3, 4]
    assert list(rep.element_fragment) == [0, 0, 1, 1, 1, 2, 2, 2, 2, -1]
    # cutting both bonds of element 2 detaches it: {0,1}, {2}, {3,4}
    rep = analyse_fragments(grain, mass, bi, bj, np.array([1, 0, 0, 1, 1, 1, 1, 1]))
    assert rep.fragment_count[0] == 3 and rep.detached[0] == 1
    assert np.allclose(rep.largest_fraction[0], 2 / 5)


def test_masses_weight_fragments():
    """Unequal masses: chain 0-1-2 with masses 1, 2, 5 cut between 1 and 2: largest = 5/8."""
    rep = analyse_fragments(np.zeros(3, int), np.array([1.0, 2.0, 5.0]), np.array([0, 1]),
                            np.array([1, 2]), np.array([1, 0]))
    assert rep.largest_fraction[0] == pytest.approx(5 / 8)
    assert np.allclose(rep.fragment_masses(), [3.0, 5.0])
    assert np.allclose(rep.fragment_masses(relative=True), [3 / 8, 5 / 8])


def test_cross_grain_bonds_ignored_and_bad_input():
    """A bond joining two grains does not merge them; mismatched arrays are refused."""
    rep = analyse_fragments(np.array([0, 1]), np.ones(2), np.array([0]), np.array([1]), np.array([1]))
    assert list(rep.fragment_count) == [1, 1] and list(rep.bond_count) == [0, 0]
    assert np.isnan(rep.intact_fraction).all()
    with pytest.raises(ValueError):
        analyse_fragments(np.zeros(3, int), np.ones(2), np.array([0]), np.array([1]), np.array([1]))
    with pytest.raises(ValueError):
        analyse_fragments(np.zeros(3, int), np.ones(3), np.array([0]), np.array([5]), np.array([1]))


def _paper_bed():
    """424 aligned hcp grains of 57 elements (228 bonds each) with four hand-cut patterns."""
    c = sphere_lattice(5.0, 1.0, "hcp")
    pairs = touching_pairs(c, 1.0)
    k, nb, g = len(c), len(pairs), 424
    grain = np.repeat(np.arange(g), k)
    mass = np.full(g * k, 2.0)
    allp = (pairs[None] + (k * np.arange(g))[:, None, None]).reshape(-1, 2)
    intact = np.ones(g * nb, dtype=np.uint8).reshape(g, nb)
    pattern = np.arange(g) % 4
    intact[pattern == 1] = 0                                    # every bond cut
    intact[np.ix_(pattern == 2, np.flatnonzero((pairs == 0).any(axis=1)))] = 0   # centre freed
    lower = c[:, 2] < -1e-9                                     # cut across the plane z = 0
    cross = lower[pairs[:, 0]] != lower[pairs[:, 1]]
    intact[np.ix_(pattern == 3, np.flatnonzero(cross))] = 0
    return c, pairs, grain, mass, allp, intact.reshape(-1), pattern, lower


def test_paper_bed_counts_and_timing():
    """24,168 elements, 96,672 bonds, 106 grains of each pattern.  Expected per pattern:
    intact: 1 fragment; all cut: 57 fragments, 57 detached; centre freed (its 12 bonds cut):
    2 fragments, 1 detached, largest 56/57; cut across z = 0: 2 fragments (sizes from the BFS
    reference), 0 detached.  Timing printed, not asserted."""
    c, pairs, grain, mass, allp, intact, pattern, lower = _paper_bed()
    analyse_fragments(grain[:57], mass[:57], allp[:228, 0], allp[:228, 1], intact[:228])  # compile
    t0 = time.perf_counter()
    rep = analyse_fragments(grain, mass, allp[:, 0], allp[:, 1], intact, time=1e-3)
    elapsed = time.perf_counter() - t0
    print(f"\nanalyse_fragments on {len(grain)} elements / {len(allp)} bonds: {elapsed * 1e3:.1f} ms")
    assert len(grain) == 24168 and len(allp) == 96672
    n_low = int(lower.sum())
    sizes3 = _components_reference(57, pairs[~((lower[pairs[:, 0]]) != lower[pairs[:, 1]])])
    assert sizes3 == sorted([n_low, 57 - n_low])
    sizes2 = _components_reference(57, pairs[~(pairs == 0).any(axis=1)])
    assert sizes2 == [1, 56]
    expect_frag = np.choose(pattern, [1, 57, 2, 2])
    expect_det = np.choose(pattern, [0, 57, 1, 0])
    expect_large = np.choose(pattern, [1.0, 1 / 57, 56 / 57, max(n_low, 57 - n_low) / 57])
    expect_bonds = np.choose(pattern, [228, 0, 216, 228 - int(((lower[pairs[:, 0]]) != lower[pairs[:, 1]]).sum())])
    assert np.array_equal(rep.fragment_count, expect_frag)
    assert np.array_equal(rep.detached, expect_det)
    assert np.allclose(rep.largest_fraction, expect_large)
    assert np.array_equal(rep.intact_bonds, expect_bonds)
    assert rep.broken_grains == 212
    assert rep.fragment_count.sum() == 106 * (1 + 57 + 2 + 2)
    assert rep.time == 1e-3


def test_sieve_curve_and_tn():
    """Sizes s = (k/57)^(1/3).  t_n counts the mass in fragments with s <= 1/n:
    t2 (s <= 0.5: k <= 7) and t3 (s <= 1/3: k <= 2) resolvable; t4 and t10 are None since one
    element is already s = 0.260 > 1/4."""
    c, pairs, grain, mass, allp, intact, pattern, lower = _paper_bed()
    rep = analyse_fragments(grain, mass, allp[:, 0], allp[:, 1], intact)
    n_low = int(lower.sum())
    small = min(n_low, 57 - n_low)
    total = 424 * 57.0
    fine2 = 106 * 57 + 106 * 1 + (106 * small if small <= 7 else 0)
    fine3 = 106 * 57 + 106 * 1 + (106 * small if small <= 2 else 0)
    assert rep.t_n(2) == pytest.approx(fine2 / total, rel=1e-12)
    assert rep.t_n(3) == pytest.approx(fine3 / total, rel=1e-12)
    assert rep.t_n(4) is None and rep.t_n(10) is None
    assert rep.smallest_resolvable_size() == pytest.approx(57 ** (-1 / 3))
    s, passing = rep.sieve_curve()
    assert s[0] == pytest.approx(57 ** (-1 / 3)) and passing[-1] == pytest.approx(1.0)
    assert np.all(np.diff(s) > 0) and np.all(np.diff(passing) > 0)
    assert passing[0] == pytest.approx((106 * 57 + 106) / total)
    # in metres: a 10 mm grain's single element is 10 mm x 0.260
    s_m, _ = rep.sieve_curve(grain_diameter=0.01)
    assert s_m[0] == pytest.approx(0.01 * 57 ** (-1 / 3))
    assert rep.summary()["t3"] == rep.t_n(3)


def test_intact_grain_is_one_fragment_for_every_lattice():
    """A whole grain of each lattice at R/r = 5 is one connected fragment (BFS agrees)."""
    for kind in ("hcp", "fcc", "cubic"):
        c = sphere_lattice(5.0, 1.0, kind)
        p = touching_pairs(c, 1.0)
        rep = analyse_fragments(np.zeros(len(c), int), np.ones(len(c)), p[:, 0], p[:, 1],
                                np.ones(len(p)))
        assert rep.fragment_count[0] == 1 == len(_components_reference(len(c), p))

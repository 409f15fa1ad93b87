"""Which bonded clusters the bond pass takes as one work item of vector lanes (engine/clusters.py).

Clusters here are chains of elements: ``chains`` copies of a chain of ``length`` elements with
bonds (0, 1), (1, 2), ... chain after chain.  Eight consecutive copies of one template (same
element count, contiguous elements, the same local bonds in the same order, one undamped bond
kind) form a lane item, provided their bonds are stored interleaved as lane_storage_order puts
them, and so do the 2 to 7 copies of a run that are left over; anything else stays one cluster
per item."""
import numpy as np
import pytest

from granfrag.engine import clusters
from granfrag.engine.clusters import (LANES, bond_order, cluster_layout, lane_storage_order,
                                      spread_order)


def _chains(chains, length=3):
    i = np.concatenate([c * length + np.arange(length - 1) for c in range(chains)])
    return chains * length, i, i + 1


def _layout(n, i, j, kind=None, lane_kind=(True,), interleave=True, **kw):
    """cluster_layout of bonds stored in (cluster, i, j) order, interleaved for lanes first."""
    kind = np.zeros(len(i), dtype=np.int64) if kind is None else kind
    lane_kind = np.array(lane_kind)
    order = lane_storage_order(n, i, j, kind, lane_kind) if interleave else np.arange(len(i))
    return cluster_layout(n, i[order], j[order], bond_kind=kind[order], lane_kind=lane_kind, **kw)


def test_eight_copies_make_one_lane_item_and_the_rest_one_partial_item():
    c = _layout(*_chains(2 * LANES + 3))
    assert c.lane_items == 3 and c.lane_clusters == 19
    assert list(c.item_start) == [0, 8, 16, 19]


def test_fewer_than_eight_copies_make_one_partial_item_and_one_copy_none():
    c = _layout(*_chains(LANES - 1))
    assert c.lane_items == 1 and c.lane_clusters == LANES - 1
    assert list(c.item_start) == [0, LANES - 1]
    one = _layout(*_chains(1))
    assert one.lane_items == 0 and list(one.item_start) == [0, 1]


def test_bonds_stored_before_partial_items_keep_their_full_items():
    """A checkpoint of 0012380 stored the 3 chains after two items of 8 in cluster order: its
    layout keeps the two full items and takes the three as single items, merged into one unit
    (of 9 elements: 17 units in all)."""
    n, i, j = _chains(2 * LANES + 3)
    kind, lane_kind = np.zeros(len(i), dtype=np.int64), np.array([True])
    layout = clusters._layout(n, i, j, None, kind, lane_kind, LANES, partial=False)
    old = clusters._lane_storage(layout[3], layout[5], len(i))
    assert list(layout[5]) == [0, 8, 16, 17, 18, 19]
    c = cluster_layout(n, i[old], j[old], bond_kind=kind, lane_kind=lane_kind)
    assert list(c.item_start) == [0, 8, 16, 17] and c.lane_items == 2
    assert len(c.element_start) == 17 + 1 and c.element_start[-2] == 16 * 3
    unmerged = cluster_layout(n, i[old], j[old], bond_kind=kind, lane_kind=lane_kind, merge=1)
    assert list(unmerged.item_start) == [0, 8, 16, 17, 18, 19]


def test_a_copy_with_other_bonds_breaks_the_run():
    n, i, j = _chains(LANES + 1)
    j = j.copy()
    i = i.copy()
    # the third chain's first bond (bond 4: two bonds a chain) joins its ends instead: (6, 8)
    i[4], j[4] = 6, 8
    order = bond_order(n, i, j)
    c = _layout(n, i[order], j[order])
    assert c.count == LANES + 1  # still nine chains, the third with other bonds
    # chains 0-1, then chain 2 (different) alone, then chains 3-8: six copies
    assert c.lane_items == 2
    assert list(c.item_start) == [0, 2, 3, 9]


def test_a_different_template_after_eight_copies():
    n1, i1, j1 = _chains(LANES, length=3)
    n2, i2, j2 = _chains(LANES, length=4)
    c = _layout(n1 + n2, np.concatenate([i1, i2 + n1]), np.concatenate([j1, j2 + n1]))
    assert c.lane_items == 2  # each template's eight copies in lanes of their own
    assert list(c.item_start) == [0, 8, 16]


def test_damped_or_mixed_kinds_stay_scalar():
    n, i, j = _chains(LANES)
    assert _layout(n, i, j, lane_kind=(False,)).lane_items == 0  # dashpots: no lanes
    kind = np.zeros(len(i), dtype=np.int64)
    kind[5] = 1  # the third copy's second bond of another kind: 2 copies, it, 5 copies
    mixed = _layout(n, i, j, kind=kind, lane_kind=(True, True))
    assert list(mixed.item_start) == [0, 2, 3, 8]


def test_elements_not_contiguous_stay_scalar():
    # the chains' elements interleaved: chain c holds elements c, c + 8, c + 16
    i = np.concatenate([[c, c + LANES] for c in range(LANES)])
    j = i + LANES
    order = bond_order(3 * LANES, i, j)
    c = _layout(3 * LANES, i[order], j[order])
    assert c.lane_items == 0


def test_lanes_must_be_one_or_the_kernel_width():
    n, i, j = _chains(LANES)
    assert _layout(n, i, j, interleave=False, lanes=1).lane_items == 0
    with pytest.raises(ValueError, match="work unit"):  # stored for lanes: no scalar layout
        _layout(n, i, j, lanes=1)
    with pytest.raises(ValueError, match="lanes = 4"):
        _layout(n, i, j, lanes=4)


def test_interleaved_storage_puts_bond_k_of_every_copy_side_by_side():
    n, i, j = _chains(LANES + 1)  # 8 copies in lanes, the ninth in cluster order after them
    order = lane_storage_order(n, i, j, np.zeros(len(i), dtype=np.int64), np.array([True]))
    # chain c's bond k is unit-order bond 2 c + k; stored at 8 k + c, the ninth chain's at 16, 17
    assert list(order) == [0, 2, 4, 6, 8, 10, 12, 14, 1, 3, 5, 7, 9, 11, 13, 15, 16, 17]


def test_bonds_stored_by_cluster_run_without_lanes_and_others_are_refused():
    n, i, j = _chains(LANES)
    assert _layout(n, i, j, interleave=False).lane_items == 0  # e.g. an older checkpoint
    swap = np.arange(len(i))
    swap[[0, 3]] = swap[[3, 0]]  # neither order
    with pytest.raises(ValueError, match="stored by work unit"):
        cluster_layout(n, i[swap], j[swap], bond_kind=np.zeros(len(i), dtype=np.int64),
                       lane_kind=np.array([True]))


def test_lane_items_spread_evenly_through_the_parallel_loop():
    # 6 lane items and 5 single clusters (free elements after them): a thread taking the first
    # half of the loop must not get all six lane items
    n, i, j = _chains(6 * LANES)
    c = _layout(n + 5, i, j, merge=1)  # the five free elements five items, not merged
    heavy = np.diff(c.item_start)[c.item_order] > 1
    assert list(heavy.astype(int)) == [1, 0, 1, 0, 1, 0, 1, 0, 1, 0, 1]
    assert sorted(c.item_order) == list(range(11))  # a permutation: every item once
    assert list(spread_order(np.array([True, True, False]))) == [0, 2, 1]
    assert list(spread_order(np.zeros(3, dtype=bool))) == [0, 1, 2]


def test_a_layout_from_before_lanes_takes_every_unit_as_an_item():
    # a checkpoint written before lanes existed holds Clusters without item fields
    c = _layout(*_chains(LANES), interleave=False, merge=1)
    old = type(c)(c.label, c.element_start, c.element_index, c.bond_start, c.phase_start)
    assert list(old.item_start) == list(range(LANES + 1))
    assert list(old.item_order) == list(range(LANES))
    args = old.kernel_args()
    assert len(args) == 7 and args[-1] == LANES  # the kernel's run-time lane count last


def test_single_units_merge_into_units_of_at_most_the_limit():
    """Runs of one-unit items (here chains stored without lanes, and free elements) merge into
    units of up to ``merge`` elements, one item each; a lane item splits the runs and keeps its
    units; each merged unit owns exactly the elements, and the bonds, of the units it joins."""
    n, i, j = _chains(LANES + 4)  # 8 chains in lanes, 4 after them in lanes too (partial item)
    c = _layout(n + 7, i, j, merge=3 * 3 + 2)  # + 7 free elements after them
    plain = _layout(n + 7, i, j, merge=1)
    assert list(np.diff(plain.item_start)) == [8, 4] + [1] * 7
    # the free elements: runs of 11 elements at most -> 7 of them as one unit
    assert list(np.diff(c.item_start)) == [8, 4, 1]
    assert np.diff(c.element_start)[-1] == 7
    scalar = _layout(n, i, j, interleave=False, merge=7)  # 12 chains of 3 elements, no lanes
    assert list(np.diff(scalar.element_start)) == [6] * 6  # two chains a unit
    assert list(np.diff(scalar.bond_start)) == [4] * 6
    assert list(scalar.item_start) == list(range(7))
    for u in range(6):  # unit u: chains 2u and 2u + 1, their elements and their bonds in order
        owned = scalar.element_index[scalar.element_start[u]:scalar.element_start[u + 1]]
        assert list(owned) == list(range(6 * u, 6 * u + 6))
    big = _layout(n, i, j, interleave=False, merge=2)  # a unit larger than the limit stays alone
    assert len(big.element_start) - 1 == LANES + 4

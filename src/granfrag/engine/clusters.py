"""Bonded clusters: the connected components of the bond graph, each owned by one thread.

Every bond joins two elements of the same cluster, so a thread that owns a cluster can add its
bond forces straight into its elements' force and torque rows: no write races, no per-bond force
buffers to gather, and a fixed summation order (bond order) whatever the thread count.  Free
elements are clusters of one.

A cluster of more than :data:`BLOCK_ELEMENTS` elements (one large grain, a rock block) would keep
one thread busy while the others wait, so it is cut into slabs of at least that many elements,
such that every bond lies inside one slab or joins slab k to slab k + 1.  Where the cluster's
bonds join elements less than a slab apart in its index order (a lattice filled row by row), the
slabs are runs of consecutive indices, which keeps the memory access of the uncut cluster;
otherwise they are runs of consecutive levels of a breadth-first search from its first element
(a bond joins elements of the same or of adjacent levels).  The bond pass then runs in up to three
phases, each parallel over its work units, which own disjoint elements:

0. every unsplit cluster and every slab: zero its elements' rows, add its inner bonds;
1. the bonds between slabs k and k + 1 for even k (each such boundary touches only its two slabs);
2. the same for odd k.

The units, and so every element's summation order, depend on the bond graph only, never on the
thread count: the same bits with any number of threads.

Lanes.  Where :data:`LANES` consecutive clusters of phase 0 are copies of one template (the same
number of elements, stored contiguously, and the same bonds in the same local order and of one
undamped kind, as every grain of a bed built by ``geometry.grains.add_grains``), the bond pass
takes them as one work item and computes bond k of all of them at once, one cluster per lane of
the CPU's vector registers (``bond_pass.bond_forces``); the builder stores their bonds template bond
by template bond, the copies side by side (:func:`lane_storage_order`).  Each element still sums
its bonds in its cluster's (i, j) order, so the items, like the units, change no bit of the
forces or the motion.  The 2 to LANES - 1 copies left at the end of a template's run (a bed of
30 grains: 3 items of 8 and 6 grains over) are an item too, its spare lanes computing its first
copy again and never written back: before issue 33 they took the scalar pass, at 1.9-2.5 times the
cost a bond (docs/speed.md, "Fine grains").  Which clusters are lane items is decided when the
simulation is built
(undamped bond kinds only): dashpots set in ``Bonds.constants`` afterwards would be ignored
there.  The other items of phase 0, free elements and clusters outside the lanes, are merged,
run by run, into units of up to a few hundred elements (:mod:`.work_items`): the same sums,
in fewer calls of the bond pass's kernels.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .work_items import MERGE_ELEMENTS, lane_items, merge_single_units, spread_order

#: Clusters with more elements than this are cut into slabs of at least this many elements.
BLOCK_ELEMENTS = 8192
#: Copies of one template that the bond pass computes side by side (one per vector lane); the
#: lane kernels of :mod:`.bond_lanes` are written for this width.
LANES = 8
#: Largest template taken in lanes (its lane buffers hold 16 doubles a lane and element, 1 MiB
#: at 1,024).  256 until issue 33, which left grains of R/r = 8 (257 hcp elements) and finer to
#: the scalar pass at a third of the element-steps per second; taken in lanes, R/r = 8 to 12
#: (257 to 955 elements) run at the bond-steps per second of 57-element grains
#: (benchmarks/bench_fine_grains.py, docs/speed.md "Fine grains").
LANE_ELEMENTS = 1024


@njit(cache=True)
def connected_components(n, a, b):
    """Component label of each of ``n`` nodes joined by the edges (a[k], b[k]).

    Labels are 0, 1, ... in the order of each component's smallest node (deterministic).
    Union-find with path halving (Tarjan 1975)."""
    parent = np.arange(n)
    for k in range(a.shape[0]):
        x = a[k]
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        y = b[k]
        while parent[y] != y:
            parent[y] = parent[parent[y]]
            y = parent[y]
        if x < y:
            parent[y] = x
        elif y < x:
            parent[x] = y
    label = np.empty(n, dtype=np.int64)
    count = 0
    for k in range(n):  # parent[k] <= k, so roots are met before their members
        root = k
        while parent[root] != root:
            root = parent[root]
        if root == k:
            label[k] = count
            count += 1
        else:
            label[k] = label[root]
    return label


@njit(cache=True)
def _slabs(n, label, bond_i, bond_j, big, block):
    """Slab of each element (-1 outside the clusters flagged in ``big``), at least ``block``
    elements each (a short last one joins the one before): runs of consecutive indices where no
    bond of the cluster spans ``block`` or more of its elements in index order, else runs of
    consecutive breadth-first levels from the cluster's smallest element."""
    slab = np.full(n, -1, dtype=np.int64)
    clusters = big.shape[0]
    rank = np.zeros(n, dtype=np.int64)
    size = np.zeros(clusters, dtype=np.int64)
    for k in range(n):
        if big[label[k]]:
            rank[k] = size[label[k]]
            size[label[k]] += 1
    band = np.zeros(clusters, dtype=np.int64)
    for b in range(bond_i.shape[0]):
        c = label[bond_i[b]]
        if big[c]:
            band[c] = max(band[c], abs(rank[bond_i[b]] - rank[bond_j[b]]))
    by_index = big & (band < block)
    for k in range(n):
        c = label[k]
        if by_index[c]:
            last = size[c] // block - 1 if size[c] % block < block // 2 else size[c] // block
            slab[k] = min(rank[k] // block, max(last, 0))
    degree = np.zeros(n + 1, dtype=np.int64)
    for b in range(bond_i.shape[0]):
        if big[label[bond_i[b]]]:
            degree[bond_i[b] + 1] += 1
            degree[bond_j[b] + 1] += 1
    start = np.cumsum(degree)
    fill = start[:-1].copy()
    adjacent = np.empty(start[-1], dtype=np.int64)
    for b in range(bond_i.shape[0]):
        if big[label[bond_i[b]]]:
            adjacent[fill[bond_i[b]]] = bond_j[b]
            fill[bond_i[b]] += 1
            adjacent[fill[bond_j[b]]] = bond_i[b]
            fill[bond_j[b]] += 1
    level = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    for root in range(n):
        if not big[label[root]] or by_index[label[root]] or level[root] >= 0:
            continue
        head, tail = 0, 1  # breadth-first search of root's cluster, in index order
        queue[0] = root
        level[root] = 0
        while head < tail:
            k = queue[head]
            head += 1
            for q in range(start[k], start[k + 1]):
                m = adjacent[q]
                if level[m] < 0:
                    level[m] = level[k] + 1
                    queue[tail] = m
                    tail += 1
        current, size, first = 0, 0, 0  # the queue holds the cluster level by level
        for q in range(tail):
            k = queue[q]
            if size >= block and level[k] != level[queue[q - 1]]:
                current += 1
                size = 0
                first = q
            slab[k] = current
            size += 1
        if current > 0 and size < block // 2:
            for q in range(first, tail):
                slab[queue[q]] = current - 1
    return slab


@dataclass(frozen=True)
class Clusters:
    """CSR layout of the work units of the bond pass (see the module docstring).

    Attributes
    ----------
    label : (n,) int64
        Cluster of each element.
    element_start, element_index : int64
        Elements owned by unit u are ``element_index[element_start[u]:element_start[u + 1]]``
        (none for the units of phases 1 and 2).
    bond_start : int64
        Bonds of unit u are ``bond_start[u]:bond_start[u + 1]`` (bonds are stored by unit), except
        in a lane item: its LANES units span ``bond_start[u0]:bond_start[u0 + LANES]`` together,
        template bond k of lane g at ``bond_start[u0] + k LANES + g``.
    phase_start : int64
        Units of phase p are ``phase_start[p]:phase_start[p + 1]`` (one phase when no cluster is
        split).
    item_start : int64
        The work items of phase 0: item q is units ``item_start[q]:item_start[q + 1]``, either one
        unit or 2 to :data:`LANES` copies of one template (see the module docstring); None (as in a
        checkpoint written before lanes existed) makes every unit its own item.
    item_order : int64
        The order in which the bond pass's parallel loop takes the items: the lane items spread
        evenly among the others (made for an even split of consecutive items among the threads;
        since the threads take the items as they come free, engine/work_queue.py, it changes
        only the order).
    """

    label: np.ndarray
    element_start: np.ndarray
    element_index: np.ndarray
    bond_start: np.ndarray
    phase_start: np.ndarray
    item_start: np.ndarray | None = None
    item_order: np.ndarray | None = None

    def __post_init__(self) -> None:
        # a layout without items (a checkpoint written before lanes existed, whose bonds are
        # stored by work unit) takes every unit of phase 0 as its own item
        if self.item_start is None:
            n0 = int(self.phase_start[1] - self.phase_start[0]) if len(self.phase_start) > 1 else 0
            object.__setattr__(self, "item_start", np.arange(n0 + 1, dtype=np.int64))
        if self.item_order is None:
            object.__setattr__(self, "item_order",
                               np.arange(len(self.item_start) - 1, dtype=np.int64))

    @property
    def count(self) -> int:
        """Bonded clusters (free elements count as clusters of one)."""
        return int(self.label.max()) + 1 if len(self.label) else 0

    @property
    def lane_items(self) -> int:
        """Work items computed in lanes (of LANES copies, or fewer at the end of a run)."""
        return int(np.count_nonzero(np.diff(self.item_start) > 1))

    @property
    def lane_clusters(self) -> int:
        """Clusters computed in lanes."""
        sizes = np.diff(self.item_start)
        return int(sizes[sizes > 1].sum())

    def kernel_args(self):
        """The layout as :func:`.bond_pass.bond_forces` takes it, :data:`LANES` last (the kernel
        takes the lane count at run time: see ``bond_lanes.add_element_lanes``)."""
        return (self.element_start, self.element_index, self.bond_start, self.phase_start,
                self.item_start, self.item_order, LANES)


def _units(n: int, bond_i: np.ndarray, bond_j: np.ndarray, block: int):
    """(cluster label, unit of each element, unit of each bond, units per phase)."""
    bond_i = np.asarray(bond_i, dtype=np.int64)
    bond_j = np.asarray(bond_j, dtype=np.int64)
    label = connected_components(n, bond_i, bond_j)
    count = int(label.max()) + 1 if n else 0
    big = np.bincount(label, minlength=count) > block
    if not big.any():
        return label, label, label[bond_i], [count]
    slab = _slabs(n, label, bond_i, bond_j, big, block)
    # phase 0: clusters in order, a split cluster as its slabs in order
    key = np.where(slab >= 0, slab, 0)
    pairs = label.astype(np.int64) * (n + 1) + key
    owners, element_unit = np.unique(pairs, return_inverse=True)
    element_unit = element_unit.reshape(-1)
    si, sj = slab[bond_i], slab[bond_j]
    if np.any(np.abs(si - sj) > 1):  # cannot happen for breadth-first levels
        raise AssertionError("a bond spans more than two slabs")
    low = np.minimum(element_unit[bond_i], element_unit[bond_j])
    cross = si != sj
    bond_unit = element_unit[bond_i].copy()
    n0 = len(owners)
    per_phase = [n0]
    for parity in (0, 1):
        sel = cross & (np.minimum(si, sj) % 2 == parity)
        boundaries, which = np.unique(low[sel], return_inverse=True)
        bond_unit[sel] = n0 + sum(per_phase[1:]) + which.reshape(-1)
        per_phase.append(len(boundaries))
    return label, element_unit, bond_unit, [p for p in per_phase if p] or [0]


def bond_order(n: int, bond_i: np.ndarray, bond_j: np.ndarray,
               block: int | None = None) -> np.ndarray:
    """Permutation that stores bonds by (work unit, i, j): by (cluster, i, j) when no cluster has
    more than ``block`` (default :data:`BLOCK_ELEMENTS`) elements."""
    _, _, bond_unit, _ = _units(n, bond_i, bond_j, BLOCK_ELEMENTS if block is None else block)
    return np.lexsort((bond_j, bond_i, bond_unit))


def _layout(n, bond_i, bond_j, block, bond_kind, lane_kind, lanes, partial=True):
    """(label, element_start, element_index, bond_start, phase_start, lane item candidates,
    unit order of the stored bonds): the layout of :func:`cluster_layout` on the bonds taken in
    (work unit, i, j) order, whatever order they are stored in; ``partial``: with the items of
    fewer than LANES copies (:func:`.work_items.lane_items`)."""
    if lanes not in (1, LANES):
        raise ValueError(f"lanes = {lanes!r}: must be 1 (no lanes) or {LANES}")
    bond_i = np.asarray(bond_i, dtype=np.int64)
    bond_j = np.asarray(bond_j, dtype=np.int64)
    label, element_unit, bond_unit, per_phase = _units(
        n, bond_i, bond_j, BLOCK_ELEMENTS if block is None else block)
    view = np.lexsort((bond_j, bond_i, bond_unit))  # stored index of each bond in unit order
    units = int(sum(per_phase))
    element_index = np.argsort(element_unit, kind="stable").astype(np.int64)
    element_start = np.zeros(units + 1, dtype=np.int64)
    np.cumsum(np.bincount(element_unit, minlength=units), out=element_start[1:])
    bond_start = np.zeros(units + 1, dtype=np.int64)
    np.cumsum(np.bincount(bond_unit, minlength=units), out=bond_start[1:])
    phase_start = np.zeros(len(per_phase) + 1, dtype=np.int64)
    np.cumsum(per_phase, out=phase_start[1:])
    n0 = int(phase_start[1] - phase_start[0]) if units else 0
    if lanes == LANES and bond_kind is not None and lane_kind is not None and n0 and len(bond_i):
        item_start = lane_items(n0, element_start, element_index, bond_start, bond_i[view],
                                 bond_j[view], np.asarray(bond_kind, dtype=np.int64)[view],
                                 np.asarray(lane_kind, dtype=np.bool_), LANES, LANE_ELEMENTS,
                                 partial)
    else:
        item_start = np.arange(n0 + 1, dtype=np.int64)
    return label, element_start, element_index, bond_start, phase_start, item_start, view


def _lane_storage(bond_start, item_start, count):
    """Unit-order index of the bond stored at each position: the bonds of a lane item of m
    copies template bond by template bond (bond k of lane g at first + k m + g), every other
    bond in unit order."""
    order = np.arange(count, dtype=np.int64)
    for q in range(len(item_start) - 1):
        u0 = item_start[q]
        m = int(item_start[q + 1] - u0)
        if m > 1:
            first, per = bond_start[u0], bond_start[u0 + 1] - bond_start[u0]
            k, g = np.divmod(np.arange(m * per), m)
            order[first:first + m * per] = first + g * per + k
    return order


def lane_storage_order(n: int, bond_i: np.ndarray, bond_j: np.ndarray, bond_kind: np.ndarray,
                       lane_kind: np.ndarray, block: int | None = None) -> np.ndarray:
    """Permutation that stores bonds kept in (work unit, i, j) order (:func:`bond_order`) as the
    lane items of the bond pass read them: template bond by template bond, the LANES copies side
    by side (one stream of memory per array, not LANES; see the module docstring)."""
    _, _, _, bond_start, _, item_start, view = _layout(n, bond_i, bond_j, block, bond_kind,
                                                       lane_kind, LANES)
    if not np.array_equal(view, np.arange(len(view))):
        raise ValueError("bonds must be stored by work unit (see clusters.bond_order)")
    return _lane_storage(bond_start, item_start, len(view))


def cluster_layout(n: int, bond_i: np.ndarray, bond_j: np.ndarray,
                   block: int | None = None, bond_kind: np.ndarray | None = None,
                   lane_kind: np.ndarray | None = None, lanes: int = LANES,
                   merge: int = MERGE_ELEMENTS) -> Clusters:
    """The :class:`Clusters` of ``n`` elements with their bonds as stored: by work unit (see
    :func:`bond_order`, with the same ``block``), or with the lane items' bonds interleaved
    (:func:`lane_storage_order`).

    ``bond_kind`` (each bond's row of constants) and ``lane_kind`` (for each row, whether its
    bonds may be computed in lanes: undamped) allow lane items; they are used where the bonds
    are stored interleaved for them, so bonds stored by work unit (built with ``lanes=False``)
    run without.  ``lanes = 1`` (or leaving the kinds out) makes every item one unit; runs of
    single-unit items are then merged into units of up to ``merge`` elements
    (:func:`merge_single_units`; 1: none merged)."""
    (label, element_start, element_index, bond_start, phase_start, item_start,
     view) = _layout(n, bond_i, bond_j, block, bond_kind, lane_kind, lanes)
    stored = np.arange(len(view))
    if not np.array_equal(view[_lane_storage(bond_start, item_start, len(view))], stored):
        # bonds stored before the items of fewer than LANES copies existed (a checkpoint of
        # 0012380 or older): their full items only
        full = _layout(n, bond_i, bond_j, block, bond_kind, lane_kind, lanes, partial=False)[5]
        if np.array_equal(view[_lane_storage(bond_start, full, len(view))], stored):
            item_start = full
        elif np.array_equal(view, stored):
            item_start = np.arange(int(item_start[-1]) + 1, dtype=np.int64)  # by unit: no lanes
        else:
            raise ValueError("bonds must be stored by work unit or for the lane items (see "
                             "clusters.bond_order and clusters.lane_storage_order)")
    if merge > 1 and len(item_start) > 1:
        # the slabs of a split cluster stay apart: they exist to share it among the threads
        first = element_index[element_start[:int(item_start[-1])]]  # of each phase-0 unit
        slab = np.bincount(label)[label[first]] > (BLOCK_ELEMENTS if block is None else block)
        element_start, bond_start, phase_start, item_start = merge_single_units(
            element_start, bond_start, phase_start, item_start, merge, keep=slab)
    item_order = spread_order(np.diff(item_start) > 1)
    return Clusters(label, element_start, element_index, bond_start, phase_start, item_start,
                    item_order)

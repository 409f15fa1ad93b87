"""The work items of the bond pass's parallel loop: which of its work units (engine/clusters.py)
are taken together, and in which order.

An item is one unit, or 2 to LANES consecutive units that are copies of one template, computed
in vector lanes (:func:`lane_items`); runs of one-unit items are merged into units of up to
:data:`MERGE_ELEMENTS` elements (:func:`merge_single_units`); the lane items are spread evenly
through the loop (:func:`spread_order`).  None of this changes a bit of the forces: each element
sums its own cluster's bonds in their order, whatever item it is in.
"""
from __future__ import annotations

import numpy as np
from numba import njit

#: Consecutive work items of one unit each (free elements, clusters outside the lanes) are
#: merged into one unit of up to this many elements (:func:`merge_single_units`): each item is a
#: call of the bond pass's kernels, about 0.1 us, which in a bed of free elements (a pour, the
#: rigid settling) cost more than the work (issue 31).
MERGE_ELEMENTS = 256


@njit(cache=True)
def lane_items(units, element_start, element_index, bond_start, bond_i, bond_j, bond_kind,
               lane_kind, lanes, max_elements, partial):
    """Start unit of each phase-0 work item (and ``units`` at the end): runs of ``lanes`` units
    that are copies of the first's template (engine/clusters.py, "Lanes"), with ``partial`` also
    the runs of 2 to ``lanes`` - 1 copies left at the end of a template's run (the last grains
    of a bed whose count is not a multiple of ``lanes``), else single units."""
    starts = np.empty(units + 1, dtype=np.int64)
    items = 0
    u = 0
    while u < units:
        n_el = element_start[u + 1] - element_start[u]
        n_b = bond_start[u + 1] - bond_start[u]
        ok = 1 < n_el <= max_elements and n_b > 0
        e00 = element_index[element_start[u]] if n_el > 0 else 0
        b00 = bond_start[u]
        if ok:
            ok = lane_kind[bond_kind[b00]]
        for q in range(n_el if ok else 0):  # u's own elements contiguous, its bonds one kind
            if element_index[element_start[u] + q] != e00 + q:
                ok = False
        for k in range(n_b if ok else 0):
            if bond_kind[b00 + k] != bond_kind[b00]:
                ok = False
        copies = 1 if ok else 0  # u itself, then the copies of its template that follow it
        while ok and copies < lanes and u + copies < units:
            v = u + copies
            e0 = element_index[element_start[v]]
            if (element_start[v + 1] - element_start[v] != n_el
                    or bond_start[v + 1] - bond_start[v] != n_b):
                break
            for q in range(n_el):
                if element_index[element_start[v] + q] != e0 + q:
                    ok = False
            for k in range(n_b):
                b = bond_start[v] + k
                if (bond_i[b] - e0 != bond_i[b00 + k] - e00
                        or bond_j[b] - e0 != bond_j[b00 + k] - e00
                        or bond_kind[b] != bond_kind[b00]):
                    ok = False
            if ok:
                copies += 1
        starts[items] = u
        items += 1
        u += copies if copies == lanes or (partial and copies > 1) else 1
    starts[items] = units
    return starts[:items + 1].copy()


def spread_order(heavy: np.ndarray) -> np.ndarray:
    """A permutation of items that puts the ``heavy`` ones evenly among the others, each in its
    own order: heavy item k at position floor((k + 1/2) n / h) of n (h heavy items), so that
    any run of consecutive positions holds its share of them to within one."""
    heavy = np.asarray(heavy, dtype=bool)
    n, h = len(heavy), int(np.count_nonzero(heavy))
    if h in (0, n):
        return np.arange(n, dtype=np.int64)
    at = np.zeros(n, dtype=bool)
    at[((np.arange(h) + 0.5) * n / h).astype(np.int64)] = True  # distinct: spacing n / h >= 1
    order = np.empty(n, dtype=np.int64)
    order[at] = np.flatnonzero(heavy)
    order[~at] = np.flatnonzero(~heavy)
    return order


@njit(cache=True)
def _merge_runs(units, item_start, size, keep, limit):
    """For :func:`merge_single_units`: whether a merged unit starts at each old unit, and
    whether an item does."""
    starts = np.ones(units, dtype=np.bool_)
    item_starts = np.zeros(units + 1, dtype=np.bool_)
    run = limit + 1  # elements of the run being merged (none open)
    for q in range(item_start.shape[0] - 1):
        u = item_start[q]
        single = item_start[q + 1] - u == 1 and not keep[u]
        if single and run + size[u] <= limit:
            starts[u] = False  # joins the run
            run += size[u]
            continue
        item_starts[u] = True
        run = size[u] if single else limit + 1
    return starts, item_starts


def merge_single_units(element_start: np.ndarray, bond_start: np.ndarray,
                       phase_start: np.ndarray, item_start: np.ndarray,
                       limit: int = MERGE_ELEMENTS, keep: np.ndarray | None = None):
    """(element_start, bond_start, phase_start, item_start) with each run of consecutive phase-0
    items of one unit merged into units of up to ``limit`` elements (a unit larger than that
    alone), one item each; lane items, the units flagged in ``keep`` (the slabs of a split
    cluster) and the units of phases 1 and 2 are kept as they are.

    A merged unit owns the elements of the units it joins, and its bonds are theirs, stored one
    unit after the other as before: the bond pass zeroes its elements, then adds its bonds in that
    order.  Every bond joins two elements of one cluster, so each element still sums its own
    cluster's bonds in their order: the same bits, in fewer calls."""
    units = len(element_start) - 1
    keep = np.zeros(int(item_start[-1]), dtype=np.bool_) if keep is None else keep
    starts, item_starts = _merge_runs(units, np.asarray(item_start, dtype=np.int64),
                                      np.diff(element_start), np.asarray(keep, dtype=np.bool_),
                                      limit)
    kept = np.flatnonzero(starts)
    new_index = np.cumsum(starts) - 1  # merged unit of each old unit
    new_index = np.append(new_index, len(kept))
    element_start = np.append(element_start[kept], element_start[-1])
    bond_start = np.append(bond_start[kept], bond_start[-1])
    phase_start = new_index[np.asarray(phase_start, dtype=np.int64)]
    n0 = int(item_start[-1])
    item_start = np.append(new_index[np.flatnonzero(item_starts[:n0])], new_index[n0])
    return (element_start.astype(np.int64), bond_start.astype(np.int64),
            phase_start.astype(np.int64), item_start.astype(np.int64))


__all__ = ["MERGE_ELEMENTS", "lane_items", "merge_single_units", "spread_order"]

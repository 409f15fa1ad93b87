"""Neighbour search: a cell list feeding a Verlet list with a skin.

Pairs (i < j) whose gap r_i + r_j + skin - d is positive are listed, sorted by (i, j), in CSR form
(``row_start``).  The list is rebuilt only when the two largest displacements since the last build
add up to more than the skin, which guarantees that no contact is missed in between (Verlet 1967;
Allen & Tildesley 2017, 5.3).  Tangential histories are carried to the new list by pair identity.
Bonded pairs are left out: a bonded pair keeps its bond record for good, which acts as a contact
once the bond breaks.  Every stage is O(N) and the result does not depend on the thread count.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .noalias import NoAliasCompiler


#: Partners per element stored in the first pass of a build (each pair is found once, from the
#: element that comes first in cell order: equal spheres have at most ~10 such partners within
#: r_i + r_j + skin; more costs a second pass, never a wrong list).
ROW_CAPACITY = 32

#: Elements a task of the search takes in turn (tasks run in parallel), and the size of the
#: buffer that collects an element's candidates within reach before their bonds are checked:
#: up to _NEAR - 1 are taken from it, more are tested again one by one.
_CHUNK = 1024
_NEAR = 128


@dataclass
class PairList:
    """Candidate contact pairs and their per-pair state.

    Attributes
    ----------
    i, j : (p,) int64
        The pair, i < j, sorted by (i, j).
    row_start : (n + 1,) int64
        Pairs with first element i are ``row_start[i]:row_start[i + 1]``.
    history : (p, 3) float64
        Tangential spring displacement [m].
    force, nxf : (p, 3) float64
        Contact force on j [N] and n x force.
    power : (p,) float64
        Power dissipated in the contact [W] at the last evaluation.
    incidence_start, incidence_pair : int64
        Per-element CSR of incident pairs; ``incidence_sign`` is +1 where the element is j, -1 where i.
    reference_x : (n, 3) float64
        Positions at the last build [m].
    skin : float
        Verlet skin [m].
    """

    i: np.ndarray
    j: np.ndarray
    row_start: np.ndarray
    history: np.ndarray
    force: np.ndarray
    nxf: np.ndarray
    power: np.ndarray
    incidence_start: np.ndarray
    incidence_pair: np.ndarray
    incidence_sign: np.ndarray
    reference_x: np.ndarray
    skin: float
    builds: int = 0

    @property
    def count(self) -> int:
        return len(self.i)


@njit(cache=True)
def _cell_grid(x, cell_size, n_cells_max):
    """Bounding box corner, cells per axis and cell size; the cells are enlarged until there are at
    most ``n_cells_max`` (the count is formed in floating point, so a far-flung element cannot
    overflow it)."""
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = x[0, a]
        hi[a] = x[0, a]
    for k in range(1, x.shape[0]):  # one pass over the positions, not six strided ones
        for a in range(3):
            lo[a] = min(lo[a], x[k, a])
            hi[a] = max(hi[a], x[k, a])
    extent = hi - lo
    size = cell_size
    while True:
        cells = 1.0
        for a in range(3):
            cells *= math.floor(extent[a] / size) + 1.0
        if cells <= n_cells_max:
            break
        size *= 1.5
    dims = np.empty(3, dtype=np.int64)
    for a in range(3):
        dims[a] = int(extent[a] / size) + 1
    return lo, dims, size


@njit(cache=True, parallel=True)
def _cell_of(x, lo, dims, size):
    """Cell index (z * ny + y) * nx + x of every element."""
    n = x.shape[0]
    cell = np.empty(n, dtype=np.int64)
    for k in prange(n):
        cx = min(int((x[k, 0] - lo[0]) / size), dims[0] - 1)
        cy = min(int((x[k, 1] - lo[1]) / size), dims[1] - 1)
        cz = min(int((x[k, 2] - lo[2]) / size), dims[2] - 1)
        cell[k] = (cz * dims[1] + cy) * dims[0] + cx
    return cell


@njit(cache=True)
def _bin(x, lo, dims, size):
    """Counting sort of the elements by cell: (CSR start of each cell, members in cell order, the
    cell of each element); the members of a cell stay in index order."""
    n = x.shape[0]
    cell = _cell_of(x, lo, dims, size)
    n_cells = dims[0] * dims[1] * dims[2]
    start = np.zeros(n_cells + 1, dtype=np.int64)
    for k in range(n):
        start[cell[k] + 1] += 1
    for c in range(n_cells):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(n, dtype=np.int64)
    for k in range(n):  # serial: members of a cell stay in index order
        members[fill[cell[k]]] = k
        fill[cell[k]] += 1
    return start, members, cell


@njit(cache=True, inline="always")
def _run(run, p, cx, cy, cz, nx, ny, nz, start):
    """Run ``run`` (0-4) of the forward stencil of the element at cell-sorted position p in cell
    (cx, cy, cz), as the sorted positions [q0, q1) (empty past the grid's edge): 0, the rest of
    its cell and cell x + 1 of its row; 1, cells x - 1 to x + 1 of row y + 1 of its layer; 2-4,
    those of rows y - 1, y, y + 1 of layer z + 1."""
    a0 = max(cx - 1, 0)
    a1 = min(cx + 1, nx - 1)
    if run == 0:
        return p + 1, start[(cz * ny + cy) * nx + a1 + 1]
    y = cy + 1 if run == 1 else cy + run - 3
    z = cz if run == 1 else cz + 1
    if z >= nz or y < 0 or y >= ny:
        return 0, 0
    base = (z * ny + y) * nx
    return start[base + a0], start[base + a1 + 1]


@njit(cache=True, inline="always")
def _within(xs, q, x0, y0, z0, reach):
    """Whether the element at sorted position q (row of ``xs``: x, y, z, radius) is closer to
    (x0, y0, z0) than ``reach`` (r_i + skin [m]) plus its radius."""
    rx = xs[q, 0] - x0
    ry = xs[q, 1] - y0
    rz = xs[q, 2] - z0
    cut = reach + xs[q, 3]
    return rx * rx + ry * ry + rz * rz < cut * cut


@njit(cache=True, inline="always")
def _add_unbonded(rows, i, j, m, capacity, bond_start, bond_other):
    """The count m of row i's partners after j: j is stored (where the row has room) and
    counted unless it is among the bonded partners of i."""
    for s in range(bond_start[i], bond_start[i + 1]):
        if bond_other[s] == j:
            return m
    if m < capacity:
        rows[i, m] = j
    return m + 1


@njit(cache=True, parallel=True)
def _forward_rows(x, radius, skin, dims, start, members, cell, bond_start, bond_other, capacity):
    """One pass of the cell search over each pair once: element i, at cell-sorted position p,
    against the later positions q > p in its own cell and its 13 forward neighbour cells (those of
    larger cell index: the rest of its x-row, the next y-row, the three y-rows of the next
    z-layer), five contiguous runs of the sorted positions (:func:`_run`).  Returns (counts,
    buffer): row i holds the partners j of element i closer than r_i + r_j + skin and not bonded
    to it; a row whose count exceeds ``capacity`` was counted in full but not stored (the caller
    retries).

    Positions and radii are first copied in cell order, so that a cell's run is contiguous;
    each candidate pair is tested once, not from both sides (half the distance tests of a full
    27-cell stencil), and no j > i test is needed.  The elements are taken in index order, which
    reads each one's bonded partners in the order they lie in memory (in cell order they were
    read at random), while the elements of a cluster, consecutive, read nearby cells.  Tasks of
    ``_CHUNK`` elements run in parallel, each a call of :func:`_forward_chunk` with its own
    collection buffer: a kernel of its own, so that numba's parfor passes, which take longest
    over a large loop body, see only the call (4.4 of the builder's 14 CPU s of compiling went
    into this kernel with the body inlined; docs/speed.md, "Compile time")."""
    n = x.shape[0]
    xs = np.empty((n, 4))
    position = np.empty(n, dtype=np.int64)
    for q in prange(n):
        k = members[q]
        xs[q, 0] = x[k, 0]
        xs[q, 1] = x[k, 1]
        xs[q, 2] = x[k, 2]
        xs[q, 3] = radius[k]
        position[k] = q
    counts = np.zeros(n, dtype=np.int64)
    rows = np.empty((n, capacity), dtype=np.int64)
    for chunk in prange((n + _CHUNK - 1) // _CHUNK):
        near = np.empty(_NEAR, dtype=np.int64)  # sorted positions within reach of element i
        _forward_chunk(xs, position, cell, start, members, dims, skin, bond_start, bond_other,
                       capacity, counts, rows, near, chunk * _CHUNK, min((chunk + 1) * _CHUNK, n))
    return counts, rows


@njit(cache=True, _nrt=False, error_model="numpy", pipeline_class=NoAliasCompiler)
def _forward_chunk(xs, position, cell, start, members, dims, skin, bond_start, bond_other,
                   capacity, counts, rows, near, i0, i1):
    """:func:`_forward_rows` for the elements i0 <= i < i1 (``xs``, ``position``: the positions
    and radii in cell order and each element's place in it): each element's count in
    ``counts[i]`` and its partners in ``rows[i]``.  The candidates within reach, about a third,
    are first collected in ``near`` without a branch, then their bonds checked (with the index
    order, 1.3 times faster at a million elements and 1.2 on the paper's bed;
    benchmarks/HISTORY.md, 2026-12-20)."""
    nx = dims[0]
    ny = dims[1]
    nz = dims[2]
    for i in range(i0, i1):
        p = position[i]
        c = cell[i]
        cx = c % nx
        cy = (c // nx) % ny
        cz = c // (nx * ny)
        x0 = xs[p, 0]
        y0 = xs[p, 1]
        z0 = xs[p, 2]
        reach = xs[p, 3] + skin
        found = 0
        for run in range(5):
            q0, q1 = _run(run, p, cx, cy, cz, nx, ny, nz, start)
            for q in range(q0, q1):
                near[min(found, _NEAR - 1)] = q
                found += _within(xs, q, x0, y0, z0, reach)
        m = 0
        if found < _NEAR:
            for e in range(found):
                m = _add_unbonded(rows, i, members[near[e]], m, capacity, bond_start,
                                  bond_other)
        else:  # more within reach than ``near`` holds (a huge skin): test them again
            for run in range(5):
                q0, q1 = _run(run, p, cx, cy, cz, nx, ny, nz, start)
                for q in range(q0, q1):
                    if _within(xs, q, x0, y0, z0, reach):
                        m = _add_unbonded(rows, i, members[q], m, capacity, bond_start,
                                          bond_other)
        counts[i] = m


@njit(cache=True)
def _to_csr(n, counts, rows):
    """The pairs found per element (row a: its partners b) as (min, max) element index in CSR,
    sorted by (i, j): a counting sort by i, then an insertion sort of each (short) row.
    O(n + pairs)."""
    row_start = np.zeros(n + 1, dtype=np.int64)
    for a in range(n):
        for s in range(counts[a]):
            row_start[min(a, rows[a, s]) + 1] += 1
    for e in range(n):
        row_start[e + 1] += row_start[e]
    pair_i = np.empty(row_start[n], dtype=np.int64)
    pair_j = np.empty(row_start[n], dtype=np.int64)
    fill = row_start[:-1].copy()
    for a in range(n):
        for s in range(counts[a]):
            b = rows[a, s]
            i = min(a, b)
            pair_i[fill[i]] = i
            pair_j[fill[i]] = max(a, b)
            fill[i] += 1
    for e in range(n):
        lo = row_start[e]
        for k in range(lo + 1, row_start[e + 1]):
            key = pair_j[k]
            b = k - 1
            while b >= lo and pair_j[b] > key:
                pair_j[b + 1] = pair_j[b]
                b -= 1
            pair_j[b + 1] = key
    return pair_i, pair_j, row_start


@njit(cache=True, parallel=True)
def _carry_history(new_i, new_j, old_row_start, old_j, old_history):
    """Tangential history of each new pair, copied from the same pair of the old list (else 0)."""
    p = new_i.shape[0]
    history = np.zeros((p, 3))
    for q in prange(p):
        i = new_i[q]
        j = new_j[q]
        lo = old_row_start[i]
        hi = old_row_start[i + 1]
        while lo < hi:  # binary search for j in the old row of i
            mid = (lo + hi) // 2
            if old_j[mid] < j:
                lo = mid + 1
            else:
                hi = mid
        if lo < old_row_start[i + 1] and old_j[lo] == j:
            history[q, 0] = old_history[lo, 0]
            history[q, 1] = old_history[lo, 1]
            history[q, 2] = old_history[lo, 2]
    return history


@njit(cache=True)
def incidence(n, a, b):
    """Per-element CSR of the records (a[k], b[k]): element a gets sign -1, element b sign +1.

    Entries of an element are ordered by record index, so gathers over them are deterministic.
    """
    m = a.shape[0]
    start = np.zeros(n + 1, dtype=np.int64)
    for k in range(m):
        start[a[k] + 1] += 1
        start[b[k] + 1] += 1
    for e in range(n):
        start[e + 1] += start[e]
    fill = start[:-1].copy()
    index = np.empty(2 * m, dtype=np.int64)
    sign = np.empty(2 * m, dtype=np.float64)
    for k in range(m):
        index[fill[a[k]]] = k
        sign[fill[a[k]]] = -1.0
        fill[a[k]] += 1
        index[fill[b[k]]] = k
        sign[fill[b[k]]] = 1.0
        fill[b[k]] += 1
    return start, index, sign


@njit(cache=True)
def bond_partners(n, bond_i, bond_j):
    """CSR of each element's bond partners: (start, other element, bond index)."""
    start, index, _ = incidence(n, bond_i, bond_j)
    other = np.empty(index.shape[0], dtype=np.int64)
    for e in range(n):
        for q in range(start[e], start[e + 1]):
            b = index[q]
            other[q] = bond_j[b] if bond_i[b] == e else bond_i[b]
    return start, other, index


def pairs_within(x: np.ndarray, radius: np.ndarray, skin: float, bond_start=None,
                 bond_other=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs i < j closer than r_i + r_j + skin [m], bonded pairs (CSR ``bond_start``,
    ``bond_other`` from :func:`bond_partners`) left out: (pair_i, pair_j, row_start), sorted by
    (i, j).  A cell search, O(n)."""
    n = len(radius)
    if bond_start is None:
        bond_start, bond_other = np.zeros(n + 1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    cell_size = 2.0 * radius.max() + skin
    lo, dims, size = _cell_grid(x, cell_size, max(8 * n, 64))
    start, members, cell = _bin(x, lo, dims, size)
    capacity = ROW_CAPACITY
    while True:
        counts, rows = _forward_rows(x, radius, skin, dims, start, members, cell, bond_start,
                                     bond_other, capacity)
        if counts.max() <= capacity:
            break
        capacity = int(counts.max())  # unequal radii or a huge skin: one more pass
    pair_i, pair_j, row_start = _to_csr(n, counts, rows)
    return pair_i, pair_j, row_start


def build_pair_list(x: np.ndarray, radius: np.ndarray, skin: float, bond_lookup,
                    previous: PairList | None = None) -> PairList:
    """Build the Verlet list of unbonded pairs for positions ``x`` [m], carrying tangential
    histories over from ``previous``.

    ``bond_lookup`` is the (start, other, index) CSR from :func:`bond_partners`.
    """
    n = len(radius)
    if n == 0:
        z = np.zeros(0, dtype=np.int64)
        return PairList(z, z, np.zeros(1, np.int64), np.zeros((0, 3)), np.zeros((0, 3)),
                        np.zeros((0, 3)), np.zeros(0), np.zeros(1, np.int64), z, np.zeros(0),
                        x.copy(), skin, 1)
    pair_i, pair_j, row_start = pairs_within(x, radius, skin, bond_lookup[0], bond_lookup[1])
    empty_j = np.zeros(0, dtype=np.int64)
    if previous is None or previous.count == 0:
        old_rows, old_j, old_h = np.zeros(n + 1, np.int64), empty_j, np.zeros((0, 3))
        old_f = old_h
    else:
        old_rows, old_j, old_h = previous.row_start, previous.j, previous.history
        old_f = previous.force
    history = _carry_history(pair_i, pair_j, old_rows, old_j, old_h)
    # the last forces too: the dashpot's prediction takes each contact's own old force out
    force = _carry_history(pair_i, pair_j, old_rows, old_j, old_f)
    inc_start, inc_pair, inc_sign = incidence(n, pair_i, pair_j)
    p = len(pair_i)
    builds = 1 if previous is None else previous.builds + 1
    return PairList(pair_i, pair_j, row_start, history, force, np.zeros((p, 3)),
                    np.zeros(p), inc_start, inc_pair, inc_sign, x.copy(), skin, builds)

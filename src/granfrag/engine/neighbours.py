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


#: Partners per element stored in the first pass of a build (equal spheres have at most ~20
#: within r_i + r_j + skin; more costs a second pass, never a wrong list).
ROW_CAPACITY = 32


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
    extent = np.empty(3)
    for a in range(3):
        lo[a] = x[:, a].min()
        extent[a] = x[:, a].max() - lo[a]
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


@njit(cache=True)
def _bin(x, lo, dims, size):
    n = x.shape[0]
    cell = np.empty(n, dtype=np.int64)
    for k in range(n):
        cx = min(int((x[k, 0] - lo[0]) / size), dims[0] - 1)
        cy = min(int((x[k, 1] - lo[1]) / size), dims[1] - 1)
        cz = min(int((x[k, 2] - lo[2]) / size), dims[2] - 1)
        cell[k] = (cz * dims[1] + cy) * dims[0] + cx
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
    return cell, start, members


@njit(cache=True, parallel=True)
def _neighbour_rows(x, radius, skin, lo, dims, size, cell, start, members, bond_start, bond_other,
                    capacity):
    """One pass of the cell search: for each element i, its unbonded partners j > i closer than
    r_i + r_j + skin, sorted, in row i of a (n, capacity) buffer.  Returns (counts, buffer); a row
    whose count exceeds ``capacity`` was counted in full but not stored (the caller retries)."""
    n = x.shape[0]
    counts = np.zeros(n, dtype=np.int64)
    rows = np.empty((n, capacity), dtype=np.int64)
    for i in prange(n):
        c = cell[i]
        cx = c % dims[0]
        cy = (c // dims[0]) % dims[1]
        cz = c // (dims[0] * dims[1])
        m = 0
        for dz in range(-1, 2):
            z = cz + dz
            if z < 0 or z >= dims[2]:
                continue
            for dy in range(-1, 2):
                y = cy + dy
                if y < 0 or y >= dims[1]:
                    continue
                for dx in range(-1, 2):
                    xx = cx + dx
                    if xx < 0 or xx >= dims[0]:
                        continue
                    cc = (z * dims[1] + y) * dims[0] + xx
                    for q in range(start[cc], start[cc + 1]):
                        j = members[q]
                        if j <= i:
                            continue
                        rx = x[j, 0] - x[i, 0]
                        ry = x[j, 1] - x[i, 1]
                        rz = x[j, 2] - x[i, 2]
                        cut = radius[i] + radius[j] + skin
                        if rx * rx + ry * ry + rz * rz < cut * cut:
                            bonded = False
                            for s in range(bond_start[i], bond_start[i + 1]):
                                if bond_other[s] == j:
                                    bonded = True
                            if bonded:
                                continue
                            if m < capacity:
                                rows[i, m] = j
                            m += 1
        counts[i] = m
        for a in range(1, min(m, capacity)):  # insertion sort: the list is ordered by (i, j)
            key = rows[i, a]
            b = a - 1
            while b >= 0 and rows[i, b] > key:
                rows[i, b + 1] = rows[i, b]
                b -= 1
            rows[i, b + 1] = key
    return counts, rows


@njit(cache=True, parallel=True)
def _compact(counts, rows, row_start):
    """Concatenate the rows of the (n, capacity) buffer into CSR (pair_i, pair_j)."""
    n = counts.shape[0]
    pair_i = np.empty(row_start[n], dtype=np.int64)
    pair_j = np.empty(row_start[n], dtype=np.int64)
    for i in prange(n):
        base = row_start[i]
        for a in range(counts[i]):
            pair_i[base + a] = i
            pair_j[base + a] = rows[i, a]
    return pair_i, pair_j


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
    cell, start, members = _bin(x, lo, dims, size)
    capacity = ROW_CAPACITY
    while True:
        counts, rows = _neighbour_rows(x, radius, skin, lo, dims, size, cell, start, members,
                                       bond_start, bond_other, capacity)
        if counts.max() <= capacity:
            break
        capacity = int(counts.max())  # unequal radii or a huge skin: one more pass
    row_start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=row_start[1:])
    pair_i, pair_j = _compact(counts, rows, row_start)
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

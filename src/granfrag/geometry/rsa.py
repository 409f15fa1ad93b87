"""The acceptance test of random sequential addition on a cell grid (a numba kernel).

Random sequential addition (Widom 1966; Feder 1980) places equal spheres one after the other at
uniform trial centres, keeping a trial when its centre is at least s = 2R + gap from every centre
placed so far.  Testing each trial against every placed centre costs O(n) per trial, O(N^2) for
the packing; with the placed centres binned in cubic cells of side at least s, only the 27 cells
around a trial can hold a centre closer than s, so a trial costs O(1) and the packing O(N)
(the cell method of molecular dynamics, Allen & Tildesley 2017, 5.3).  The trials are drawn by
the caller (:func:`granfrag.geometry.packing.random_packing`); the kernel accepts them in order,
so the packing is the same as the direct test's for the same draws.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: The grid has at most this many cells per sphere to place (larger cells beyond it).
CELLS_PER_SPHERE = 8


class CellGrid:
    """Cubic cells of side ``cell`` [m] over the box ``low`` .. ``high`` [m], with the linked
    lists of the centres placed in them (``head`` per cell, ``link`` per centre; -1 ends)."""

    def __init__(self, low, high, spacing: float, count: int):
        low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
        span = np.maximum(high - low, spacing)
        cell = float(spacing)
        cells = np.maximum(np.floor(span / cell), 1).astype(np.int64)
        limit = CELLS_PER_SPHERE * max(int(count), 1) + 64
        while int(np.prod(cells)) > limit:  # a tall, sparse region: fewer, larger cells
            cell *= 1.25
            cells = np.maximum(np.floor(span / cell), 1).astype(np.int64)
        self.low = low
        self.cell = span / cells  # >= spacing on every axis
        self.cells = cells
        self.head = np.full(int(np.prod(cells)), -1, dtype=np.int64)
        self.link = np.full(max(int(count), 1), -1, dtype=np.int64)


@njit(cache=True)
def _cell_of(p, low, cell, cells):
    c = np.empty(3, dtype=np.int64)
    for a in range(3):
        k = int(math.floor((p[a] - low[a]) / cell[a]))
        c[a] = min(max(k, 0), cells[a] - 1)
    return c


@njit(cache=True)
def accept_trials(trials, placed, placed_count, wanted, spacing2, low, cell, cells, head, link):
    """Accept the ``trials`` (m, 3) [m] in order into ``placed`` (from row ``placed_count`` on,
    until ``wanted`` are placed), each one at least sqrt(``spacing2``) [m] from every centre placed
    before it; returns (centres placed, trials used).  ``head``/``link`` are the cell lists of the
    grid (``low``, ``cell`` [m], ``cells``), updated with each centre placed."""
    n = placed_count
    used = 0
    for t in range(trials.shape[0]):
        if n >= wanted:
            break
        used += 1
        p = trials[t]
        c = _cell_of(p, low, cell, cells)
        free = True
        for i in range(max(c[0] - 1, 0), min(c[0] + 2, cells[0])):
            for j in range(max(c[1] - 1, 0), min(c[1] + 2, cells[1])):
                for k in range(max(c[2] - 1, 0), min(c[2] + 2, cells[2])):
                    q = head[(i * cells[1] + j) * cells[2] + k]
                    while q >= 0:
                        d2 = 0.0
                        for a in range(3):
                            d = placed[q, a] - p[a]
                            d2 += d * d
                        if d2 < spacing2:
                            free = False
                            break
                        q = link[q]
                    if not free:
                        break
                if not free:
                    break
            if not free:
                break
        if free:
            for a in range(3):
                placed[n, a] = p[a]
            key = (c[0] * cells[1] + c[1]) * cells[2] + c[2]
            link[n] = head[key]
            head[key] = n
            n += 1
    return n, used


__all__ = ["CELLS_PER_SPHERE", "CellGrid", "accept_trials"]

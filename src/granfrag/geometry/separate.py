"""Placing rigid clusters by geometry: pushed apart until no element of one overlaps an element of
another or a wall, then dropped straight down onto each other.

A bed of clusters packed as spheres of the cluster's full extent R_ext = max|c| + r is far looser
than the clusters can pack: between its facets an hcp cluster's surface lies up to 0.25 R_ext
inside that sphere, so neighbouring clusters nest into each other's hollows and such a bed sinks by
a fifth of its height under gravity (docs/physics.md section 5).  Packing spheres of a smaller
radius starts close to the dense bed, but then neighbouring clusters overlap where their corners
meet.  :func:`separate_clusters` removes those overlaps by pure geometry, moving each cluster as a
rigid body (translation only, orientations kept):

    u_q = sum over overlapping pairs (a in q, b in p) of -(2r - |x_b - x_a|) / 2 * n_ab
          + the push out of the floor and the cylinder,

applied with an under-relaxation ``relax`` (a Jacobi iteration of the linear complementarity
problem of non-penetration, as in the geometric packing methods of Jodrey & Tory 1985 and
Lubachevsky & Stillinger 1990), until the deepest overlap is below ``tolerance`` r.  Candidate
pairs come from a k-d tree (scipy) kept for as many iterations as the moves stay within its skin.
:func:`drop_clusters` then moves each cluster down until it touches one below it or the floor, and
:func:`cluster_extent` is the radius of the sphere that holds a cluster.  The bed is then settled
dynamically by the protocols (:mod:`granfrag.protocols.compact`, :mod:`granfrag.protocols.settle`).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Separation:
    """How a separation ended: iterations, the deepest overlap left (over r), converged or not,
    and the mean and largest rigid move of a cluster [m]."""

    iterations: int
    max_overlap: float
    converged: bool
    mean_move: float
    max_move: float


def separate_clusters(x: np.ndarray, first: np.ndarray, count: np.ndarray, element_radius: float,
                      cylinder_radius: float, floor: float = 0.0, tolerance: float = 1.0e-4,
                      relax: float = 0.6, max_iterations: int = 5000, progress=None
                      ) -> tuple[np.ndarray, Separation]:
    """Move rigid clusters apart until no two elements of different clusters, and no element and
    the floor (z = ``floor``) or the cylinder wall (radius ``cylinder_radius`` about the z axis),
    overlap by more than ``tolerance`` r (module docstring).

    Parameters
    ----------
    x : (n, 3) float64
        Element centres [m], grain-major: cluster q is ``first[q] : first[q] + count[q]``.
    first, count : (g,) int64
    element_radius : float
        r [m] (equal elements).
    cylinder_radius : float
        Inner radius of the container [m].
    progress : callable, optional
        ``progress(None, fields)`` every 10 passes, ``fields`` the pass and the deepest overlap
        against ``tolerance`` (the stop test).

    Returns
    -------
    (x, Separation)
        The moved centres (a copy) and how it ended.
    """
    x = np.array(x, dtype=float, copy=True)
    r = float(element_radius)
    first = np.asarray(first, dtype=np.int64)
    count = np.asarray(count, dtype=np.int64)
    g = len(first)
    grain = np.repeat(np.arange(g), count)
    start = x.copy()
    skin = 0.5 * r
    reference, pairs = None, None
    worst = np.inf
    for iteration in range(max_iterations + 1):
        if reference is None or np.max(np.abs(x - reference)) > 0.5 * skin:
            reference = x.copy()
            found = cKDTree(x).query_pairs(2.0 * r + skin, output_type="ndarray")
            pairs = found[grain[found[:, 0]] != grain[found[:, 1]]]
        a, b = pairs[:, 0], pairs[:, 1]
        d = x[b] - x[a]
        dist = np.linalg.norm(d, axis=1)
        depth = 2.0 * r - dist
        hit = (depth > 0.0) & (dist > 0.0)  # coincident centres have no direction: left to others
        a, b, depth = a[hit], b[hit], depth[hit]
        n = d[hit] / dist[hit, None]
        push = np.zeros((g, 3))
        np.add.at(push, grain[a], -0.5 * depth[:, None] * n)
        np.add.at(push, grain[b], 0.5 * depth[:, None] * n)
        below = np.maximum(floor + r - np.minimum.reduceat(x[:, 2], first), 0.0)
        push[:, 2] += below
        radial = np.hypot(x[:, 0], x[:, 1])
        outside = radial + r - cylinder_radius
        out = np.maximum(np.maximum.reduceat(outside, first), 0.0)
        deepest = (outside == out[grain]) & (outside > 0.0)  # each cluster's farthest element
        inward = np.zeros((g, 2))
        np.add.at(inward, grain[deepest], x[deepest, :2] / radial[deepest, None])
        norm = np.maximum(np.linalg.norm(inward, axis=1), 1e-300)
        push[:, :2] -= out[:, None] * inward / norm[:, None]
        worst = max(float(depth.max()) if len(depth) else 0.0, float(below.max()),
                    float(out.max())) / r
        if progress is not None and iteration % 10 == 0:
            progress(None, {"pass": f"{iteration}", "deepest overlap":
                            f"{worst:.3g} r (done below {tolerance:g} r)"})
        if worst <= tolerance or iteration == max_iterations:
            break  # (no move after the last measurement: max_overlap describes the x returned)
        x += relax * push[grain]
    moves = np.linalg.norm((x - start)[first], axis=1)
    return x, Separation(iteration, worst, worst <= tolerance, float(moves.mean()),
                         float(moves.max()))


def cluster_extent(template: np.ndarray, element_radius: float) -> float:
    """Radius [m] of the smallest sphere about the grain centre holding every element:
    R_ext = max |c_k| + r over the element offsets c_k."""
    return float(np.max(np.linalg.norm(template, axis=1))) + float(element_radius)


def drop_clusters(x: np.ndarray, first: np.ndarray, count: np.ndarray, element_radius: float,
                  floor: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Move each cluster straight down until it touches a cluster below it or the floor.

    Clusters are taken by the height of their lowest element, lowest first.  An element at p falls
    onto an element at q below it (horizontal distance h < 2r) after a drop of
    p_z - q_z - sqrt(4 r^2 - h^2), and onto the floor after p_z - r - floor; a cluster drops by the
    least of these over its elements.  Clusters never overlap after the move if they did not before.

    Parameters
    ----------
    x : (n, 3) float64
        Element centres [m], grain-major: cluster q is ``first[q] : first[q] + count[q]``.
    first, count : (g,) int64
    element_radius : float
        r [m] (equal elements).
    floor : float
        z of the floor plane [m].

    Returns
    -------
    (x, drops)
        The moved centres (a copy) and each cluster's drop [m].
    """
    x = np.array(x, dtype=float, copy=True)
    first = np.asarray(first, dtype=np.int64)
    count = np.asarray(count, dtype=np.int64)
    r = float(element_radius)
    if len(first) == 0:
        return x, np.zeros(0)
    lows = np.minimum.reduceat(x[:, 2], first)
    order = np.argsort(lows, kind="stable")
    # the placed elements by square cells of side 2r in (x, y): a falling element can only meet
    # one within 2r horizontally, so only the 3 x 3 cells about it are searched
    cell = 2.0 * r
    low = x[:, :2].min(axis=0) - cell
    cells = (np.floor((x[:, :2].max(axis=0) + cell - low) / cell) + 1).astype(np.int64)
    drops = np.zeros(len(first))
    _drop_in_order(x, first, count, order, r, float(floor), low, cell, cells, drops)
    return x, drops


@njit(cache=True)
def _drop_in_order(x, first, count, order, r, floor, low, cell, cells, drops):
    """The drops of :func:`drop_clusters`, cluster ``order[0]`` first, on a grid of (x, y) cells
    of side ``cell`` >= 2r from ``low`` [m] (``cells`` per axis); moves ``x``, fills ``drops``."""
    four_r2 = 4.0 * r * r
    head = np.full(cells[0] * cells[1], -1, dtype=np.int64)
    link = np.full(x.shape[0], -1, dtype=np.int64)
    for q in order:
        a0, a1 = first[q], first[q] + count[q]
        drop = np.inf
        for k in range(a0, a1):
            drop = min(drop, x[k, 2] - r - floor)
            ci = int((x[k, 0] - low[0]) / cell)
            cj = int((x[k, 1] - low[1]) / cell)
            for i in range(max(ci - 1, 0), min(ci + 2, cells[0])):
                for j in range(max(cj - 1, 0), min(cj + 2, cells[1])):
                    m = head[i * cells[1] + j]
                    while m >= 0:
                        dx = x[k, 0] - x[m, 0]
                        dy = x[k, 1] - x[m, 1]
                        h2 = dx * dx + dy * dy
                        if h2 < four_r2 and x[m, 2] < x[k, 2]:
                            drop = min(drop, x[k, 2] - x[m, 2] - np.sqrt(four_r2 - h2))
                        m = link[m]
        drop = max(drop, 0.0)
        drops[q] = drop
        for k in range(a0, a1):
            x[k, 2] -= drop
            key = int((x[k, 0] - low[0]) / cell) * cells[1] + int((x[k, 1] - low[1]) / cell)
            link[k] = head[key]
            head[key] = k

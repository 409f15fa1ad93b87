"""Bonded clusters: the connected components of the bond graph, each owned by one thread.

Every bond joins two elements of the same cluster, so a thread that owns a cluster can add its
bond forces straight into its elements' force and torque rows: no write races, no per-bond force
buffers to gather, and a fixed summation order (bond order) whatever the thread count.  Free
elements are clusters of one.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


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


@dataclass(frozen=True)
class Clusters:
    """CSR layout of the bonded clusters.

    Attributes
    ----------
    label : (n,) int64
        Cluster of each element.
    element_start, element_index : int64
        Elements of cluster c are ``element_index[element_start[c]:element_start[c + 1]]``.
    bond_start : int64
        Bonds of cluster c are ``bond_start[c]:bond_start[c + 1]`` (bonds are stored by cluster).
    """

    label: np.ndarray
    element_start: np.ndarray
    element_index: np.ndarray
    bond_start: np.ndarray

    @property
    def count(self) -> int:
        return len(self.element_start) - 1

    def kernel_args(self):
        return (self.element_start, self.element_index, self.bond_start)


def bond_order(n: int, bond_i: np.ndarray, bond_j: np.ndarray) -> np.ndarray:
    """Permutation that stores bonds by (cluster, i, j)."""
    label = connected_components(n, bond_i, bond_j)
    return np.lexsort((bond_j, bond_i, label[bond_i]))


def cluster_layout(n: int, bond_i: np.ndarray, bond_j: np.ndarray) -> Clusters:
    """The :class:`Clusters` of ``n`` elements; the bonds must be stored by cluster."""
    label = connected_components(n, bond_i, bond_j)
    bond_label = label[bond_i]
    if np.any(np.diff(bond_label) < 0):
        raise ValueError("bonds must be stored by cluster (see clusters.bond_order)")
    count = int(label.max()) + 1 if n else 0
    element_index = np.argsort(label, kind="stable").astype(np.int64)
    element_start = np.zeros(count + 1, dtype=np.int64)
    np.cumsum(np.bincount(label, minlength=count), out=element_start[1:])
    bond_start = np.zeros(count + 1, dtype=np.int64)
    np.cumsum(np.bincount(bond_label, minlength=count), out=bond_start[1:])
    return Clusters(label, element_start, element_index, bond_start)

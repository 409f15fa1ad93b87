"""Fragments of bonded grains, read from which bonds survive (docs/physics.md section 6).

A fragment is a connected set of elements of one grain joined by intact bonds (connected components
of the grain's intact-bond graph; a grain starts as one fragment).  An element that had bonds and
whose bonds are all broken has *detached* (the paper's definition of a broken grain); it is a
fragment of its own.  Bonds joining two different grains, and elements of no grain (grain id -1),
are ignored.

Per grain: intact-bond fraction, number of fragments, largest fragment's mass fraction, detached
elements.  System: the fragment mass distribution, the sieve curve and the t_n indices.

Fragment size (DECISION, documented choice): the *relative equivalent diameter*

    s = d / D = (m / M)^(1/3),

m the fragment's mass and M its parent grain's mass.  With the default grain-mass-conserving
element mass (M = rho_g pi D^3 / 6) this is exactly d = (6 m / (pi rho_g))^(1/3) divided by the
grain diameter D = 2 R; with equal elements it is (k / K)^(1/3), k of the grain's K elements.
Passing a grain diameter gives sizes in metres.

t_n (Narayanan & Whiten 1988) is the mass fraction of the grains' material in fragments of size
s <= 1/n.  No fragment is smaller than one element, s_min = (1/K)^(1/3), so t_n is *resolvable*
only when s_min < 1/n; otherwise it is always 0 by construction and :meth:`FragmentReport.t_n`
returns None.  With 57 elements s_min = 0.260: t2 and t3 are resolvable, t4 and t10 are not.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from ..engine.clusters import connected_components


@njit(cache=True)
def fragment_roots(n, bond_i, bond_j, intact, grain):
    """Connected components over intact same-grain bonds.

    Returns (root, degree, intact_degree): root[k] is the smallest element id of k's fragment
    (deterministic), degree/intact_degree count k's same-grain bonds (all / intact).  The
    components come from the union-find of :func:`granfrag.engine.clusters.connected_components`.
    """
    degree = np.zeros(n, dtype=np.int64)
    live = np.zeros(n, dtype=np.int64)
    keep = np.zeros(bond_i.shape[0], dtype=np.bool_)
    for b in range(bond_i.shape[0]):
        i = bond_i[b]
        j = bond_j[b]
        if grain[i] < 0 or grain[i] != grain[j]:
            continue
        degree[i] += 1
        degree[j] += 1
        if intact[b] != 0:
            live[i] += 1
            live[j] += 1
            keep[b] = True
    label = connected_components(n, bond_i[keep], bond_j[keep])
    # labels are numbered in the order of each component's smallest element
    first = np.full(n, -1, dtype=np.int64)
    for k in range(n):
        if first[label[k]] < 0:
            first[label[k]] = k
    root = np.empty(n, dtype=np.int64)
    for k in range(n):
        root[k] = first[label[k]]
    return root, degree, live


@dataclass(frozen=True)
class FragmentReport:
    """Fragments of every grain at one time.

    Attributes
    ----------
    time : float or None
        Simulated time [s] of the state analysed (None for raw arrays without a time).
    grain_ids : (g,) int64
        Grain ids, ascending.
    grain_mass : (g,) float64
        M, the sum of the grain's element masses [kg].
    element_count, bond_count, intact_bonds : (g,) int64
        Elements K of each grain, its bonds (all, intact).
    intact_fraction : (g,) float64
        intact_bonds / bond_count (nan for a grain without bonds).
    fragment_count : (g,) int64
        Connected components of the grain's intact-bond graph.
    largest_fraction : (g,) float64
        Largest fragment's mass / M.
    detached : (g,) int64
        Elements that had bonds and have none left.
    fragment_grain : (f,) int64
        Row (0..g-1, not the id) of each fragment's grain; fragments are ordered by grain, then by
        their smallest element id.
    fragment_mass : (f,) float64
        Fragment masses [kg].
    fragment_elements : (f,) int64
        Elements per fragment.
    element_fragment : (n,) int64
        Fragment index of each element (-1 for elements of no grain).
    """

    time: float | None
    grain_ids: np.ndarray
    grain_mass: np.ndarray
    element_count: np.ndarray
    bond_count: np.ndarray
    intact_bonds: np.ndarray
    intact_fraction: np.ndarray
    fragment_count: np.ndarray
    largest_fraction: np.ndarray
    detached: np.ndarray
    fragment_grain: np.ndarray
    fragment_mass: np.ndarray
    fragment_elements: np.ndarray
    element_fragment: np.ndarray

    @property
    def grain_count(self) -> int:
        return len(self.grain_ids)

    @property
    def broken_grains(self) -> int:
        """Grains with at least one detached element (the paper's broken grain)."""
        return int(np.count_nonzero(self.detached > 0))

    def fragment_masses(self, relative: bool = False) -> np.ndarray:
        """Masses of all fragments [kg], or as fractions m / M of their grain (``relative``)."""
        if relative:
            return self.fragment_mass / self.grain_mass[self.fragment_grain]
        return self.fragment_mass.copy()

    def fragment_sizes(self, grain_diameter=None) -> np.ndarray:
        """Equivalent size of every fragment: s = (m / M)^(1/3), times D [m] if given.

        ``grain_diameter``: a float or a (g,) array (one per grain row) [m]."""
        s = np.cbrt(self.fragment_masses(relative=True))
        if grain_diameter is not None:
            s = s * np.broadcast_to(np.asarray(grain_diameter, float), (self.grain_count,))[
                self.fragment_grain]
        return s

    def smallest_resolvable_size(self) -> float:
        """s_min = max over grains of (1 / K)^(1/3): no fragment can be finer than one element."""
        return float(np.max(np.cbrt(1.0 / self.element_count))) if self.grain_count else np.nan

    def sieve_curve(self, grain_diameter=None) -> tuple[np.ndarray, np.ndarray]:
        """Cumulative mass fraction passing versus size.

        Returns (sizes, passing): the distinct fragment sizes, ascending (relative s = d / D, or
        metres with ``grain_diameter``), and the fraction of the total grain mass in fragments of
        size <= each.  The last value is 1.
        """
        s = self.fragment_sizes(grain_diameter)
        order = np.argsort(s, kind="stable")
        s = s[order]
        cum = np.cumsum(self.fragment_mass[order]) / self.fragment_mass.sum()
        last = np.r_[np.diff(s) > 1e-12 * max(s[-1], 1e-300), True] if len(s) else np.zeros(0, bool)
        return s[last], cum[last]

    def resolvable(self, n: float) -> bool:
        """True when a fragment of size 1/n of its grain can exist: s_min < 1/n."""
        return self.grain_count > 0 and self.smallest_resolvable_size() < (1.0 / n) * (1 - 1e-12)

    def t_n(self, n: float) -> float | None:
        """Mass fraction in fragments of size <= 1/n of their grain, or None if not resolvable.

        Examples: t_n(2), t_n(3) for 57-element grains; t_n(10) is None there."""
        if not n > 1:
            raise ValueError(f"n = {n!r}: t_n needs n > 1")
        if not self.resolvable(n):
            return None
        s = self.fragment_sizes()
        fine = s <= 1.0 / n * (1 + 1e-12)
        return float(self.fragment_mass[fine].sum() / self.fragment_mass.sum())

    def summary(self) -> dict:
        """System totals: grains, broken grains, fragments, mean intact fraction, t2, t3."""
        return {"grains": self.grain_count, "broken_grains": self.broken_grains,
                "fragments": int(self.fragment_count.sum()),
                "intact_fraction": float(self.intact_bonds.sum() / max(self.bond_count.sum(), 1)),
                "t2": self.t_n(2), "t3": self.t_n(3)}


def analyse_fragments(source, mass=None, bond_i=None, bond_j=None, intact=None,
                      time=None) -> FragmentReport:
    """Fragments of every grain.

    Parameters
    ----------
    source : Simulation or (n,) int array
        A :class:`~granfrag.engine.simulation.Simulation` (all other arguments then come from it),
        or the grain id of each element (-1: none), e.g. read back from saved output.
    mass : (n,) array [kg]
        Element masses (raw-array form).
    bond_i, bond_j : (b,) int arrays
        Bonded element pairs (raw-array form).
    intact : (b,) bool or uint8 array
        1 while the bond holds (raw-array form).
    time : float, optional
        Time [s] to record in the report (default: the simulation's time).

    Returns
    -------
    FragmentReport

    Examples
    --------
    >>> import numpy as np
    >>> rep = analyse_fragments(np.zeros(3, int), np.ones(3), np.array([0, 1]), np.array([1, 2]),
    ...                         np.array([1, 0]))
    >>> int(rep.fragment_count[0]), float(rep.largest_fraction[0]), int(rep.detached[0])
    (2, 0.6666666666666666, 1)
    """
    if hasattr(source, "elements") and hasattr(source, "bonds"):
        el, bd = source.elements, source.bonds
        grain, mass, bond_i, bond_j, intact = el.grain, el.mass, bd.i, bd.j, bd.intact
        time = source.time if time is None else time
    elif mass is None or bond_i is None or bond_j is None or intact is None:
        raise ValueError("analyse_fragments: give a Simulation, or grain, mass, bond_i, bond_j, intact")
    else:
        grain = source
    grain = np.ascontiguousarray(grain, dtype=np.int64)
    mass = np.ascontiguousarray(mass, dtype=np.float64)
    bond_i = np.ascontiguousarray(bond_i, dtype=np.int64)
    bond_j = np.ascontiguousarray(bond_j, dtype=np.int64)
    intact = np.ascontiguousarray(intact, dtype=np.uint8)
    n = len(grain)
    if mass.shape != (n,):
        raise ValueError(f"mass: expected shape ({n},), got {mass.shape}")
    if not (bond_i.shape == bond_j.shape == intact.shape) or bond_i.ndim != 1:
        raise ValueError("bond_i, bond_j and intact must be 1-D arrays of equal length")
    if len(bond_i) and (min(bond_i.min(), bond_j.min()) < 0 or max(bond_i.max(), bond_j.max()) >= n):
        raise ValueError("bond ends must be element ids in [0, n)")

    root, degree, live = fragment_roots(n, bond_i, bond_j, intact, grain)
    member = grain >= 0
    grain_ids, grain_row = np.unique(grain[member], return_inverse=True)
    g = len(grain_ids)
    # fragments: distinct roots of grain elements, ordered by grain row then root id
    roots, element_frag = np.unique(root[member], return_inverse=True)
    frag_grain = grain_row[np.searchsorted(np.flatnonzero(member), roots)]
    element_frag = element_frag.reshape(-1)
    order = np.lexsort((roots, frag_grain))
    rank = np.empty(len(order), dtype=np.int64)
    rank[order] = np.arange(len(order))
    element_frag = rank[element_frag]
    frag_grain = frag_grain[order]
    f = len(roots)
    frag_mass = np.bincount(element_frag, weights=mass[member], minlength=f)
    frag_elements = np.bincount(element_frag, minlength=f).astype(np.int64)

    grain_mass = np.bincount(grain_row, weights=mass[member], minlength=g)
    element_count = np.bincount(grain_row, minlength=g).astype(np.int64)
    bond_count = np.bincount(grain_row, weights=degree[member], minlength=g).astype(np.int64) // 2
    intact_bonds = np.bincount(grain_row, weights=live[member], minlength=g).astype(np.int64) // 2
    detached = np.bincount(grain_row, weights=((degree[member] > 0) & (live[member] == 0)),
                           minlength=g).astype(np.int64)
    fragment_count = np.bincount(frag_grain, minlength=g).astype(np.int64)
    largest = np.zeros(g)
    np.maximum.at(largest, frag_grain, frag_mass)
    with np.errstate(invalid="ignore", divide="ignore"):
        intact_fraction = np.where(bond_count > 0, intact_bonds / np.maximum(bond_count, 1), np.nan)
    element_fragment = np.full(n, -1, dtype=np.int64)
    element_fragment[member] = element_frag
    return FragmentReport(time=None if time is None else float(time), grain_ids=grain_ids,
                          grain_mass=grain_mass, element_count=element_count,
                          bond_count=bond_count, intact_bonds=intact_bonds,
                          intact_fraction=intact_fraction, fragment_count=fragment_count,
                          largest_fraction=largest / grain_mass, detached=detached,
                          fragment_grain=frag_grain, fragment_mass=frag_mass,
                          fragment_elements=frag_elements, element_fragment=element_fragment)

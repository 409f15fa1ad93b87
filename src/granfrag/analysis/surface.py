"""The surface of the grains and the new surface their fracture creates (docs/physics.md section 6).

Each element of a lattice grain owns its Voronoi cell in the lattice; for hcp and fcc of spacing
2 r the cell is the trapezo-rhombic or the rhombic dodecahedron of volume V = 4 sqrt(2) r^3 with
z = 12 faces, for the simple cubic lattice the cube of side 2 r (V = 8 r^3, z = 6).  Every face is
the perpendicular bisector of one nearest-neighbour bond, at distance r from the site, so the cell
is z pyramids of height r, V = z a r / 3, and every face has the area

    a = 3 V / (z r):   a = sqrt(2) r^2 (hcp, fcc),   a = 4 r^2 (cubic).

(All twelve faces of the hcp cell are equal although six are rhombi and six trapezoids;
tests/physics/test_surface.py measures them on scipy's Voronoi tessellation.)

DECISION (the surface of a grain): the exposed facets of its elements, a facet counting as
exposed unless an intact bond of the grain joins its two elements.  A grain of K elements and I
intact bonds has the surface S = a (z K - 2 I); as built (all B bonds intact) S0 = a (z K - 2 B),
the outer surface of the union of its cells (within 3 to 16 % of 4 pi R^2 for R/r = 5 to 10, the
cells' steps on the sphere).  A broken bond opens its facet on both of its elements: the new
surface is 2 a per broken bond, exactly, and S never decreases (a bond never heals).  S / S0 is
the ratio a closed-vessel test sees as the growth of the burning surface.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Nearest neighbours of a site in each lattice (:data:`granfrag.geometry.lattice.LATTICES`).
COORDINATION = {"hcp": 12, "fcc": 12, "cubic": 6}
#: Voronoi cell volume / r^3 of each lattice at spacing 2 r.
CELL_VOLUME = {"hcp": 4.0 * math.sqrt(2.0), "fcc": 4.0 * math.sqrt(2.0), "cubic": 8.0}


def facet_area(lattice: str, element_radius):
    """a = 3 V / (z r) [m^2], the Voronoi face between two bonded elements of radius r [m].

    >>> round(facet_area("hcp", 1.0), 6), facet_area("cubic", 0.5)
    (1.414214, 1.0)
    """
    if lattice not in COORDINATION:
        raise ValueError(f"lattice = {lattice!r}: must be one of {sorted(COORDINATION)}")
    r = np.asarray(element_radius, dtype=float)
    return 3.0 * CELL_VOLUME[lattice] * r ** 2 / COORDINATION[lattice]


@dataclass(frozen=True)
class Surfaces:
    """The grains' surfaces at one time (module doc).

    Attributes
    ----------
    initial : (g,) float64
        S0 of each grain [m^2], all its bonds intact.
    current : (g,) float64
        S of each grain [m^2] now.
    """

    initial: np.ndarray
    current: np.ndarray

    @property
    def ratio(self) -> np.ndarray:
        """(g,) S / S0 per grain."""
        return self.current / self.initial

    @property
    def new(self) -> float:
        """S - S0 of all grains [m^2]."""
        return float(self.current.sum() - self.initial.sum())

    def total_ratio(self, select=None) -> float:
        """sum S / sum S0 over the grains ``select`` (a mask or index; all by default)."""
        sel = slice(None) if select is None else select
        s0 = float(np.sum(self.initial[sel]))
        return float(np.sum(self.current[sel]) / s0) if s0 > 0 else math.nan


def grain_surfaces(report, element_radius: np.ndarray, lattice: str) -> Surfaces:
    """S0 and S of every grain of a :class:`~granfrag.analysis.fragments.FragmentReport`.

    ``element_radius``: (n,) the elements' radii [m] (one radius a grain, as the lattice builds
    them; the grain's mean is used).  S = a (z K - 2 I), S0 = a (z K - 2 B) (module doc).
    """
    member = report.element_fragment >= 0
    rows = report.fragment_grain[report.element_fragment[member]]
    r = np.bincount(rows, weights=np.asarray(element_radius, float)[member],
                    minlength=report.grain_count) / np.maximum(report.element_count, 1)
    a = facet_area(lattice, r)
    z = COORDINATION[lattice]
    k = report.element_count.astype(float)
    return Surfaces(initial=a * (z * k - 2.0 * report.bond_count),
                    current=a * (z * k - 2.0 * report.intact_bonds))

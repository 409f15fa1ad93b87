"""The grains' surface and the new surface of broken bonds (granfrag.analysis.surface,
docs/physics.md section 6).

The facet of a bond is the Voronoi face between its two lattice sites; here the faces are measured
on scipy's Voronoi tessellation of the lattice (an independent construction): a = sqrt(2) r^2 for
hcp and fcc (the cell volume 4 sqrt(2) r^3 = 12 a r / 3), 4 r^2 for the simple cubic lattice."""
import math

import numpy as np
import pytest
from scipy.spatial import Voronoi

import granfrag as gf
from granfrag.analysis.fragments import analyse_fragments
from granfrag.analysis.surface import facet_area, grain_surfaces
from granfrag.geometry import add_grains
from granfrag.geometry.lattice import sphere_lattice


def polygon_area(vertices, normal):
    """Area of a planar convex polygon given in any order, by the shoelace sum."""
    c = vertices.mean(axis=0)
    u = vertices[0] - c
    v = np.cross(normal, u)
    order = np.argsort(np.arctan2((vertices - c) @ v, (vertices - c) @ u))
    p = vertices[order]
    return 0.5 * np.linalg.norm(np.sum(np.cross(p, np.roll(p, -1, axis=0)), axis=0))


def voronoi_faces(points):
    """{(p, q): area} of every bounded Voronoi face of ``points``."""
    vor = Voronoi(points)
    faces = {}
    for (p, q), rv in zip(vor.ridge_points, vor.ridge_vertices):
        if -1 in rv:
            continue
        n = points[q] - points[p]
        faces[(min(p, q), max(p, q))] = polygon_area(vor.vertices[rv], n / np.linalg.norm(n))
    return faces


@pytest.mark.parametrize("lattice, faces, exact", [("hcp", 12, math.sqrt(2.0)),
                                                   ("fcc", 12, math.sqrt(2.0)),
                                                   ("cubic", 6, 4.0)])
def test_facet_is_the_voronoi_face(lattice, faces, exact):
    """The central site's cell has z faces, all of area a (to 1e-9), all facing nearest
    neighbours at 2 r; a scales as r^2."""
    pts = sphere_lattice(4.0, 1.0, lattice)
    centre = int(np.argmin(np.linalg.norm(pts, axis=1)))
    mine = {k: a for k, a in voronoi_faces(pts).items() if centre in k}
    assert len(mine) == faces
    for (p, q), a in mine.items():
        assert np.linalg.norm(pts[p] - pts[q]) == pytest.approx(2.0, rel=1e-9)
        assert a == pytest.approx(exact, rel=1e-9)
        assert facet_area(lattice, 1.0) == pytest.approx(a, rel=1e-9)
    assert facet_area(lattice, 1e-3) == pytest.approx(exact * 1e-6, rel=1e-12)


def one_grain(lattice="hcp", R=5e-3, r=1e-3):
    law = gf.BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                     tensile_strength=10.0, compressive_strength=30.0, cohesion=15.0)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(1e9, 0.2, 2500.0))
    add_grains(b, [[0.0, 0.0, 0.0], [0.03, 0.0, 0.0]], R, r, mat, law, lattice=lattice,
               orientation="aligned")
    return b.build(dt="auto")


@pytest.mark.parametrize("lattice", ["hcp", "fcc", "cubic"])
def test_initial_surface_is_the_outer_surface_of_the_cells(lattice):
    """S0 = the area of the Voronoi faces between the grain's sites and the lattice sites outside
    it (measured on a lattice of radius 9 r around the grain of R/r = 5), and S / S0 = 1 at
    rest with every bond intact."""
    r = 1.0
    big = sphere_lattice(9.0, r, lattice)
    inside = np.linalg.norm(big, axis=1) + r <= 5.0 * r * (1 + 1e-9)
    outer = sum(a for (p, q), a in voronoi_faces(big).items() if inside[p] != inside[q])
    sim = one_grain(lattice, 5.0, 1.0)
    s = grain_surfaces(analyse_fragments(sim), sim.elements.radius, lattice)
    assert s.initial[0] == pytest.approx(outer, rel=1e-9)
    assert np.all(s.ratio == 1.0) and s.new == 0.0


def test_each_broken_bond_adds_its_two_facets():
    """Breaking bonds one at a time (in a random order, across both grains): S grows by exactly
    2 a per bond (to 1e-12 relative), never falls, and S / S0 of all bonds broken is
    z K / (z K - 2 B)."""
    sim = one_grain()
    a = facet_area("hcp", 1e-3)
    rng = np.random.default_rng(4)
    previous = grain_surfaces(analyse_fragments(sim), sim.elements.radius, "hcp")
    for k, bond in enumerate(rng.permutation(sim.bonds.count)):
        sim.bonds.intact[bond] = 0
        now = grain_surfaces(analyse_fragments(sim), sim.elements.radius, "hcp")
        assert now.new - previous.new == pytest.approx(2 * a, rel=1e-9)
        assert now.new == pytest.approx(2 * a * (k + 1), rel=1e-12)
        assert np.all(now.current >= previous.current)
        previous = now
    K, B = 57, 228  # hcp at R/r = 5: 57 elements, 228 bonds (12 K - 2 B = 228 outer facets)
    assert previous.ratio == pytest.approx(12 * K / (12 * K - 2 * B), rel=1e-12)

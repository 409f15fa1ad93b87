"""Grain lattices: element counts from shell geometry, touching pairs, rotations."""
import math
import re

import numpy as np
import pytest

from granfrag.geometry.lattice import (random_rotation, random_rotations, sphere_lattice,
                                       touching_pairs)


@pytest.mark.parametrize("kind, count, bonds, coordination", [
    ("hcp", 57, 228, 12),    # shells 1+12+6+2+18+12+6 within |c| <= 2a
    ("fcc", 55, 216, 12),    # shells 1+12+6+24+12
    ("cubic", 33, 60, 6),    # integer points with i^2+j^2+k^2 <= 4: 1+6+12+8+6
])
def test_counts_at_R_over_r_5(kind, count, bonds, coordination):
    """R/r = 5: |c| <= 4 r = 2 a; the counts follow from the lattice shells (module docstring).

    Bonds counted exactly: hcp 228 per grain (96,672 for the paper's 424 grains), fcc 216, cubic 60;
    the centre element has its full coordination (12, 12, 6)."""
    c = sphere_lattice(5e-3, 1e-3, kind)
    assert len(c) == count
    assert np.all(np.linalg.norm(c, axis=1) + 1e-3 <= 5e-3 * (1 + 1e-9))
    assert np.allclose(c[0], 0.0)
    pairs = touching_pairs(c, 1e-3)
    assert len(pairs) == bonds
    assert np.bincount(pairs.ravel(), minlength=count)[0] == coordination
    d = np.linalg.norm(c[pairs[:, 1]] - c[pairs[:, 0]], axis=1)
    assert np.allclose(d, 2e-3, rtol=1e-9)


@pytest.mark.parametrize("kind", ["hcp", "fcc", "cubic"])
def test_touching_pairs_are_the_engine_cell_search(kind):
    """touching_pairs (scipy's k-d tree, then the cell search's own test) gives exactly the pairs,
    in the same order, of the engine's cell search with a skin of 2 r tolerance: on lattices of
    R/r = 3 to 10, turned and shifted, on random points, and on a row at exactly d = 2 r."""
    from granfrag.engine.neighbours import pairs_within

    def cell_search(x, r, tol=1e-6):
        cutoff = 2.0 * r * (1.0 + tol)
        pi, pj, _ = pairs_within(np.ascontiguousarray(x), np.full(len(x), r), cutoff - 2.0 * r)
        return np.column_stack([pi, pj])

    rng = np.random.default_rng(4)
    inputs = []
    for ratio in (3, 5, 6.5, 10):
        r = 5.4e-3 / ratio
        c = sphere_lattice(5.4e-3, r, kind)
        inputs += [(c, r), (c @ random_rotation(rng).T + rng.normal(size=3) * 0.01, r)]
    inputs += [(rng.uniform(0.0, 1.0, (2000, 3)), 0.03),
               (np.cumsum(np.full((40, 3), [2e-3, 0.0, 0.0]), axis=0), 1e-3)]
    for x, r in inputs:
        expected = cell_search(x, r)
        assert len(expected) > 0
        np.testing.assert_array_equal(touching_pairs(x, r), expected)


@pytest.mark.parametrize("offsets, radius, named", [
    ([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0]], 1.0, "offsets[1]"),
    ([[0.0, 0.0, 0.0], [2.0, np.inf, 0.0]], 1.0, "offsets[1]"),
    ([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]], np.inf, "element_radius"),
    ([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]], 0.0, "element_radius")])
def test_touching_pairs_refuses_what_it_cannot_measure(offsets, radius, named):
    """A non-finite centre or radius is refused with the offending value named (the cell search
    dropped a NaN element silently and never ended on an infinite one)."""
    with pytest.raises(ValueError, match=re.escape(named)):
        touching_pairs(np.array(offsets), radius)


def test_paper_bed_bond_count():
    """424 hcp grains x 228 bonds = 96,672 bonds (the issue's 'about 97,000')."""
    assert 424 * len(touching_pairs(sphere_lattice(5.0, 1.0), 1.0)) == 96672


def test_hcp_nearest_neighbour_spacing_and_layers():
    """hcp: min spacing exactly 2 r; layers at z = 2 r sqrt(2/3) k."""
    c = sphere_lattice(9.0, 1.0, "hcp")
    z = np.unique(np.round(c[:, 2] / (2 * math.sqrt(2 / 3)), 9))
    assert np.allclose(z, np.round(z))
    diff = c[:, None, :] - c[None, :, :]
    d = np.linalg.norm(diff, axis=2) + np.eye(len(c)) * 1e9
    assert d.min() == pytest.approx(2.0, rel=1e-12)


def test_single_element_and_errors():
    """R = r: a single element at the centre; bad arguments are refused."""
    assert sphere_lattice(1.0, 1.0).shape == (1, 3)
    with pytest.raises(ValueError):
        sphere_lattice(1.0, 2.0)
    with pytest.raises(ValueError):
        sphere_lattice(5.0, 1.0, "bcc")
    with pytest.raises(ValueError):
        sphere_lattice(5.0, 1.0, rotation=np.diag([1.0, 1.0, -1.0]))


def test_rotation_keeps_pairs():
    """A rotated lattice has the same distances: same bond count, rotated offsets."""
    rot = random_rotation(3)
    c0 = sphere_lattice(5.0, 1.0)
    c = sphere_lattice(5.0, 1.0, rotation=rot)
    assert np.allclose(c, c0 @ rot.T)
    assert np.array_equal(touching_pairs(c, 1.0), touching_pairs(c0, 1.0))


def test_random_rotations_uniform():
    """Uniform on SO(3): orthogonal, det +1; E[R] = 0 and E[R_zz^2] = 1/3 (5 sigma on 20,000)."""
    m = random_rotations(np.random.default_rng(1), 20000)
    assert np.allclose(np.einsum("nij,nkj->nik", m, m), np.eye(3), atol=1e-12)
    assert np.allclose(np.linalg.det(m), 1.0)
    sigma = 1 / math.sqrt(3 * 20000)
    assert np.all(np.abs(m.mean(axis=0)) < 5 * sigma)
    # Var(R_zz^2) = E[z^4] - 1/9 = 1/5 - 1/9 = 4/45 for a uniform unit vector
    assert abs((m[:, 2, 2] ** 2).mean() - 1 / 3) < 5 * math.sqrt(4 / 45 / 20000)
    assert np.allclose(random_rotation(7), random_rotation(7))


def test_touching_pairs_matches_brute_force():
    """Cell search == all-pairs search on 600 random points (cutoff 2 r (1 + 1e-6))."""
    rng = np.random.default_rng(0)
    x = rng.random((600, 3)) * 0.02
    r = 1e-3
    pairs = touching_pairs(x, r)
    d = np.linalg.norm(x[:, None] - x[None, :], axis=2)
    i, j = np.nonzero(np.triu(d <= 2 * r * (1 + 1e-6), k=1))
    assert len(i) > 50
    assert np.array_equal(pairs, np.column_stack([i, j]))
    assert touching_pairs(x[:1], r).shape == (0, 2)


def _builder():
    import granfrag as gf
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    return b, b.add_material(gf.Material(30e9, 0.2, 2600.0)), gf.BondLaw()


def test_add_grains_masses_ids_and_bonds():
    """Two calls of add_grains: grain ids continue (0, 1 then 2); element mass = rho_g 4/3 pi R^3
    / 57 by default (grain mass conserved), rho 4/3 pi r^3 with element_density='material';
    57 elements and 228 bonds per grain, all of length 2 r; GrainSet bond ranges match the built
    simulation's bond arrays (built without lanes: in lanes the three copies' bonds interleave)."""
    from granfrag.geometry import add_grains
    b, mat, law = _builder()
    g1 = add_grains(b, [[0, 0, 0], [0.02, 0, 0]], 5e-3, 1e-3, mat, law, seed=3,
                    velocities=[1.0, 0.0, 0.0])
    g2 = add_grains(b, [[0, 0.02, 0]], 5e-3, 1e-3, mat, law, element_density="material",
                    grain_density=3000.0)
    assert list(g1.grain_ids) == [0, 1] and list(g2.grain_ids) == [2]
    assert list(g1.first_element) == [0, 57] and list(g2.first_element) == [114]
    m_grain = 2600.0 * 4 / 3 * math.pi * 5e-3**3
    assert np.allclose(g1.grain_mass, m_grain, rtol=1e-14)
    assert g2.grain_mass[0] == pytest.approx(57 * 2600.0 * 4 / 3 * math.pi * 1e-9, rel=1e-14)
    sim = b.build(dt="auto", lanes=False)
    el = sim.elements
    assert el.count == 171 and sim.bonds.count == 3 * 228
    assert np.allclose(el.mass[:114], m_grain / 57) and np.allclose(el.mass[114:], 2600 * 4 / 3 * math.pi * 1e-9)
    assert list(np.bincount(el.grain)) == [57, 57, 57]
    assert np.allclose(el.v[:114], [1, 0, 0]) and np.allclose(el.v[114:], 0)
    first, count = g1.bond_ranges(sim.bonds)
    assert list(first) == list(g1.first_bond) == [0, 228] and list(count) == [228, 228]
    assert list(g2.bond_ranges(sim.bonds)[0]) == list(g2.first_bond) == [456]
    d = np.linalg.norm(el.x[sim.bonds.j] - el.x[sim.bonds.i], axis=1)
    assert np.allclose(d, 2e-3, rtol=1e-12)
    assert np.allclose(el.x[:57].mean(axis=0), 0, atol=1e-12)
    # random orientations differ per grain and are proper rotations
    assert not np.allclose(g1.rotations[0], g1.rotations[1])
    assert np.allclose(np.linalg.det(g1.rotations), 1.0)


def test_add_grains_aligned_and_errors():
    """orientation='aligned' uses the identity; bad options are refused."""
    from granfrag.geometry import add_grains
    b, mat, law = _builder()
    gs = add_grains(b, [[0, 0, 0]], 5e-3, 1e-3, mat, law, lattice="fcc", orientation="aligned")
    assert np.allclose(gs.rotations[0], np.eye(3)) and gs.elements_per_grain == 55
    assert gs.bonds_per_grain == 216
    for bad in (dict(lattice="bcc"), dict(orientation="sideways"), dict(element_density="x"),
                dict(material=5), dict(grain_density=-1.0)):
        kw = dict(material=mat)
        kw.update(bad)
        with pytest.raises(ValueError):
            add_grains(b, [[0, 0, 0]], 5e-3, 1e-3, bond_law=law, **kw)


def test_add_grains_paper_bed_is_fast():
    """The paper's 424 grains: 24,168 elements, 96,672 bonds (timing printed, not asserted)."""
    import time
    from granfrag.geometry import add_grains
    b, mat, law = _builder()
    add_grains(b, [[0, 0, 0]], 5e-3, 1e-3, mat, law)          # load the compiled kernel
    b, mat, law = _builder()
    centres = np.stack(np.meshgrid(*(np.arange(8) * 0.011,) * 3, indexing="ij"), -1).reshape(-1, 3)[:424]
    t0 = time.perf_counter()
    gs = add_grains(b, centres, 5e-3, 1e-3, mat, law, seed=7)
    elapsed = time.perf_counter() - t0
    print(f"\nadd_grains: 424 grains in {elapsed * 1e3:.1f} ms")
    assert b.element_count == 24168 and gs.bond_count.sum() == 96672

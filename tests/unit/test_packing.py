"""Grain packings: overlap-free, inside the cylinder, identical for a seed, counts from geometry."""
from __future__ import annotations

import math

import numpy as np
import pytest

from granfrag.geometry.packing import (PackingError, default_height, lattice_packing,
                                       packing_fraction, random_packing)

R = 1.0e-3
RC = 5.0e-3


def test_random_overlap_free_and_reproducible():
    """RSA: every pair at least 2R + gap apart (to 1e-12 m), inside the walls; same seed, same bits;
    another seed, other centres."""
    gap = 1e-5
    a = random_packing(40, R, RC, default_height(40, R, RC, 0.25), gap=gap, seed=3)
    b = random_packing(40, R, RC, default_height(40, R, RC, 0.25), gap=gap, seed=3)
    c = random_packing(40, R, RC, default_height(40, R, RC, 0.25), gap=gap, seed=4)
    assert np.array_equal(a.centres, b.centres)
    assert not np.allclose(a.centres, c.centres)
    assert a.min_clearance() >= -1e-12
    d = np.sqrt(((a.centres[:, None] - a.centres[None]) ** 2).sum(-1)) + np.eye(40)
    assert d.min() >= 2 * R + gap - 1e-12


def test_fraction_formula():
    """fraction = N 4/3 pi R^3 / (pi R_c^2 z_top) with z_top = max z + R."""
    p = random_packing(20, R, RC, 0.02, seed=1)
    top = p.centres[:, 2].max() + R
    assert p.fraction == pytest.approx(20 * 4 / 3 * math.pi * R ** 3 / (math.pi * RC ** 2 * top), rel=1e-12)
    assert packing_fraction(p.centres, R, RC)[1] == pytest.approx(top)


def test_lattice_layers():
    """Spacing 2R in a disc of reach R_c - R = 4R: layer A (centred) holds the centre, 6 at 2R and
    6 at 2 sqrt3 R (3.46R) and 6 at 4R = 19 sites; 19 grains fill exactly one layer at z = R;
    the 20th starts a second layer.  No two grains closer than 2R."""
    one = lattice_packing(19, R, RC)
    assert np.allclose(one.centres[:, 2], R)
    two = lattice_packing(25, R, RC)
    assert np.sum(two.centres[:, 2] > R * 1.5) == 6
    assert two.min_clearance() >= -1e-12
    dz = two.centres[:, 2].max() - R
    assert dz <= 2 * R * math.sqrt(2 / 3) + 1e-12  # no higher than close packing's layer step


def test_does_not_fit_says_why():
    """50 grains cannot be placed in a cylinder 6R high (they would fill 0.44 of it, above the
    jamming fraction 0.38 of random sequential addition), and not at all in one 3R high (0.89,
    above the densest packing of spheres: refused before any trial)."""
    with pytest.raises(PackingError) as info:
        random_packing(50, R, RC, 6 * R, seed=0)
    e = info.value
    assert e.key == "packing.height" and "fits only" in e.rule and "of grains.count = 50" in e.rule
    n = int(e.rule.split("fits only ")[1].split()[0])
    assert 5 <= n < 50
    with pytest.raises(PackingError) as info:
        random_packing(50, R, RC, 3 * R, seed=0)
    assert info.value.key == "packing.height" and "would fill 0.889" in info.value.rule


def test_cylinder_too_narrow():
    with pytest.raises(PackingError, match="container.diameter"):
        lattice_packing(3, R, 0.9 * R)


def _direct_rsa(count, radius, cylinder_radius, height, gap, seed):
    """Random sequential addition tested against every placed centre, as random_packing drew it
    before the cell grid (the same batches of 512 trials from the same generator)."""
    rng = np.random.default_rng(seed)
    reach, s2 = cylinder_radius - radius, (2.0 * radius + gap) ** 2
    placed, trials = [], 0
    while len(placed) < count:
        rr = reach * np.sqrt(rng.random(512))
        th = 2.0 * math.pi * rng.random(512)
        zz = radius + (height - 2.0 * radius) * rng.random(512)
        for c in np.column_stack([rr * np.cos(th), rr * np.sin(th), zz]):
            trials += 1
            if not placed or np.min(((np.asarray(placed) - c) ** 2).sum(1)) >= s2:
                placed.append(c)
                if len(placed) == count:
                    break
    return np.asarray(placed), trials


@pytest.mark.parametrize("count, fraction, height", [(60, 0.25, None), (30, 0.15, None),
                                                      (12, None, 0.5)])
def test_the_cell_grid_accepts_the_same_trials_as_the_direct_test(count, fraction, height):
    """The cell grid of geometry/rsa.py changes no packing: for the same draws it keeps the same
    trials, in a column at 0.25 and at 0.15 and in a tall sparse one (0.5 m for 12 grains: the
    grid's cells grown beyond 2R + gap to stay within 8 per grain), bit for bit."""
    gap = 0.05 * R
    h = height or default_height(count, R, RC, fraction)
    grid = random_packing(count, R, RC, h, gap=gap, seed=11)
    direct, trials = _direct_rsa(count, R, RC, h, gap, 11)
    assert np.array_equal(grid.centres, direct)
    assert grid.note.startswith(f"{trials} trials")

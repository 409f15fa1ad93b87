"""Small-strain stiffness of a bonded fcc block along [100] against the lattice's exact constants.

Derivation (docs/physics.md sections 2 and 7).  fcc with nearest-neighbour spacing a = 2 r, volume per
element V = a^3 / sqrt(2), 12 bonds along n = (+-1, +-1, 0)/sqrt(2) and permutations.  Under a
uniform small strain e (no element spin, by symmetry) a bond's normal spring stretches by
a (n.e.n) and its shear spring by the tangential part of a e n, so the energy density is

    W = 1/(4 V) sum_12 [k_n a^2 (n.e.n)^2 + k_s a^2 (|e n|^2 - (n.e.n)^2)].

The fcc lattice is a Bravais lattice (every element a centre of inversion), so this affine field
is an exact equilibrium of the interior (Cauchy-Born).  Summing the 12 directions:

    C11 = sqrt(2) (k_n + k_s) / a,   C12 = (k_n - k_s) / (sqrt(2) a),
    E_[100] = (C11 - C12)(C11 + 2 C12) / (C11 + C12),   nu_[100] = C12 / (C11 + C12).

(k_s = 0: E_[100] = 2/3 C11 and nu_[100] = 1/3.)  The block is strained by an affine velocity field
on very heavy elements (1e12 kg: the bond forces do not alter the motion), and the stress is the
virial of its interior elements, sigma = -(1 / 2V) sum_bonds (x_j - x_i) (x) F_j.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from granfrag.geometry.lattice import touching_pairs

R = 1e-3
KN = 2e7
KS = 5e6
LAW = gf.BondLaw(stiffness="explicit", normal_stiffness=KN, shear_stiffness=KS,
                 rate_dependent=False)


def _fcc_block(cubes):
    a = 2 * R
    idx = np.arange(2 * cubes + 1)
    i, j, k = (g.ravel() for g in np.meshgrid(idx, idx, idx, indexing="ij"))
    keep = (i + j + k) % 2 == 0
    return np.column_stack([i[keep], j[keep], k[keep]]) * a / math.sqrt(2)


def test_fcc_block_stiffness_along_100():
    """Uniaxial stress along [100]: strain e = 1e-4 along x with the exact lateral strain
    -nu_[100] e; interior virial stress sigma_xx = E_[100] e within 0.2 % (the 2 % of the issue
    holds with a wide margin: the only errors are O(e) geometric terms), lateral stresses below
    0.2 % of sigma_xx, interior elements in equilibrium (net force < 1e-6 of a bond force)."""
    a = 2 * R
    c11 = math.sqrt(2) * (KN + KS) / a
    c12 = (KN - KS) / (math.sqrt(2) * a)
    e_100 = (c11 - c12) * (c11 + 2 * c12) / (c11 + c12)
    nu_100 = c12 / (c11 + c12)
    x = _fcc_block(4)
    pairs = touching_pairs(x, R)
    n = len(x)
    coordination = np.bincount(pairs.ravel(), minlength=n)
    interior = coordination == 12
    assert n == 365 and interior.sum() == 171   # even-sum points of [0,8]^3, and of [1,7]^3
    rate = 1.0
    strain = 1e-4
    grad = rate * np.diag([1.0, -nu_100, -nu_100])
    centre = x.mean(axis=0)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    b.add_elements(x, R, mat, velocities=(x - centre) @ grad.T, masses=np.full(n, 1e12))
    b.add_bonds(pairs, LAW)
    steps = 400
    sim = b.build(dt=strain / rate / steps)
    sim.step(steps)
    assert sim.time == pytest.approx(strain / rate, rel=1e-12)
    bo = sim.bonds
    dvec = sim.elements.x[bo.j] - sim.elements.x[bo.i]
    tensor = -np.einsum("ba,bc->bac", dvec, bo.force)         # per bond, (x_j - x_i) (x) F_j
    per_element = np.zeros((n, 3, 3))
    np.add.at(per_element, bo.i, tensor)
    np.add.at(per_element, bo.j, tensor)
    volume = a**3 / math.sqrt(2)
    sigma = per_element[interior].mean(axis=0) / (2 * volume)
    assert sigma[0, 0] == pytest.approx(e_100 * strain, rel=2e-3)
    assert abs(sigma[1, 1]) < 2e-3 * sigma[0, 0] and abs(sigma[2, 2]) < 2e-3 * sigma[0, 0]
    bond_force = np.linalg.norm(bo.force, axis=1).max()
    assert np.abs(sim.forces[interior]).max() < 1e-6 * bond_force
    assert bo.intact.all()
    # the lattice is stiffer along [100] than a block with nu = 0 would suggest from C11 alone
    assert e_100 < c11

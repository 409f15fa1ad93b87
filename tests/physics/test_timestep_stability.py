"""Stability of the largest accepted time step for bonded grains (docs/physics.md section 5; issue 12
point 3).

The check accepts dt <= 0.25 min(dt_R, dt_b), dt_b = min(sqrt(m / k_n), sqrt(0.4 m / k_s)).  Velocity
Verlet is stable while omega dt < 2 for every mode.  The fastest modes of a close-packed bonded
lattice are the breathing of an element against its 12 bonds and its rotation against their shear
springs (omega^2 up to 40 k_s / m when all twist it in phase); at the accepted limit both give
omega dt of about 1, a factor 2 inside the bound, whichever of k_n and k_s is larger.

Checked here on a vibrating 57-element grain (random velocities and spins, no contacts, no damping)
at exactly the largest accepted dt, for k_s > k_n in each stiffness mode: "elastic" with nu = -0.3
(k_s = 3.14 k_n), "ratio" with a = 2, "explicit" with k_s = 4 k_n (k_s = k_n and 10 k_n, and
k_s < k_n, behaved the same when this was written: 2-4 % over 20,000 steps).
Over 100,000 steps the total energy stays within 10 % of its start (measured: 3-4 %, the bounded
O((omega dt)^2) oscillation of Verlet's shadow energy; an unstable mode grows by orders of
magnitude within a few hundred steps).
"""
from __future__ import annotations

import numpy as np
import pytest

import granfrag as gf
from granfrag.geometry import add_grains
from reference import (SAFE_FRACTION_DOC, bond_stiffness_elastic, bond_stiffness_ratio, bond_time,
                       rayleigh_time)

R = 1e-3
STRONG = dict(tensile_strength=1e9, compressive_strength=1e9, cohesion=1e9, rate_dependent=False)
#: (k_n, k_s) of each law by docs/physics.md section 2's formulas, restated (tests/reference.py).
STIFFNESS = {"elastic nu=-0.3": bond_stiffness_elastic(30e9, -0.3, R),
             "ratio a=2": bond_stiffness_ratio(30e9, 2.0, R),
             "explicit ks=4kn": (1e7, 4e7)}
LAWS = {
    "elastic nu=-0.3": gf.BondLaw(stiffness="elastic", young_modulus=30e9, poisson_ratio=-0.3, **STRONG),
    "ratio a=2": gf.BondLaw(stiffness="ratio", young_modulus=30e9, shear_ratio=2.0, **STRONG),
    "explicit ks=4kn": gf.BondLaw(stiffness="explicit", normal_stiffness=1e7, shear_stiffness=4e7,
                                  **STRONG),
}


@pytest.mark.parametrize("name", list(LAWS))
def test_vibrating_grain_bounded_at_the_largest_accepted_step(name):
    law = LAWS[name]
    kn, ks = STIFFNESS[name]
    assert law.stiffnesses(R) == pytest.approx((kn, ks), rel=1e-12)
    assert ks >= kn
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(1e9, 0.2, 2600.0))  # soft contacts: the bond limit governs
    gs = add_grains(b, [[0.0, 0.0, 0.0]], 5 * R, R, mat, law, seed=1)
    limits = b.build(dt="auto").limits
    m = gs.grain_mass[0] / 57  # the grain's mass kept (docs/physics.md section 1)
    assert limits.bond == pytest.approx(bond_time(m, kn, ks), rel=1e-12)
    assert limits.rayleigh == pytest.approx(rayleigh_time(R, m / (4 / 3 * np.pi * R**3), 1e9, 0.2),
                                            rel=1e-12)
    assert limits.bond < limits.rayleigh
    assert limits.stable_limit == pytest.approx(SAFE_FRACTION_DOC * limits.bond, rel=1e-15)
    sim = b.build(dt=limits.stable_limit)           # the largest dt the check accepts
    with pytest.raises(ValueError, match="stable limit"):
        b.build(dt=limits.stable_limit * 1.001)
    rng = np.random.default_rng(0)
    sim.elements.v[:] = rng.normal(0.0, 0.01, sim.elements.v.shape)
    sim.elements.w[:] = rng.normal(0.0, 10.0, sim.elements.w.shape)
    e0 = sim.energies()["total"]
    worst = 0.0
    for _ in range(100):
        sim.step(1000)
        worst = max(worst, abs(sim.energies()["total"] / e0 - 1.0))
    assert sim.bonds.intact.all()
    assert worst < 0.1

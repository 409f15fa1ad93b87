"""Pairs whose two sides differ, where a law written with the wrong side's quantity shows.

Every bond of a granfrag grain joins two equal elements, so a lever or a reduced quantity taken from
the wrong element changes nothing there.  docs/physics.md section 2 (AMENDED) writes the bond
torques with the levers s r_i and s r_j, s = d / (r_i + r_j): they add up to d, so the torques
balance the moment of the pair forces and angular momentum is conserved to round-off.  Here a bond
joins elements of radii 1 mm and 2 mm (explicit springs), strained in its normal and both shear
directions and spinning: the total angular momentum about the origin,
L = sum (x m v + I w), I = 2/5 m r^2 evaluated here, stays at its start to round-off; with the
levers swapped it drifts by orders of magnitude more.

Second, a tangential spring's energy: two equal elastic spheres meet obliquely (e = 1, mu = 1: no
dashpot); at the largest tangential load the tangential spring's share, 1/2 |F_t|^2 / k_t with the
Mindlin k_t = 8 G* sqrt(R* delta) evaluated here from the overlap the test measures, is what the
engine's elastic energy holds beyond the Hertz part 2/5 K delta^2.5 (K = 4/3 E* sqrt(R*)).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from reference import hertz_contact_time, reduced


def _angular_momentum(sim):
    el = sim.elements
    inertia = 0.4 * el.mass * el.radius**2
    return (np.cross(el.x, el.mass[:, None] * el.v) + inertia[:, None] * el.w).sum(axis=0)


def test_unequal_bonded_pair_conserves_angular_momentum():
    """Radii 1 and 2 mm, k_n = 1e6, k_s = 5e5 N/m, rest length 2 % shorter than the distance,
    relative velocities along and across the bond, spins of 300-800 rad/s, 2000 steps at 0.02 of
    the bond time: |L(t) - L(0)| < 1e-9 |L(0)| (round-off of sums of ~1e-9 quantities)."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    b.add_elements([[0.0, 0.0, 0.0], [3e-3, 0.0, 0.0]], radii=[1e-3, 2e-3], material=mat,
                   velocities=[[0.01, 0.02, -0.01], [-0.01, -0.03, 0.02]],
                   angular_velocities=[[300.0, -500.0, 800.0], [-400.0, 600.0, 350.0]])
    law = gf.BondLaw(stiffness="explicit", normal_stiffness=1e6, shear_stiffness=5e5,
                     tensile_strength=1e9, compressive_strength=1e9, cohesion=1e9,
                     rate_dependent=False)
    b.add_bonds([[0, 1]], law, rest_length=[0.98 * 3e-3])
    light = 2600.0 * 4.0 / 3.0 * math.pi * 1e-9
    sim = b.build(dt=0.02 * math.sqrt(light / 1e6))
    l0 = _angular_momentum(sim)
    worst = 0.0
    for _ in range(20):
        sim.step(100)
        worst = max(worst, float(np.linalg.norm(_angular_momentum(sim) - l0)))
    assert sim.bonds.intact.all()
    assert np.abs(sim.bonds.shear[0]).max() > 1e-3   # the shear springs are loaded
    assert worst < 1e-9 * float(np.linalg.norm(l0))


def test_sticking_oblique_contact_stores_its_tangential_energy():
    """Two glass spheres (E 48 GPa, nu 0.2, R 10 mm) meet at 1 m/s normal and 0.3 m/s tangential
    relative speed, e = 1, mu = 1, no gravity, about 1000 steps per contact.  At the step of the
    largest tangential force the engine's elastic contact energy equals 2/5 K delta^2.5 +
    1/2 |F_t|^2 / k_t from the test's own overlap and the measured tangential force, within 1e-6
    of the tangential part (measured 1e-13), which is then 6 % of the elastic energy: a wrong k_t
    in the energy alone fails.  Up to then nothing has dissipated (e = 1: no dashpot; a spring
    below its Coulomb limit is conservative; the ledger once booked k_t |v_t|^2 dt / 2 a step
    there).  (The total is not conserved to the integration's accuracy here:
    the stored 1/2 k_t(delta) |xi|^2 of a spring kept as a displacement xi is not the work done on
    it while k_t changes with the overlap, so the booked energy runs up to 1.4 % above its start
    during the contact and ends 0.2 % above it, measured; docs/physics.md section 4 allows the
    displacement form.)"""
    glass = gf.Material(48e9, 0.20, 2800.0)
    radius, v_n, v_t = 0.010, 1.0, 0.3
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=gf.ContactLaw(restitution=1.0, friction=1.0))
    m = b.add_material(glass)
    b.add_elements([[0.0, 0.0, 0.0], [2.0 * radius, 0.0, 0.0]], radii=radius, material=m,
                   velocities=[[0.5 * v_n, 0.5 * v_t, 0.0], [-0.5 * v_n, -0.5 * v_t, 0.0]])
    e_star = glass.young_modulus / (2.0 * (1.0 - glass.poisson_ratio**2))
    g = glass.young_modulus / (2.0 * (1.0 + glass.poisson_ratio))
    g_star = 1.0 / (2.0 * (2.0 - glass.poisson_ratio) / g)
    r_star = reduced(radius, radius)
    k_hertz = 4.0 / 3.0 * e_star * math.sqrt(r_star)
    mass = glass.density * 4.0 / 3.0 * math.pi * radius**3
    t_c = hertz_contact_time(reduced(mass, mass), v_n, e_star, r_star)
    sim = b.build(dt=t_c / 1000.0)
    x, f = sim.elements.x, sim.elements.f
    best = None
    for _ in range(1200):
        sim.step(1)
        e = sim.energies()
        d = x[1] - x[0]
        dist = float(np.linalg.norm(d))
        delta = 2.0 * radius - dist
        if delta <= 0.0:
            continue
        n = d / dist
        f_t = f[1] - (f[1] @ n) * n
        tangential = 0.5 * float(f_t @ f_t) / (8.0 * g_star * math.sqrt(r_star * delta))
        if best is None or tangential > best[0]:
            best = (tangential, 0.4 * k_hertz * delta**2.5, e["elastic_contacts"], e["dissipated"])
    tangential, normal, engine, dissipated = best
    assert dissipated == 0.0
    assert tangential > 0.01 * engine
    assert engine - normal == pytest.approx(tangential, rel=1e-6)

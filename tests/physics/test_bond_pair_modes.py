"""Vibration modes of a bonded pair of equal elements and energy of a vibrating grain.

docs/physics.md sections 2 and 7.  Two elements of mass m, radius r, one bond (k_n, k_s), no gravity:

* normal (breathing) mode: reduced mass m/2, omega_n = sqrt(2 k_n / m);
* shear + rotation mode: with s = (u_j - u_i) - r (theta_i + theta_j) the tangential slip of the
  contact points, m u_j'' = -k_s s, I theta_j'' = r k_s s (I = 2/5 m r^2) give
  s'' = -k_s (2/m + 2 r^2 / I) s = -(7 k_s / m) s, omega_s = sqrt(7 k_s / m).
  Started with zero angular momentum (spins w = -5/2 u/r about n x t), the pair does not orbit and
  the transverse position of j oscillates at omega_s alone.

A wrong sign of the rotation term in v_rel (torques unchanged) gives s'' = +(3 k_s / m) s: the
shear mode grows instead of oscillating, which the second test catches.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from granfrag.geometry import add_grains
from reference import bond_stiffness_ratio

RADIUS = 1e-3
RHO = 2600.0
LAW = gf.BondLaw(stiffness="ratio", young_modulus=30e9, shear_ratio=0.1, rate_dependent=False,
                 tensile_strength=1e9, compressive_strength=1e9, cohesion=1e9)
N_DIR = np.array([1.0, 2.0, 2.0]) / 3.0            # an oblique bond direction
T_DIR = np.array([2.0, 1.0, -2.0]) / 3.0           # perpendicular to it


def _pair(v_i, v_j, w_i=(0, 0, 0), w_j=(0, 0, 0), dt_fraction=0.01):
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, RHO))
    x = np.array([-RADIUS * N_DIR, RADIUS * N_DIR])
    b.add_elements(x, RADIUS, mat, velocities=[v_i, v_j], angular_velocities=[w_i, w_j])
    b.add_bonds([[0, 1]], LAW)
    mass = RHO * 4 / 3 * math.pi * RADIUS**3
    kn, ks = bond_stiffness_ratio(30e9, 0.1, RADIUS)   # docs/physics.md section 2, restated
    assert LAW.stiffnesses(RADIUS) == pytest.approx((kn, ks), rel=1e-12)
    return b.build(dt=dt_fraction * math.sqrt(mass / kn)), mass, kn, ks


def _period(t, s):
    """Mean period from the linearly interpolated zero crossings of s(t) (every second one)."""
    k = np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0)
    tc = t[k] - s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k])
    assert len(tc) >= 11, "fewer than 5 periods recorded"
    return 2.0 * (tc[-1] - tc[0]) / (len(tc) - 1)


def _record(sim, signal, periods, omega):
    steps = int(periods * 2 * math.pi / omega / sim.dt) + 1
    t, s = [sim.time], [signal(sim)]
    for _ in range(steps):
        sim.step(1)
        t.append(sim.time)
        s.append(signal(sim))
    return np.array(t), np.array(s)


def test_normal_mode_frequency_and_energy():
    """omega_n = sqrt(2 k_n / m) within 0.5 % over 8 periods (dt = 0.01 sqrt(m/k_n): the Verlet
    frequency error (omega dt)^2 / 24 ~ 1e-5, the zero crossings interpolated to far better: 1e-3
    is the period's accuracy over 8 periods with margin); the energy, evaluated here from the
    state as 1/2 m (|v_i|^2 + |v_j|^2) + 1/2 k_n (d - 2r)^2 with k_n restated, is conserved to 1e-4
    (the Verlet energy fluctuation (omega dt)^2 / 8 ~ 3e-5) and equals the engine's total at every
    step (1e-9); momentum stays 0 to round-off."""
    u = 0.01
    sim, m, kn, ks = _pair(-u * N_DIR, u * N_DIR)
    omega = math.sqrt(2 * kn / m)
    energy, engine = [], []

    def own_energy(s):
        d = np.linalg.norm(s.elements.x[1] - s.elements.x[0])
        return 0.5 * m * float(np.sum(s.elements.v**2)) + 0.5 * kn * (d - 2 * RADIUS) ** 2

    e0 = own_energy(sim)

    def stretch(s):
        energy.append(own_energy(s))
        engine.append(s.energies()["total"])
        return np.linalg.norm(s.elements.x[1] - s.elements.x[0]) - 2 * RADIUS

    t, s = _record(sim, stretch, 8, omega)
    assert 2 * math.pi / _period(t, s) == pytest.approx(omega, rel=1e-3)
    assert max(abs(np.array(energy) - e0)) < 1e-4 * e0
    assert np.array(engine) == pytest.approx(np.array(energy), rel=1e-9, abs=1e-12 * e0)
    assert np.all(np.abs(sim.momentum) < 1e-12 * m * u)
    assert sim.bonds.intact.all()


def test_shear_rotation_mode_frequency():
    """omega_s = sqrt(7 k_s / m) within 0.5 % over 6 periods, bond along an oblique direction.
    v_j = -v_i = u t, w_i = w_j = -(5/2) u / r (n x t): zero angular momentum, slip rate 7 u."""
    u = 0.01
    spin = -2.5 * u / RADIUS * np.cross(N_DIR, T_DIR)
    sim, m, kn, ks = _pair(-u * T_DIR, u * T_DIR, spin, spin, dt_fraction=0.01)
    omega = math.sqrt(7 * ks / m)
    t, s = _record(sim, lambda s: float(s.elements.x[1] @ T_DIR), 6, omega)
    assert 2 * math.pi / _period(t, s) == pytest.approx(omega, rel=5e-3)
    assert np.linalg.norm(sim.angular_momentum()) < 1e-9 * m * u * RADIUS


def test_vibrating_grain_conserves_energy():
    """A 57-element hcp grain, random orientation, elements given random velocities (zero mean,
    0.05 m/s): no damping, no gravity; total energy (kinetic + bond elastic) stays within 1e-3 of
    its start over 3000 steps at dt = 0.02 sqrt(m/k_n) (the fastest lattice mode, omega <=
    sqrt(2 x 12 k_n / m), gives a Verlet energy fluctuation below (omega dt)^2 / 8 = 1.2e-3);
    linear and angular momentum conserved to round-off."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, RHO))
    gs = add_grains(b, [[0.0, 0.0, 0.0]], 5 * RADIUS, RADIUS, mat, LAW, seed=4)
    rng = np.random.default_rng(2)
    v = rng.normal(0.0, 0.05, (57, 3))
    v -= v.mean(axis=0)
    m = gs.grain_mass[0] / 57
    kn, _ = bond_stiffness_ratio(30e9, 0.1, RADIUS)
    sim = b.build(dt=0.02 * math.sqrt(m / kn))
    sim.elements.v[:] = v   # bonds are unstressed at t = 0, so the initial forces stay valid
    e0 = sim.energies()["total"]
    l0 = sim.angular_momentum()
    energies = []
    for _ in range(30):
        sim.step(100)
        energies.append(sim.energies())
    total = np.array([e["total"] for e in energies])
    assert max(abs(total - e0)) < 1e-3 * e0
    assert min(e["elastic_bonds"] for e in energies) > 0.05 * e0   # energy is exchanged
    assert np.all(np.abs(sim.momentum) < 1e-12 * 57 * m * 0.05)
    assert np.allclose(sim.angular_momentum(), l0, atol=1e-10 * 57 * m * 0.05 * 5 * RADIUS)
    assert sim.bonds.intact.all()

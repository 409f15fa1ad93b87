"""Conservation laws of the engine (docs/physics.md section 7; issue 2 point 7).

- Internal contact forces conserve linear momentum sum m v and angular momentum
  sum (x m v + I w) to round-off: pair forces are equal and opposite, and the torques use levers that
  add up to the centre distance, so velocity Verlet keeps both exactly (up to floating point).
- A settled pile on a frictionless-walled floor carries its whole weight on the floor.
- Without damping or friction the total energy of sim.energies() is conserved up to the O(dt^2)
  error of velocity Verlet.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from reference import rayleigh_time


def _dense_cluster(seed, side=5, radius=1e-3):
    """A cube of side^3 overlapping spheres (lattice spacing 2 r, radii r (1 +- 2 %), jitter 2 %)
    contracting towards its centre, with random spins."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    x = g * 2.0 * radius + rng.uniform(-0.02, 0.02, g.shape) * radius
    x -= x.mean(axis=0)
    r = radius * rng.uniform(0.98, 1.02, len(x))
    v = -20.0 * x + rng.normal(0.0, 0.02, x.shape)
    w = rng.normal(0.0, 20.0, x.shape)
    return x, r, v, w


def test_momentum_conserved_by_internal_forces():
    """125 overlapping spheres, friction mu = 0.3, restitution e = 0.5 (dashpots on), no walls, no
    gravity, 400 steps (about 150 contacts at the start, several neighbour rebuilds):
    |P(t) - P(0)| <= 1e-14 sum m|v| and |L(t) - L(0)| <= 1e-13 (sum |x m v| + sum I|w|), the scale
    of round-off; L about the origin, L = sum x m v + I w."""
    x, r, v, w = _dense_cluster(seed=1)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=gf.ContactLaw(restitution=0.5, friction=0.3))
    m = b.add_material(gf.Material(1e7, 0.25, 2500.0))
    b.add_elements(x, r, material=m, velocities=v, angular_velocities=w)
    sim = b.build(dt="auto")
    el = sim.elements
    p_scale = float(np.sum(el.mass[:, None] * np.abs(el.v)))
    l_scale = float(np.sum(np.abs(np.cross(el.x, el.mass[:, None] * el.v)))
                    + np.sum(el.inertia[:, None] * np.abs(el.w)))
    p0, l0 = sim.momentum.copy(), sim.angular_momentum().copy()
    contacts = len(sim.contact_forces()[0])
    assert contacts > 100
    for _ in range(4):
        sim.step(100)
        assert np.abs(sim.momentum - p0).max() <= 1e-14 * p_scale
        assert np.abs(sim.angular_momentum() - l0).max() <= 1e-13 * l_scale
    assert sim.pairs.builds > 2  # histories were carried through rebuilds
    # the forces and torques of one evaluation balance too (the discrete statement of the above)
    assert np.abs(el.f.sum(axis=0)).max() <= 1e-14 * np.abs(el.f).sum()


def test_pile_floor_force_equals_weight():
    """A square pyramid of 204 equal soft spheres (E 100 kPa, nu 0.3, rho 1000 kg/m^3, r 1 mm;
    layers 8x8 ... 1x1 in the hollows of the layer below) on a floor plane, its base held by four
    frictionless side planes, gravity on, mu = 0.3, e = 0.3, Cundall local damping 0.7.  After
    1200 steps at dt = 0.2 x the Rayleigh time the kinetic energy is below 1e-4 W r and the floor's
    vertical force equals the weight W = sum m g within 1 % (frictionless side planes carry no
    vertical load by construction, so the floor must carry it all)."""
    radius, k = 1e-3, 8
    pts = [((2 * ix - (n - 1)) * radius, (2 * iy - (n - 1)) * radius, radius + layer * math.sqrt(2) * radius)
           for layer in range(k) for n in [k - layer] for ix in range(n) for iy in range(n)]
    soft = gf.Material(1e5, 0.3, 1000.0)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81), contact=gf.ContactLaw(restitution=0.3, friction=0.3))
    m = b.add_material(soft)
    b.add_elements(pts, radius, material=m)
    floor = b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material=soft, friction=0.3, restitution=0.3)
    for normal in ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)):
        b.add_plane(-k * radius * np.asarray(normal, float), normal, material=soft, friction=0.0,
                    restitution=0.3)
    rayleigh = rayleigh_time(radius, soft.density, soft.young_modulus, soft.poisson_ratio)
    sim = b.build(dt=0.2 * rayleigh, local_damping=0.7)
    assert sim.elements.count == 204
    weight = float(sim.elements.mass.sum()) * 9.81
    sim.step(1200)
    assert sim.energies()["kinetic_translational"] < 1e-4 * weight * radius
    assert sim.wall_forces()[floor, 2] == pytest.approx(weight, rel=0.01)


def _gas_energy_deviation(dt_fraction, duration=2e-3, seed=3):
    """Largest |E(t)/E(0) - 1| over a run of 60 elastic, frictionless spheres in a closed box."""
    rng = np.random.default_rng(seed)
    radius = 1e-3
    g = np.stack(np.meshgrid(*[np.arange(4)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)[:60]
    x = (g - 1.5) * 2.8 * radius + rng.uniform(-0.3, 0.3, g.shape) * radius  # no overlaps
    v = rng.normal(0.0, 1.0, x.shape)
    mat = gf.Material(1e8, 0.3, 2500.0)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=gf.ContactLaw(restitution=1.0, friction=0.0))
    m = b.add_material(mat)
    b.add_elements(x, radius, material=m, velocities=v)
    for axis in range(3):
        for sign in (1.0, -1.0):
            normal = np.zeros(3)
            normal[axis] = sign
            b.add_plane(-6.0 * radius * normal, normal, material=mat, friction=0.0, restitution=1.0)
    critical = b.build(dt="auto").limits.critical
    sim = b.build(dt=dt_fraction * critical)
    e0 = sim.energies()["total"]
    steps = int(round(duration / sim.dt))
    deviation = 0.0
    while sim.step_count < steps:
        sim.step(1)
        deviation = max(deviation, abs(sim.energies()["total"] / e0 - 1.0))
    return deviation


def test_gas_energy_conserved_second_order():
    """60 spheres (E 100 MPa, r 1 mm, random velocities ~1 m/s) in a box of six planes, e = 1, mu = 0,
    no gravity, 2 ms (a few collisions per sphere).  The drift, the largest |E(t)/E(0) - 1| of
    sim.energies()["total"] over the run, is bounded: below 5e-4 at dt = 0.1 t_R (the "auto" step,
    t_R the Rayleigh time) and below 1.5e-4 at dt = 0.05 t_R.  It is velocity Verlet's O(dt^2)
    energy error inside contacts: the ratio of the two drifts is 2^p with p = 2 +- 0.4 (measured 4.1,
    and 3.5-4.8 for other seeds)."""
    coarse = _gas_energy_deviation(0.1)
    fine = _gas_energy_deviation(0.05)
    assert coarse < 5e-4
    assert fine < 1.5e-4
    assert 1.6 < math.log2(coarse / fine) < 2.4

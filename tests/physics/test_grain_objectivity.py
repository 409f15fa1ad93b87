"""Objectivity: a rigidly spinning bonded grain creates no spurious bond forces 
(docs/physics.md sections 2, 7).

In a rigid rotation at omega every contact point moves with the body: v_rel = (v_j - v_i) -
(r_i w_i + r_j w_j) x n = omega x (x_j - x_i) - 2 r omega x n = 0, and the stored shear spring is
rotated with n, so nothing accumulates.  A non-objective kernel (spring not rotated, or the spin
term missing) gains about k_s (2 r omega) dt per step, 0.08-0.12 N here, i.e. hundreds of newtons
after thousands of steps.

What remains is physical: the bonds must supply the centripetal force, so a grain that starts
unstressed vibrates about a slightly stretched state, with bond forces of the order of the
centrifugal load.  (Strictly zero forces are impossible at 1000 rad/s; the tests bound the forces
by that load.)  The bond levers are s r_i and s r_j with s = d / (r_i + r_j) (docs/physics.md section
2, amended): they add up to d, so a rigid rotation leaves no tangential slip at all and the torques
balance the pair's moment, which conserves angular momentum to round-off however strained the
bonds are.  The stored shear spring also turns with the pair's mean spin about n (the twist).
"""
from __future__ import annotations

import math

import numpy as np

import granfrag as gf
from granfrag.geometry import add_grains
from reference import bond_stiffness_ratio

R = 1e-3
OMEGA = 1000.0
LAW = gf.BondLaw(stiffness="ratio", young_modulus=30e9, shear_ratio=0.1)
KN, KS = bond_stiffness_ratio(30e9, 0.1, R)  # docs/physics.md section 2, restated


def _spin(sim, axis, centre):
    om = OMEGA * np.asarray(axis, float) / np.linalg.norm(axis)
    sim.elements.v[:] = np.cross(om, sim.elements.x - centre)   # unstressed at t = 0
    sim.elements.w[:] = om
    return om


def _angular_momentum_scale(sim):
    """sum |x m v| + sum I |w| [kg m^2/s]: the scale of the round-off in the angular momentum."""
    el = sim.elements
    return float(np.sum(np.abs(np.cross(el.x, el.mass[:, None] * el.v)))
                 + np.sum(el.inertia[:, None] * np.abs(el.w)))


def _bond_forces(sim):
    b = sim.bonds
    d = np.linalg.norm(sim.elements.x[b.j] - sim.elements.x[b.i], axis=1)
    n = (sim.elements.x[b.j] - sim.elements.x[b.i]) / d[:, None]
    return b.kn * (d - b.rest_length), b.shear, n


def test_spinning_dumbbell_has_no_shear_force():
    """Two bonded elements spinning at 1000 rad/s about z (bond along x), 4000 steps: the normal
    force oscillates in [0, 2 m omega^2 r] (+1 %) about the centripetal m omega^2 r; |F_s| stays
    below 1e-3 m omega^2 r (measured 3e-4: as the bond breathes, the orbit rate of the pair
    changes as 1/d^2 against unchanged spins, a real slip of order 2 omega (d - d0); a rigid pair
    would have none); spin and bond kept."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    b.add_elements([[-R, 0, 0], [R, 0, 0]], R, mat)
    b.add_bonds([[0, 1]], LAW)
    kn = KN
    m = 2600.0 * 4 / 3 * math.pi * R**3
    sim = b.build(dt=0.02 * math.sqrt(m / kn))
    _spin(sim, (0, 0, 1), np.zeros(3))
    centripetal = m * OMEGA**2 * R
    fn_max = fs_max = 0.0
    for _ in range(40):
        sim.step(100)
        fn, fs, _ = _bond_forces(sim)
        fn_max = max(fn_max, abs(fn[0]))
        fs_max = max(fs_max, np.linalg.norm(fs[0]))
    assert 0.5 * centripetal < fn_max < 2.02 * centripetal
    assert fs_max < 1e-3 * centripetal
    assert sim.bonds.intact.all()
    assert np.allclose(sim.elements.w[:, 2], OMEGA, rtol=1e-5)


def test_spinning_grain_keeps_its_bonds():
    """A 57-element hcp grain (R = 5 r, random orientation) spinning at 1000 rad/s about an
    oblique axis for 10,000 steps: no bond lost; every bond force below twice the centrifugal force
    of a hemisphere, 2 (M/2) omega^2 (3R/8) = 2.55 N (a non-objective kernel exceeds it within
    ~25 steps); shear springs stay in the tangent plane (|F_s . n| < 1e-9 |F_s|); angular
    momentum conserved to round-off (1e-13 of sum |x m v| + I |w|) and the mean element spin within 2e-3 of 1000 rad/s (the centrifugal
    stretch, ~1e-5 of the grain size, changes the moment of inertia and the spin shares in the
    vibration)."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    gs = add_grains(b, [[0.0, 0.0, 0.0]], 5 * R, R, mat, LAW, seed=1)
    m = gs.grain_mass[0] / 57
    kn, ks = KN, KS
    sim = b.build(dt=0.02 * math.sqrt(m / kn))
    om = _spin(sim, (1.0, -2.0, 3.0), np.zeros(3))
    scale = _angular_momentum_scale(sim)
    l0 = sim.angular_momentum()
    bound = 2 * 0.5 * gs.grain_mass[0] * OMEGA**2 * 3 * 5 * R / 8
    assert ks * 2 * R * OMEGA * sim.dt * 25 > bound       # what a non-objective kernel would gain
    worst = 0.0
    for _ in range(100):
        sim.step(100)
        fn, fs, n = _bond_forces(sim)
        worst = max(worst, np.max(np.hypot(fn, np.linalg.norm(fs, axis=1))))
        fs_norm = np.linalg.norm(fs, axis=1)
        assert np.all(np.abs(np.einsum("ij,ij->i", fs, n)) <= 1e-9 * fs_norm + 1e-300)
    assert worst < bound
    assert sim.bonds.intact.all() and sim.broken_bond_count == 0
    assert np.abs(sim.angular_momentum() - l0).max() <= 1e-13 * scale
    assert np.allclose(sim.elements.w.mean(axis=0), om, rtol=0, atol=2e-3 * OMEGA)


def test_strained_spinning_pair_conserves_angular_momentum():
    """A bond stretched by 1e-3 d0 and sheared by a spring of 0.5 k_n 1e-3 d0 normal to it, both
    elements in rigid rotation at 1000 rad/s about an oblique axis, 10,000 steps: angular momentum
    conserved to round-off (1e-13 of sum |x m v| + I |w|; levers r_i and r_j, which add up to
    d0 rather than d, leave a torque 1e-3 d0 |F_s| and a drift of about 1e-4 of L here), the shear
    spring stays in the tangent plane (|F_s . n| < 1e-9 |F_s|) and bounded (below 3 times its
    start: the pair vibrates in its shear and normal modes)."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    n0 = np.array([1.0, 2.0, 2.0]) / 3.0
    t0 = np.array([2.0, 1.0, -2.0]) / 3.0
    b.add_elements([-R * n0, R * n0], R, mat)
    b.add_bonds([[0, 1]], LAW, rest_length=2 * R * (1 - 1e-3))
    kn = KN
    m = 2600.0 * 4 / 3 * math.pi * R**3
    sim = b.build(dt=0.02 * math.sqrt(m / kn))
    shear0 = 0.5 * kn * 2e-3 * R
    sim.bonds.shear[0] = shear0 * t0
    _spin(sim, (3.0, -1.0, 2.0), np.zeros(3))
    l0 = sim.angular_momentum()
    scale = _angular_momentum_scale(sim)
    lengths = []
    for _ in range(100):
        sim.step(100)
        fn, fs, n = _bond_forces(sim)
        lengths.append(np.linalg.norm(fs[0]))
        assert abs(fs[0] @ n[0]) <= 1e-9 * lengths[-1]
    assert sim.bonds.intact.all()
    assert np.abs(sim.angular_momentum() - l0).max() <= 1e-13 * scale
    assert max(lengths) < 3 * shear0


def test_shear_spring_turns_with_the_mean_spin_about_the_bond():
    """The twist: a pair bonded along x, its shear spring 1 N along y, the elements spinning about
    the bond axis at w_i = 1000 and w_j = 3000 rad/s and otherwise at rest.  The spins about n add
    nothing to v_rel ((w x n) = 0), so in the first step the spring only turns, by the mean spin
    2000 dt about x (docs/physics.md section 2, amended): checked to round-off (1e-15), and so is its
    length.  (Over many steps there is no simple closed form: the spring turns with the spins while
    the translational shear vibration of the centres keeps its plane in space, as a Foucault
    pendulum does.)"""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    b.add_elements([[-R, 0, 0], [R, 0, 0]], R, mat, angular_velocities=[[OMEGA, 0, 0], [3 * OMEGA, 0, 0]])
    b.add_bonds([[0, 1]], LAW)
    kn = KN
    m = 2600.0 * 4 / 3 * math.pi * R**3
    sim = b.build(dt=0.02 * math.sqrt(m / kn))
    sim.bonds.shear[0] = (0.0, 1.0, 0.0)
    sim.step(1)
    a = 2 * OMEGA * sim.dt
    np.testing.assert_allclose(sim.bonds.shear[0], [0.0, math.cos(a), math.sin(a)], rtol=0, atol=1e-15)

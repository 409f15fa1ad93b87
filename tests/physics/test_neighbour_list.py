"""The Verlet-list engine against a brute-force all-pairs reference, and thread-count independence.

The reference (tests/reference.py) evaluates the contact law of docs/physics.md section 4 over every pair
with plain numpy and keeps its own tangential springs; it is fed the engine's positions and
half-step velocities each step, so the two must agree to round-off as long as the neighbour list
misses no contact and carries every tangential history through its rebuilds.
"""
from __future__ import annotations

import numba
import numpy as np
import pytest

import granfrag as gf
from reference import all_pairs_contact_forces, history_matrix

GRAVITY = (0.0, 0.0, -9.81)


def _random_dense_system(seed, n=100, skin_fraction=0.05):
    """n spheres of two materials, radii 1 mm (1 +- 10 %), packed into a cube so that most touch
    (overlaps up to about 5 % of r), random velocities 0.05 m/s and spins 50 rad/s; mu = 0.3,
    e = 0.5.  A small skin forces frequent rebuilds."""
    rng = np.random.default_rng(seed)
    radius = 1e-3
    side = int(np.ceil(n ** (1.0 / 3.0)))
    g = np.stack(np.meshgrid(*[np.arange(side)] * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    g = g[rng.permutation(len(g))[:n]]
    x = g * 1.95 * radius + rng.uniform(-0.05, 0.05, (n, 3)) * radius
    r = radius * rng.uniform(0.9, 1.1, n)
    b = gf.SystemBuilder(gravity=GRAVITY, contact=gf.ContactLaw(restitution=0.5, friction=0.3))
    stiff = b.add_material(gf.Material(5e7, 0.25, 2500.0))
    soft = b.add_material(gf.Material(2e7, 0.35, 1500.0))
    half = n // 2
    b.add_elements(x[:half], r[:half], material=stiff, velocities=rng.normal(0, 0.05, (half, 3)),
                   angular_velocities=rng.normal(0, 50.0, (half, 3)))
    b.add_elements(x[half:], r[half:], material=soft, velocities=rng.normal(0, 0.05, (n - half, 3)),
                   angular_velocities=rng.normal(0, 50.0, (n - half, 3)))
    return b.build(dt="auto", skin=skin_fraction * radius)


def _reference(sim, x, v, w, history, dt, v_pred=None, w_pred=None, old_pair_force=None):
    el = sim.elements
    e_star, g_star = sim.contact_tables
    law = sim.contact_law
    return all_pairs_contact_forces(x, v, w, el.radius, el.mass, el.material, e_star, g_star,
                                    law.alpha, law.friction, history, dt, gravity=GRAVITY,
                                    v_pred=v_pred, w_pred=w_pred, old_pair_force=old_pair_force)


def _assert_close(engine, reference, what):
    scale = np.abs(reference).max()
    err = np.abs(engine - reference).max()
    assert err <= 1e-12 * scale, f"{what}: max error {err:.3g} vs scale {scale:.3g}"


@pytest.mark.parametrize("seed", [11, 12])
def test_forces_match_all_pairs_reference_through_rebuilds(seed):
    """Random dense configurations (100 spheres, about 150 contacts): the element forces and torques
    of the engine equal the all-pairs reference to 1e-12 of the largest value, at t = 0 and at every
    one of 150 steps, with the reference keeping its own tangential springs; the engine's springs
    equal the reference's to 1e-12 of the largest; the Verlet list was rebuilt several times."""
    sim = _random_dense_system(seed)
    el, dt = sim.elements, sim.dt
    n = el.count
    f, t, history, pair_force = _reference(sim, el.x, el.v, el.w, np.zeros((n, n, 3)), 0.0)
    _assert_close(el.f, f, "force at t = 0")
    _assert_close(el.t, t, "torque at t = 0")
    contacts = len(sim.contact_forces()[0])
    assert contacts > 100
    for step in range(150):
        v_half = el.v + (0.5 * dt / el.mass)[:, None] * el.f
        w_half = el.w + (0.5 * dt / el.inertia)[:, None] * el.t
        v_pred = v_half + (0.5 * dt / el.mass)[:, None] * el.f
        w_pred = w_half + (0.5 * dt / el.inertia)[:, None] * el.t
        sim.step(1)
        f, t, history, pair_force = _reference(sim, el.x, v_half, w_half, history, dt, v_pred,
                                               w_pred, pair_force)
        _assert_close(el.f, f, f"force at step {step + 1}")
        _assert_close(el.t, t, f"torque at step {step + 1}")
    p = sim.pairs
    _assert_close(history_matrix(n, p.i, p.j, p.history), history, "tangential springs")
    assert np.abs(history).max() > 0.0
    assert sim.pairs.builds >= 3


def _run_frictional_system(threads, steps=300):
    numba.set_num_threads(threads)
    sim = _random_dense_system(seed=5, n=120, skin_fraction=0.1)
    sim.serial_below = 0  # 120 elements: run the parallel kernels all the same
    sim.step(steps)
    p = sim.pairs
    return (sim.elements.x.copy(), sim.elements.v.copy(), sim.elements.w.copy(),
            sim.elements.f.copy(), history_matrix(sim.elements.count, p.i, p.j, p.history),
            sim.elements.dissipated.copy())


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_same_bits_with_one_and_two_threads():
    """A dense frictional system (120 spheres, mu = 0.3, e = 0.5, gravity) run 300 steps with
    numba.set_num_threads(1) and with 2: positions, velocities, spins, forces, tangential springs
    and dissipated energies are bit-for-bit identical (pair forces per pair, gathered per element
    in a fixed order; no thread-count-dependent reduction)."""
    before = numba.get_num_threads()
    try:
        one = _run_frictional_system(1)
        two = _run_frictional_system(2)
    finally:
        numba.set_num_threads(before)
    for a, b in zip(one, two):
        assert np.array_equal(a, b)
    assert not np.array_equal(one[0], _random_dense_system(seed=5, n=120).elements.x)  # it moved

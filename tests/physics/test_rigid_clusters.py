"""Rigid clusters (engine/rigid.py, protocols/rigid.py): a grain moved as one rigid body keeps its
shape, obeys Newton's laws for its translation and Euler's for its rotation, comes to rest on the
floor carrying its weight, and takes a time step set by its mass and inertia; bonds switched on
at its rest carry no load at the switch (docs/physics.md section 5)."""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from granfrag.engine.rigid import rigid_bodies, rigid_time_scale
from granfrag.geometry.grains import add_grains
from granfrag.protocols.rigid import RigidClusters, cluster_pairs
from granfrag.scenario.rigid_bed import bonded_state

R, r = 3e-3, 1e-3  # 13 hcp elements a grain


def _grain_builder(centres, gravity=(0.0, 0.0, -9.81), floor=True, friction=0.3):
    b = gf.SystemBuilder(gravity=gravity, contact=gf.ContactLaw(restitution=0.5, friction=friction))
    mat = b.add_material(gf.Material(1e9, 0.2, 2500.0))
    law = gf.BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                     tensile_strength=2.0, compressive_strength=6.0, cohesion=3.0)
    scratch = gf.SystemBuilder(gravity=gravity)
    scratch.add_material(gf.Material(1e9, 0.2, 2500.0))
    grains = add_grains(scratch, np.asarray(centres, float), R, r, 0, law, seed=3)
    x = grains.element_positions()
    k = int(grains.element_count[0])
    b.add_elements(x, r, material=mat, masses=np.repeat(grains.grain_mass / k, k),
                   grain=np.repeat(grains.grain_ids, k))
    if floor:
        b.add_plane((0, 0, 0), (0, 0, 1), gf.Material(200e9, 0.3, 7800.0), friction=friction)
    return b, grains


def test_inertia_tensor_of_a_dumbbell_by_hand():
    """Two elements of mass m, own inertia I at +-a on x: M = 2m, X = 0,
    J = diag(2I, 2I + 2ma^2, 2I + 2ma^2); its farthest element's lever is a, so
    m_eff = 1 / (1/M + a^2/J_min) with J_min = 2I, and the time scale dt_R sqrt(m_eff / m)."""
    m, inertia, a = 2.0, 0.3, 1.5
    x = np.array([[-a, 0.0, 0.0], [a, 0.0, 0.0]])
    total, centre, offsets, jinv = rigid_bodies(x, np.array([m, m]), np.array([inertia, inertia]),
                                                np.array([0]), np.array([2]))
    assert total[0] == 2 * m and np.allclose(centre[0], 0.0) and np.allclose(offsets, x)
    assert np.allclose(np.linalg.inv(jinv[0]), np.diag([2 * inertia, 2 * inertia + 2 * m * a * a,
                                                         2 * inertia + 2 * m * a * a]))
    m_eff = 1.0 / (1.0 / (2 * m) + a * a / (2 * inertia))
    scale = rigid_time_scale(1e-6, np.array([m, m]), offsets, total, jinv, np.array([0]),
                             np.array([2]))
    assert scale == pytest.approx(1e-6 * math.sqrt(m_eff / m), rel=1e-12)


def test_a_spinning_grain_in_free_fall_keeps_its_shape_and_obeys_newton_and_euler():
    """No contact, gravity g: after n steps of dt the centre's velocity is g n dt exactly (to
    rounding), its height x0 - g dt^2 n(n+1)/2 (the leapfrog's drift after each kick); the
    angular momentum about the centre stays what it was, every element distance stays the
    template's (to 1e-12 r), and the rotational energy 1/2 omega . L changes less than 1e-6
    over a turn of about a radian (Allen & Tildesley 2017, 3.3)."""
    b, grains = _grain_builder([[0.0, 0.0, 0.05]], floor=False)
    sim = b.build(dt="auto")
    el = sim.elements
    rigid = RigidClusters(sim, grains.first_element, grains.element_count)
    omega = np.array([30.0, -50.0, 80.0])  # rad/s, a general axis: the grain tumbles
    d = el.x - rigid.centre[0]
    el.v[:] = np.cross(omega, d)
    el.w[:] = omega
    pairs = cluster_pairs(grains.first_element, grains.element_count, el.x, 2.01 * r)
    before = np.linalg.norm(el.x[pairs[:, 1]] - el.x[pairs[:, 0]], axis=1)
    z0 = rigid.centre[0, 2]
    rigid.step(1)  # the momenta are read from the elements at each step() call
    L0 = rigid.momentum[0].copy()
    energy0 = 0.5 * float(rigid.momentum[0] @ el.w[0])
    n = 400
    rigid.step(n - 1)
    dt, g = rigid.dt, 9.81
    assert rigid.velocity[0] == pytest.approx([0.0, 0.0, -g * n * dt], abs=1e-12)
    assert rigid.centre[0, 2] == pytest.approx(z0 - g * dt * dt * n * (n + 1) / 2, rel=1e-9)
    assert np.allclose(rigid.momentum[0], L0, rtol=1e-12, atol=1e-18)
    after = np.linalg.norm(el.x[pairs[:, 1]] - el.x[pairs[:, 0]], axis=1)
    assert np.max(np.abs(after - before)) < 1e-12 * r
    turned = np.linalg.norm(omega) * n * dt
    assert 0.2 < turned < 3.0
    energy = 0.5 * float(rigid.momentum[0] @ el.w[0])
    assert energy == pytest.approx(energy0, rel=1e-6)


def test_a_grain_settles_on_the_floor_carrying_its_weight():
    """A grain dropped 1 mm onto the floor, with local damping and kinetic damping, comes to rest
    (root-mean-square speed below 1 mm/s over 2 ms) with the floor pushing up its weight M g
    within 0.5 %, and no element of it closer than its template neighbours (no pair of its own
    is in the contact list)."""
    from granfrag.protocols.settle import settle_until_at_rest

    b, grains = _grain_builder([[0.0, 0.0, R + 1e-3]])
    sim = b.build(dt="auto")
    rigid = RigidClusters(sim, grains.first_element, grains.element_count, damping=0.3)
    assert sim.pairs.count == 0  # one grain: every listed pair would be its own
    result = settle_until_at_rest(rigid, 1e-3, 0.5, min_time=5e-3, kinetic_damping=True)
    assert result.converged
    sim.evaluate(rigid.dt)
    floor = float(sim.walls.force[:, 0, 2].sum())
    weight = float(grains.grain_mass[0]) * 9.81
    assert floor == pytest.approx(weight, rel=5e-3)
    assert rigid.dt > 2.0 * sim.limits.stable_limit, (rigid.dt, sim.limits.stable_limit)


def test_bonds_switched_on_at_rest_carry_no_load():
    """bonded_state takes each bond's rest length from the positions: the bonds of grains built
    from it have F_n = k_n (d - d0) = 0 and no shear at the switch, whatever the positions (here
    a grain stretched by 1 % along x, which the template's rest lengths would load)."""
    from granfrag.geometry.statistics import bond_load_ratio

    law = gf.BondLaw(stiffness="elastic", young_modulus=1e9, poisson_ratio=0.2,
                     tensile_strength=2.0, compressive_strength=6.0, cohesion=3.0)
    scratch = gf.SystemBuilder()
    mat = scratch.add_material(gf.Material(1e9, 0.2, 2500.0))
    grains = add_grains(scratch, np.array([[0.0, 0.0, 0.01]]), R, r, mat, law, seed=3)
    x = grains.element_positions() * np.array([1.01, 1.0, 1.0])
    for state, loaded in ((bonded_state(grains, x), False),
                          ({**bonded_state(grains, x), "rest_length": None}, True)):
        b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
        mat = b.add_material(gf.Material(1e9, 0.2, 2500.0))
        if state["rest_length"] is None:  # the template's own lengths
            t = grains.template
            state["rest_length"] = np.linalg.norm(t[grains.template_pairs[:, 1]]
                                                  - t[grains.template_pairs[:, 0]], axis=1)
        add_grains(b, grains.centres, R, r, mat, law, seed=3, rotations=grains.rotations,
                   state=state)
        sim = b.build(dt="auto")
        ratio = bond_load_ratio(sim)
        assert (ratio > 0.1) if loaded else (ratio == 0.0), ratio
        if not loaded:
            assert np.max(np.abs(sim.elements.f)) == 0.0


def test_the_rigid_step_is_the_asked_fraction_of_the_contact_time_scale():
    """``step`` (``[bed] rigid_step``) scales the rigid clusters' time step and nothing else: at
    0.5 the limit is half the time scale, to the bit; outside (0, 1] it is refused by name."""
    b, grains = _grain_builder([[0.0, 0.0, 3.1e-3], [0.0, 0.0, 9.3e-3]])
    full = RigidClusters(b.build(dt="auto"), grains.first_element, grains.element_count)
    b, grains = _grain_builder([[0.0, 0.0, 3.1e-3], [0.0, 0.0, 9.3e-3]])
    half = RigidClusters(b.build(dt="auto"), grains.first_element, grains.element_count,
                         step=0.5)
    assert half.dt == 0.5 * full.dt and half.limits.stable_limit == 0.5 * full.limits.stable_limit
    for bad in (0.0, 1.5):
        b, grains = _grain_builder([[0.0, 0.0, 3.1e-3]])
        with pytest.raises(ValueError, match="step = "):
            RigidClusters(b.build(dt="auto"), grains.first_element, grains.element_count,
                          step=bad)

"""SystemBuilder and parameter-record validation: every bad input is refused with a ValueError that
names the offending item, before anything runs; good input gives the documented arrays."""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf

GLASS = gf.Material(48e9, 0.20, 2800.0)


def _builder():
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    m = b.add_material(GLASS)
    b.add_elements([[0.0, 0.0, 0.0], [0.03, 0.0, 0.0]], radii=0.01, material=m)
    return b


def test_element_arrays():
    """Masses default to rho 4/3 pi r^3, inertia is 2/5 m r^2, velocities are stored as given,
    grain ids default to -1 (to 1e-15)."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    m = b.add_material(GLASS)
    ids = b.add_elements([[0, 0, 0], [0.05, 0, 0]], radii=[0.01, 0.02], material=m,
                         velocities=[[1, 2, 3], [4, 5, 6]], angular_velocities=[[0, 0, 7], [0, 0, 8]])
    sim = b.build(dt="auto")
    el = sim.elements
    assert list(ids) == [0, 1]
    mass = GLASS.density * 4.0 / 3.0 * math.pi * np.array([0.01, 0.02]) ** 3
    assert el.mass == pytest.approx(mass, rel=1e-15)
    assert el.inertia == pytest.approx(0.4 * mass * np.array([0.01, 0.02]) ** 2, rel=1e-15)
    assert np.array_equal(el.v, [[1, 2, 3], [4, 5, 6]])
    assert np.array_equal(el.w, [[0, 0, 7], [0, 0, 8]])
    assert np.array_equal(el.grain, [-1, -1])


@pytest.mark.parametrize("call, match", [
    (lambda b: b.add_elements([[0, 0, 0]], radii=0.0, material=0), "radii"),
    (lambda b: b.add_elements([[0, 0, 0]], radii=0.01, material=5), "material"),
    (lambda b: b.add_elements([[0, 0, 0]], radii=0.01, material=0, masses=-1.0), "masses"),
    (lambda b: b.add_elements([[0, 0, 0]], radii=0.01, material=0, velocities=[[1, 2]]), "velocities"),
    (lambda b: b.add_plane((0, 0, 0), (0, 0, 1), material=GLASS, friction=-0.1), "friction"),
    (lambda b: b.add_plane((0, 0, 0), (0, 0, 0), material=GLASS), "normal"),
    (lambda b: b.add_cylinder(0.0, material=GLASS), "cylinder radius"),
    (lambda b: b.set_piston(0, 1.0, [0.0], [1.0]), "piston wall"),
    (lambda b: b.build(dt="auto", local_damping=1.0), "local_damping"),
    (lambda b: b.build(dt="auto", skin=0.0), "skin"),
])
def test_builder_refuses_bad_input(call, match):
    """Each bad argument raises ValueError whose message names it."""
    with pytest.raises(ValueError, match=match):
        call(_builder())


@pytest.mark.parametrize("kwargs, match", [
    (dict(mass=0.0, times=[0.0], values=[1.0]), "piston mass"),
    (dict(mass=1.0, times=[0.0, 0.0], values=[1.0, 2.0]), "increase"),
    (dict(mass=1.0, times=[0.0, 1.0], values=[1.0]), "equal length"),
    (dict(mass=1.0, times=[0.0], values=[1.0], mode="pressure"), "mode"),
])
def test_piston_validation(kwargs, match):
    """A piston needs a positive mass, a strictly increasing table of matching length, a known mode."""
    b = _builder()
    top = b.add_plane((0, 0, 0.1), (0, 0, -1), material=GLASS)
    with pytest.raises(ValueError, match=match):
        b.set_piston(top, **kwargs)


def test_piston_on_cylinder_refused():
    """Only a plane can be a piston."""
    b = _builder()
    wall = b.add_cylinder(0.1, material=GLASS)
    with pytest.raises(ValueError, match="piston wall"):
        b.set_piston(wall, 1.0, [0.0], [1.0])


def test_build_without_elements_or_material():
    """Building with no material, or no elements, is refused."""
    with pytest.raises(ValueError, match="material"):
        gf.SystemBuilder().build()
    b = gf.SystemBuilder()
    b.add_material(GLASS)
    with pytest.raises(ValueError, match="elements"):
        b.build()


def test_bond_validation():
    """A bond needs two distinct existing elements, and a pair is bonded at most once."""
    law = gf.BondLaw(stiffness="explicit", normal_stiffness=1e6, shear_stiffness=1e5)
    for pairs, match in (([[0, 0]], "distinct"), ([[0, 7]], "distinct"), ([[0, 1], [1, 0]], "twice")):
        b = _builder()
        b.add_bonds(pairs, law)
        with pytest.raises(ValueError, match=match):
            b.build(dt="auto")


@pytest.mark.parametrize("args, match", [
    ((0.0, 0.2, 1000.0), "young_modulus"),
    ((1e9, 0.5, 1000.0), "poisson_ratio"),
    ((1e9, -1.0, 1000.0), "poisson_ratio"),
    ((1e9, 0.2, 0.0), "density"),
])
def test_material_validation(args, match):
    """E > 0, -1 < nu < 0.5, rho > 0."""
    with pytest.raises(ValueError, match=match):
        gf.Material(*args)


@pytest.mark.parametrize("kwargs, match", [
    (dict(restitution=0.0), "restitution"),
    (dict(restitution=1.2), "restitution"),
    (dict(friction=-0.1), "friction"),
    (dict(tangential="linear"), "tangential"),
    (dict(tangential="constant"), "tangential_stiffness"),
])
def test_contact_law_validation(kwargs, match):
    """0 < e <= 1, mu >= 0, a known tangential model, k_t > 0 for the constant model."""
    with pytest.raises(ValueError, match=match):
        gf.ContactLaw(**kwargs)


def test_rigid_wall_material():
    """Material(inf, nu) is a rigid wall: a sphere-wall contact then has E* = E_s / (1 - nu_s^2)."""
    b = _builder()
    b.add_plane((0, 0, -0.01), (0, 0, 1), material=gf.Material(math.inf, 0.3))
    sim = b.build(dt="auto")
    assert sim.walls.e_star[0, 0] == pytest.approx(GLASS.young_modulus / (1 - 0.2**2), rel=1e-15)

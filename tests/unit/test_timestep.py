"""The critical time step and its enforcement (docs/physics.md section 5).

    dt_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766),   dt_b = sqrt(m / k_n),
    refused above 0.25 x min(dt_R, dt_b); "auto" = 0.1 x min(dt_R, dt_b) (the fractions of
    docs/physics.md section 5 and docs/scenario.md, restated in tests/reference.py).
"""
from __future__ import annotations

import math

import pytest

import granfrag as gf
from granfrag.engine.timestep import resolve_time_step, time_step_limits
from reference import AUTO_FRACTION_DOC as AUTO_FRACTION
from reference import SAFE_FRACTION_DOC as SAFE_FRACTION
from reference import bond_time, rayleigh_time

GLASS = gf.Material(48e9, 0.20, 2800.0)
R = 0.01


def _rayleigh(material, r):
    return rayleigh_time(r, material.density, material.young_modulus, material.poisson_ratio)


def _two_spheres(bonded=False):
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    m = b.add_material(GLASS)
    b.add_elements([[0.0, 0.0, 0.0], [2.0 * R, 0.0, 0.0]], radii=R, material=m)
    if bonded:
        b.add_bonds([[0, 1]], gf.BondLaw(stiffness="explicit", normal_stiffness=1e9,
                                         shear_stiffness=1e8))
    return b


def test_rayleigh_time_by_hand():
    """Glass sphere r = 10 mm: dt_R = pi r sqrt(rho/G) / (0.1631 nu + 0.8766) = 12.93 us (to 1e-12);
    no bonds: the bond time is inf."""
    mass = GLASS.density * 4.0 / 3.0 * math.pi * R**3
    limits = time_step_limits([R], [mass], [GLASS.young_modulus], [GLASS.poisson_ratio])
    assert limits.rayleigh == pytest.approx(_rayleigh(GLASS, R), rel=1e-12)
    assert limits.rayleigh == pytest.approx(12.93e-6, rel=1e-3)
    assert math.isinf(limits.bond)
    assert limits.stable_limit == pytest.approx(SAFE_FRACTION * limits.rayleigh, rel=1e-15)


def test_bond_time_by_hand():
    """A bond of k_n = 1e9 N/m between two 11.7 g glass spheres: dt_b = sqrt(m / k_n) = 3.43 us,
    smaller than dt_R, so it sets the critical step."""
    sim = _two_spheres(bonded=True).build(dt="auto")
    mass = GLASS.density * 4.0 / 3.0 * math.pi * R**3
    assert sim.limits.bond == pytest.approx(math.sqrt(mass / 1e9), rel=1e-12)
    assert sim.limits.critical == sim.limits.bond


def test_shear_spring_sets_the_bond_time_when_stiffer():
    """With k_s = 4 k_n the rotation against the shear springs is the faster mode (docs/physics.md
    section 5, AMENDED): dt_b = sqrt(0.4 m / k_s) = sqrt(m / (10 k_n)), not sqrt(m / k_n)."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    m = b.add_material(GLASS)
    b.add_elements([[0.0, 0.0, 0.0], [2.0 * R, 0.0, 0.0]], radii=R, material=m)
    b.add_bonds([[0, 1]], gf.BondLaw(stiffness="explicit", normal_stiffness=1e9,
                                     shear_stiffness=4e9))
    sim = b.build(dt="auto")
    mass = GLASS.density * 4.0 / 3.0 * math.pi * R**3
    assert sim.limits.bond == pytest.approx(math.sqrt(0.4 * mass / 4e9), rel=1e-12)
    assert sim.limits.bond == pytest.approx(bond_time(mass, 1e9, 4e9), rel=1e-12)
    assert sim.dt == pytest.approx(AUTO_FRACTION * sim.limits.bond, rel=1e-12)


def test_auto_is_below_the_limit():
    """dt = "auto" gives AUTO_FRACTION x the critical time, which is below the accepted limit."""
    sim = _two_spheres().build(dt="auto")
    assert sim.dt == pytest.approx(AUTO_FRACTION * _rayleigh(GLASS, R), rel=1e-12)
    assert sim.dt < sim.limits.stable_limit
    bonded = _two_spheres(bonded=True).build(dt="auto")
    assert bonded.dt < bonded.limits.stable_limit


def test_unstable_time_step_refused_naming_both_limits():
    """A dt just above SAFE_FRACTION x min(dt_R, dt_b) raises ValueError whose message names the
    Rayleigh time and the bond time sqrt(m/k_n) with their values; a dt just below is accepted."""
    b = _two_spheres(bonded=True)
    limits = b.build(dt="auto").limits
    with pytest.raises(ValueError) as err:
        b.build(dt=1.01 * limits.stable_limit)
    text = str(err.value)
    assert "Rayleigh" in text and "bond" in text
    assert f"{limits.rayleigh:.4g}" in text and f"{limits.bond:.4g}" in text
    assert b.build(dt=0.99 * limits.stable_limit).dt == 0.99 * limits.stable_limit


@pytest.mark.parametrize("dt", [0.0, -1e-7, "fast"])
def test_invalid_time_step(dt):
    """dt <= 0 or a string other than "auto" is refused with ValueError naming dt."""
    with pytest.raises(ValueError, match="dt"):
        resolve_time_step(dt, time_step_limits([R], [1.0], [GLASS.young_modulus], [0.2]))

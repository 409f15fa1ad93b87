"""Bond failure: tension cut-off (with and without strain-rate factors), Mohr-Coulomb shear at two
normal loads, compression cap; the mode and forces recorded (docs/physics.md section 3).

The elements are made very heavy (1e12 kg) so that the bond forces do not change their prescribed
velocities (relative change < 1e-9): the bond is loaded at a constant rate.  A bond is checked
every step on its elastic forces, so it breaks at the first step where the force reaches the
strength: the recorded force lies in [strength, strength + one step's increment), the increment
being k_n |v_n| dt (normal) or k_s |v_t| dt (shear).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from reference import PHI_COMPRESSION_PAPER, PHI_TENSION_PAPER, derived_friction_tangent, rate_factor

R = 1e-3
KN = 1e8
KS = 1e8
HEAVY = 1e12
STEPS = 2000  # steps to reach the strength


def _law(**kw):
    base = dict(stiffness="explicit", normal_stiffness=KN, shear_stiffness=KS,
                tensile_strength=1.2e3, compressive_strength=3.6e3, cohesion=1.8e3)
    base.update(kw)
    return gf.BondLaw(**base)


def _pair(law, v_j, rest_length=None, dt=1e-6, mass=HEAVY):
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    b.add_elements([[0, 0, 0], [2 * R, 0, 0]], R, mat, velocities=[[0, 0, 0], v_j],
                   masses=[mass, mass])
    b.add_bonds([[0, 1]], law, rest_length=rest_length)
    return b.build(dt=dt)


def _run_until_broken(sim, max_steps):
    while sim.bonds.intact[0] and sim.step_count < max_steps:
        sim.step(50)
    assert not sim.bonds.intact[0], "the bond did not break"
    return sim.broken_bonds()


@pytest.mark.parametrize("rate_dependent, speed", [(False, 0.1), (True, 1e-9), (True, 1e-3),
                                                   (True, 0.5)])
def test_tension_break(rate_dependent, speed):
    """Pulled apart at constant speed V: breaks at k_n (d - d0) = F_t phi_t(x), x = log10(V/d0 /
    1e-6 1/s) (phi = 1 without rate dependence; eq. 8's polynomial restated in tests/reference.py):
    x = -3.3 (held at the vertex 0.341: phi_t = 0.869, the quasi-static floor), 5.7 and 8.4 here
    (phi_t 2.13 and 3.71), within one step's increment k_n V dt; mode 'tension'; time =
    (d - d0)/V within one step."""
    law = _law(rate_dependent=rate_dependent)
    strength = 1.2e3 * (rate_factor(PHI_TENSION_PAPER, speed / (2 * R)) if rate_dependent else 1.0)
    if rate_dependent:
        expected_phi = {1e-9: 0.8692, 1e-3: 2.13, 0.5: 3.71}[speed]  # by hand from eq. 8
        assert strength / 1.2e3 == pytest.approx(expected_phi, abs=6e-3)
    dt = strength / KN / speed / STEPS
    # the pair must stay far from its own oscillation (period 2 pi sqrt(m / 2 k_n)) while it is
    # loaded for strength / (k_n V): 1e12 kg does for V >= 1e-3 m/s, 1e20 kg for 1e-9 m/s
    sim = _pair(law, [speed, 0, 0], dt=dt, mass=HEAVY if speed >= 1e-3 else 1e20)
    rec = _run_until_broken(sim, 3 * STEPS)
    inc = KN * speed * dt
    assert list(rec["mode"]) == ["tension"]
    assert strength <= rec["fn"][0] < strength + inc * (1 + 1e-6)
    assert rec["time"][0] == pytest.approx(strength / KN / speed, abs=1.01 * dt)
    assert rec["fs"][0] < 1e-9 * strength
    assert rec["grain"][0] == -1


@pytest.mark.parametrize("normal_load", [500.0, 2000.0])
def test_shear_break_on_mohr_coulomb_line(normal_load):
    """Held in compression F_n = -N by a rest length d0 = 2r + N/k_n and sheared at constant
    speed: breaks at |F_s| = F_coh + tan(phi_b) (-F_n), tan(phi_b) = 1/sqrt(3) (sin phi_b = (3.6 -
    1.2)/(3.6 + 1.2)), i.e. 2088.7 N at N = 500 N and 2954.7 N at 2 kN, with F_n the recorded
    normal force (the slip s stretches the bond by sqrt(4 r^2 + s^2) - 2 r: F_n = -N + 11 N at N = 500 N); within one step's increment k_s V dt; mode 'shear'.
    No rate dependence (the normal strain rate is ~0 here)."""
    law = _law(rate_dependent=False)
    speed = 0.05
    tan_phi = 1 / math.sqrt(3)
    assert derived_friction_tangent(1.2e3, 3.6e3) == pytest.approx(tan_phi, rel=1e-12)
    target = 1.8e3 + tan_phi * normal_load
    dt = target / KS / speed / STEPS
    sim = _pair(law, [0, speed, 0], rest_length=2 * R + normal_load / KN, dt=dt)
    assert sim.bonds.intact[0]
    rec = _run_until_broken(sim, 3 * STEPS)
    fn, fs = rec["fn"][0], rec["fs"][0]
    assert list(rec["mode"]) == ["shear"]
    slip = fs / KS   # d = sqrt((2r)^2 + slip^2): the slip stretches the bond a little
    assert fn == pytest.approx(-normal_load + KN * (math.hypot(2 * R, slip) - 2 * R), rel=1e-3)
    line = 1.8e3 + tan_phi * max(-fn, 0.0)
    assert line <= fs < line + KS * speed * dt * (1 + 1e-3)


@pytest.mark.parametrize("rate_dependent", [False, True])
def test_compression_break(rate_dependent):
    """Pushed together at constant speed: breaks at -F_n = F_c phi_c(x) (x = log10(V/d0/1e-6) =
    7.7, phi_c = 2.16; or phi = 1), within one step's increment; mode 'compression'."""
    speed = 0.1
    strength = 3.6e3 * (rate_factor(PHI_COMPRESSION_PAPER, speed / (2 * R)) if rate_dependent
                        else 1.0)
    assert strength / 3.6e3 == pytest.approx(2.16 if rate_dependent else 1.0, abs=5e-3)
    dt = strength / KN / speed / STEPS
    sim = _pair(_law(rate_dependent=rate_dependent), [-speed, 0, 0], dt=dt)
    rec = _run_until_broken(sim, 3 * STEPS)
    assert list(rec["mode"]) == ["compression"]
    assert strength <= -rec["fn"][0] < strength + KN * speed * dt * (1 + 1e-6)


def test_broken_bond_becomes_contact():
    """After a compression break the pair overlaps (d < 2 r): it is now an ordinary Hertz contact
    on the same record, pushing the elements apart (force on j along +n)."""
    speed = 0.1
    dt = 3.6e3 / KN / speed / STEPS
    sim = _pair(_law(rate_dependent=False), [-speed, 0, 0], dt=dt)
    _run_until_broken(sim, 3 * STEPS)
    sim.step(1)
    d = sim.elements.x[1, 0] - sim.elements.x[0, 0]
    assert d < 2 * R
    assert sim.bonds.force[0, 0] > 0.0          # repulsion on j
    assert sim.forces[1, 0] == pytest.approx(sim.bonds.force[0, 0])


def test_shear_broken_bond_restarts_its_tangential_spring():
    """Elements overlapping by 0.01 r, bond held in compression (500 N) and sheared at 0.05 m/s
    until it breaks in shear.  The record is then a Hertz contact whose tangential spring started
    from zero at the break: |xi| <= V dt (steps since the break + 1), tens of nanometres, where a
    carried-over bond spring (~2 kN) would read as kilometres; its tangential force obeys
    |F_t| <= mu F_n (mu = 0.1).  e = 1: with these 1e12 kg elements any normal dashpot would
    swamp the Hertz spring and clip the contact force to zero."""
    law = _law(rate_dependent=False)
    speed, normal_load, overlap = 0.05, 500.0, 0.01 * R
    dt = (1.8e3 + normal_load / math.sqrt(3)) / KS / speed / STEPS
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0),
                         contact=gf.ContactLaw(restitution=1.0, friction=0.1))
    mat = b.add_material(gf.Material(30e9, 0.2, 2600.0))
    b.add_elements([[0, 0, 0], [2 * R - overlap, 0, 0]], R, mat,
                   velocities=[[0, 0, 0], [0, speed, 0]], masses=[HEAVY, HEAVY])
    b.add_bonds([[0, 1]], law, rest_length=2 * R - overlap + normal_load / KN)
    sim = b.build(dt=dt)
    rec = _run_until_broken(sim, 3 * STEPS)
    assert list(rec["mode"]) == ["shear"]
    steps_since = round((sim.time - rec["time"][0]) / dt) + 1
    xi = np.linalg.norm(sim.bonds.shear[0])
    assert 0.0 < xi <= speed * dt * steps_since * (1 + 1e-6)
    f = sim.bonds.force[0]
    n = (sim.elements.x[1] - sim.elements.x[0]) / np.linalg.norm(sim.elements.x[1] - sim.elements.x[0])
    fn = f @ n
    assert fn > 0.0                                    # still overlapping: repulsive
    assert np.linalg.norm(f - fn * n) <= 0.1 * fn * (1 + 1e-9)

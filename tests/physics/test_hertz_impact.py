"""Elastic Hertz impacts against Chung & Ooi (2011) benchmark tests 1 and 2
(docs/physics.md section 7).

Chung, Y.C. & Ooi, J.Y., "Benchmark tests for verifying discrete element modelling codes at particle
impact level", Granular Matter 13:643-656 (2011).  With e = 1, no friction and no gravity, Hertz
theory (Johnson 1985, section 11.4) gives for the relative normal impact speed v:

    delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5),   F_max = 4/3 E* sqrt(R*) delta_max^(3/2),
    t_c       = 2.868 (m*^2 / (R* E*^2 v))^(1/5).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import granfrag as gf
from reference import hertz_contact_time, hertz_peak_force, hertz_peak_overlap, reduced

CHUNK = 1  # steps between samples: every step, about 1000 samples per contact, so that a peak is
          # sampled within (pi / 2000)^2 / 2 = 1e-6 of its value


#: Chung & Ooi 2011 test 1: glass, E 48 GPa, nu 0.20, rho 2800 kg/m^3, R 10 mm.
GLASS = gf.Material(48e9, 0.20, 2800.0)
GLASS_RADIUS = 0.010


def _glass_pair():
    """Two glass spheres just touching, meeting head-on at +-10 m/s (e = 1, no friction, no
    gravity), dt = 4e-8 s: about 1000 steps per contact."""
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=gf.ContactLaw(restitution=1.0, friction=0.0))
    m = b.add_material(GLASS)
    b.add_elements([[0.0, 0.0, 0.0], [2.0 * GLASS_RADIUS, 0.0, 0.0]], radii=GLASS_RADIUS,
                   material=m, velocities=[[10.0, 0.0, 0.0], [-10.0, 0.0, 0.0]])
    return b.build(dt=4e-8)


def _contact_history(sim, overlap, force, max_steps):
    """Sample (time, overlap, force) every CHUNK steps until the bodies have separated."""
    times, overlaps, forces = [0.0], [overlap(sim)], [force(sim)]
    touched = False
    while sim.step_count < max_steps:
        sim.step(CHUNK)
        times.append(sim.time)
        overlaps.append(overlap(sim))
        forces.append(force(sim))
        touched = touched or overlaps[-1] > 0.0
        if touched and overlaps[-1] < 0.0:
            break
    return np.array(times), np.array(overlaps), np.array(forces)


def _measure(times, overlaps, forces):
    """Peak overlap [m], peak force [N] and contact time [s] of a contact that starts at t = 0.

    The contact ends where the overlap crosses zero; near there the overlap is linear in time
    (the force ~ delta^1.5 is negligible), so linear interpolation between samples is exact to
    far better than the sampling interval.
    """
    assert overlaps[-1] < 0.0, "the bodies did not separate"
    k = int(np.flatnonzero(overlaps > 0.0)[-1])
    t_end = times[k] + (times[k + 1] - times[k]) * overlaps[k] / (overlaps[k] - overlaps[k + 1])
    return overlaps.max(), forces.max(), t_end


def test_chung_ooi_test1_two_glass_spheres():
    """Chung & Ooi 2011 test 1: two glass spheres (E 48 GPa, nu 0.20, rho 2800 kg/m^3, R 10 mm)
    meet head-on at +-10 m/s, e = 1, no friction, no gravity.

    E* = E / (2 (1 - nu^2)), R* = R/2, m* = m/2, v = 20 m/s.  Peak overlap, peak force and contact
    time within 0.2 % of the published 274.1 um, 10.70 kN, 40.34 us and of the Hertz formulas of
    the module docstring evaluated here (which agree with the published values within 0.1 %, their
    rounding to four digits).  dt = 4e-8 s, about 1000 steps per contact: velocity Verlet's error is
    of order (dt / t_c)^2 = 1e-6, so 0.2 % is twice the references' own accuracy; an error of 0.5 %
    in the Hertz stiffness K moves these quantities by 0.2 % (they scale as K^-0.4 ... K^0.6).
    """
    glass, radius = GLASS, GLASS_RADIUS
    sim = _glass_pair()
    x, f = sim.elements.x, sim.elements.f
    overlap = lambda s: 2.0 * radius - float(np.linalg.norm(x[1] - x[0]))
    force = lambda s: float(np.linalg.norm(f[1]))
    delta_max, f_max, t_c = _measure(*_contact_history(sim, overlap, force, max_steps=2000))

    mass = glass.density * 4.0 / 3.0 * math.pi * radius**3
    m_star, r_star = reduced(mass, mass), reduced(radius, radius)
    e_star = 1.0 / (2.0 * (1.0 - glass.poisson_ratio**2) / glass.young_modulus)
    theory = (hertz_peak_overlap(m_star, 20.0, e_star, r_star),
              hertz_peak_force(m_star, 20.0, e_star, r_star),
              hertz_contact_time(m_star, 20.0, e_star, r_star))
    published = (274.1e-6, 10.70e3, 40.34e-6)
    assert theory == pytest.approx(published, rel=1e-3)
    assert (delta_max, f_max, t_c) == pytest.approx(published, rel=2e-3)
    assert (delta_max, f_max, t_c) == pytest.approx(theory, rel=2e-3)
    assert sim.elements.v[:, 0] == pytest.approx([-10.0, 10.0], rel=1e-3)  # e = 1: elastic rebound


def test_chung_ooi_test2_aluminium_sphere_on_rigid_plane():
    """Chung & Ooi 2011 test 2: an Al-alloy sphere (E 70 GPa, nu 0.30, rho 2699 kg/m^3, R 0.1 m)
    falls at 0.2 m/s onto a rigid plane (Material(inf, 0.3)), e = 1, no friction, no gravity.

    E* = E / (1 - nu^2), R* = R, m* = m.  Peak overlap, peak force (the plane's reaction) and contact
    time within 0.2 % of the published 49.72 um, 11.37 kN, 731.7 us and of the Hertz formulas (the
    tolerance's reason as in test 1).  dt = 7e-7 s, about 1000 steps per contact.
    """
    alloy = gf.Material(70e9, 0.30, 2699.0)
    radius = 0.10
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=gf.ContactLaw(restitution=1.0, friction=0.0))
    m = b.add_material(alloy)
    b.add_elements([[0.0, 0.0, radius]], radii=radius, material=m, velocities=[[0.0, 0.0, -0.2]])
    b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material=gf.Material(math.inf, 0.3),
                friction=0.0, restitution=1.0)
    sim = b.build(dt=7e-7)
    x = sim.elements.x
    overlap = lambda s: radius - float(x[0, 2])
    force = lambda s: float(s.wall_forces()[0, 2])
    delta_max, f_max, t_c = _measure(*_contact_history(sim, overlap, force, max_steps=2000))

    mass = alloy.density * 4.0 / 3.0 * math.pi * radius**3
    e_star = alloy.young_modulus / (1.0 - alloy.poisson_ratio**2)
    theory = (hertz_peak_overlap(mass, 0.2, e_star, radius),
              hertz_peak_force(mass, 0.2, e_star, radius),
              hertz_contact_time(mass, 0.2, e_star, radius))
    published = (49.72e-6, 11.37e3, 731.7e-6)
    assert theory == pytest.approx(published, rel=1e-3)
    assert (delta_max, f_max, t_c) == pytest.approx(published, rel=2e-3)
    assert (delta_max, f_max, t_c) == pytest.approx(theory, rel=2e-3)
    assert sim.elements.v[0, 2] == pytest.approx(0.2, rel=1e-3)  # e = 1: elastic rebound


def test_contact_energy_is_the_work_of_the_measured_force():
    """The engine's elastic contact energy is the work of the contact force it applies, and the
    work done up to the peak overlap is the kinetic energy of the relative motion.

    Chung & Ooi test 1 again, stepped one step at a time: the test integrates W(delta) = integral
    of |F| d(delta) along the approach by the trapezoid rule over the steps (about 500 before the
    peak: relative error O(1/500^2) = 4e-6), from the force and overlap it reads.  Checked:
    W(delta_max) = 1/2 m* v^2 (Hertz: 2/5 K delta_max^2.5 = 1/2 m* v^2) within 0.2 %; the engine's
    ``elastic_contacts`` equals W(delta) within 0.1 % of 1/2 m* v^2 at every step of the approach
    (so its energy is not checked against itself: a wrong exponent or prefactor in the energy alone
    fails here, and one in the force alone fails the peak tests above); the engine's kinetic energy
    equals 1/2 m (|v_0|^2 + |v_1|^2) from the velocities to round-off."""
    glass, radius = GLASS, GLASS_RADIUS
    sim = _glass_pair()
    mass = glass.density * 4.0 / 3.0 * math.pi * radius**3
    relative_kinetic = 0.5 * (mass / 2.0) * 20.0**2
    x, f, v = sim.elements.x, sim.elements.f, sim.elements.v
    overlaps, forces, engine = [0.0], [0.0], [0.0]
    while True:
        sim.step(1)
        delta = 2.0 * radius - float(np.linalg.norm(x[1] - x[0]))
        if delta < overlaps[-1]:
            break                                   # past the peak
        overlaps.append(max(delta, 0.0))
        forces.append(float(np.linalg.norm(f[1])) if delta > 0.0 else 0.0)
        e = sim.energies()
        engine.append(e["elastic_contacts"])
        kinetic = 0.5 * mass * float(np.sum(v**2))
        assert e["kinetic_translational"] == pytest.approx(kinetic, rel=1e-12)
    overlaps, forces = np.array(overlaps), np.array(forces)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (forces[1:] + forces[:-1]) * np.diff(overlaps))])
    assert len(overlaps) > 400
    assert work[-1] == pytest.approx(relative_kinetic, rel=2e-3)
    assert np.max(np.abs(np.array(engine) - work)) < 1e-3 * relative_kinetic

"""Oblique impact of a sphere on a plane in the sliding regime (docs/physics.md section 7).

Rigid-body impact theory (Maw, Barber & Fawcett 1976; Thornton et al. 2013): a sphere of radius R
hitting a plane with normal speed v_n and tangential speed v_t, no initial spin, slides during the
whole contact when the contact point never sticks, i.e. when v_t >= (7/2) mu (1 + e) v_n
(tan theta >= 3.5 mu (1 + e), theta the incidence angle from the normal).  The tangential impulse is
then mu times the normal impulse m (1 + e) v_n, so

    v_t' = v_t - mu (1 + e) v_n,     w' = (5/2) mu (1 + e) v_n / R     (I = 2/5 m R^2).
"""
from __future__ import annotations

import math

import pytest

import granfrag as gf
from reference import hertz_contact_time


@pytest.mark.parametrize("restitution, friction", [(0.5, 0.3), (0.9, 0.1)])
def test_oblique_impact_sliding(restitution, friction):
    """Al-alloy sphere (E 70 GPa, nu 0.30, R 10 mm) on a rigid plane with friction mu and
    restitution e, no gravity, v_n = 1 m/s and tan theta = 2 x 3.5 mu (1 + e) (well inside the
    sliding regime): rebound v_t' = v_t - mu (1 + e) v_n and spin w' = (5/2) mu (1 + e) v_n / R
    within 0.1 %, the rebound normal speed e v_n within 0.2 %, spin about the axis n x v_t.
    docs/physics.md asks 2 %; the impulse relations are exact for any normal force law while the
    contact slides throughout, and the engine meets them to 3e-7 (measured; e to 9e-7), so the
    tolerances are the integration's accuracy with margin, not the document's."""
    alloy = gf.Material(70e9, 0.30, 2699.0)
    radius = 0.010
    v_n = 1.0
    v_t = 2.0 * 3.5 * friction * (1.0 + restitution) * v_n
    b = gf.SystemBuilder(gravity=(0.0, 0.0, 0.0),
                         contact=gf.ContactLaw(restitution=restitution, friction=friction))
    m = b.add_material(alloy)
    b.add_elements([[0.0, 0.0, radius]], radii=radius, material=m, velocities=[[v_t, 0.0, -v_n]])
    b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), material=gf.Material(math.inf, 0.3),
                friction=friction, restitution=restitution)
    mass = alloy.density * 4.0 / 3.0 * math.pi * radius**3
    e_star = alloy.young_modulus / (1.0 - alloy.poisson_ratio**2)
    t_c = hertz_contact_time(mass, v_n, e_star, radius)
    sim = b.build(dt=t_c / 1000.0)
    x, v, w = sim.elements.x, sim.elements.v, sim.elements.w
    while x[0, 2] <= radius and sim.step_count < 3000:  # in contact, or still approaching
        sim.step(10)
    assert x[0, 2] > radius, "the sphere did not leave the plane"
    impulse = friction * (1.0 + restitution) * v_n
    assert v[0, 0] == pytest.approx(v_t - impulse, rel=1e-3)
    assert w[0, 1] == pytest.approx(2.5 * impulse / radius, rel=1e-3)
    assert v[0, 2] == pytest.approx(restitution * v_n, rel=2e-3)
    assert abs(v[0, 1]) + abs(w[0, 0]) * radius + abs(w[0, 2]) * radius < 1e-12 * v_t

"""The force-driven piston of docs/physics.md section 5: m_p z'' = -F_load(t) + R + m_p g.

A piston plate pressed by a constant load onto one soft sphere resting on the floor."""
import math

import pytest

import granfrag as gf

R = 0.01              # sphere radius [m]
E, NU, RHO = 1e7, 0.3, 2500.0
LOAD, MASS = 10.0, 0.1  # [N], [kg]
STEEL = gf.Material(200e9, 0.3, 7800.0)


def _piston_on_sphere(gravity, restitution):
    b = gf.SystemBuilder(gravity=(0.0, 0.0, -gravity),
                         contact=gf.ContactLaw(restitution=restitution, friction=0.0))
    m = b.add_material(gf.Material(E, NU, RHO))
    b.add_elements([[0.0, 0.0, R]], radii=R, material=m)
    b.add_plane((0, 0, 0), (0, 0, 1), STEEL, restitution=restitution)
    top = b.add_plane((0, 0, 2 * R), (0, 0, -1), STEEL, restitution=restitution)
    b.set_piston(top, MASS, [0.0], [LOAD])
    return b.build(dt="auto")


def test_piston_comes_to_rest_where_the_bed_carries_load_and_weight():
    """At rest the sphere carries F_load + m_p g from the piston and passes F_load + (m_p + m) g to
    the floor, within 1e-3; the sphere is then squeezed by the Hertz overlaps at those forces:
    delta = (F / (4/3 E* sqrt(r)))^(2/3) on each side, within 1e-3."""
    g = 9.81
    sim = _piston_on_sphere(g, restitution=0.3)
    sim.run(until=0.4)
    m = sim.elements.mass[0]
    top_force = LOAD + MASS * g
    assert -sim.piston.reaction == pytest.approx(top_force, rel=1e-3)
    assert sim.wall_forces()[0, 2] == pytest.approx(top_force + m * g, rel=1e-3)
    assert abs(sim.walls.velocity[1, 2]) < 1e-4
    e_star = 1.0 / ((1 - NU**2) / E + (1 - 0.3**2) / STEEL.young_modulus)
    k = 4.0 / 3.0 * e_star * math.sqrt(R)
    gap = sim.walls.point[1, 2] - 0.0
    squeeze = 2 * R - gap
    expected = (top_force / k) ** (2 / 3) + ((top_force + m * g) / k) ** (2 / 3)
    assert squeeze == pytest.approx(expected, rel=1e-3)


def _energy_error(dt_scale):
    """Largest |total energy| / load work over the same simulated time at dt = dt_scale x auto."""
    sim = _piston_on_sphere(0.0, restitution=1.0)
    sim.dt *= dt_scale
    worst = 0.0
    for _ in range(int(round(400 / dt_scale))):
        sim.step(10)
        worst = max(worst, abs(sim.energies()["total"]))
    assert sim.load_work > 1e-3  # the load did work on the system
    return worst / sim.load_work


def test_energy_balance_counts_the_work_of_the_load():
    """Undamped (e = 1), no gravity: the piston bounces on the elastic sphere for 4000 steps.
    kinetic + elastic + piston energy - load work (sim.energies()["total"], 0 at the start) stays
    below 3e-4 of the load work at the auto dt (measured 1.75e-4), and halving dt divides that
    error by 3 to 5: the O(dt^2) error of velocity Verlet, nothing missing from the balance."""
    coarse = _energy_error(1.0)
    fine = _energy_error(0.5)
    assert coarse < 3e-4
    assert 3.0 < coarse / fine < 5.0

"""The run stops with a clear message when it leaves the model's validity (DESIGN.md faults)."""
import pytest

import granfrag as gf


def _pair(speed, max_overlap=0.5, bounds=None):
    """Two soft spheres (r = 1 cm) closing at ``speed`` [m/s]."""
    b = gf.SystemBuilder(gravity=(0, 0, 0), contact=gf.ContactLaw(restitution=1.0, friction=0.0))
    m = b.add_material(gf.Material(1e6, 0.3, 1000.0))
    b.add_elements([[0, 0, 0], [0.0201, 0, 0]], radii=0.01, material=m,
                   velocities=[[speed / 2, 0, 0], [-speed / 2, 0, 0]])
    return b.build(dt=1e-6, max_overlap=max_overlap, bounds=bounds)


def test_overlap_beyond_bound_stops_the_run_and_names_it():
    """Hertz peak overlap (15 m* v^2 / (16 E* sqrt(R*)))^0.4 at 20 m/s is 0.78 r > 0.5 r."""
    sim = _pair(20.0)
    with pytest.raises(gf.SimulationError, match=r"overlap of 0\.5\d* r between element 0 and element 1"):
        for _ in range(3000):
            sim.step(1)
    assert sim.largest_overlap()[0] > 0.5


def test_gentle_impact_stays_within_the_bound():
    """At 1 m/s the peak overlap is 0.24 r (< 0.5 r): no error, and the spheres separate."""
    sim = _pair(1.0)
    sim.step(20000)
    assert sim.elements.v[0, 0] < 0 < sim.elements.v[1, 0]


def test_leaving_the_domain_stops_the_run():
    """An element crossing the given bounds is reported with its id."""
    sim = _pair(-2.0, bounds=([-0.02, -1, -1], [0.07, 1, 1]))
    with pytest.raises(gf.SimulationError, match="element 0 .* left the domain"):
        sim.step(30000)


def test_max_overlap_must_be_positive():
    with pytest.raises(ValueError, match="max_overlap"):
        _pair(1.0, max_overlap=0.0)

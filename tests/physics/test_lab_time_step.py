"""The grain laboratory's strengths against the time step of the loading, with the bonds rate
independent.

With ``rate_dependent = false`` a bond's strengths are constants, and a quasi-static test's peak
must not depend on the time step once the step resolves the elements' motion: the loading is
damped (local damping 0.7) and its speed is far below the waves'.  The paper's material (its
elements, bond stiffness and strengths, ``examples/paper_2014.toml``) is tested with the rate law
off in a Brazilian disc and a uniaxial compression cylinder, 8 elements across, at 0.05 m/s:
at the largest stable step and at a quarter of it the strengths agree within 3 %.  Measured on
2026-12-25 at 12 elements across, the Brazilian strength 0.4565 and 0.4581 MPa, the UCS 1.587 and
1.598 MPa (0.35 and 0.6 % apart), while a step 3 % smaller moved them 0.1 and 0.9 %: the
specimens' failure is a cascade, and any change of the trajectory moves its peak by about a
percent.

With the rate law on (eq. 8 at the bond's instantaneous strain rate, docs/physics.md section 3)
the crush and the compression test are not converged in the step: their strengths fall as the step
is cut (docs/physics.md section 9, "Time step"), and ``granfrag lab --time-step`` is how a user
measures it on a material.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from granfrag.lab.tests import compression_sample, tension_sample
from granfrag.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[2]
SPEED = 0.05  # m/s, the lab's default first speed
ACROSS = 8


@pytest.fixture(scope="module")
def rate_independent():
    raw = tomllib.loads((ROOT / "examples" / "paper_2014.toml").read_text())
    raw["bond"]["rate_dependent"] = False
    return parse_scenario(raw, ROOT / "examples" / "paper_2014.toml", check_geometry=False)


@pytest.mark.parametrize("sampler, key", [(tension_sample, "tensile_strength_Pa"),
                                          (compression_sample, "ucs_Pa")],
                         ids=["brazilian", "compression"])
def test_a_rate_independent_strength_does_not_depend_on_the_time_step(rate_independent, sampler,
                                                                      key):
    full = sampler(rate_independent, 0, SPEED, 0.3, across=ACROSS)
    quarter = sampler(rate_independent, 0, SPEED, 0.3, across=ACROSS, time_step=0.25)
    assert full["failed"] and quarter["failed"]
    assert quarter["dt_s"] == pytest.approx(0.25 * full["dt_s"], rel=1e-12)
    assert quarter[key] == pytest.approx(full[key], rel=0.03)


def test_the_time_step_is_a_fraction_of_the_stable_one(rate_independent):
    with pytest.raises(ValueError, match=r"time_step = 1.5: must be in \(0, 1\]"):
        tension_sample(rate_independent, 0, SPEED, 0.3, across=ACROSS, time_step=1.5)

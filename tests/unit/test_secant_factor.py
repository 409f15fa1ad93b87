"""The calibration's common strength factor with one strength target (lab/calibrate.py
``secant_factor``): the root of log(measured / target) in log(factor) on known functions."""
from __future__ import annotations

import math

import pytest

from granfrag.lab.calibrate import SECANT_EVALUATIONS, secant_factor


class _Counted:
    """A residual that records the points it is called at: ``f(x)``, or the next of ``values``."""

    def __init__(self, f=None, values=()):
        self.f, self.values, self.points = f, iter(values), []

    @property
    def calls(self) -> int:
        return len(self.points)

    def __call__(self, x):
        self.points.append(x)
        return self.f(x) if self.f is not None else next(self.values)


def test_a_linear_lattice_is_met_in_one_evaluation():
    """Strength proportional to the factor (slope 1): the first step, -r0, is the root."""
    r = _Counted(lambda x: x + 0.04)
    x, res, n = secant_factor(r, 0.04, 1e-3)
    assert x == pytest.approx(-0.04, abs=1e-15) and abs(res) <= 1e-15
    assert n == 1 == r.calls


@pytest.mark.parametrize("slope", [0.6, 0.8, 1.3, 1.9])
def test_a_slope_other_than_one_converges_as_the_secant_does(slope):
    """log strength = slope log factor + c: the first step misses by (1 - slope) r0, the
    second (the exact secant of a straight line) lands on the root, -c / slope."""
    c = -0.05
    r = _Counted(lambda x: slope * x + c)
    x, res, n = secant_factor(r, c, 1e-4)
    assert x == pytest.approx(-c / slope, abs=1e-12) and abs(res) <= 1e-4
    assert n == 2 == r.calls


def test_a_curved_response_converges_within_the_tolerance():
    """A smooth response, log strength = 0.9 x + 0.05 x^2 - 0.03: within 1e-5 in a few steps."""
    f = _Counted(lambda x: 0.9 * x + 0.05 * x * x - 0.03)
    x, res, n = secant_factor(f, -0.03, 1e-5)
    assert abs(res) <= 1e-5 and abs(f.f(x) - res) == 0.0
    assert n <= 4


def test_steps_in_the_response_end_at_the_best_point_within_the_budget():
    """A response with steps of 0.01 (the order of the breaks changing) never reaches 1e-4:
    the search stops after SECANT_EVALUATIONS and returns the point of the least |residual|
    it evaluated, with that residual."""
    seen = {}

    def stepped(x):
        seen[x] = 0.01 * math.floor((x + 0.0237) / 0.01 + 0.5) + 0.003
        return seen[x]

    x, res, n = secant_factor(stepped, 0.0237, 1e-4)
    assert n == SECANT_EVALUATIONS == len(seen)
    assert res == seen[x] == min(seen.values(), key=abs)
    assert abs(res) < 0.0237


def test_a_shallow_secant_is_held_at_one_half():
    """A nearly flat stretch (secant 0.1 between the first two points) would send the third
    point far away: the slope is held at 0.5, so the step is at most twice the residual."""
    shallow = _Counted(values=[0.018, 0.0])
    secant_factor(shallow, 0.02, 1e-6)
    assert shallow.points == pytest.approx([-0.02, -0.02 - 0.018 / 0.5], abs=1e-15)


def test_a_steep_secant_is_held_at_two():
    """log strength = 3 x - 0.03: the first step (slope 1) lands at x = 0.03, r = 0.06; the
    secant 3 is held at 2, so the next point is 0.03 - 0.06 / 2 = 0."""
    steep = _Counted(lambda x: 3.0 * x - 0.03)
    secant_factor(steep, -0.03, 1e-6)
    assert steep.points[:2] == pytest.approx([0.03, 0.0], abs=1e-15)


def test_a_falling_secant_takes_the_slope_one():
    """A residual that rises as the factor falls (the order of the breaks changing) gives a
    negative secant: the step falls back to the slope 1, towards the root, not away from it."""
    falling_then_root = _Counted(values=[0.05, 0.01, 0.0])
    x, res, n = secant_factor(falling_then_root, 0.02, 1e-6)
    # the second secant, (0.01 - 0.05) / (-0.07 + 0.02) = 0.8, is positive again
    assert falling_then_root.points == pytest.approx([-0.02, -0.07, -0.07 - 0.01 / 0.8], abs=1e-15)
    assert (x, res, n) == (pytest.approx(-0.0825), 0.0, 3)


@pytest.mark.parametrize("bad", [math.nan, -math.inf])
def test_a_residual_that_is_not_finite_ends_the_search_at_the_best_point(bad):
    """A mean strength of NaN (a sample that never failed) or zero ends the search: the best
    point so far is returned, and no point is tried beyond it."""
    then_bad = _Counted(values=[0.01, bad])
    x, res, n = secant_factor(then_bad, 0.03, 1e-6)
    assert n == 2 == then_bad.calls and all(math.isfinite(p) for p in then_bad.points)
    assert (x, res) == (pytest.approx(-0.03), 0.01)


def test_a_start_within_the_tolerance_or_not_finite_evaluates_nothing():
    """|r0| <= tol, or r0 not finite: (0, r0, 0) without a call."""
    r = _Counted(lambda x: x)
    assert secant_factor(r, 0.0, 1e-3) == (0.0, 0.0, 0)
    assert secant_factor(r, 5e-4, 1e-3) == (0.0, 5e-4, 0)
    x, res, n = secant_factor(r, math.nan, 1e-3)
    assert (x, n) == (0.0, 0) and math.isnan(res) and r.calls == 0

"""The sphere pour (protocols/pour.py): 150 frictionless glass spheres of R = 2 mm dropped from a
loose column (random sequential addition at a fraction of 0.15) into a 24 mm cylinder and settled
at the stable time step until their root-mean-square speed is below 0.02 m/s and their centre of
mass has stopped sinking.  Checked from the positions alone, with the Hertz law of
docs/physics.md section 4: the spheres carry their weight on the floor, each one is held, none
overlaps beyond what the weight of the whole pour could press, the packing is as dense as a poured
one, and the same seed gives the same bits."""
from __future__ import annotations

import math

import numpy as np
import pytest

from granfrag.geometry.packing import packing_fraction
from granfrag.physics.contact import ContactLaw
from granfrag.physics.materials import Material
from granfrag.protocols.pour import WallSpec, pour
from granfrag.scenario.packing import loose_column

R, RC, N, G = 2.0e-3, 12.0e-3, 150, 9.81
GLASS = Material(1.0e9, 0.25, 2500.0)
E_STAR = GLASS.young_modulus / (2.0 * (1.0 - GLASS.poisson_ratio ** 2))  # alike bodies
MASS = GLASS.density * 4.0 / 3.0 * math.pi * R ** 3


def _poured(seed: int):
    loose = loose_column(N, R, RC, 0.05 * R, seed)
    x, note = pour(loose.centres, R, RC, material=GLASS, contact=ContactLaw(friction=0.0),
                   gravity=(0.0, 0.0, -G), bottom=WallSpec(GLASS), cylinder=WallSpec(GLASS),
                   max_time=2.0, damping=0.3, speed=0.02)
    return loose, x, note


@pytest.fixture(scope="module")
def poured():
    return _poured(3)


def _hertz(depth, radius_star):
    """Hertz normal force 4/3 E* sqrt(R*) delta^(3/2) [N] of an overlap ``depth`` [m] >= 0."""
    return 4.0 / 3.0 * E_STAR * math.sqrt(radius_star) * np.maximum(depth, 0.0) ** 1.5


def _static_forces(x):
    """(net force on each sphere from its contacts and weight [N], floor reaction [N])."""
    d = x[:, None, :] - x[None, :, :]
    dist = np.linalg.norm(d, axis=2)
    np.fill_diagonal(dist, np.inf)
    pair = _hertz(2.0 * R - dist, R / 2.0)
    net = (pair[:, :, None] * d / dist[:, :, None]).sum(axis=1)
    floor = _hertz(R - x[:, 2], R)
    net[:, 2] += floor - MASS * G
    rho = np.hypot(x[:, 0], x[:, 1])
    wall = _hertz(rho + R - RC, R)  # the cylinder pushes inwards, horizontally
    net[:, :2] -= (wall / rho)[:, None] * x[:, :2]
    return net, float(floor.sum())


def test_the_floor_carries_the_weight_and_every_sphere_is_held(poured):
    """Frictionless walls carry no vertical force: the floor's Hertz reaction is the weight
    N m g (0.124 N) within 3 % (measured: 1.005, 0.993, 1.002 for seeds 3-5); the net force on a
    sphere (contacts and weight) is below 0.1 m g for half the spheres, 0.25 m g for nine in ten
    and 0.5 m g for all but one in fifty (measured for seed 3: 0.07, 0.16, 0.34 m g; what is left
    are contacts still ringing by nanometres and a sphere or two settling into their cages: the
    stop test is on the whole pour's energy, not on its last sphere)."""
    _, x, _ = poured
    net, floor = _static_forces(x)
    assert floor == pytest.approx(N * MASS * G, rel=0.03)
    residual = np.linalg.norm(net, axis=1) / (MASS * G)
    assert np.quantile(residual, 0.5) < 0.1
    assert np.quantile(residual, 0.9) < 0.25
    assert np.quantile(residual, 0.98) < 0.5


def test_no_overlap_beyond_the_weight_of_the_whole_pour(poured):
    """The deepest overlap between spheres, with the floor and with the cylinder is below the
    Hertz overlap that the weight of all 150 spheres would press into one sphere-sphere contact,
    (3 N m g / (4 E* sqrt(R/2)))^(2/3) = 3.1 um = 0.0016 R, and every sphere is inside the
    cylinder."""
    _, x, _ = poured
    bound = (3.0 * N * MASS * G / (4.0 * E_STAR * math.sqrt(R / 2.0))) ** (2.0 / 3.0)
    assert bound / R == pytest.approx(0.0016, abs=1e-4)
    d = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
    np.fill_diagonal(d, np.inf)
    assert 2.0 * R - d.min() < bound
    assert R - x[:, 2].min() < bound
    assert np.hypot(x[:, 0], x[:, 1]).max() + R - RC < bound


def test_the_pour_is_dense_and_settled_in_time(poured):
    """Poured from a column at 0.15 (checked), the spheres fill 0.46-0.56 of the cylinder up to the
    top of the highest one (measured: 0.49, 0.50, 0.50 for seeds 3-5; the walls and the free
    surface keep a poured bed of 6 spheres across below the bulk's random packing, 0.64), and the
    stop test ends the pour after the spheres have fallen (0.12 s from the column's top, 74 mm)
    and well within its limit: between 0.1 and 1 s of simulated time at the stable step
    (measured: 0.47-0.58 s)."""
    loose, x, note = poured
    assert loose.fraction < 0.16
    fraction, _ = packing_fraction(x, R, RC)
    assert 0.46 < fraction < 0.56
    settled = float(note.split("settled in ")[1].split(" s")[0])
    assert 0.1 < settled < 1.0
    assert "rms speed" in note


def test_the_same_seed_gives_the_same_bits_and_another_seed_another_bed(poured):
    """Two pours from seed 3 are identical to the bit; seed 4 gives other positions and a
    packing fraction within 0.03 of seed 3's."""
    _, x, _ = poured
    _, again, _ = _poured(3)
    _, other, _ = _poured(4)
    assert np.array_equal(x, again)
    assert not np.allclose(x, other)
    assert abs(packing_fraction(other, R, RC)[0] - packing_fraction(x, R, RC)[0]) < 0.03

"""The lane kernel's springs against the scalar bond, lane by lane (engine/bond_lanes.py, issue 13).

Eight bonds between two elements 2 r apart (stretched by 1e-6), each with its own stored shear
spring and spins, go through ``lane_springs`` at once and, one by one, through ``bond_record.bond`` (the
scalar path).  A lane on the ordinary path must give the scalar bond's force, torques and new
spring to the bit; a lane that leaves it (the spring turned far from the new tangent plane, a
fast spin, a broken bond, a spring whose square underflows) must be flagged for the scalar path
instead, and one that may fail (beyond the strength floors)
for the strength check, which keeps its outputs when it holds."""
import math

import numpy as np
from numba import njit

from granfrag.engine import bond_lanes as fm
from granfrag.engine.bond_record import bond, strength_mode
from granfrag.physics.bonds import MODE_INTACT

R = 1e-3
KN, KS = 1e6, 1e5


@njit
def _lanes(P, E, kn, ks, dt):
    """The lanes for bonds from template element 0 to template element 1 of the block E."""
    fm.lane_springs(P, E, 0, fm.ELEMENT_ROWS * fm.LANES, kn, ks, 10.0, 30.0, 15.0, 0.5, dt,
                     fm.LANES)


def _pairs():
    """Radii of the lanes' elements, rest lengths (2 r) and kinds (0) of their bonds."""
    lanes = fm.LANES
    return np.full(2 * lanes, R), np.full(lanes, 2 * R), np.zeros(lanes, dtype=np.int64)


def _law(strengths=(1e3, 3e3, 1.5e3, 0.5), floors=(10.0, 30.0, 15.0)):
    """(constants, rate_table) of one bond kind: k_n, k_s, the static tensile, compressive and
    cohesive strengths [N] and tan(phi_b), the strengths' floors [N]; rate independent."""
    constants = np.zeros((1, 12))
    constants[0, :2] = KN, KS
    constants[0, 4:8] = strengths
    constants[0, 9:12] = floors
    return constants, np.zeros((1, 10))


def _blocks(x, v, w, d0, shear, intact):
    """The bond rows P (rest length, spring, 1.0 where broken) and the element block E of the
    lanes' bonds g from element 2g (template element 0, i) to 2g + 1 (template element 1, j)."""
    lanes = fm.LANES
    P = np.zeros(fm.ROWS * lanes)
    E = np.zeros(2 * fm.ELEMENT_ROWS * lanes)
    for g in range(lanes):
        P[fm.D0 * lanes + g] = d0[g]
        for r in range(3):
            P[(fm.SHEAR + r) * lanes + g] = shear[g, r]
        P[fm.SCALAR * lanes + g] = 0.0 if intact[g] else 1.0
        for a, k in enumerate((2 * g, 2 * g + 1)):
            for r, value in enumerate([*x[k], *v[k], *w[k], R]):
                E[(a * fm.ELEMENT_ROWS + r) * lanes + g] = value
    return P, E


@njit
def _check_mode(P, E, g, kn, constants, rate_table):
    """The strength check of lane g as the lane item makes it (engine/bond_pass.py)."""
    fn, fs2, vn = fm.lane_check_values(P, E, 0, fm.ELEMENT_ROWS * fm.LANES, g, kn)
    return strength_mode(0, fn, fs2, vn, P[fm.D0 * fm.LANES + g], constants, rate_table)


@njit
def _scalar(b, x, v, w, radius, d0, kind, constants, rate_table, shear, intact, force, dt):
    n = x.shape[0]
    z = np.zeros((n, 3))
    zi = np.zeros(n, dtype=np.int64)
    fb = np.zeros(shear.shape[0])
    return bond(b, np.uint64(2 * b), np.uint64(2 * b + 1), x, v, w, z, z, radius,
                    np.ones(n), zi, d0, kind, constants, rate_table, shear, intact,
                    np.zeros(shear.shape[0], dtype=np.int8), fb, fb.copy(), force, fb.copy(),
                    np.full((1, 1), 1e9), np.full((1, 1), 4e8), 0.0, 0.1, 0, 0.0, dt)


def test_ordinary_lanes_match_the_scalar_bond_and_the_others_are_flagged():
    lanes = fm.LANES
    dt = 1e-7
    x = np.zeros((2 * lanes, 3))
    x[1::2, 0] = 2 * R * (1 + 1e-6)
    v = np.zeros_like(x)
    v[1::2, 1] = 1e-3  # a shear rate
    w = np.zeros_like(x)
    w[::2, 2] = 3.0
    shear = np.zeros((lanes, 3))
    shear[:, 1] = 1e-3  # in the plane normal to x
    # lane 0: ordinary, no twist (the spins are normal to n)
    shear[1] = (1e-3, 1e-3, 0.0)  # far out of the new tangent plane (q = 1/2): flagged
    w[4] = (5e4, 0.0, 0.0)  # lane 2: ordinary, twisted by theta = 2.5e-3 (the series)
    w[6] = (5e5, 0.0, 0.0)  # lane 3: theta = 2.5e-2, theta^2 = 6e-4: flagged
    shear[4] = (1e-170, 1e-170, 0.0)  # its square underflows to 0, not its n part: flagged
    shear[5] = (0.0, 50.0, 0.0)  # beyond the cohesion floor (15 N): flagged for the check
    intact = np.ones(lanes, dtype=np.int8)
    intact[6] = 0  # broken: flagged; lane 7: ordinary
    radius, d0, kind = _pairs()
    constants, rate_table = _law()
    P, E = _blocks(x, v, w, d0, shear, intact)
    _lanes(P, E, KN, KS, dt)
    paths = [P[fm.SCALAR * lanes + g] for g in range(lanes)]
    S, C, V = fm.SCALAR_BOND, fm.CHECK, fm.VECTOR
    assert paths == [V, S, V, S, S, C, S, V]
    # lane 5 may fail (beyond the floors) but is intact by its strength (cohesion 1.5 kN): the
    # strength check on lane_check_values keeps its outputs, which are the scalar bond's
    assert _check_mode(P, E, 5, KN, constants, rate_table) == MODE_INTACT
    for g in (0, 2, 5, 7):  # the ordinary lanes: the scalar bond's bits
        force = np.zeros((lanes, 3))
        sh = shear.copy()
        fx, fy, fz, mx, my, mz, pw, broke = _scalar(g, x, v, w, radius, d0, kind, constants,
                                                    rate_table, sh, intact.copy(), force, dt)
        assert broke == 0 and pw == 0.0
        got = [P[(fm.FORCE + r) * lanes + g] for r in range(3)]
        assert got == [fx, fy, fz], g
        assert [P[(fm.TORQUE_I + r) * lanes + g] for r in range(3)] == [-R * mx, -R * my, -R * mz]
        assert [P[(fm.TORQUE_J + r) * lanes + g] for r in range(3)] == [-R * mx, -R * my, -R * mz]
        assert [P[(fm.NEW_SHEAR + r) * lanes + g] for r in range(3)] == list(sh[g])
        assert math.isfinite(fx) and fx < 0  # stretched: j pulled back towards i


def _bits(values):
    """The bit patterns of floats (so that 0.0 and -0.0 differ)."""
    return list(np.array(values, dtype=np.float64).view(np.int64))


def test_broken_lanes_apart_give_the_scalar_contacts_zero_and_the_others_are_flagged():
    lanes = fm.LANES
    dt = 1e-7
    x = np.zeros((2 * lanes, 3))
    x[1::2, 0] = 2 * R * (1 + 1e-6)  # apart by default
    x[5, 0] = 2 * R * (1 - 1e-4)  # lane 2: overlapping, a contact
    x[9, 0] = 2 * R  # lane 4: exactly touching, d^2 = (r_i + r_j)^2: apart by the contact's test
    v = np.zeros_like(x)
    v[1::2, 1] = 1e-3
    w = np.zeros_like(x)
    shear = np.zeros((lanes, 3))
    shear[1] = (-0.0, -0.0, 0.0)  # a zero spring with negative zeros: stored as it was
    shear[3] = (0.0, 1e-9, 0.0)  # lane 3: apart with a spring the contact must reset: flagged
    intact = np.zeros(lanes, dtype=np.int8)
    intact[5:] = 1  # lanes 5-7 intact and ordinary
    radius, d0, kind = _pairs()
    constants, rate_table = _law()
    P, E = _blocks(x, v, w, d0, shear, intact)
    _lanes(P, E, KN, KS, dt)
    flagged = [P[fm.SCALAR * lanes + g] != 0.0 for g in range(lanes)]
    assert flagged == [False, False, True, True, False, False, False, False]
    assert P[fm.SCALAR * lanes + 2] == P[fm.SCALAR * lanes + 3] == fm.SCALAR_BOND
    for g in (0, 1, 4, 5):  # apart (0, 1, 4) and intact (5): the scalar bond's bits
        force = np.full((lanes, 3), 7.0)  # overwritten by the scalar bond
        sh = shear.copy()
        fx, fy, fz, mx, my, mz, pw, broke = _scalar(g, x, v, w, radius, d0, kind, constants,
                                                    rate_table, sh, intact.copy(), force, dt)
        assert broke == 0 and pw == 0.0
        lane = [P[(row + r) * lanes + g] for row in (fm.FORCE, fm.TORQUE_I, fm.TORQUE_J,
                                                     fm.NEW_SHEAR) for r in range(3)]
        assert _bits(lane) == _bits([fx, fy, fz, -R * mx, -R * my, -R * mz,
                                     -R * mx, -R * my, -R * mz, *sh[g]]), g
        assert _bits(force[g]) == _bits(lane[:3]), g  # the record the vector path stores
        if g != 5:
            assert [fx, fy, fz] == [0.0, 0.0, 0.0]
    assert _bits(P[fm.NEW_SHEAR * lanes + 1:(fm.NEW_SHEAR + 2) * lanes + 1:lanes]) == _bits(
        [-0.0, -0.0])


def test_a_rate_dependent_strength_check_keeps_the_bonds_that_hold_and_fails_the_others():
    """Bonds stretched past the static tensile strength F_t0 = 1 N (the floor) to 1.02 N: the
    one opening at 1e-3 m/s (a strain rate of 0.5 1/s, phi_t = 1 + 0.1 log10(0.5 / 1e-6) =
    1.57) holds, the one at rest fails in tension, as the scalar bond decides; one at 0.5 N stays
    on the vector path."""
    lanes = fm.LANES
    dt = 1e-7
    fn_of = [1.02, 1.02, 0.5, 1.02, 1.02, 0.5, 0.5, 1.02]
    opening = [1e-3, 0.0, 0.0, 1e-3, 0.0, 1e-3, 0.0, 1e-3]
    x = np.zeros((2 * lanes, 3))
    v = np.zeros_like(x)
    for g in range(lanes):
        x[2 * g + 1, 0] = 2 * R + fn_of[g] / KN
        v[2 * g + 1, 0] = opening[g]
    w = np.zeros_like(x)
    shear = np.zeros((lanes, 3))
    intact = np.ones(lanes, dtype=np.int8)
    radius, d0, kind = _pairs()
    # static strengths 1, 3, 1.5 N and tan(phi_b), and as floors: the factors never fall below 1
    constants, rate_table = _law((1.0, 3.0, 1.5, 0.5), (1.0, 3.0, 1.5))
    rate_table[0] = (1.0, 1e-6, 1.0, 0.1, 0.0, 1.0, 0.1, 0.0, 0.0, 0.0)
    P, E = _blocks(x, v, w, d0, shear, intact)
    fm.lane_springs(P, E, 0, fm.ELEMENT_ROWS * lanes, KN, KS, 1.0, 3.0, 1.5, 0.5, dt, lanes)
    paths = [P[fm.SCALAR * lanes + g] for g in range(lanes)]
    assert paths == [fm.VECTOR if f < 1.0 else fm.CHECK for f in fn_of]
    for g in range(lanes):
        sh, force, alive = shear.copy(), np.zeros((lanes, 3)), intact.copy()
        fx, fy, fz, mx, my, mz, pw, broke = _scalar(g, x, v, w, radius, d0, kind, constants,
                                                    rate_table, sh, alive, force, dt)
        holds = fn_of[g] < 1.0 or opening[g] > 0.0
        assert broke == (0 if holds else 1), g
        if paths[g] == fm.CHECK:
            assert (_check_mode(P, E, g, KN, constants, rate_table) == MODE_INTACT) == holds, g
        if holds:  # the lane's outputs are the scalar bond's bits
            lane = [P[(row + r) * lanes + g] for row in (fm.FORCE, fm.NEW_SHEAR) for r in range(3)]
            assert _bits(lane) == _bits([fx, fy, fz, *sh[g]]), g

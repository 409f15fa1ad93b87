"""The bond pass in vector lanes: one template bond of LANES copies of a grain at once.

Where :data:`.clusters.LANES` consecutive clusters are copies of one template (every bed of
``add_grains``), the bond pass takes them as one work item (:func:`.bond_pass.bond_forces`): it
copies the elements' rows into a block, lane by lane, computes bond k of all copies at once
(:func:`lane_springs`, one copy per lane of the CPU's vector registers, the springs of
physics/bonds.py operation for operation as the scalar :func:`.bond_record.bond` computes them, so
with the same bits, and a broken bond whose elements are apart as the contact law's zero), hands
every other broken lane, every lane off the series path and every one that fails its strength
check to that scalar bond, and writes the sums back.  Each element still sums its bonds in its
cluster's (i, j) order, so the lanes change no bit of the forces or the motion (docs/speed.md,
"The lanes").
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..physics.bonds import bond_force, bond_springs, bond_twist, lever_moment, may_fail
from ..physics.tangent import plane_series_scale, turn_by, twist_series
from .clusters import LANES

if LANES != 8:  # move_lanes is written out for eight lanes
    raise ImportError(f"clusters.LANES = {LANES}: the lane kernels are written for 8")


# Rows of the block P of LANES values in which :func:`lane_springs` computes one template bond
# of LANES clusters at once: inputs (rest length, shear spring), outputs (new shear spring, force
# on j, torques -r_i lever n x F and -r_j lever n x F, and the path the lane takes, below).  The
# elements' rows are read from the lane item's element block E, where row r (x, v, w, then r) of
# template element a in lane g lies at (ELEMENT_ROWS a + r) LANES + g: the ten rows of an element
# side by side.
D0, SHEAR = 0, 1
NEW_SHEAR, FORCE, TORQUE_I, TORQUE_J, SCALAR, ROWS = 4, 7, 10, 13, 16, 17
# Values of row SCALAR on return: the lane's outputs stand (VECTOR), the lane takes the scalar
# bond (SCALAR_BOND), or the lane is ordinary but may fail (CHECK): its outputs stand if the
# strength check of :func:`.bond_record.strength_mode` on :func:`lane_check_values` finds it
# intact, else it takes the scalar bond.
VECTOR, SCALAR_BOND, CHECK = 0.0, 1.0, 2.0
ELEMENT_ROWS = 10
FORCE_ROWS = 6  # force and torque rows of an element in the sums FT, laid out alike


# How far ahead the lane items ask for their data (.prefetch): the rows of the template bond this
# many bonds on (d0, intact, shear and force records), and the rows of the element this many on in
# the element block's fill and write-back.  A lane item streams through about ten arrays at once,
# more than the hardware prefetchers follow: at a million elements, from memory, the bond pass ran
# 1.11-1.15 times faster with them (median of in-process paired ratios; 8 or 32 elements ahead
# within a few per cent of it); on the paper's bed, from the last-level cache, as fast as without
# (docs/speed.md, "Memory-bound sizes and prefetch").
PREFETCH_BONDS = np.uint64(16 * LANES)
PREFETCH_ELEMENTS = np.uint64(16)

U1, U2, U3, U4, U5, U6, U7 = (np.uint64(k) for k in range(1, LANES))
_R1, _R2, _R3, _R4, _R5, _R6, _R7, _R8, _R9 = (np.uint64(k * LANES) for k in range(1, 10))
@njit(cache=True, inline="always")
def move_lanes(dst, d, src, s):
    """dst[d:d + LANES] = src[s:s + LANES], every load before every store (a tuple is evaluated
    first), at unsigned offsets: with no negative-index wraparound per index the eight addresses
    are visibly consecutive, and LLVM's code generator merges the moves into 4-double ones.
    (Numba runs LLVM without its SLP vectoriser unless NUMBA_SLP_VECTORIZE=1, so straight-line
    arithmetic on the lanes is never packed: see :func:`add_element_lanes`.)"""
    d = np.uint64(d)
    s = np.uint64(s)
    a0, a1, a2, a3, a4, a5, a6, a7 = (src[s], src[s + U1], src[s + U2], src[s + U3],
                                      src[s + U4], src[s + U5], src[s + U6], src[s + U7])
    dst[d], dst[d + U1], dst[d + U2], dst[d + U3] = a0, a1, a2, a3
    dst[d + U4], dst[d + U5], dst[d + U6], dst[d + U7] = a4, a5, a6, a7


@njit(cache=True, inline="always")
def add_element_lanes(FT, o, P, sign, torque, lane_count):
    """One element's six sums for one template bond in all lanes: FT rows 0-2 from offset ``o``
    += sign times P's force rows, FT rows 3-5 += P's torque rows from offset ``torque`` (sign =
    +-1: the same bits as adding or subtracting; rows of LANES values, see above).

    One loop, which LLVM's loop vectoriser packs, for the six rows: each loop at run-time offsets
    into two arrays needs its own run-time check that they do not overlap, and an element's rows
    lie at fixed distances from one base, so six rows in one loop take one check where a loop a
    row took six (with the element loops below, the bond pass 1.06-1.33 times faster
    in-process on the paper's bed and 1.10-1.23 at a million elements, docs/speed.md, "The
    lanes").  ``lane_count`` is LANES, but known only at run time: a
    loop this small with a known eight iterations is unrolled before the vectoriser sees it,
    and its unrolled adds would stay scalar (no SLP vectoriser, see :func:`move_lanes`;
    docs/speed.md, "The lanes")."""
    o = np.uint64(o)
    tq = np.uint64(torque)
    fo = np.uint64(FORCE * LANES)
    for g in range(lane_count):
        u = np.uint64(g)
        FT[o + u] += sign * P[fo + u]
        FT[o + _R1 + u] += sign * P[fo + _R1 + u]
        FT[o + _R2 + u] += sign * P[fo + _R2 + u]
        FT[o + _R3 + u] += P[tq + u]
        FT[o + _R4 + u] += P[tq + _R1 + u]
        FT[o + _R5 + u] += P[tq + _R2 + u]


@njit(cache=True, inline="always")
def _lane_pair(E, i0, j0, u):
    """The pair of lane ``u`` from the element block E (rows above; elements at ``i0``,
    ``j0``): radii, d^2, d, 1/d, the unit normal n from i to j, the lever d / (r_i + r_j), the
    velocity of j's contact point relative to i's, its normal part v_n and the two spins, as
    :func:`.contact_pass.relative_velocity` forms them."""
    ri = E[i0 + _R9 + u]
    rj = E[j0 + _R9 + u]
    rx = E[j0 + u] - E[i0 + u]
    ry = E[j0 + _R1 + u] - E[i0 + _R1 + u]
    rz = E[j0 + _R2 + u] - E[i0 + _R2 + u]
    d2 = rx * rx + ry * ry + rz * rz
    d = math.sqrt(d2)
    inv_d = 1.0 / d
    nx = rx * inv_d
    ny = ry * inv_d
    nz = rz * inv_d
    lever = d / (ri + rj)
    wix = E[i0 + _R6 + u]
    wiy = E[i0 + _R7 + u]
    wiz = E[i0 + _R8 + u]
    wjx = E[j0 + _R6 + u]
    wjy = E[j0 + _R7 + u]
    wjz = E[j0 + _R8 + u]
    ax = lever * (ri * wix + rj * wjx)
    ay = lever * (ri * wiy + rj * wjy)
    az = lever * (ri * wiz + rj * wjz)
    vx = E[j0 + _R3 + u] - E[i0 + _R3 + u] - (ay * nz - az * ny)
    vy = E[j0 + _R4 + u] - E[i0 + _R4 + u] - (az * nx - ax * nz)
    vz = E[j0 + _R5 + u] - E[i0 + _R5 + u] - (ax * ny - ay * nx)
    vn = vx * nx + vy * ny + vz * nz
    return ri, rj, d2, d, inv_d, nx, ny, nz, lever, vx, vy, vz, vn, wix, wiy, wiz, wjx, wjy, wjz


@njit(cache=True, inline="always")
def lane_check_values(P, E, oi, oj, g, kn):
    """(F_n [N], |F_s|^2 [N^2], v_n [m/s]) of lane ``g``, which :func:`lane_springs` flagged
    ``CHECK``, for its strength check: the same operations on the same rows (the normal force of
    physics.bonds.bond_springs, the square of the new spring it stored), so the same bits."""
    pair = _lane_pair(E, np.uint64(oi), np.uint64(oj), np.uint64(g))
    d = pair[3]
    vn = pair[12]
    fn = kn * (d - P[D0 * LANES + g])
    sx = P[NEW_SHEAR * LANES + g]
    sy = P[(NEW_SHEAR + 1) * LANES + g]
    sz = P[(NEW_SHEAR + 2) * LANES + g]
    return fn, sx * sx + sy * sy + sz * sz, vn


@njit(cache=True, inline="always")
def lane_springs(P, E, oi, oj, kn, ks, f_t, f_c, f_coh, tan_phi, dt, lane_count):
    """The springs of an intact, undamped bond in each of the LANES lanes of the block P (rows
    above), between the elements whose rows start at ``oi`` and ``oj`` in the element block E,
    operation for operation as :func:`.bond_record.bond` computes them on its ordinary path (the
    same law functions of physics/bonds.py and physics/tangent.py, on their series paths), so
    with the same bits.  A lane that leaves that path (a bond broken, a spring turned too far for
    the rotations' series forms, coincident elements, a NaN) is flagged ``SCALAR_BOND`` in row
    ``SCALAR``, and its outputs are then not used; except a broken bond (row ``SCALAR`` nonzero
    on entry) whose elements are apart (d^2 >= (r_i + r_j)^2, the test of
    :func:`.contact_pass.element_contact`) with a zero contact spring: its outputs are that
    function's for it (no force, -r 0 as torques, the spring as stored), ``VECTOR``.  An
    ordinary lane outside the floors' envelope (:func:`physics.bonds.may_fail`) is flagged
    ``CHECK``: its outputs stand unless its strength check fails it.  The loop over the lanes
    reads each array at fixed offsets from one base (E at two), so LLVM vectorises it; it runs
    to ``lane_count`` (LANES, known only at run time), because a loop of a known eight
    iterations may not check at run time that E and P do not overlap, and would stay scalar
    (docs/speed.md, "The lanes")."""
    i0 = np.uint64(oi)
    j0 = np.uint64(oj)
    for g in range(lane_count):
        u = np.uint64(g)
        (ri, rj, d2, d, inv_d, nx, ny, nz, lever, vx, vy, vz, vn, wix, wiy, wiz, wjx, wjy,
         wjz) = _lane_pair(E, i0, j0, u)
        tx = vx - vn * nx
        ty = vy - vn * ny
        tz = vz - vn * nz
        # physics.tangent.rotate_into_plane on its series path (q < 1e-5), which leaves a zero
        # spring (s2 = 0) or one already in the plane (proj = 0) as it is
        sx = s0x = P[SHEAR * LANES + g]
        sy = s0y = P[(SHEAR + 1) * LANES + g]
        sz = s0z = P[(SHEAR + 2) * LANES + g]
        s2 = sx * sx + sy * sy + sz * sz
        proj = sx * nx + sy * ny + sz * nz
        q = proj * proj / s2 if s2 != 0.0 else 0.0
        scale = plane_series_scale(q)
        sx = (sx - proj * nx) * scale
        sy = (sy - proj * ny) * scale
        sz = (sz - proj * nz) * scale
        # physics.tangent.turn_about_normal on its series path (theta^2 < 1e-4)
        theta = bond_twist(wix, wiy, wiz, wjx, wjy, wjz, nx, ny, nz, dt)
        t2 = theta * theta
        c, sn = twist_series(theta, t2)
        sx, sy, sz = turn_by(sx, sy, sz, nx, ny, nz, c, sn)
        fn, sx, sy, sz, fs2 = bond_springs(kn, ks, d, P[D0 * LANES + g], sx, sy, sz, tx, ty, tz,
                                           dt)
        # (written so that a NaN takes the scalar path too; s2 = 0 with proj != 0 is a spring
        # whose square underflowed, which rotate_into_plane leaves as it is)
        broken = P[SCALAR * LANES + g] != 0.0
        # a broken bond whose elements are apart and whose contact spring is zero is what
        # contact_pass.element_contact makes of it: no force, the spring left as it is (most of
        # a fragmented bed's broken bonds); the lane gives those values, with the same bits
        apart = (broken & (d2 >= (ri + rj) * (ri + rj))
                 & (s0x == 0.0) & (s0y == 0.0) & (s0z == 0.0))
        off_path = (broken | (not q < 1e-5) | (not t2 < 1e-4)
                    | ((s2 == 0.0) & (proj != 0.0)) | (not inv_d < math.inf)
                    | (fn != fn) | (fs2 != fs2))
        check = may_fail(fn, fs2, f_t, f_c, f_coh, tan_phi)
        fx, fy, fz = bond_force(fn, nx, ny, nz, sx, sy, sz)
        mx, my, mz = lever_moment(lever, nx, ny, nz, fx, fy, fz)
        if apart:
            sx, sy, sz = s0x, s0y, s0z
            fx = fy = fz = mx = my = mz = 0.0
        path = SCALAR_BOND if off_path else (CHECK if check else VECTOR)
        P[SCALAR * LANES + g] = VECTOR if apart else path
        P[NEW_SHEAR * LANES + g] = sx
        P[(NEW_SHEAR + 1) * LANES + g] = sy
        P[(NEW_SHEAR + 2) * LANES + g] = sz
        P[FORCE * LANES + g] = fx
        P[(FORCE + 1) * LANES + g] = fy
        P[(FORCE + 2) * LANES + g] = fz
        P[TORQUE_I * LANES + g] = -ri * mx
        P[(TORQUE_I + 1) * LANES + g] = -ri * my
        P[(TORQUE_I + 2) * LANES + g] = -ri * mz
        P[TORQUE_J * LANES + g] = -rj * mx
        P[(TORQUE_J + 1) * LANES + g] = -rj * my
        P[(TORQUE_J + 2) * LANES + g] = -rj * mz




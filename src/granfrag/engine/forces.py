"""Compiled force stages of one time step: bonds, contacts, walls, and the per-element gather.

Bond forces are computed in parallel over bonded clusters (see :mod:`.clusters`): the thread that
owns a cluster adds each bond straight into its two elements.  Contact forces between unbonded
elements are computed once per pair, in parallel over pairs, and stored as the force on j and
n x force; each element then sums its pairs in a fixed order (its incidence list), in parallel over
elements.  No two threads write the same memory, so a run gives the same bits with any number of
threads.

A bonded pair lives on its bond record for good: while intact it carries the springs, once broken
the same record is an ordinary Hertz-Mindlin contact whose tangential spring starts from zero
(Yade's fragile cohesive law works the same way).  The Verlet list therefore holds unbonded pairs only.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..physics.bonds import MODE_INTACT, failure_mode, rate_factor
from ..physics.contact import hertz_mindlin_step
from ..physics.tangent import rotate_into_plane, turn_about_normal
from .clusters import LANES
from .prefetch import prefetch_read, prefetch_write
from .state import WALL_PLANE

if LANES != 8:  # _move_lanes is written out for eight lanes
    raise ImportError(f"clusters.LANES = {LANES}: the lane kernels are written for 8")


@njit(cache=True, inline="always")
def _store_row(rows, k, cx, cy, cz):
    """rows[k] = (cx, cy, cz)."""
    rows[k, 0] = cx
    rows[k, 1] = cy
    rows[k, 2] = cz


@njit(cache=True, inline="always")
def _relative_velocity(i, j, nx, ny, nz, v, w, radius, lever=1.0):
    """Velocity of j's contact point relative to i's: (v_j - v_i) - lever (r_i w_i + r_j w_j) x n
    (the levers of the two elements are lever r_i and lever r_j)."""
    ax = lever * (radius[i] * w[i, 0] + radius[j] * w[j, 0])
    ay = lever * (radius[i] * w[i, 1] + radius[j] * w[j, 1])
    az = lever * (radius[i] * w[i, 2] + radius[j] * w[j, 2])
    vx = v[j, 0] - v[i, 0] - (ay * nz - az * ny)
    vy = v[j, 1] - v[i, 1] - (az * nx - ax * nz)
    vz = v[j, 2] - v[i, 2] - (ax * ny - ay * nx)
    return vx, vy, vz


@njit(cache=True, inline="always")
def _element_contact(i, j, x, v, w, vp, wp, radius, mass, material, e_star, g_star, alpha, mu,
                     kt_model, kt_const, history, p, old_force, dt):
    """Hertz-Mindlin contact of elements i and j whose tangential spring is ``history[p]``.

    ``old_force[p]`` is the pair's force on j at the last evaluation (read for the dashpot's
    prediction, see physics.contact).  Updates the spring (reset when the elements are apart) and
    returns (force on j [N],
    s n x force with s = d / (r_i + r_j), dissipated power [W]).  Arrays are passed one by one and indexed here: a tuple
    unpacked or a row view taken inside a hot loop costs reference counting on every call."""
    rx = x[j, 0] - x[i, 0]
    ry = x[j, 1] - x[i, 1]
    rz = x[j, 2] - x[i, 2]
    d2 = rx * rx + ry * ry + rz * rz
    reach = radius[i] + radius[j]
    if d2 >= reach * reach:
        if history[p, 0] != 0.0 or history[p, 1] != 0.0 or history[p, 2] != 0.0:
            history[p, 0] = 0.0
            history[p, 1] = 0.0
            history[p, 2] = 0.0
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    d = math.sqrt(d2)
    nx = rx / d
    ny = ry / d
    nz = rz / d
    # the contact point divides the centre line as r_i : r_j, so the levers are s r_i and s r_j
    # with s = d / (r_i + r_j): they add up to d, the torques balance the pair's moment and
    # angular momentum is conserved (full radii as levers would create O(delta/r) spurious torque)
    s = d / reach
    vx, vy, vz = _relative_velocity(i, j, nx, ny, nz, v, w, radius, s)
    vpx, vpy, vpz = _relative_velocity(i, j, nx, ny, nz, vp, wp, radius, s)
    mi = material[i]
    mj = material[j]
    r_star = radius[i] * radius[j] / reach
    m_star = mass[i] * mass[j] / (mass[i] + mass[j])
    fx, fy, fz, fn, pw, history[p, 0], history[p, 1], history[p, 2] = hertz_mindlin_step(
        nx, ny, nz, reach - d, vx, vy, vz, vpx, vpy, vpz,
        old_force[p, 0] * nx + old_force[p, 1] * ny + old_force[p, 2] * nz, e_star[mi, mj], g_star[mi, mj], r_star,
        m_star, alpha, mu, kt_model, kt_const, history[p, 0], history[p, 1], history[p, 2], dt)
    return (fx, fy, fz, s * (ny * fz - nz * fy), s * (nz * fx - nx * fz),
            s * (nx * fy - ny * fx), pw)


@njit(cache=True, inline="always")
def _listed_pair(p, pair_i, pair_j, x, v, w, vp, wp, radius, mass, material, e_star, g_star, alpha,
                 mu, kt_model, kt_const, history, force, nxf, power, dt):
    """Contact of the listed (unbonded) pair p: :func:`_element_contact`, its force on j, n x force
    and dissipated power [W] stored in row p of ``force``, ``nxf``, ``power``."""
    fx, fy, fz, mx, my, mz, pw = _element_contact(pair_i[p], pair_j[p], x, v, w, vp, wp, radius,
                                                  mass, material, e_star, g_star, alpha, mu,
                                                  kt_model, kt_const, history, p, force, dt)
    _store_row(force, p, fx, fy, fz)
    _store_row(nxf, p, mx, my, mz)
    power[p] = pw


@njit(cache=True, inline="always")
def _apply_pair(f, t, dissipated, radius, i, j, fx, fy, fz, mx, my, mz, power, dt):
    """Add a pair force (on j; i gets the opposite) and its torques T_k = -r_k n x F_j."""
    f[i, 0] -= fx
    f[i, 1] -= fy
    f[i, 2] -= fz
    f[j, 0] += fx
    f[j, 1] += fy
    f[j, 2] += fz
    t[i, 0] -= radius[i] * mx
    t[i, 1] -= radius[i] * my
    t[i, 2] -= radius[i] * mz
    t[j, 0] -= radius[j] * mx
    t[j, 1] -= radius[j] * my
    t[j, 2] -= radius[j] * mz
    e = 0.5 * power * dt
    dissipated[i] += e
    dissipated[j] += e


@njit(cache=True, inline="always")
def may_fail(fn, fs2, f_t, f_c, f_coh, tan_phi):
    """False when a bond with normal force fn and squared shear force fs2 is surely inside its
    Mohr-Coulomb envelope (the same test as failure_mode, without a square root)."""
    if fn >= f_t or -fn >= f_c:
        return True
    limit = f_coh + tan_phi * max(-fn, 0.0)
    return fs2 >= limit * limit * (1.0 - 1e-12)  # a hair inside: sqrt(fs2) >= limit never missed


@njit(cache=True, inline="always")
def _bond(b, i, j, x, v, w, vp, wp, radius, mass, material, d0, kind, constants, rate_table, shear,
          intact, break_mode, break_fn, break_fs, force, break_energy, e_star, g_star, alpha, mu,
          kt_model, kt_const, dt):
    """Bond b between elements i and j: the springs of an intact bond and their failure check
    (docs/physics.md sections 2-3), or the contact of a broken one.  Updates the bond's record
    (shear spring, force on j, failure; the caller stores the time of a failure) and returns
    (force on j [N], lever n x force, dissipated power [W], 1 if it broke now else 0) for
    :func:`_apply_pair`.  (At most 30 arguments: CPython passes more as a tuple, which numba
    cannot inline.)"""
    broke = 0
    if intact[b] != 0:
        c = kind[b]
        kn = constants[c, 0]
        ks = constants[c, 1]
        rx = x[j, 0] - x[i, 0]
        ry = x[j, 1] - x[i, 1]
        rz = x[j, 2] - x[i, 2]
        d = math.sqrt(rx * rx + ry * ry + rz * rz)
        inv_d = 1.0 / d
        nx = rx * inv_d
        ny = ry * inv_d
        nz = rz * inv_d
        # levers s r_i and s r_j, s = d / (r_i + r_j), as contacts use: they add up to d,
        # so the torques balance the pair's moment and angular momentum is conserved to
        # round-off however strained the bond (docs/physics.md section 2, amended)
        lever = d / (radius[i] + radius[j])
        vx, vy, vz = _relative_velocity(i, j, nx, ny, nz, v, w, radius, lever)
        vn = vx * nx + vy * ny + vz * nz
        tx = vx - vn * nx
        ty = vy - vn * ny
        tz = vz - vn * nz
        fn = kn * (d - d0[b])  # Jiang 2014 eq. 3, total form, tension > 0
        sx, sy, sz = rotate_into_plane(shear[b, 0], shear[b, 1], shear[b, 2], nx, ny, nz)
        # ... and turn it with the pair's mean spin about n (the twist that tilting n
        # into the new plane cannot see)
        spin = 0.5 * ((w[i, 0] + w[j, 0]) * nx + (w[i, 1] + w[j, 1]) * ny
                      + (w[i, 2] + w[j, 2]) * nz)
        sx, sy, sz = turn_about_normal(sx, sy, sz, nx, ny, nz, spin * dt)
        sx -= ks * tx * dt
        sy -= ks * ty * dt
        sz -= ks * tz * dt
        fs2 = sx * sx + sy * sy + sz * sz
        # strength with the strain-rate factors of Jiang 2014 eq. 8, rate = |d(d)/dt| / d0.
        # No factor falls below its floor (columns 9-11), so a bond inside the floor
        # envelope cannot break and the logarithm is skipped: an exact shortcut.
        tan_phi = constants[c, 7]
        mode = MODE_INTACT
        if may_fail(fn, fs2, constants[c, 9], constants[c, 10], constants[c, 11],
                    tan_phi):
            row = int(constants[c, 8])
            phi_t = 1.0
            phi_c = 1.0
            if rate_table[row, 0] != 0.0:
                rate = abs(vn) / d0[b]
                xr = math.log10(rate / rate_table[row, 1]) if rate > 0.0 else -1e300
                phi_t = rate_factor(xr, rate_table[row, 2], rate_table[row, 3],
                                    rate_table[row, 4], rate_table[row, 8])
                phi_c = rate_factor(xr, rate_table[row, 5], rate_table[row, 6],
                                    rate_table[row, 7], rate_table[row, 9])
            mode = failure_mode(fn, math.sqrt(fs2), phi_t * constants[c, 4],
                                phi_c * constants[c, 5],
                                math.sqrt(phi_t * phi_c) * constants[c, 6], tan_phi)
        if mode == MODE_INTACT:
            shear[b, 0] = sx
            shear[b, 1] = sy
            shear[b, 2] = sz
            # force on j: the normal spring pulls j back towards i in tension; the
            # dashpots are never stored
            cn = constants[c, 2]
            cs = constants[c, 3]
            fx = -fn * nx + sx
            fy = -fn * ny + sy
            fz = -fn * nz + sz
            pw = 0.0
            if cn != 0.0 or cs != 0.0:  # dashpots at the predicted velocity
                px, py, pz = _relative_velocity(i, j, nx, ny, nz, vp, wp, radius, lever)
                if dt == 0.0:
                    px, py, pz = vx, vy, vz
                pn = px * nx + py * ny + pz * nz
                px -= pn * nx
                py -= pn * ny
                pz -= pn * nz
                fx -= cn * pn * nx + cs * px
                fy -= cn * pn * ny + cs * py
                fz -= cn * pn * nz + cs * pz
                pw = cn * pn * pn + cs * (px * px + py * py + pz * pz)
            _store_row(force, b, fx, fy, fz)
            return (fx, fy, fz, lever * (ny * fz - nz * fy), lever * (nz * fx - nx * fz),
                    lever * (nx * fy - ny * fx), pw, 0)
        intact[b] = 0
        break_mode[b] = mode
        break_fn[b] = fn
        break_fs[b] = math.sqrt(fs2)
        # the springs' energy is released, less the Hertz energy of the contact that
        # takes over where the pair overlaps (its tangential spring starts at zero)
        released = 0.5 * fn * fn / kn + (0.5 * fs2 / ks if ks > 0.0 else 0.0)
        overlap = radius[i] + radius[j] - d
        if overlap > 0.0:
            released -= (0.4 * 4.0 / 3.0 * e_star[material[i], material[j]]
                         * math.sqrt(radius[i] * radius[j] / (radius[i] + radius[j]))
                         * overlap * overlap * math.sqrt(overlap))
        break_energy[b] = released
        for a in range(3):
            shear[b, a] = 0.0  # the contact replacing the bond starts without history
        broke = 1
    # a broken bond (now or earlier) is an ordinary contact on the same record
    fx, fy, fz, mx, my, mz, pw = _element_contact(i, j, x, v, w, vp, wp, radius, mass,
                                                  material, e_star, g_star, alpha, mu,
                                                  kt_model, kt_const, shear, b, force, dt)
    _store_row(force, b, fx, fy, fz)
    return fx, fy, fz, mx, my, mz, pw, broke


# Rows of the block P of LANES values in which :func:`_lane_springs` computes one template bond
# of LANES clusters at once: inputs (rest length, shear spring), outputs (new shear spring, force
# on j, torques -r_i lever n x F and -r_j lever n x F, and 1.0 where the lane must take the scalar
# path instead).  The elements' rows are read from the lane item's element block E, where row r
# (x, v, w, then r) of template element a in lane g lies at (_ELEMENT_ROWS a + r) LANES + g: the
# ten rows of an element side by side.
_D0, _SHEAR = 0, 1
_NEW_SHEAR, _FORCE, _TORQUE_I, _TORQUE_J, _SCALAR, _ROWS = 4, 7, 10, 13, 16, 17
_ELEMENT_ROWS = 10
_FORCE_ROWS = 6  # force and torque rows of an element in the sums FT, laid out alike


# How far ahead the lane items ask for their data (.prefetch): the rows of the template bond this
# many bonds on (d0, intact, shear and force records), and the rows of the element this many on in
# the element block's fill and write-back.  A lane item streams through about ten arrays at once,
# more than the hardware prefetchers follow: at a million elements, from memory, the bond pass ran
# 1.11-1.15 times faster with them (median of in-process paired ratios; 8 or 32 elements ahead
# within a few per cent of it); on the paper's bed, from the last-level cache, as fast as without
# (benchmarks/README.md section 6i).
_PREFETCH_BONDS = np.uint64(16 * LANES)
_PREFETCH_ELEMENTS = np.uint64(16)

_U1, _U2, _U3, _U4, _U5, _U6, _U7 = (np.uint64(k) for k in range(1, LANES))
_R1, _R2, _R3, _R4, _R5, _R6, _R7, _R8, _R9 = (np.uint64(k * LANES) for k in range(1, 10))


@njit(cache=True, inline="always")
def _move_lanes(dst, d, src, s):
    """dst[d:d + LANES] = src[s:s + LANES], every load before every store (a tuple is evaluated
    first), at unsigned offsets: with no negative-index wraparound per index the eight addresses
    are visibly consecutive, and LLVM's code generator merges the moves into 4-double ones.
    (Numba runs LLVM without its SLP vectoriser unless NUMBA_SLP_VECTORIZE=1, so straight-line
    arithmetic on the lanes is never packed: see :func:`_add_element_lanes`.)"""
    d = np.uint64(d)
    s = np.uint64(s)
    a0, a1, a2, a3, a4, a5, a6, a7 = (src[s], src[s + _U1], src[s + _U2], src[s + _U3],
                                      src[s + _U4], src[s + _U5], src[s + _U6], src[s + _U7])
    dst[d], dst[d + _U1], dst[d + _U2], dst[d + _U3] = a0, a1, a2, a3
    dst[d + _U4], dst[d + _U5], dst[d + _U6], dst[d + _U7] = a4, a5, a6, a7


@njit(cache=True, inline="always")
def _add_element_lanes(FT, o, P, sign, torque, lane_count):
    """One element's six sums for one template bond in all lanes: FT rows 0-2 from offset ``o``
    += sign times P's force rows, FT rows 3-5 += P's torque rows from offset ``torque`` (sign =
    +-1: the same bits as adding or subtracting; rows of LANES values, see above).

    One loop, which LLVM's loop vectoriser packs, for the six rows: each loop at run-time offsets
    into two arrays needs its own run-time check that they do not overlap, and an element's rows
    lie at fixed distances from one base, so six rows in one loop take one check where a loop a
    row took six (with the element loops below, the bond pass 1.06-1.33 times faster
    in-process on the paper's bed and 1.10-1.23 at a million elements, benchmarks/README.md
    section 6f).  ``lane_count`` is LANES, but known only at run time: a
    loop this small with a known eight iterations is unrolled before the vectoriser sees it,
    and its unrolled adds would stay scalar (no SLP vectoriser, see :func:`_move_lanes`;
    section 6c)."""
    o = np.uint64(o)
    tq = np.uint64(torque)
    fo = np.uint64(_FORCE * LANES)
    for g in range(lane_count):
        u = np.uint64(g)
        FT[o + u] += sign * P[fo + u]
        FT[o + _R1 + u] += sign * P[fo + _R1 + u]
        FT[o + _R2 + u] += sign * P[fo + _R2 + u]
        FT[o + _R3 + u] += P[tq + u]
        FT[o + _R4 + u] += P[tq + _R1 + u]
        FT[o + _R5 + u] += P[tq + _R2 + u]


@njit(cache=True, inline="always")
def _lane_springs(P, E, oi, oj, kn, ks, f_t, f_c, f_coh, tan_phi, dt, lane_count):
    """The springs of an intact, undamped bond in each of the LANES lanes of the block P (rows
    above), between the elements whose rows start at ``oi`` and ``oj`` in the element block E,
    operation for operation as :func:`_bond` computes them on its ordinary path, so with the
    same bits.  A lane that may leave that path (a bond broken or possibly failing, a spring
    turned too far for the rotations' series forms, coincident elements) is flagged in row
    ``_SCALAR``, and its outputs are then not used.  The loop over the lanes reads each array at
    fixed offsets from one base (E at two), so LLVM vectorises it; it runs to ``lane_count``
    (LANES, known only at run time), because a loop of a known eight iterations may not check
    at run time that E and P do not overlap, and would stay scalar (benchmarks/README.md
    section 6d)."""
    i0 = np.uint64(oi)
    j0 = np.uint64(oj)
    for g in range(lane_count):
        u = np.uint64(g)
        ri = E[i0 + _R9 + u]
        rj = E[j0 + _R9 + u]
        rx = E[j0 + u] - E[i0 + u]
        ry = E[j0 + _R1 + u] - E[i0 + _R1 + u]
        rz = E[j0 + _R2 + u] - E[i0 + _R2 + u]
        d = math.sqrt(rx * rx + ry * ry + rz * rz)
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
        tx = vx - vn * nx
        ty = vy - vn * ny
        tz = vz - vn * nz
        fn = kn * (d - P[_D0 * LANES + g])
        # physics.tangent.rotate_into_plane on its series path (q < 1e-5), which leaves a zero
        # spring (s2 = 0) or one already in the plane (proj = 0) as it is
        sx = P[_SHEAR * LANES + g]
        sy = P[(_SHEAR + 1) * LANES + g]
        sz = P[(_SHEAR + 2) * LANES + g]
        s2 = sx * sx + sy * sy + sz * sz
        proj = sx * nx + sy * ny + sz * nz
        q = proj * proj / s2 if s2 != 0.0 else 0.0
        scale = 1.0 + q * (0.5 + 0.375 * q)
        sx = (sx - proj * nx) * scale
        sy = (sy - proj * ny) * scale
        sz = (sz - proj * nz) * scale
        # physics.tangent.turn_about_normal on its series path (theta^2 < 1e-4)
        theta = 0.5 * ((wix + wjx) * nx + (wiy + wjy) * ny + (wiz + wjz) * nz) * dt
        t2 = theta * theta
        c = 1.0 - t2 * (0.5 - t2 / 24.0)
        sn = theta * (1.0 - t2 * (1.0 / 6.0 - t2 / 120.0))
        cx = ny * sz - nz * sy
        cy = nz * sx - nx * sz
        cz = nx * sy - ny * sx
        sx = sx * c + cx * sn
        sy = sy * c + cy * sn
        sz = sz * c + cz * sn
        sx -= ks * tx * dt
        sy -= ks * ty * dt
        sz -= ks * tz * dt
        fs2 = sx * sx + sy * sy + sz * sz
        limit = f_coh + tan_phi * max(-fn, 0.0)
        # (written so that a NaN takes the scalar path too; s2 = 0 with proj != 0 is a spring
        # whose square underflowed, which rotate_into_plane leaves as it is)
        scalar = ((P[_SCALAR * LANES + g] != 0.0) | (fn >= f_t) | (-fn >= f_c)
                  | (fs2 >= limit * limit * (1.0 - 1e-12)) | (not q < 1e-5) | (not t2 < 1e-4)
                  | ((s2 == 0.0) & (proj != 0.0)) | (not inv_d < math.inf))
        fx = -fn * nx + sx
        fy = -fn * ny + sy
        fz = -fn * nz + sz
        mx = lever * (ny * fz - nz * fy)
        my = lever * (nz * fx - nx * fz)
        mz = lever * (nx * fy - ny * fx)
        P[_SCALAR * LANES + g] = 1.0 if scalar else 0.0
        P[_NEW_SHEAR * LANES + g] = sx
        P[(_NEW_SHEAR + 1) * LANES + g] = sy
        P[(_NEW_SHEAR + 2) * LANES + g] = sz
        P[_FORCE * LANES + g] = fx
        P[(_FORCE + 1) * LANES + g] = fy
        P[(_FORCE + 2) * LANES + g] = fz
        P[_TORQUE_I * LANES + g] = -ri * mx
        P[(_TORQUE_I + 1) * LANES + g] = -ri * my
        P[(_TORQUE_I + 2) * LANES + g] = -ri * mz
        P[_TORQUE_J * LANES + g] = -rj * mx
        P[(_TORQUE_J + 1) * LANES + g] = -rj * my
        P[(_TORQUE_J + 2) * LANES + g] = -rj * mz


@njit(cache=True, parallel=True)
def bond_forces(x, v, w, vp, wp, f, t, radius, mass, material, dissipated, bi, bj, d0, kind, constants,
                rate_table, shear, intact, break_time, break_mode, break_fn, break_fs, force,
                break_energy, element_start, element_index, bond_start, phase_start, item_start,
                item_order, lane_count, e_star, g_star, alpha, mu, kt_model, kt_const, time, dt,
                pair_i, pair_j, phistory, pforce, pnxf, ppower):
    """Zero the force and torque of every element, then add the spring forces of the intact bonds,
    check their failure (docs/physics.md sections 2-3), and add the contact forces of broken ones.

    The unbonded contact pairs ``pair_i``, ``pair_j`` (:func:`contact_forces`, with their
    ``phistory``, ``pforce``, ``pnxf``, ``ppower``) are evaluated in the same parallel region,
    spread over the work items of phase 0 in proportion to their count: one fork-join a step
    fewer.  A pair writes its own rows only and reads no array the bonds write, so the result is
    the same bits as the two kernels one after the other.

    Runs in parallel over bonded clusters; each cluster's thread owns its elements' rows, and
    sums its bonds in the cluster's (i, j) order (a lane item too, whose bonds are stored
    interleaved).  A cluster too large for one thread comes as slabs and the
    bonds between them, in up to three phases of work units; in phase 0, runs of LANES copies
    of one template are one work item, computed in vector lanes (:func:`_lane_springs`; see
    :mod:`.clusters`; ``lane_count`` must be :data:`LANES`, passed at run time for
    :func:`_add_element_lanes` and :func:`_lane_springs`).  Returns the number of bonds broken in
    this call.
    (Loop bodies are inlined: numba reference-counts every array handed to a non-inlined call,
    which would cost more than the bond itself.  Arrays come one by one, never unpacked from a
    tuple: numba 0.68 can drop writes to a 1-D array unpacked from a tuple inside a prange
    loop.)"""
    if lane_count != LANES:
        raise ValueError("bond_forces: lane_count must be clusters.LANES")
    broken = 0
    n_pairs = pair_i.shape[0]
    n_items = item_start.shape[0] - 1
    n_first = max(n_items, 1)
    for phase in range(phase_start.shape[0] - 1):
        lo = 0 if phase == 0 else phase_start[phase]
        hi = n_items if phase == 0 else phase_start[phase + 1]
        for item in prange(lo, hi):
            u0 = item
            u1 = item + 1
            if phase == 0:  # this item's units and its share of the contact pairs
                q = item_order[item]
                u0 = item_start[q]
                u1 = item_start[q + 1]
                for p in range(n_pairs * item // n_first, n_pairs * (item + 1) // n_first):
                    _listed_pair(p, pair_i, pair_j, x, v, w, vp, wp, radius, mass, material,
                                 e_star, g_star, alpha, mu, kt_model, kt_const, phistory, pforce,
                                 pnxf, ppower, dt)
            if u1 - u0 == LANES and phase == 0:
                # LANES copies of one template, bond k of all of them at once (lanes above)
                n_el = element_start[u0 + 1] - element_start[u0]
                first = bond_start[u0]
                e_first = element_index[element_start[u0]]
                c = kind[first]
                kn = constants[c, 0]
                ks = constants[c, 1]
                # the lane item's element block and its force sums (rows above), each element's
                # eight lanes side by side; filled and written back lane by lane, so that the
                # reads and writes run through each cluster's rows in order (at a million
                # elements, from memory: benchmarks/README.md section 6f)
                E = np.empty(_ELEMENT_ROWS * n_el * LANES)
                FT = np.zeros(_FORCE_ROWS * n_el * LANES)
                P = np.empty(_ROWS * LANES)
                for g in range(LANES):
                    for a in range(n_el):
                        el = np.uint64(element_index[element_start[u0 + g]] + a)
                        ahead = (el + _PREFETCH_ELEMENTS) * _U3
                        prefetch_read(x, ahead)
                        prefetch_read(v, ahead)
                        prefetch_read(w, ahead)
                        prefetch_read(radius, el + _PREFETCH_ELEMENTS)
                        for r in range(3):
                            E[np.uint64((a * _ELEMENT_ROWS + r) * LANES + g)] = x[el, r]
                            E[np.uint64((a * _ELEMENT_ROWS + 3 + r) * LANES + g)] = v[el, r]
                            E[np.uint64((a * _ELEMENT_ROWS + 6 + r) * LANES + g)] = w[el, r]
                        E[np.uint64((a * _ELEMENT_ROWS + 9) * LANES + g)] = radius[el]
                for k in range(bond_start[u0 + 1] - first):
                    # template bond k of lane g is stored at first + k LANES + g
                    # (clusters.lane_storage_order): its data for all lanes lie side by side
                    row = first + k * LANES
                    ahead = np.uint64(row) + _PREFETCH_BONDS
                    prefetch_read(d0, ahead)
                    prefetch_read(intact, ahead)
                    for line in range(3):  # LANES rows of 3 doubles: 3 lines of 8 doubles
                        offset = ahead * _U3 + np.uint64(8 * line)
                        prefetch_write(shear, offset)
                        prefetch_write(force, offset)
                    ia = bi[row] - e_first
                    ib = bj[row] - e_first
                    _move_lanes(P, _D0 * LANES, d0, row)
                    for g in range(LANES):
                        bl = np.uint64(row + g)
                        for r in range(3):
                            P[(_SHEAR + r) * LANES + g] = shear[bl, r]
                        P[_SCALAR * LANES + g] = 0.0 if intact[bl] != 0 else 1.0
                    _lane_springs(P, E, ia * _ELEMENT_ROWS * LANES, ib * _ELEMENT_ROWS * LANES, kn,
                                  ks, constants[c, 9], constants[c, 10], constants[c, 11],
                                  constants[c, 7], dt, lane_count)
                    for g in range(LANES):
                        b = np.uint64(row + g)
                        if P[_SCALAR * LANES + g] != 0.0:
                            i = np.uint64(bi[b])
                            j = np.uint64(bj[b])
                            fx, fy, fz, mx, my, mz, pw, broke = _bond(
                                b, i, j, x, v, w, vp, wp, radius, mass, material, d0, kind,
                                constants, rate_table, shear, intact, break_mode, break_fn,
                                break_fs, force, break_energy, e_star, g_star, alpha, mu,
                                kt_model, kt_const, dt)
                            if broke:
                                break_time[b] = time
                                broken += 1
                            P[_FORCE * LANES + g] = fx
                            P[(_FORCE + 1) * LANES + g] = fy
                            P[(_FORCE + 2) * LANES + g] = fz
                            P[_TORQUE_I * LANES + g] = -radius[i] * mx
                            P[(_TORQUE_I + 1) * LANES + g] = -radius[i] * my
                            P[(_TORQUE_I + 2) * LANES + g] = -radius[i] * mz
                            P[_TORQUE_J * LANES + g] = -radius[j] * mx
                            P[(_TORQUE_J + 1) * LANES + g] = -radius[j] * my
                            P[(_TORQUE_J + 2) * LANES + g] = -radius[j] * mz
                            e = 0.5 * pw * dt  # as _apply_pair (an intact undamped bond adds 0)
                            dissipated[i] += e
                            dissipated[j] += e
                        else:
                            for r in range(3):
                                shear[b, r] = P[(_NEW_SHEAR + r) * LANES + g]
                                force[b, r] = P[(_FORCE + r) * LANES + g]
                    # as _apply_pair: f_i -= F, t_i -= r_i M, then f_j += F, t_j -= r_j M
                    _add_element_lanes(FT, ia * _FORCE_ROWS * LANES, P, -1.0, _TORQUE_I * LANES,
                                       lane_count)
                    _add_element_lanes(FT, ib * _FORCE_ROWS * LANES, P, 1.0, _TORQUE_J * LANES,
                                       lane_count)
                for g in range(LANES):
                    for a in range(n_el):
                        el = np.uint64(element_index[element_start[u0 + g]] + a)
                        ahead = (el + _PREFETCH_ELEMENTS) * _U3
                        prefetch_write(f, ahead)
                        prefetch_write(t, ahead)
                        for r in range(3):
                            f[el, r] = FT[np.uint64((a * _FORCE_ROWS + r) * LANES + g)]
                            t[el, r] = FT[np.uint64((a * _FORCE_ROWS + 3 + r) * LANES + g)]
                u1 = u0  # done: no unit left for the scalar pass
            for unit in range(u0, u1):
                for q in range(element_start[unit], element_start[unit + 1]):
                    k = element_index[q]
                    for a in range(3):
                        f[k, a] = 0.0
                        t[k, a] = 0.0
                # unsigned indices: numba then skips the negative-index wraparound test
                for b in range(bond_start[unit], bond_start[unit + 1]):
                    i = np.uint64(bi[b])
                    j = np.uint64(bj[b])
                    fx, fy, fz, mx, my, mz, pw, broke = _bond(
                        b, i, j, x, v, w, vp, wp, radius, mass, material, d0, kind, constants,
                        rate_table, shear, intact, break_mode, break_fn, break_fs, force,
                        break_energy, e_star, g_star, alpha, mu, kt_model, kt_const, dt)
                    if broke:
                        break_time[b] = time
                        broken += 1
                    _apply_pair(f, t, dissipated, radius, i, j, fx, fy, fz, mx, my, mz, pw, dt)
    return broken


@njit(cache=True, parallel=True)
def contact_forces(x, v, w, vp, wp, radius, mass, material, pair_i, pair_j, history, force, nxf, power,
                   e_star, g_star, alpha, mu, kt_model, kt_const, dt):
    """Hertz-Mindlin forces of every listed (unbonded) pair that overlaps; tangential history is
    dropped when a contact opens.  Stores the force on j, n x force and the dissipated power [W].
    (The time step evaluates the pairs inside :func:`bond_forces`, in the same parallel region;
    this kernel does the same on its own, e.g. to time the stage.)"""
    for p in prange(pair_i.shape[0]):
        _listed_pair(p, pair_i, pair_j, x, v, w, vp, wp, radius, mass, material, e_star, g_star,
                     alpha, mu, kt_model, kt_const, history, force, nxf, power, dt)


@njit(cache=True, inline="always")
def _wall_contact(k, wi, x, v, w, vp, wp, radius, mass, material, kind, point, normal, wall_radius,
                  velocity, e_star, g_star, friction, alpha, history, wforce, kt_model, kt_const, dt):
    """Force on element k from wall wi, with the wall as body i (no radius, no spin).

    Updates the tangential spring ``history[k, wi]`` when touching and returns
    (touching, fx, fy, fz, nx, ny, nz, power): the force [N], the normal from wall to element,
    the dissipated power [W]."""
    r = radius[k]
    touching = False
    if kind[wi] == WALL_PLANE:
        nx = normal[wi, 0]
        ny = normal[wi, 1]
        nz = normal[wi, 2]
        delta = r - ((x[k, 0] - point[wi, 0]) * nx + (x[k, 1] - point[wi, 1]) * ny
                     + (x[k, 2] - point[wi, 2]) * nz)
        touching = delta > 0.0
        ux = velocity[wi, 0]
        uy = velocity[wi, 1]
        uz = velocity[wi, 2]
    else:  # inner surface of a cylinder: the normal points from the wall to the axis
        qx = x[k, 0] - point[wi, 0]
        qy = x[k, 1] - point[wi, 1]
        qz = x[k, 2] - point[wi, 2]
        along = qx * normal[wi, 0] + qy * normal[wi, 1] + qz * normal[wi, 2]
        qx -= along * normal[wi, 0]
        qy -= along * normal[wi, 1]
        qz -= along * normal[wi, 2]
        rho2 = qx * qx + qy * qy + qz * qz
        inner = wall_radius[wi] - r
        nx = 1.0
        ny = 0.0
        nz = 0.0
        delta = 0.0
        if inner <= 0.0 or rho2 >= inner * inner:  # else clear of the wall: no square root
            rho = math.sqrt(rho2)
            delta = r - (wall_radius[wi] - rho)
            touching = delta > 0.0
            if rho > 0.0:
                nx = -qx / rho
                ny = -qy / rho
                nz = -qz / rho
        ux = 0.0
        uy = 0.0
        uz = 0.0
    if not touching:
        return False, 0.0, 0.0, 0.0, nx, ny, nz, 0.0
    vx = v[k, 0] - ux - r * (w[k, 1] * nz - w[k, 2] * ny)
    vy = v[k, 1] - uy - r * (w[k, 2] * nx - w[k, 0] * nz)
    vz = v[k, 2] - uz - r * (w[k, 0] * ny - w[k, 1] * nx)
    # predicted velocity for the dashpots (the wall's own velocity is the prescribed or half-step one)
    px = vp[k, 0] - ux - r * (wp[k, 1] * nz - wp[k, 2] * ny)
    py = vp[k, 1] - uy - r * (wp[k, 2] * nx - wp[k, 0] * nz)
    pz = vp[k, 2] - uz - r * (wp[k, 0] * ny - wp[k, 1] * nx)
    m = material[k]
    fx, fy, fz, fn, pw, history[k, wi, 0], history[k, wi, 1], history[k, wi, 2] = \
        hertz_mindlin_step(nx, ny, nz, delta, vx, vy, vz, px, py, pz,
                           wforce[k, wi, 0] * nx + wforce[k, wi, 1] * ny + wforce[k, wi, 2] * nz,
                           e_star[wi, m], g_star[wi, m], r,
                           mass[k], alpha[wi], friction[wi], kt_model, kt_const,
                           history[k, wi, 0], history[k, wi, 1], history[k, wi, 2], dt)
    return True, fx, fy, fz, nx, ny, nz, pw


@njit(cache=True, inline="always")
def kick_drift_element(k, x, v, w, f, t, mass, inertia, h, dt, reference_x, vp, wp):
    """integrator.kick_drift for element k; returns its |x_k - x_ref_k|^2 [m^2]."""
    a = h / mass[k]
    b = h / inertia[k]
    return _kick_drift_store(k, x, v, w, vp, wp, reference_x, a, b, h, dt,
                             v[k, 0], v[k, 1], v[k, 2], w[k, 0], w[k, 1], w[k, 2],
                             f[k, 0], f[k, 1], f[k, 2], t[k, 0], t[k, 1], t[k, 2],
                             vp[k, 0], vp[k, 1], vp[k, 2], wp[k, 0], wp[k, 1], wp[k, 2])


@njit(cache=True, inline="always")
def _half_kick(a, b, vx, vy, vz, wx, wy, wz, fx, fy, fz, tx, ty, tz):
    """v + a F and w + b T [m/s, rad/s], a = h/m, b = h/I: a half-kick of velocity Verlet."""
    return vx + a * fx, vy + a * fy, vz + a * fz, wx + b * tx, wy + b * ty, wz + b * tz


@njit(cache=True, inline="always")
def _kick_drift_store(k, x, v, w, vp, wp, reference_x, a, b, h, dt, vx, vy, vz, wx, wy, wz,
                      fx, fy, fz, tx, ty, tz, ax, ay, az, bx, by, bz):
    """The opening half-kick and drift of element k from its velocities v, w, force f, torque
    t and smooth accelerations (ax, ay, az), (bx, by, bz) as values, a = h/m, b = h/I: v += a f,
    w += b t, vp = v + h a_smooth, wp likewise, x += dt v; stores them and returns
    |x_k - x_ref_k|^2 [m^2].  Every value is loaded before any store, so that LLVM keeps them in
    registers (it cannot tell the arrays apart)."""
    vx, vy, vz, wx, wy, wz = _half_kick(a, b, vx, vy, vz, wx, wy, wz, fx, fy, fz, tx, ty, tz)
    xx = x[k, 0] + dt * vx
    xy = x[k, 1] + dt * vy
    xz = x[k, 2] + dt * vz
    ex = xx - reference_x[k, 0]
    ey = xy - reference_x[k, 1]
    ez = xz - reference_x[k, 2]
    _store_row(v, k, vx, vy, vz)
    _store_row(w, k, wx, wy, wz)
    _store_row(vp, k, vx + h * ax, vy + h * ay, vz + h * az)
    _store_row(wp, k, wx + h * bx, wy + h * by, wz + h * bz)
    _store_row(x, k, xx, xy, xz)
    return ex * ex + ey * ey + ez * ez


@njit(cache=True, inline="always")
def _add_wall(hit, r, fx, fy, fz, tx, ty, tz, pw, gx, gy, gz, nx, ny, nz, wall_power):
    """The force (gx, gy, gz) [N] of a wall touching an element of radius r [m] added to the
    element's force, its torque -r n x g [N m] to the torque, its dissipated power [W] to pw;
    nothing when the wall does not touch (adding the zeros would change only the sign of a zero
    sum).  (A helper, not an ``if`` in the gather's loop: numba's parfor pass fails on that
    one, "unexpected cycle in lookup()".)"""
    if not hit:
        return fx, fy, fz, tx, ty, tz, pw
    return (fx + gx, fy + gy, fz + gz, tx - r * (ny * gz - nz * gy), ty - r * (nz * gx - nx * gz),
            tz - r * (nx * gy - ny * gx), pw + wall_power)


@njit(cache=True, parallel=True)
def gather(x, v, w, vp, wp, f, t, radius, mass, inertia, material, dissipated, pinc_start, pinc_index,
           pinc_sign, pforce, pnxf, pair_power, kind, point, normal, wall_radius, velocity, e_star,
           g_star, friction, alpha, history, wforce, touching, near, moved, gravity, local_damping,
           kt_model, kt_const, dt, h, drift, reference_x):
    """Complete each element's force and torque (its bonds are already in f, t): its contact pairs
    in a fixed order, its walls, gravity and optional Cundall local damping; accumulate its
    dissipated energy, then apply the closing half-kick v += h f/m, w += h T/I (h = 0: none).
    ``vp``, ``wp`` are read for the wall dashpots, then receive the acceleration without local
    damping (see integrator.kick_drift).  Wall w is evaluated for element k only where bit w is
    set in ``near[k]``, ``touching[k]`` or ``moved`` (:mod:`.wall_reach`: the other elements
    cannot reach it; a contact made while the wall counted as moved is followed until it opens).

    With ``drift`` each element then makes at once the next step's opening kick and drift
    (:func:`_kick_drift_store`, from the force, velocities and accelerations still held as
    values, displacement from ``reference_x``): one parallel region a step instead of two.  An
    element's gather reads and writes its own rows only (the pair forces are complete), and its
    kick and drift need its own force only, so every element goes through the same operations
    as with the two kernels one after the other: the same bits.  (Every row is stored once, at
    the end: LLVM cannot tell the arrays apart, and re-reading a row just stored cost a third of
    the gather, benchmarks/README.md section 6c.)  With ``drift`` the total force and torque are
    not stored: the next kernel to read f and t is the next step's bond pass, which overwrites
    them, so f and t hold the total only after a gather without drift (as every compiled call's
    last step is, integrator.advance); this, and an element's dissipated energy left unread
    where it adds nothing, take 64 of about 420 bytes an element off the gather's memory
    traffic (benchmarks/README.md section 6h).  Returns max_k |x_k - x_ref_k|^2 [m^2] after
    that drift (0 without it)."""
    n_walls = kind.shape[0]
    d2max = 0.0
    for k in prange(x.shape[0]):
        r = radius[k]
        fx = f[k, 0] + mass[k] * gravity[0]
        fy = f[k, 1] + mass[k] * gravity[1]
        fz = f[k, 2] + mass[k] * gravity[2]
        tx = t[k, 0]
        ty = t[k, 1]
        tz = t[k, 2]
        pw = 0.0
        for q in range(pinc_start[k], pinc_start[k + 1]):
            p = pinc_index[q]
            s = pinc_sign[q]
            fx += s * pforce[p, 0]
            fy += s * pforce[p, 1]
            fz += s * pforce[p, 2]
            tx -= r * pnxf[p, 0]  # T_k = -r_k n x F_j for both ends of the pair
            ty -= r * pnxf[p, 1]
            tz -= r * pnxf[p, 2]
            pw += 0.5 * pair_power[p]
        for wi in range(n_walls):
            if ((near[k] | touching[k] | moved) >> wi) & 1 == 0:
                continue
            hit, gx, gy, gz, nx, ny, nz, wpw = _wall_contact(
                k, wi, x, v, w, vp, wp, radius, mass, material, kind, point, normal, wall_radius, velocity,
                e_star, g_star, friction, alpha, history, wforce, kt_model, kt_const, dt)
            bit = np.int64(1) << wi
            if hit:
                wforce[k, wi, 0] = gx
                wforce[k, wi, 1] = gy
                wforce[k, wi, 2] = gz
                touching[k] |= bit
            elif touching[k] & bit:  # the contact opened: drop its force and history
                for a in range(3):
                    wforce[k, wi, a] = 0.0
                    history[k, wi, a] = 0.0
                touching[k] &= ~bit
            fx, fy, fz, tx, ty, tz, pw = _add_wall(hit, r, fx, fy, fz, tx, ty, tz, pw, gx, gy, gz,
                                                   nx, ny, nz, wpw)
        # the smooth acceleration, kept for the dashpots' prediction (integrator.kick_drift turns
        # it into v_pred): Cundall damping, which flips with sign(v), would poison it
        m = mass[k]
        inertia_k = inertia[k]
        ax = fx / m
        ay = fy / m
        az = fz / m
        bx = tx / inertia_k
        by = ty / inertia_k
        bz = tz / inertia_k
        if local_damping > 0.0:  # Cundall: F -= gamma |F| sign(v), per component
            # the damping force's power, gamma sum |F_a| |v_a| (+ rotation), is dissipated
            pw += local_damping * (abs(fx * v[k, 0]) + abs(fy * v[k, 1]) + abs(fz * v[k, 2])
                                   + abs(tx * w[k, 0]) + abs(ty * w[k, 1]) + abs(tz * w[k, 2]))
            fx -= local_damping * abs(fx) * np.sign(v[k, 0])
            fy -= local_damping * abs(fy) * np.sign(v[k, 1])
            fz -= local_damping * abs(fz) * np.sign(v[k, 2])
            tx -= local_damping * abs(tx) * np.sign(w[k, 0])
            ty -= local_damping * abs(ty) * np.sign(w[k, 1])
            tz -= local_damping * abs(tz) * np.sign(w[k, 2])
        vx = v[k, 0]
        vy = v[k, 1]
        vz = v[k, 2]
        wx = w[k, 0]
        wy = w[k, 1]
        wz = w[k, 2]
        a = h / m
        c = h / inertia_k
        if h != 0.0:
            vx, vy, vz, wx, wy, wz = _half_kick(a, c, vx, vy, vz, wx, wy, wz, fx, fy, fz, tx, ty,
                                                tz)
        if pw != 0.0:  # (adding a zero would change no bit; an undamped bonded element adds none)
            dissipated[k] += pw * dt
        if drift:
            d2max = max(d2max, _kick_drift_store(k, x, v, w, vp, wp, reference_x, a, c, h, dt,
                                                 vx, vy, vz, wx, wy, wz, fx, fy, fz, tx, ty, tz,
                                                 ax, ay, az, bx, by, bz))
        else:
            _store_row(f, k, fx, fy, fz)
            _store_row(t, k, tx, ty, tz)
            _store_row(v, k, vx, vy, vz)
            _store_row(w, k, wx, wy, wz)
            _store_row(vp, k, ax, ay, az)
            _store_row(wp, k, bx, by, bz)
    return d2max

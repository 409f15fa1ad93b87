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
from .state import WALL_PLANE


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
    force[p, 0] = fx
    force[p, 1] = fy
    force[p, 2] = fz
    nxf[p, 0] = mx
    nxf[p, 1] = my
    nxf[p, 2] = mz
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


@njit(cache=True, parallel=True)
def bond_forces(x, v, w, vp, wp, f, t, radius, mass, material, dissipated, bi, bj, d0, kind, constants,
                rate_table, shear, intact, break_time, break_mode, break_fn, break_fs, force,
                break_energy, element_start, element_index, bond_start, phase_start, e_star, g_star,
                alpha, mu, kt_model, kt_const, time, dt, pair_i, pair_j, phistory, pforce, pnxf,
                ppower):
    """Zero the force and torque of every element, then add the spring forces of the intact bonds,
    check their failure (docs/physics.md sections 2-3), and add the contact forces of broken ones.

    The unbonded contact pairs ``pair_i``, ``pair_j`` (:func:`contact_forces`, with their
    ``phistory``, ``pforce``, ``pnxf``, ``ppower``) are evaluated in the same parallel region,
    spread over the units of phase 0 in proportion to their count: one fork-join a step fewer.
    A pair writes its own rows only and reads no array the bonds write, so the result is the same
    bits as the two kernels one after the other.

    Runs in parallel over bonded clusters; each cluster's thread owns its elements' rows, and
    sums its bonds in stored order.  A cluster too large for one thread comes as slabs and the
    bonds between them, in up to three phases of work units (see :mod:`.clusters`).  Returns the
    number of bonds broken in this call.
    (The loop body is written out here: numba reference-counts every array handed to a
    non-inlined call, which would cost more than the bond itself.  Arrays come one by one, never
    unpacked from a tuple: numba 0.68 can drop writes to a 1-D array unpacked from a tuple inside
    a prange loop.)"""
    broken = 0
    n_pairs = pair_i.shape[0]
    n_first = max(phase_start[1] - phase_start[0], 1)
    # phases run one after another (clusters.py); the body keeps its indentation so that this
    # change stays apart from edits of the bond law below (re-indent once those are merged)
    for phase in range(phase_start.shape[0] - 1):
      for cluster in prange(phase_start[phase], phase_start[phase + 1]):  # noqa: E111
        if phase == 0:  # this unit's share of the contact pairs
            u = cluster - phase_start[0]
            for p in range(n_pairs * u // n_first, n_pairs * (u + 1) // n_first):
                _listed_pair(p, pair_i, pair_j, x, v, w, vp, wp, radius, mass, material, e_star,
                             g_star, alpha, mu, kt_model, kt_const, phistory, pforce, pnxf,
                             ppower, dt)
        for q in range(element_start[cluster], element_start[cluster + 1]):
            k = element_index[q]
            for a in range(3):
                f[k, a] = 0.0
                t[k, a] = 0.0
        # unsigned indices: numba then skips the negative-index wraparound test on each access
        for b in range(bond_start[cluster], bond_start[cluster + 1]):
            i = np.uint64(bi[b])
            j = np.uint64(bj[b])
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
                    force[b, 0] = fx
                    force[b, 1] = fy
                    force[b, 2] = fz
                    _apply_pair(f, t, dissipated, radius, i, j, fx, fy, fz,
                                lever * (ny * fz - nz * fy), lever * (nz * fx - nx * fz),
                                lever * (nx * fy - ny * fx), pw, dt)
                    continue
                intact[b] = 0
                break_time[b] = time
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
                broken += 1
            # a broken bond (now or earlier) is an ordinary contact on the same record
            fx, fy, fz, mx, my, mz, pw = _element_contact(i, j, x, v, w, vp, wp, radius, mass,
                                                          material, e_star, g_star, alpha, mu,
                                                          kt_model, kt_const, shear, b, force, dt)
            force[b, 0] = fx
            force[b, 1] = fy
            force[b, 2] = fz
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
    """integrator.kick_drift for element k (here so that :func:`gather` can make it too); returns
    its |x_k - x_ref_k|^2 [m^2]."""
    a = h / mass[k]
    b = h / inertia[k]
    d2 = 0.0
    for c in range(3):
        v[k, c] += a * f[k, c]
        w[k, c] += b * t[k, c]
        vp[k, c] = v[k, c] + h * vp[k, c]
        wp[k, c] = w[k, c] + h * wp[k, c]
        x[k, c] += dt * v[k, c]
        e = x[k, c] - reference_x[k, c]
        d2 += e * e
    return d2


@njit(cache=True, parallel=True)
def gather(x, v, w, vp, wp, f, t, radius, mass, inertia, material, dissipated, pinc_start, pinc_index,
           pinc_sign, pforce, pnxf, pair_power, kind, point, normal, wall_radius, velocity, e_star,
           g_star, friction, alpha, history, wforce, touching, gravity, local_damping, kt_model,
           kt_const, dt, h, drift, reference_x):
    """Complete each element's force and torque (its bonds are already in f, t): its contact pairs
    in a fixed order, its walls, gravity and optional Cundall local damping; accumulate its
    dissipated energy, then apply the closing half-kick v += h f/m, w += h T/I (h = 0: none).
    ``vp``, ``wp`` are read for the wall dashpots, then receive the acceleration without local
    damping (see integrator.kick_drift).

    With ``drift`` each element then makes at once the next step's opening kick and drift
    (:func:`kick_drift_element`, displacement from ``reference_x``): one parallel region a
    step instead of two.  An element's gather reads and writes its own rows only (the pair forces
    are complete), and its kick and drift need its own force only, so every element goes through
    the same operations as with the two kernels one after the other: the same bits.  Returns
    max_k |x_k - x_ref_k|^2 [m^2] after that drift (0 without it)."""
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
            fx += gx
            fy += gy
            fz += gz
            tx -= r * (ny * gz - nz * gy)
            ty -= r * (nz * gx - nx * gz)
            tz -= r * (nx * gy - ny * gx)
            pw += wpw
        # the smooth acceleration, kept for the dashpots' prediction (integrator.kick_drift turns
        # it into v_pred): Cundall damping, which flips with sign(v), would poison it
        vp[k, 0] = fx / mass[k]
        vp[k, 1] = fy / mass[k]
        vp[k, 2] = fz / mass[k]
        wp[k, 0] = tx / inertia[k]
        wp[k, 1] = ty / inertia[k]
        wp[k, 2] = tz / inertia[k]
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
        f[k, 0] = fx
        f[k, 1] = fy
        f[k, 2] = fz
        t[k, 0] = tx
        t[k, 1] = ty
        t[k, 2] = tz
        dissipated[k] += pw * dt
        if h != 0.0:
            a = h / mass[k]
            c = h / inertia[k]
            v[k, 0] += a * fx
            v[k, 1] += a * fy
            v[k, 2] += a * fz
            w[k, 0] += c * tx
            w[k, 1] += c * ty
            w[k, 2] += c * tz
        if drift:
            d2max = max(d2max, kick_drift_element(k, x, v, w, f, t, mass, inertia, h, dt,
                                                  reference_x, vp, wp))
    return d2max

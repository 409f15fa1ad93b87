"""Compiled force stages of one time step: bonds, contacts, walls, and the per-element gather.

Pair forces (bonds and contacts) are computed once per pair, in parallel over pairs, and stored as
the force on j and n x force; each element then sums its pairs in a fixed order (its incidence list),
in parallel over elements.  No two threads write the same memory, so a run gives the same bits with
any number of threads.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..physics.bonds import MODE_INTACT, failure_mode, rate_factor
from ..physics.contact import hertz_mindlin
from .state import WALL_PLANE


@njit(cache=True, parallel=True)
def bond_forces(x, v, w, radius, bonds, time, dt):
    """Spring forces of the intact bonds and their failure check (PHYSICS.md sections 2-3).

    Returns (number of bonds broken in this call, dissipated power per bond [W]).
    """
    (bi, bj, d0, kn, ks, cn, cs, f_t0, f_c0, f_coh0, tan_phi, law, rate_table, shear, intact,
     break_time, break_mode, break_fn, break_fs, force, nxf) = bonds
    nb = bi.shape[0]
    power = np.zeros(nb)
    broken = np.zeros(nb, dtype=np.int64)
    for b in prange(nb):
        if intact[b] == 0:
            continue
        i = bi[b]
        j = bj[b]
        rx = x[j, 0] - x[i, 0]
        ry = x[j, 1] - x[i, 1]
        rz = x[j, 2] - x[i, 2]
        d = math.sqrt(rx * rx + ry * ry + rz * rz)
        nx = rx / d
        ny = ry / d
        nz = rz / d
        # velocity of j's contact point relative to i's: (v_j - v_i) - (r_i w_i + r_j w_j) x n
        ax = radius[i] * w[i, 0] + radius[j] * w[j, 0]
        ay = radius[i] * w[i, 1] + radius[j] * w[j, 1]
        az = radius[i] * w[i, 2] + radius[j] * w[j, 2]
        vx = v[j, 0] - v[i, 0] - (ay * nz - az * ny)
        vy = v[j, 1] - v[i, 1] - (az * nx - ax * nz)
        vz = v[j, 2] - v[i, 2] - (ax * ny - ay * nx)
        vn = vx * nx + vy * ny + vz * nz
        tx = vx - vn * nx
        ty = vy - vn * ny
        tz = vz - vn * nz
        fn = kn[b] * (d - d0[b])  # Jiang 2014 eq. 3, total form, tension > 0
        # shear spring: rotate into the new tangent plane keeping its length, then increment
        sx = shear[b, 0]
        sy = shear[b, 1]
        sz = shear[b, 2]
        old2 = sx * sx + sy * sy + sz * sz
        if old2 > 0.0:
            proj = sx * nx + sy * ny + sz * nz
            sx -= proj * nx
            sy -= proj * ny
            sz -= proj * nz
            new2 = sx * sx + sy * sy + sz * sz
            scale = math.sqrt(old2 / new2) if new2 > 0.0 else 0.0
            sx *= scale
            sy *= scale
            sz *= scale
        sx -= ks[b] * tx * dt
        sy -= ks[b] * ty * dt
        sz -= ks[b] * tz * dt
        fs = math.sqrt(sx * sx + sy * sy + sz * sz)
        # strength with the strain-rate factors of Jiang 2014 eq. 8, rate = |d(d)/dt| / d0
        row = law[b]
        phi_t = 1.0
        phi_c = 1.0
        if rate_table[row, 0] != 0.0:
            rate = abs(vn) / d0[b]
            xr = math.log10(rate / rate_table[row, 1]) if rate > 0.0 else -1e300
            phi_t = rate_factor(xr, rate_table[row, 2], rate_table[row, 3], rate_table[row, 4],
                                rate_table[row, 8])
            phi_c = rate_factor(xr, rate_table[row, 5], rate_table[row, 6], rate_table[row, 7],
                                rate_table[row, 9])
        mode = failure_mode(fn, fs, phi_t * f_t0[b], phi_c * f_c0[b],
                            math.sqrt(phi_t * phi_c) * f_coh0[b], tan_phi[b])
        if mode != MODE_INTACT:
            intact[b] = 0
            break_time[b] = time
            break_mode[b] = mode
            break_fn[b] = fn
            break_fs[b] = fs
            broken[b] = 1
            for a in range(3):
                shear[b, a] = 0.0
                force[b, a] = 0.0
                nxf[b, a] = 0.0
            continue
        shear[b, 0] = sx
        shear[b, 1] = sy
        shear[b, 2] = sz
        # force on j: normal spring pulls j back towards i in tension; dashpots never stored
        fx = -fn * nx + sx - cn[b] * vn * nx - cs[b] * tx
        fy = -fn * ny + sy - cn[b] * vn * ny - cs[b] * ty
        fz = -fn * nz + sz - cn[b] * vn * nz - cs[b] * tz
        force[b, 0] = fx
        force[b, 1] = fy
        force[b, 2] = fz
        nxf[b, 0] = ny * fz - nz * fy
        nxf[b, 1] = nz * fx - nx * fz
        nxf[b, 2] = nx * fy - ny * fx
        power[b] = cn[b] * vn * vn + cs[b] * (tx * tx + ty * ty + tz * tz)
    return broken.sum(), power


@njit(cache=True, parallel=True)
def contact_forces(x, v, w, radius, mass, material, pair_i, pair_j, pair_bond, bond_intact,
                   history, force, nxf, e_star, g_star, alpha, mu, kt_model, kt_const, dt):
    """Hertz-Mindlin forces of every listed pair that overlaps and is not held by an intact bond.

    Returns the dissipated power per pair [W]; tangential history is dropped when a contact opens.
    """
    p_count = pair_i.shape[0]
    power = np.zeros(p_count)
    for p in prange(p_count):
        i = pair_i[p]
        j = pair_j[p]
        rx = x[j, 0] - x[i, 0]
        ry = x[j, 1] - x[i, 1]
        rz = x[j, 2] - x[i, 2]
        d2 = rx * rx + ry * ry + rz * rz
        reach = radius[i] + radius[j]
        bonded = pair_bond[p] >= 0 and bond_intact[pair_bond[p]] != 0
        if bonded or d2 >= reach * reach:
            for a in range(3):
                history[p, a] = 0.0
                force[p, a] = 0.0
                nxf[p, a] = 0.0
            continue
        d = math.sqrt(d2)
        nx = rx / d
        ny = ry / d
        nz = rz / d
        ax = radius[i] * w[i, 0] + radius[j] * w[j, 0]
        ay = radius[i] * w[i, 1] + radius[j] * w[j, 1]
        az = radius[i] * w[i, 2] + radius[j] * w[j, 2]
        vx = v[j, 0] - v[i, 0] - (ay * nz - az * ny)
        vy = v[j, 1] - v[i, 1] - (az * nx - ax * nz)
        vz = v[j, 2] - v[i, 2] - (ax * ny - ay * nx)
        mi = material[i]
        mj = material[j]
        r_star = radius[i] * radius[j] / reach
        m_star = mass[i] * mass[j] / (mass[i] + mass[j])
        fx, fy, fz, fn, pw = hertz_mindlin(nx, ny, nz, reach - d, vx, vy, vz, e_star[mi, mj],
                                           g_star[mi, mj], r_star, m_star, alpha, mu, kt_model,
                                           kt_const, history[p], dt)
        force[p, 0] = fx
        force[p, 1] = fy
        force[p, 2] = fz
        nxf[p, 0] = ny * fz - nz * fy
        nxf[p, 1] = nz * fx - nx * fz
        nxf[p, 2] = nx * fy - ny * fx
        power[p] = pw
    return power


@njit(cache=True, inline="always")
def _wall_contact(k, wi, x, v, w, radius, mass, material, walls, kt_model, kt_const, dt):
    """Force on element k from wall wi (zero when apart); returns (fx, fy, fz, nx, ny, nz, power)."""
    kind, point, normal, wall_radius, velocity, e_star, g_star, friction, alpha, history, wforce = walls
    r = radius[k]
    if kind[wi] == WALL_PLANE:
        nx = normal[wi, 0]
        ny = normal[wi, 1]
        nz = normal[wi, 2]
        gap = ((x[k, 0] - point[wi, 0]) * nx + (x[k, 1] - point[wi, 1]) * ny
               + (x[k, 2] - point[wi, 2]) * nz)
        delta = r - gap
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
        rho = math.sqrt(qx * qx + qy * qy + qz * qz)
        delta = r - (wall_radius[wi] - rho)
        if rho > 0.0:
            nx = -qx / rho
            ny = -qy / rho
            nz = -qz / rho
        else:
            nx = 1.0
            ny = 0.0
            nz = 0.0
        ux = 0.0
        uy = 0.0
        uz = 0.0
    if delta <= 0.0:
        history[k, wi, 0] = 0.0
        history[k, wi, 1] = 0.0
        history[k, wi, 2] = 0.0
        return 0.0, 0.0, 0.0, nx, ny, nz, 0.0
    # the wall is body i (no radius, no spin): v_rel = (v - u) - r w x n
    vx = v[k, 0] - ux - r * (w[k, 1] * nz - w[k, 2] * ny)
    vy = v[k, 1] - uy - r * (w[k, 2] * nx - w[k, 0] * nz)
    vz = v[k, 2] - uz - r * (w[k, 0] * ny - w[k, 1] * nx)
    m = material[k]
    fx, fy, fz, fn, pw = hertz_mindlin(nx, ny, nz, delta, vx, vy, vz, e_star[wi, m], g_star[wi, m],
                                       r, mass[k], alpha[wi], friction[wi], kt_model, kt_const,
                                       history[k, wi], dt)
    return fx, fy, fz, nx, ny, nz, pw


@njit(cache=True, parallel=True)
def gather(elements, pairs, pair_power, bond_incidence, bond_force, bond_nxf, bond_power, walls,
           gravity, local_damping, kt_model, kt_const, dt):
    """Total force and torque on every element: its pairs and bonds (in a fixed order), its walls,
    gravity and optional Cundall local damping; accumulates each element's dissipated energy."""
    x, v, w, f, t, radius, mass, inertia, material, dissipated = elements
    pinc_start, pinc_index, pinc_sign, pforce, pnxf = pairs
    binc_start, binc_index, binc_sign = bond_incidence
    n_walls = walls[0].shape[0]
    wforce = walls[10]
    for k in prange(x.shape[0]):
        r = radius[k]
        fx = mass[k] * gravity[0]
        fy = mass[k] * gravity[1]
        fz = mass[k] * gravity[2]
        tx = 0.0
        ty = 0.0
        tz = 0.0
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
        for q in range(binc_start[k], binc_start[k + 1]):
            b = binc_index[q]
            s = binc_sign[q]
            fx += s * bond_force[b, 0]
            fy += s * bond_force[b, 1]
            fz += s * bond_force[b, 2]
            tx -= r * bond_nxf[b, 0]
            ty -= r * bond_nxf[b, 1]
            tz -= r * bond_nxf[b, 2]
            pw += 0.5 * bond_power[b]
        for wi in range(n_walls):
            gx, gy, gz, nx, ny, nz, wpw = _wall_contact(k, wi, x, v, w, radius, mass, material,
                                                        walls, kt_model, kt_const, dt)
            wforce[k, wi, 0] = gx
            wforce[k, wi, 1] = gy
            wforce[k, wi, 2] = gz
            fx += gx
            fy += gy
            fz += gz
            tx -= r * (ny * gz - nz * gy)
            ty -= r * (nz * gx - nx * gz)
            tz -= r * (nx * gy - ny * gx)
            pw += wpw
        if local_damping > 0.0:  # Cundall: F -= gamma |F| sign(v), per component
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

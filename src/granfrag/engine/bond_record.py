"""One bond record in the scalar bond loop: an intact bond's springs and failure check, or the
contact of a broken one (docs/physics.md sections 2-4).

A bonded pair lives on its bond record for good: while intact it carries the springs, once broken
the same record is an ordinary Hertz-Mindlin contact whose tangential spring starts from zero
(Yade's fragile cohesive law works the same way).  The laws are physics/bonds.py's; the vector
lanes (:mod:`.bond_lanes`) compute the same springs eight bonds at a time (and a broken bond apart
as no force) and hand the others to :func:`bond`: a broken bond in contact, or with a contact
spring to reset, a bond off the springs' series path, and one that fails :func:`strength_mode`.
"""
from __future__ import annotations

import math

from numba import njit

from ..physics.bonds import (MODE_INTACT, bond_force, bond_springs, bond_strengths, bond_twist,
                             failure_mode, lever_moment, may_fail, rate_factors)
from ..physics.contact import hertz_elastic_energy
from ..physics.tangent import rotate_into_plane, turn_about_normal
from .contact_pass import element_contact, relative_velocity, store_row
from .state import (BOND_CN, BOND_COHESION, BOND_COHESION_FLOOR, BOND_COMPRESSIVE,
                    BOND_COMPRESSIVE_FLOOR, BOND_CS, BOND_KN, BOND_KS, BOND_LAW, BOND_TAN_PHI,
                    BOND_TENSILE, BOND_TENSILE_FLOOR, RATE_COMPRESSION_C0, RATE_COMPRESSION_C1,
                    RATE_COMPRESSION_C2, RATE_COMPRESSION_X_MIN, RATE_DEPENDENT, RATE_TENSION_C0,
                    RATE_TENSION_C1, RATE_TENSION_C2, RATE_TENSION_X_MIN, RATE_UNIT)


@njit(cache=True, inline="always")
def strength_mode(c, fn, fs2, vn, d0, constants, rate_table):
    """The failure mode (physics/bonds.py ``MODE_*``) of a bond of kind ``c`` with normal force
    ``fn`` [N, tension > 0], squared shear force ``fs2`` [N^2], normal relative speed ``vn``
    [m/s] and rest length ``d0`` [m]: its strengths with the strain-rate factors of Jiang 2014
    eq. 8 at the rate |vn| / d0 [1/s] (where its law is rate dependent), then Mohr-Coulomb
    (docs/physics.md section 3)."""
    row = int(constants[c, BOND_LAW])
    phi_t = 1.0
    phi_c = 1.0
    if rate_table[row, RATE_DEPENDENT] != 0.0:
        phi_t, phi_c = rate_factors(
            abs(vn) / d0, rate_table[row, RATE_UNIT], rate_table[row, RATE_TENSION_C0],
            rate_table[row, RATE_TENSION_C1], rate_table[row, RATE_TENSION_C2],
            rate_table[row, RATE_TENSION_X_MIN], rate_table[row, RATE_COMPRESSION_C0],
            rate_table[row, RATE_COMPRESSION_C1], rate_table[row, RATE_COMPRESSION_C2],
            rate_table[row, RATE_COMPRESSION_X_MIN])
    f_t, f_c, f_coh = bond_strengths(phi_t, phi_c, constants[c, BOND_TENSILE],
                                     constants[c, BOND_COMPRESSIVE], constants[c, BOND_COHESION])
    return failure_mode(fn, math.sqrt(fs2), f_t, f_c, f_coh, constants[c, BOND_TAN_PHI])


@njit(cache=True, inline="always")
def bond(b, i, j, x, v, w, vp, wp, radius, mass, material, d0, kind, constants, rate_table, shear,
         intact, break_mode, break_fn, break_fs, force, break_energy, e_star, g_star, alpha, mu,
         kt_model, kt_const, dt):
    """Bond b between elements i and j: the springs of an intact bond and their failure check
    (docs/physics.md sections 2-3), or the contact of a broken one.  Updates the bond's record
    (shear spring, force on j, failure; the caller stores the time of a failure) and returns
    (force on j [N], lever n x force, dissipated power [W], 1 if it broke now else 0) for
    :func:`.contact_pass.apply_pair`.  (At most 30 arguments: CPython passes more as a tuple,
    which numba cannot inline.  Loose arrays, not tuples: this runs once per bond inside the bond
    pass's loop, where a tuple of arrays would be reference-counted on every call.)"""
    broke = 0
    if intact[b] != 0:
        c = kind[b]
        kn = constants[c, BOND_KN]
        ks = constants[c, BOND_KS]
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
        vx, vy, vz = relative_velocity(i, j, nx, ny, nz, v, w, radius, lever)
        vn = vx * nx + vy * ny + vz * nz
        tx = vx - vn * nx
        ty = vy - vn * ny
        tz = vz - vn * nz
        sx, sy, sz = rotate_into_plane(shear[b, 0], shear[b, 1], shear[b, 2], nx, ny, nz)
        # ... and turn it with the pair's mean spin about n (the twist that tilting n
        # into the new plane cannot see)
        sx, sy, sz = turn_about_normal(sx, sy, sz, nx, ny, nz,
                                       bond_twist(w[i, 0], w[i, 1], w[i, 2], w[j, 0], w[j, 1],
                                                  w[j, 2], nx, ny, nz, dt))
        fn, sx, sy, sz, fs2 = bond_springs(kn, ks, d, d0[b], sx, sy, sz, tx, ty, tz, dt)
        # strength with the strain-rate factors of Jiang 2014 eq. 8, rate = |d(d)/dt| / d0.
        # No factor falls below its floor, so a bond inside the floor envelope cannot break
        # and the logarithm is skipped: an exact shortcut.
        mode = MODE_INTACT
        if may_fail(fn, fs2, constants[c, BOND_TENSILE_FLOOR], constants[c, BOND_COMPRESSIVE_FLOOR],
                    constants[c, BOND_COHESION_FLOOR], constants[c, BOND_TAN_PHI]):
            mode = strength_mode(c, fn, fs2, vn, d0[b], constants, rate_table)
        if mode == MODE_INTACT:
            shear[b, 0] = sx
            shear[b, 1] = sy
            shear[b, 2] = sz
            # the dashpots are never stored
            cn = constants[c, BOND_CN]
            cs = constants[c, BOND_CS]
            fx, fy, fz = bond_force(fn, nx, ny, nz, sx, sy, sz)
            pw = 0.0
            if cn != 0.0 or cs != 0.0:  # dashpots at the predicted velocity
                px, py, pz = relative_velocity(i, j, nx, ny, nz, vp, wp, radius, lever)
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
            store_row(force, b, fx, fy, fz)
            mx, my, mz = lever_moment(lever, nx, ny, nz, fx, fy, fz)
            return fx, fy, fz, mx, my, mz, pw, 0
        intact[b] = 0
        break_mode[b] = mode
        break_fn[b] = fn
        break_fs[b] = math.sqrt(fs2)
        # the springs' energy is released, less the Hertz energy of the contact that
        # takes over where the pair overlaps (its tangential spring starts at zero)
        released = 0.5 * fn * fn / kn + (0.5 * fs2 / ks if ks > 0.0 else 0.0)
        overlap = radius[i] + radius[j] - d
        if overlap > 0.0:
            released -= hertz_elastic_energy(overlap, e_star[material[i], material[j]],
                                             radius[i] * radius[j] / (radius[i] + radius[j]))
        break_energy[b] = released
        for a in range(3):
            shear[b, a] = 0.0  # the contact replacing the bond starts without history
        broke = 1
    # a broken bond (now or earlier) is an ordinary contact on the same record
    fx, fy, fz, mx, my, mz, pw = element_contact(i, j, x, v, w, vp, wp, radius, mass,
                                                 material, e_star, g_star, alpha, mu,
                                                 kt_model, kt_const, shear, b, force, dt)
    store_row(force, b, fx, fy, fz)
    return fx, fy, fz, mx, my, mz, pw, broke

"""The bond pass: every element's force and torque set to the sum of its bonds, and the unbonded
contact pairs computed in the same parallel region.

Bond forces are computed in parallel over bonded clusters (see :mod:`.clusters`): the thread that
owns a cluster adds each bond straight into its two elements, so no two threads write the same
memory and a run gives the same bits with any number of threads.  A bond is one record
(:mod:`.bond_record`); a work item of LANES copies of one template runs in vector lanes
(:mod:`.bond_lanes`).
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .noalias import NoAliasCompiler

from ..physics.bonds import MODE_INTACT
from .bond_lanes import (CHECK, D0, ELEMENT_ROWS, FORCE, FORCE_ROWS, NEW_SHEAR, PREFETCH_BONDS,
                         PREFETCH_ELEMENTS, ROWS, SCALAR, SCALAR_BOND, SHEAR, TORQUE_I,
                         TORQUE_J, U3, VECTOR, add_element_lanes, lane_check_values,
                         lane_springs, move_lanes)
from .bond_record import bond, strength_mode
from .clusters import LANES
from .contact_pass import apply_pair, listed_pair
from .prefetch import prefetch_read, prefetch_write
from .work_queue import WORKERS, take
from .state import (BOND_COHESION_FLOOR, BOND_COMPRESSIVE_FLOOR, BOND_KN, BOND_KS, BOND_TAN_PHI,
                    BOND_TENSILE_FLOOR, PAIRS_POWER)


@njit(cache=True, parallel=True)
def bond_forces(elements, bonds, layout, contact, pairs, time, dt):
    """Zero the force and torque of every element, then add the spring forces of the intact bonds,
    check their failure (docs/physics.md sections 2-3), and add the contact forces of broken ones.

    ``elements``, ``bonds``, ``layout`` and ``pairs`` are the kernel_args() tuples of the state
    (engine/state.py, Clusters.kernel_args, Simulation._pair_args), ``contact`` = (E*, G* tables,
    alpha, mu, k_t model, k_t).  The unbonded contact pairs of ``pairs``
    (:func:`.contact_pass.contact_forces`) are evaluated in the same parallel region,
    spread over the work items of phase 0 in proportion to their count: one fork-join a step
    fewer.  A pair writes its own rows only and reads no array the bonds write, so the result is
    the same bits as the two kernels one after the other.

    Runs in parallel over bonded clusters, each phase's work items taken by the threads one by
    one as they come free (:mod:`.work_queue`: split evenly in advance, as numba's parallel loop
    does, they left a thread waiting for its partner); each cluster's thread owns its elements'
    rows, and sums its bonds in the cluster's (i, j) order (a lane item too, whose bonds are stored
    interleaved).  A cluster too large for one thread comes as slabs and the
    bonds between them, in up to three phases of work units; in phase 0, runs of LANES copies
    of one template (or the 2 to LANES - 1 at the end of such a run) are one work item,
    computed in vector lanes (:func:`.bond_lanes.lane_springs`; see :mod:`.clusters`; the
    layout's lane count must be :data:`LANES`, passed at run time for
    :func:`.bond_lanes.add_element_lanes` and :func:`.bond_lanes.lane_springs`).  Returns the
    number of bonds broken in this call.
    The three parts a work item runs, :func:`lane_item`, :func:`scalar_units` and
    :func:`pair_share`, are kernels of their own, called once per item and not inlined: each is
    compiled (and cached) on its own, so the first compile makes them in separate processes at
    once (granfrag/warmup.py), and this parallel loop, over which numba's parfor passes take
    longest, holds only their calls (docs/speed.md, "Compile time").  They are compiled as numba
    compiles a parallel loop's body: with ``error_model="numpy"`` (a float division by zero gives
    inf or nan, as here, instead of a test and a branch on every division that keeps LLVM from
    vectorising the lanes: with the default error model the bond pass ran 3.2 times slower), and
    without numba's runtime (``_nrt=False``: no reference counting, some fifty atomic increments
    and as many decrements a call, of the arrays they unpack).  They allocate nothing; the lane
    item's blocks are allocated here.  Within each, the per-bond code that takes arrays is inlined
    (numba would reference-count the arrays of a call per bond); the laws of ``physics/``,
    functions of scalars, are kernels of their own that LLVM inlines when it links them (all
    but the Hertz-Mindlin step, which stays a call; docs/speed.md, "Compile time").  (numba
    0.68.1 drops writes, inside a prange loop, to a 1-D array unpacked from a tuple, see
    engine/state.py: the loop hands the tuples on.)"""
    (element_start, _element_index, _bond_start, phase_start, item_start, item_order,
     lane_count) = layout
    if lane_count != LANES:
        raise ValueError("bond_forces: lane_count must be clusters.LANES")
    n_pairs = pairs[0].shape[0]
    n_items = item_start.shape[0] - 1
    n_first = max(n_items, 1)
    broken = np.zeros(WORKERS, dtype=np.int64)  # each worker's count
    for phase in range(phase_start.shape[0] - 1):
        lo = 0 if phase == 0 else phase_start[phase]
        hi = n_items if phase == 0 else phase_start[phase + 1]
        taken = np.zeros(1, dtype=np.int64)
        for worker in prange(WORKERS):  # the items shared at run time (engine/work_queue.py)
            item = lo + take(taken)
            while item < hi:
                u0 = item
                u1 = item + 1
                if phase == 0:  # this item's units and its share of the contact pairs
                    q = item_order[item]
                    u0 = item_start[q]
                    u1 = item_start[q + 1]
                    pair_share(elements, contact, pairs, dt, n_pairs * item // n_first,
                               n_pairs * (item + 1) // n_first)
                if u1 - u0 > 1 and phase == 0:
                    # the lane item's element block and its force sums (rows of bond_lanes),
                    # each element's eight lanes side by side, allocated here: the kernels it
                    # calls run without numba's reference counting (see lane_item)
                    n_el = element_start[u0 + 1] - element_start[u0]
                    E = np.empty(ELEMENT_ROWS * n_el * LANES)
                    FT = np.zeros(FORCE_ROWS * n_el * LANES)
                    P = np.empty(ROWS * LANES)
                    broken[worker] += lane_item(elements, bonds, layout, contact, time, dt, u0,
                                                u1 - u0, E, FT, P)
                else:
                    broken[worker] += scalar_units(elements, bonds, layout, contact, time, dt,
                                                   u0, u1)
                item = lo + take(taken)
    return broken.sum()


@njit(cache=True, _nrt=False, error_model="numpy", pipeline_class=NoAliasCompiler)
def pair_share(elements, contact, pairs, dt, p0, p1):
    """The contact forces of the listed (unbonded) pairs p0 <= p < p1
    (:func:`.contact_pass.listed_pair`), each stored in its own rows."""
    x, v, w, _f, _t, radius, mass, _inertia, material, _dissipated, vp, wp = elements
    e_star, g_star, alpha, mu, kt_model, kt_const = contact
    pair_i, pair_j, phistory, pforce, pnxf, _ppower, _start, _index, _sign = pairs
    ppower = pairs[PAIRS_POWER]
    for p in range(p0, p1):
        listed_pair(p, pair_i, pair_j, x, v, w, vp, wp, radius, mass, material,
                    e_star, g_star, alpha, mu, kt_model, kt_const, phistory, pforce,
                    pnxf, ppower, dt)


@njit(cache=True, _nrt=False, error_model="numpy", pipeline_class=NoAliasCompiler)
def lane_item(elements, bonds, layout, contact, time, dt, u0, m, E, FT, P):
    """The lane item of the ``m`` units from ``u0`` (copies of one template, 2 <= m <= LANES):
    their elements' forces and torques set to the sum of their bonds, template bond k of all
    copies at once (:func:`.bond_lanes.lane_springs`), each lane it flags ``SCALAR_BOND`` (a
    broken bond in contact or with a contact spring, a spring off the series path, a NaN) or
    ``CHECK`` that fails the strength check of :func:`.bond_record.strength_mode` by the scalar
    :func:`.bond_record.bond`.  ``E`` (ELEMENT_ROWS n LANES), ``FT`` (FORCE_ROWS n
    LANES, zeros) and ``P`` (ROWS LANES) are the item's element block, force sums and bond
    rows, n its clusters' elements each.  Returns the number of bonds broken now."""
    # (unpacked whole: the prange bug of engine/state.py is of parallel loops only)
    x, v, w, f, t, radius, mass, _inertia, material, dissipated, vp, wp = elements
    (bi, bj, d0, kind, constants, rate_table, shear_t, intact, break_time, break_mode, break_fn,
     break_fs, force_t, break_energy) = bonds
    shear = shear_t.T  # (b, 3) views of the (3, b) records (state.Bonds.kernel_args)
    force = force_t.T
    n_bonds = np.uint64(shear_t.shape[1])
    element_start, element_index, bond_start, _phases, _items, _order, lane_count = layout
    e_star, g_star, alpha, mu, kt_model, kt_const = contact
    broken = 0
    # m copies of one template, bond k of all of them at once (lanes above); in an
    # item of m < LANES copies lanes m.. compute lane 0's copy again, never written
    n_el = element_start[u0 + 1] - element_start[u0]
    first = bond_start[u0]
    e_first = element_index[element_start[u0]]
    c = kind[first]
    kn = constants[c, BOND_KN]
    ks = constants[c, BOND_KS]
    # the lane item's element block and its force sums (rows above), each element's
    # eight lanes side by side; filled and written back lane by lane, so that the
    # reads and writes run through each cluster's rows in order (at a million
    # elements, from memory: docs/speed.md, "Memory-bound sizes and prefetch")
    for g in range(LANES):
        copy = u0 + g if g < m else u0
        for a in range(n_el):
            el = np.uint64(element_index[element_start[copy]] + a)
            ahead = (el + PREFETCH_ELEMENTS) * U3
            prefetch_read(x, ahead)
            prefetch_read(v, ahead)
            prefetch_read(w, ahead)
            prefetch_read(radius, el + PREFETCH_ELEMENTS)
            for r in range(3):
                E[np.uint64((a * ELEMENT_ROWS + r) * LANES + g)] = x[el, r]
                E[np.uint64((a * ELEMENT_ROWS + 3 + r) * LANES + g)] = v[el, r]
                E[np.uint64((a * ELEMENT_ROWS + 6 + r) * LANES + g)] = w[el, r]
            E[np.uint64((a * ELEMENT_ROWS + 9) * LANES + g)] = radius[el]
    for k in range(bond_start[u0 + 1] - first):
        # template bond k of lane g is stored at first + k m + g
        # (clusters.lane_storage_order): its data for all lanes lie side by side
        row = first + k * m
        ahead = np.uint64(row) + PREFETCH_BONDS
        prefetch_read(d0, ahead)
        prefetch_read(intact, ahead)
        for r in range(3):  # LANES values of each component: a line of 8 doubles
            offset = np.uint64(r) * n_bonds + ahead
            prefetch_write(shear_t, offset)
            prefetch_write(force_t, offset)
        ia = bi[row] - e_first
        ib = bj[row] - e_first
        if m == LANES:
            move_lanes(P, D0 * LANES, d0, row)
            for r in range(3):  # each component of the eight springs side by side
                move_lanes(P, (SHEAR + r) * LANES, shear_t[r], row)
            for g in range(LANES):
                bl = np.uint64(row + g)
                P[SCALAR * LANES + g] = 0.0 if intact[bl] != 0 else 1.0
        else:  # a partial item: its spare lanes take its first copy's bond
            for g in range(LANES):
                bl = np.uint64(row + g if g < m else row)
                P[D0 * LANES + g] = d0[bl]
                for r in range(3):
                    P[(SHEAR + r) * LANES + g] = shear[bl, r]
                P[SCALAR * LANES + g] = 0.0 if intact[bl] != 0 else 1.0
        lane_springs(P, E, ia * ELEMENT_ROWS * LANES, ib * ELEMENT_ROWS * LANES, kn,
                      ks, constants[c, BOND_TENSILE_FLOOR],
                     constants[c, BOND_COMPRESSIVE_FLOOR],
                     constants[c, BOND_COHESION_FLOOR], constants[c, BOND_TAN_PHI],
                     dt, lane_count)
        vector = m == LANES
        for g in range(LANES):
            vector &= P[SCALAR * LANES + g] == 0.0
        if vector:  # the common case: the eight springs and forces stored as runs
            for r in range(3):
                move_lanes(shear_t[r], row, P, (NEW_SHEAR + r) * LANES)
                move_lanes(force_t[r], row, P, (FORCE + r) * LANES)
        else:
            for g in range(LANES):  # (LANES, not m: a loop of known count, unrolled)
                b = np.uint64(row + g)
                path = P[SCALAR * LANES + g] if g < m else VECTOR  # (a spare lane: none)
                if path == CHECK:  # ordinary but may fail: the strength check
                    fn, fs2, vn = lane_check_values(P, E, ia * ELEMENT_ROWS * LANES,
                                                    ib * ELEMENT_ROWS * LANES, g, kn)
                    path = VECTOR if strength_mode(c, fn, fs2, vn, d0[b], constants,
                                                   rate_table) == MODE_INTACT else SCALAR_BOND
                if g >= m:  # a spare lane of a partial item: nothing to write
                    pass
                elif path != VECTOR:
                    i = np.uint64(bi[b])
                    j = np.uint64(bj[b])
                    fx, fy, fz, mx, my, mz, pw, broke = bond(
                        b, i, j, x, v, w, vp, wp, radius, mass, material, d0, kind,
                        constants, rate_table, shear, intact, break_mode, break_fn,
                        break_fs, force, break_energy, e_star, g_star, alpha, mu,
                        kt_model, kt_const, dt)
                    if broke:
                        break_time[b] = time
                        broken += 1
                    P[FORCE * LANES + g] = fx
                    P[(FORCE + 1) * LANES + g] = fy
                    P[(FORCE + 2) * LANES + g] = fz
                    P[TORQUE_I * LANES + g] = -radius[i] * mx
                    P[(TORQUE_I + 1) * LANES + g] = -radius[i] * my
                    P[(TORQUE_I + 2) * LANES + g] = -radius[i] * mz
                    P[TORQUE_J * LANES + g] = -radius[j] * mx
                    P[(TORQUE_J + 1) * LANES + g] = -radius[j] * my
                    P[(TORQUE_J + 2) * LANES + g] = -radius[j] * mz
                    e = 0.5 * pw * dt  # as _apply_pair (an intact undamped bond adds 0)
                    dissipated[i] += e
                    dissipated[j] += e
                else:
                    for r in range(3):
                        shear[b, r] = P[(NEW_SHEAR + r) * LANES + g]
                        force[b, r] = P[(FORCE + r) * LANES + g]
        # as _apply_pair: f_i -= F, t_i -= r_i M, then f_j += F, t_j -= r_j M
        add_element_lanes(FT, ia * FORCE_ROWS * LANES, P, -1.0, TORQUE_I * LANES,
                           lane_count)
        add_element_lanes(FT, ib * FORCE_ROWS * LANES, P, 1.0, TORQUE_J * LANES,
                           lane_count)
    for g in range(LANES):
        for a in range(n_el if g < m else 0):
            el = np.uint64(element_index[element_start[u0 + g]] + a)
            ahead = (el + PREFETCH_ELEMENTS) * U3
            prefetch_write(f, ahead)
            prefetch_write(t, ahead)
            for r in range(3):
                f[el, r] = FT[np.uint64((a * FORCE_ROWS + r) * LANES + g)]
                t[el, r] = FT[np.uint64((a * FORCE_ROWS + 3 + r) * LANES + g)]
    return broken


@njit(cache=True, _nrt=False, error_model="numpy", pipeline_class=NoAliasCompiler)
def scalar_units(elements, bonds, layout, contact, time, dt, u0, u1):
    """Units u0 <= unit < u1 one bond at a time (:func:`.bond_record.bond`): their elements'
    forces and torques zeroed, then each bond added in the unit's order.  Returns the number of
    bonds broken now."""
    x, v, w, f, t, radius, mass, _inertia, material, dissipated, vp, wp = elements
    (bi, bj, d0, kind, constants, rate_table, shear_t, intact, break_time, break_mode, break_fn,
     break_fs, force_t, break_energy) = bonds
    shear = shear_t.T  # (b, 3) views of the (3, b) records (state.Bonds.kernel_args)
    force = force_t.T
    element_start, element_index, bond_start = layout[0], layout[1], layout[2]
    e_star, g_star, alpha, mu, kt_model, kt_const = contact
    broken = 0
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
            fx, fy, fz, mx, my, mz, pw, broke = bond(
                b, i, j, x, v, w, vp, wp, radius, mass, material, d0, kind, constants,
                rate_table, shear, intact, break_mode, break_fn, break_fs, force,
                break_energy, e_star, g_star, alpha, mu, kt_model, kt_const, dt)
            if broke:
                break_time[b] = time
                broken += 1
            apply_pair(f, t, dissipated, radius, i, j, fx, fy, fz, mx, my, mz, pw, dt)
    return broken

"""The gather: each element's force and torque completed (its contact pairs in a fixed order, its
walls, gravity, local damping) and its closing half-kick, in parallel over elements; within a
compiled chunk also the next step's opening kick and drift (velocity Verlet, engine/integrator.py).

An element's gather reads and writes its own rows only, so a run gives the same bits with any
number of threads.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .noalias import NoAliasCompiler

from .contact_pass import store_row
from .state import ELEMENTS_DISSIPATED, WALLS_TOUCHING
from .wall_pass import add_wall, wall_contact
from .work_queue import WORKERS, take

#: Chunks of elements in the gather's parallel loop, each one call of :func:`gather_range`,
#: taken by the threads one by one as they come free (:mod:`.work_queue`): 32 calls a step
#: cost nothing, and a thread is never left waiting for more than one chunk's work.
CHUNKS = 32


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
    store_row(v, k, vx, vy, vz)
    store_row(w, k, wx, wy, wz)
    store_row(vp, k, vx + h * ax, vy + h * ay, vz + h * az)
    store_row(wp, k, wx + h * bx, wy + h * by, wz + h * bz)
    store_row(x, k, xx, xy, xz)
    return ex * ex + ey * ey + ez * ez


@njit(cache=True, parallel=True)
def gather(elements, pairs, walls, moved, gravity, local_damping, contact, dt, h, drift,
           reference_x):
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
    the gather, docs/speed.md, "Load once, store once".)  With ``drift`` the total force and torque are
    not stored: the next kernel to read f and t is the next step's bond pass, which overwrites
    them, so f and t hold the total only after a gather without drift (as every compiled call's
    last step is, integrator.advance); this, and an element's dissipated energy left unread
    where it adds nothing, take 64 of about 420 bytes an element off the gather's memory
    traffic (docs/speed.md, "Load once, store once").  Returns max_k |x_k - x_ref_k|^2 [m^2] after
    that drift (0 without it).

    ``elements``, ``pairs``, ``walls`` are the kernel_args() tuples of the state (engine/state.py,
    Simulation._pair_args), ``contact`` the contact law's (its tangential model and constant k_t
    are used); ``moved`` the bits of :func:`.wall_reach.moved_walls`.  The tuples are unpacked
    here, outside the loop, the 1-D arrays this kernel writes taken by index (numba 0.68.1 drops
    writes, in a prange loop, to a 1-D array unpacked from a tuple: see engine/state.py).

    The parallel loop shares :data:`CHUNKS` chunks of elements among the threads at run time
    (:mod:`.work_queue`; with the bond pass's items shared alike, 2 threads step the paper's
    bed at rest up to 1.23 times faster than with numba's even split in advance), each chunk a call
    of :func:`gather_range`, a kernel of its own (not inlined), which holds the element's
    operations: it is compiled and cached on its own, and numba's parfor passes, which take
    longest over a large loop body, see only the call (docs/speed.md, "Compile time").  It is
    compiled as numba compiles a loop body, with ``error_model="numpy"`` and without numba's
    runtime (``_nrt=False``: no reference counting of the arrays it unpacks, a call; see
    bond_pass.bond_forces)."""
    n = elements[0].shape[0]
    chunks = min(n, CHUNKS)
    taken = np.zeros(1, dtype=np.int64)
    worst = np.zeros(WORKERS)
    for worker in prange(WORKERS):  # the chunks shared at run time (engine/work_queue.py)
        c = take(taken)
        while c < chunks:
            worst[worker] = max(worst[worker], gather_range(
                elements, pairs, walls, moved, gravity, local_damping, contact, dt, h, drift,
                reference_x, n * c // chunks, n * (c + 1) // chunks))
            c = take(taken)
    return worst.max()


@njit(cache=True, _nrt=False, error_model="numpy", pipeline_class=NoAliasCompiler)
def gather_range(elements, pairs, walls, moved, gravity, local_damping, contact, dt, h, drift,
                 reference_x, k0, k1):
    """:func:`gather` for the elements k0 <= k < k1, one after the other; returns their
    max_k |x_k - x_ref_k|^2 [m^2] after the drift (0 without it)."""
    x, v, w, f, t, radius, mass, inertia, material, _dissipated, vp, wp = elements
    dissipated = elements[ELEMENTS_DISSIPATED]
    _i, _j, _history, pforce, pnxf, pair_power, pinc_start, pinc_index, pinc_sign = pairs
    (kind, point, normal, wall_radius, velocity, e_star, g_star, friction, alpha, history,
     wforce, _touching, _work, near, _near_geometry) = walls
    touching = walls[WALLS_TOUCHING]
    _e_star, _g_star, _alpha, _mu, kt_model, kt_const = contact
    n_walls = kind.shape[0]
    d2max = 0.0
    # unsigned indices, as numba gives a parallel loop's: no negative-index wraparound test
    for k in range(np.uint64(k0), np.uint64(k1)):
        r = radius[k]
        fx = f[k, 0] + mass[k] * gravity[0]
        fy = f[k, 1] + mass[k] * gravity[1]
        fz = f[k, 2] + mass[k] * gravity[2]
        tx = t[k, 0]
        ty = t[k, 1]
        tz = t[k, 2]
        pw = 0.0
        for q in range(pinc_start[k], pinc_start[k + np.uint64(1)]):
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
            hit, gx, gy, gz, nx, ny, nz, wpw = wall_contact(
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
            fx, fy, fz, tx, ty, tz, pw = add_wall(hit, r, fx, fy, fz, tx, ty, tz, pw, gx, gy, gz,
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
            store_row(f, k, fx, fy, fz)
            store_row(t, k, tx, ty, tz)
            store_row(v, k, vx, vy, vz)
            store_row(w, k, wx, wy, wz)
            store_row(vp, k, ax, ay, az)
            store_row(wp, k, bx, by, bz)
    return d2max

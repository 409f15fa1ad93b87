"""Velocity Verlet for translation and rotation, and the compiled chunk of steps.

One step (Allen & Tildesley 2017, 3.2.1; rotation of spheres needs no orientation):

    kick_drift (half-kick, drift, displacement check) -> [refresh neighbours once the two largest
    displacements add up to more than the skin] -> bond_forces (with the contact pairs) -> gather
    (walls, sum, closing half-kick) -> piston reaction and half-kick

Spring increments v_t dt use the half-step velocity, the centred difference (x(t+dt) - x(t))/dt;
the dashpots use the velocity predicted at t + dt, v(t + dt/2) + dt/2 a(t), which kick_drift
writes beside it (see :mod:`granfrag.physics.contact` for why).  Many steps run inside one
compiled call; it returns to Python only when the neighbour list must be rebuilt or the chunk is
done.

Every parallel kernel is a region whose fork-join costs a thread wake-up where idle threads have
gone to sleep (OMP_WAIT_POLICY=passive after a spin of about 10 ms, see granfrag.threads; a wake-up
took about 75 us on one 2-core test VM and far more on another), so a step runs two regions, not
four: the bond pass takes the unbonded contact pairs along, and within a compiled chunk the
gather of one step makes the kick and drift of the next (gather.gather with ``drift``).  Element
by element and pair by pair the operations are the same, so are the bits.
"""
from __future__ import annotations

import numpy as np
from numba import njit, prange

from .bond_pass import bond_forces
from .gather import gather, kick_drift_element
from .state import PISTON_FORCE, PISTON_VELOCITY, WALL_PLANE
from .wall_reach import moved_walls


@njit(cache=True, parallel=True)
def kick_drift(x, v, w, f, t, mass, inertia, h, dt, reference_x, vp, wp):
    """Opening half-kick and drift: v += h f/m, w += h T/I, x += dt v (h = dt/2), and the
    predicted velocities at the end of the step, vp = v + h a, wp = w + h alpha (for the dashpots),
    with a, alpha the accelerations without Cundall local damping that gather.gather left in vp,
    wp (that damping flips with sign(v) step by step, and extrapolating it would pump energy into
    the two-step mode of a settling bed).

    Returns max_k |x_k - x_ref_k|^2 [m^2], the displacement since the last neighbour build."""
    d2max = 0.0
    for k in prange(x.shape[0]):
        d2max = max(d2max, kick_drift_element(k, x, v, w, f, t, mass, inertia, h, dt,
                                              reference_x, vp, wp))
    return d2max


@njit(cache=True)
def two_largest_displacements(x, reference_x):
    """d1 + d2 [m], the two largest displacements since the last neighbour build.

    A pair missing from the Verlet list was farther apart than r_i + r_j + skin at the build, so it
    can touch only once d_i + d_j > skin: the list stays valid while d1 + d2 <= skin (a sharper
    test than d1 <= skin/2 when a few elements fly much faster than the rest)."""
    d1 = 0.0
    d2 = 0.0
    for k in range(x.shape[0]):
        e = ((x[k, 0] - reference_x[k, 0]) ** 2 + (x[k, 1] - reference_x[k, 1]) ** 2
             + (x[k, 2] - reference_x[k, 2]) ** 2)
        if e > d1:
            d2 = d1
            d1 = e
        elif e > d2:
            d2 = e
    return np.sqrt(d1) + np.sqrt(d2)


@njit(cache=True)
def interpolate(times, values, t):
    """Piecewise-linear table lookup, held constant outside [times[0], times[-1]]."""
    if t <= times[0]:
        return values[0]
    if t >= times[-1]:
        return values[-1]
    k = np.searchsorted(times, t) - 1
    s = (t - times[k]) / (times[k + 1] - times[k])
    return values[k] + s * (values[k + 1] - values[k])


@njit(cache=True)
def _wall_work(n, kind, velocity, wforce, touching, work, free_wall, dt):
    """Work of the planes moved at a prescribed velocity u on the elements, summed in work[:, 3]
    [J] by the trapezoid rule dt u . (F_old + F_new) / 2 (u the velocity of the drift just made),
    F the plane's total force on the elements, kept in work[:, :3].  ``free_wall`` (a
    force-driven piston) is skipped: it is a body whose energy is counted as such.  A serial sum
    over the elements touching a moving plane: the same bits for any thread count."""
    for wi in range(kind.shape[0]):
        if kind[wi] != WALL_PLANE or wi == free_wall:
            continue
        if velocity[wi, 0] == 0.0 and velocity[wi, 1] == 0.0 and velocity[wi, 2] == 0.0:
            if work[wi, 0] != 0.0 or work[wi, 1] != 0.0 or work[wi, 2] != 0.0:
                for c in range(3):
                    work[wi, c] = 0.0  # a plane at rest does no work; forget its old force
            continue
        bit = np.int64(1) << wi
        fx = 0.0
        fy = 0.0
        fz = 0.0
        for k in range(n):
            if touching[k] & bit:
                fx += wforce[k, wi, 0]
                fy += wforce[k, wi, 1]
                fz += wforce[k, wi, 2]
        work[wi, 3] += 0.5 * dt * ((work[wi, 0] + fx) * velocity[wi, 0]
                                   + (work[wi, 1] + fy) * velocity[wi, 1]
                                   + (work[wi, 2] + fz) * velocity[wi, 2])
        work[wi, 0] = fx
        work[wi, 1] = fy
        work[wi, 2] = fz


@njit(cache=True)
def _evaluate_forces(time, dt, h, elements, bonds, clusters, pairs, walls, piston, piston_io,
                     gravity, local_damping, contact, drift, reference_x, skin):
    """All forces and torques at the current positions, then the closing half-kick h (0: none);
    ``skin`` [m] is the neighbour list's (see :func:`.wall_reach.moved_walls`).  With ``drift`` the
    gather also makes the next step's opening kick and drift (see :func:`~.gather.gather`).

    Returns (bonds broken, max_k |x_k - x_ref_k|^2 [m^2] after that drift, 0 without it).
    ``piston_io`` receives [reaction along the piston normal [N], net force on the piston [N]]
    (its third entry is the load's work, see _move_walls).
    """
    x = elements[0]
    (w_kind, w_point, w_normal, w_radius, w_velocity, w_e_star, w_g_star, w_friction, w_alpha,
     w_history, w_force, w_touching, w_work, w_near, w_near_geometry) = walls
    # the parallel kernels take the state's tuples (see bond_pass.bond_forces)
    broken = bond_forces(elements, bonds, clusters, contact, pairs, time, dt)  # and the pairs
    moved2 = gather(elements, pairs, walls,
                    moved_walls(w_kind, w_point, w_normal, w_radius, w_near_geometry, skin), gravity,
                    local_damping, contact, dt, h, drift, reference_x)
    wall, p_mass, mode, times, values = piston
    _wall_work(x.shape[0], w_kind, w_velocity, w_force, w_touching, w_work,
               wall if mode == PISTON_FORCE else -1, dt)
    if wall >= 0:
        normal, wforce, touching = w_normal, w_force, w_touching
        bit = np.int64(1) << wall
        reaction = 0.0
        for k in range(x.shape[0]):  # serial sum: the same bits for any thread count
            if touching[k] & bit:
                reaction -= (wforce[k, wall, 0] * normal[wall, 0]
                             + wforce[k, wall, 1] * normal[wall, 1]
                             + wforce[k, wall, 2] * normal[wall, 2])
        weight = p_mass * (gravity[0] * normal[wall, 0] + gravity[1] * normal[wall, 1]
                           + gravity[2] * normal[wall, 2])
        load = interpolate(times, values, time) if mode == PISTON_FORCE else 0.0
        piston_io[0] = reaction
        piston_io[1] = load + reaction + weight
    return broken, moved2


@njit(cache=True)
def _piston_half_kick(walls, piston, piston_io, h):
    wall, p_mass, mode, times, values = piston
    if wall >= 0 and mode == PISTON_FORCE:
        normal = walls[2]
        velocity = walls[4]
        dv = h * piston_io[1] / p_mass
        for c in range(3):
            velocity[wall, c] += dv * normal[wall, c]


@njit(cache=True)
def _move_walls(walls, piston, piston_io, time, dt):
    """Planes move with their velocity; a velocity-driven piston follows its table; the work of a
    force-driven piston's load, F_load(t + dt/2) times the drift along the normal, is summed in
    ``piston_io[2]`` [J]."""
    point, normal, velocity = walls[1], walls[2], walls[4]
    wall, p_mass, mode, times, values = piston
    if wall >= 0 and mode == PISTON_VELOCITY:
        speed = interpolate(times, values, time + 0.5 * dt)
        for c in range(3):
            velocity[wall, c] = speed * normal[wall, c]
    if wall >= 0 and mode == PISTON_FORCE:
        along = (velocity[wall, 0] * normal[wall, 0] + velocity[wall, 1] * normal[wall, 1]
                 + velocity[wall, 2] * normal[wall, 2])
        piston_io[2] += interpolate(times, values, time + 0.5 * dt) * along * dt
    for wi in range(point.shape[0]):
        if walls[0][wi] == WALL_PLANE:
            for c in range(3):
                point[wi, c] += dt * velocity[wi, c]


@njit(cache=True)
def advance(n_steps, resume, time, dt, h, skin, elements, bonds, clusters, pairs,
            reference_x, walls, piston, piston_io, gravity, local_damping, contact, counters):
    """Run up to ``n_steps`` velocity Verlet steps of ``dt`` [s], kicking by ``h`` = dt / 2.

    ``resume`` finishes a step left after its drift (forces and closing half-kick).  Returns
    (steps completed or started, time [s], True if the neighbour list must be rebuilt first).
    ``counters[0]`` accumulates broken bonds.  ``advance(0, True, time, dt, 0.0, ...)`` is one
    force evaluation at the current positions, the springs advanced over ``dt``, and no kick: the
    step and the forces of a build share this one compiled kernel (numba links the passes into
    every kernel that calls them, which costs seconds of compiling each, docs/speed.md).
    """
    x, v, w, f, t, radius, mass, inertia, material, dissipated, vp, wp = elements
    # the opening kick and drift of a step is made by the gather of the step before
    # (gather.gather with drift) whenever both are in this call: one parallel region a step fewer
    drifted = False
    moved2 = 0.0
    if resume:
        drifted = n_steps > 0
        broken, moved2 = _evaluate_forces(time, dt, h, elements, bonds, clusters, pairs, walls,
                                          piston, piston_io, gravity, local_damping, contact,
                                          drifted, reference_x, skin)
        counters[0] += broken
        _piston_half_kick(walls, piston, piston_io, h)
    for s in range(n_steps):
        _piston_half_kick(walls, piston, piston_io, h)
        if not drifted:
            moved2 = kick_drift(x, v, w, f, t, mass, inertia, h, dt, reference_x, vp, wp)
        _move_walls(walls, piston, piston_io, time, dt)
        time += dt
        if moved2 > 0.25 * skin * skin and two_largest_displacements(x, reference_x) > skin:
            return s + 1, time, True
        drifted = s + 1 < n_steps
        broken, moved2 = _evaluate_forces(time, dt, h, elements, bonds, clusters, pairs, walls,
                                          piston, piston_io, gravity, local_damping, contact,
                                          drifted, reference_x, skin)
        counters[0] += broken
        _piston_half_kick(walls, piston, piston_io, h)
    return n_steps, time, False

"""Rigid clusters: each grain of a simulation moved as one rigid body by the forces on its elements.

While a bed settles, its intact clusters need not vibrate at the frequency of their bonds: moved
as rigid bodies (one translation and one rotation per grain), they take a time step set by the
Hertz contacts between grains and by the grain's mass and inertia, not by the stiffest bond
(docs/physics.md section 5).  The forces are the engine's own: the contact and wall passes of
:meth:`Simulation.evaluate <granfrag.engine.simulation.Simulation.evaluate>` (the step's kernel,
:func:`~granfrag.engine.integrator.advance`, of no step) on a simulation without bonds, whose pair
list leaves out the elements of one grain (:meth:`Simulation.exclude_pairs
<granfrag.engine.simulation.Simulation.exclude_pairs>`).

Per grain q with elements k (mass m_k, own inertia I_k, offsets d_k = x_k - X_q from the centre of
mass X_q):

    F_q = sum_k f_k,        T_q = sum_k (d_k x f_k + t_k),
    M_q = sum_k m_k,        J_q = sum_k [m_k (|d_k|^2 1 - d_k d_k^T) + I_k 1],

integrated by the leapfrog (symplectic Euler) scheme for a rigid body (Allen & Tildesley 2017,
section 3.3): V += dt F / M, L += dt T, X += dt V, the rotation Q turned by the angle |omega| dt
about omega = Q J0^-1 Q^T L (Rodrigues' formula), with J0 the inertia tensor in the grain's
starting frame; then x_k = X + Q c_k, v_k = V + omega x (Q c_k), w_k = omega.  Cundall's local
damping acts on F and T per component, as the gather does on an element's.

The stable step: an element at the lever arm a of a grain in contact along a normal across the
lever moves with the effective mass m_eff = 1 / (1/M + a^2 / J_min), so the contact time scale
grows from the element's Rayleigh time dt_R by sqrt(m_eff / m); :func:`rigid_time_scale` returns
dt_R sqrt(min m_eff / max m), the Rayleigh time of :class:`~.timestep.TimeStepLimits` for the
rigid clusters.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .noalias import NoAliasCompiler


def rigid_bodies(x: np.ndarray, mass: np.ndarray, inertia: np.ndarray, first: np.ndarray,
                 count: np.ndarray):
    """Each grain's mass M [kg], centre of mass X [m], body offsets c = x - X [m] (in the
    grain's starting frame), and inverse inertia tensor J0^-1 [1/(kg m^2)] (module docstring),
    for grains of ``count`` elements starting at ``first`` (grain-major element order)."""
    g = len(first)
    grain = np.repeat(np.arange(g), count)
    total = np.bincount(grain, weights=mass, minlength=g)
    centre = np.column_stack([np.bincount(grain, weights=mass * x[:, a], minlength=g)
                              for a in range(3)]) / total[:, None]
    offsets = x - centre[grain]
    d2 = np.einsum("ka,ka->k", offsets, offsets)
    per_element = (mass * d2 + inertia)[:, None, None] * np.eye(3)[None] \
        - mass[:, None, None] * offsets[:, :, None] * offsets[:, None, :]
    tensor = np.zeros((g, 3, 3))
    np.add.at(tensor, grain, per_element)
    return total, centre, offsets, np.linalg.inv(tensor)


def rigid_time_scale(rayleigh: float, element_mass: np.ndarray, offsets: np.ndarray,
                     total: np.ndarray, inverse_inertia: np.ndarray, first: np.ndarray,
                     count: np.ndarray) -> float:
    """The contact time scale of rigid clusters [s]: the element Rayleigh time ``rayleigh``
    times sqrt(min m_eff / max m), m_eff = 1 / (1/M + a^2 / J_min) with a the farthest element's
    lever of its grain (module docstring)."""
    g = len(first)
    grain = np.repeat(np.arange(g), count)
    lever2 = np.zeros(g)
    np.maximum.at(lever2, grain, np.einsum("ka,ka->k", offsets, offsets))
    j_min = 1.0 / np.linalg.eigvalsh(inverse_inertia).max(axis=1)
    effective = 1.0 / (1.0 / total + lever2 / j_min)
    return float(rayleigh) * math.sqrt(float(effective.min()) / float(np.max(element_mass)))


@njit(cache=True, parallel=True)
def grain_momenta(x, v, w, mass, inertia, first, count, centre, velocity, momentum):
    """Each grain's velocity V = sum m_k v_k / M [m/s] and angular momentum about its centre
    L = sum (m_k d_k x v_k + I_k w_k) [kg m^2/s] from its elements' velocities (exact for a rigid
    motion), into ``velocity`` and ``momentum``."""
    for q in prange(first.shape[0]):
        px = py = pz = lx = ly = lz = total = 0.0
        for k in range(first[q], first[q] + count[q]):
            m = mass[k]
            dx = x[k, 0] - centre[q, 0]
            dy = x[k, 1] - centre[q, 1]
            dz = x[k, 2] - centre[q, 2]
            total += m
            px += m * v[k, 0]
            py += m * v[k, 1]
            pz += m * v[k, 2]
            lx += m * (dy * v[k, 2] - dz * v[k, 1]) + inertia[k] * w[k, 0]
            ly += m * (dz * v[k, 0] - dx * v[k, 2]) + inertia[k] * w[k, 1]
            lz += m * (dx * v[k, 1] - dy * v[k, 0]) + inertia[k] * w[k, 2]
        velocity[q, 0] = px / total
        velocity[q, 1] = py / total
        velocity[q, 2] = pz / total
        momentum[q, 0] = lx
        momentum[q, 1] = ly
        momentum[q, 2] = lz


@njit(cache=True)
def _angular_velocity(rot, jinv, lx, ly, lz):
    """omega = Q J0^-1 Q^T L [rad/s] for the rotation ``rot`` (3, 3) and J0^-1 ``jinv``."""
    bx = rot[0, 0] * lx + rot[1, 0] * ly + rot[2, 0] * lz
    by = rot[0, 1] * lx + rot[1, 1] * ly + rot[2, 1] * lz
    bz = rot[0, 2] * lx + rot[1, 2] * ly + rot[2, 2] * lz
    cx = jinv[0, 0] * bx + jinv[0, 1] * by + jinv[0, 2] * bz
    cy = jinv[1, 0] * bx + jinv[1, 1] * by + jinv[1, 2] * bz
    cz = jinv[2, 0] * bx + jinv[2, 1] * by + jinv[2, 2] * bz
    return (rot[0, 0] * cx + rot[0, 1] * cy + rot[0, 2] * cz,
            rot[1, 0] * cx + rot[1, 1] * cy + rot[1, 2] * cz,
            rot[2, 0] * cx + rot[2, 1] * cy + rot[2, 2] * cz)


@njit(cache=True)
def _damped(f, gamma, u):
    """Cundall's local damping of one component: f - gamma |f| sign(u)."""
    return f - gamma * abs(f) * np.sign(u)


@njit(cache=True, parallel=True)
def rigid_update(x, v, w, vp, wp, f, t, first, count, offsets, centre, velocity, momentum,
                 rotation, inverse_inertia, total, dt, damping, reference_x):
    """One leapfrog step of every grain as a rigid body from its elements' forces ``f`` and
    torques ``t`` (module docstring), with Cundall local damping ``damping``; then every element's
    position, velocity and spin from its grain's pose (``vp``, ``wp``, which the contact dashpots
    read as the velocities at the next evaluation, get the same).  Returns
    max_k |x_k - reference_x_k|^2 [m^2], for the neighbour list."""
    d2max = 0.0
    for q in prange(first.shape[0]):
        # (q as int64: with the bare loop index numba compiled this call twice, for two index
        # types; tests/integration/test_warmup_coverage.py)
        d2max = max(d2max, _rigid_grain(np.int64(q), x, v, w, vp, wp, f, t, first, count, offsets,
                                        centre, velocity, momentum, rotation, inverse_inertia,
                                        total, dt, damping, reference_x))
    return d2max


@njit(cache=True, _nrt=False, error_model="numpy", pipeline_class=NoAliasCompiler)
def _rigid_grain(q, x, v, w, vp, wp, f, t, first, count, offsets, centre, velocity, momentum,
                 rotation, inverse_inertia, total, dt, damping, reference_x):
    """:func:`rigid_update` for grain q; returns its elements' max_k |x_k - reference_x_k|^2
    [m^2].  A kernel of its own, called from the parallel loop: numba's parfor passes, which take
    longest over a large loop body, see only the call (docs/speed.md, "Compile time").  Compiled
    as numba compiles a loop body it finds free of aliases (``noalias``: the callers pass
    distinct arrays; without it the rigid step ran 1.1-1.4 times slower), without numba's
    runtime (it allocates nothing)."""
    X0 = centre[q, 0]
    X1 = centre[q, 1]
    X2 = centre[q, 2]
    fx = fy = fz = tx = ty = tz = 0.0
    for k in range(first[q], first[q] + count[q]):
        dx = x[k, 0] - X0
        dy = x[k, 1] - X1
        dz = x[k, 2] - X2
        fx += f[k, 0]
        fy += f[k, 1]
        fz += f[k, 2]
        tx += dy * f[k, 2] - dz * f[k, 1] + t[k, 0]
        ty += dz * f[k, 0] - dx * f[k, 2] + t[k, 1]
        tz += dx * f[k, 1] - dy * f[k, 0] + t[k, 2]
    rot = rotation[q]
    jinv = inverse_inertia[q]
    if damping > 0.0:
        ox, oy, oz = _angular_velocity(rot, jinv, momentum[q, 0], momentum[q, 1],
                                       momentum[q, 2])
        fx = _damped(fx, damping, velocity[q, 0])
        fy = _damped(fy, damping, velocity[q, 1])
        fz = _damped(fz, damping, velocity[q, 2])
        tx = _damped(tx, damping, ox)
        ty = _damped(ty, damping, oy)
        tz = _damped(tz, damping, oz)
    a = dt / total[q]
    vx = velocity[q, 0] + a * fx
    vy = velocity[q, 1] + a * fy
    vz = velocity[q, 2] + a * fz
    lx = momentum[q, 0] + dt * tx
    ly = momentum[q, 1] + dt * ty
    lz = momentum[q, 2] + dt * tz
    X0 += dt * vx
    X1 += dt * vy
    X2 += dt * vz
    ox, oy, oz = _angular_velocity(rot, jinv, lx, ly, lz)
    angle = math.sqrt(ox * ox + oy * oy + oz * oz) * dt
    if angle > 0.0:  # Q <- exp(angle [e]x) Q, Rodrigues' formula
        scale = dt / angle
        ex = ox * scale
        ey = oy * scale
        ez = oz * scale
        s = math.sin(angle)
        c1 = 1.0 - math.cos(angle)
        t00 = 1.0 - c1 * (ey * ey + ez * ez)
        t01 = c1 * ex * ey - s * ez
        t02 = c1 * ex * ez + s * ey
        t10 = c1 * ey * ex + s * ez
        t11 = 1.0 - c1 * (ex * ex + ez * ez)
        t12 = c1 * ey * ez - s * ex
        t20 = c1 * ez * ex - s * ey
        t21 = c1 * ez * ey + s * ex
        t22 = 1.0 - c1 * (ex * ex + ey * ey)
        for c in range(3):
            r0 = rot[0, c]
            r1 = rot[1, c]
            r2 = rot[2, c]
            rot[0, c] = t00 * r0 + t01 * r1 + t02 * r2
            rot[1, c] = t10 * r0 + t11 * r1 + t12 * r2
            rot[2, c] = t20 * r0 + t21 * r1 + t22 * r2
        ox, oy, oz = _angular_velocity(rot, jinv, lx, ly, lz)
    centre[q, 0] = X0
    centre[q, 1] = X1
    centre[q, 2] = X2
    velocity[q, 0] = vx
    velocity[q, 1] = vy
    velocity[q, 2] = vz
    momentum[q, 0] = lx
    momentum[q, 1] = ly
    momentum[q, 2] = lz
    worst = 0.0
    for k in range(first[q], first[q] + count[q]):
        cx = offsets[k, 0]
        cy = offsets[k, 1]
        cz = offsets[k, 2]
        dx = rot[0, 0] * cx + rot[0, 1] * cy + rot[0, 2] * cz
        dy = rot[1, 0] * cx + rot[1, 1] * cy + rot[1, 2] * cz
        dz = rot[2, 0] * cx + rot[2, 1] * cy + rot[2, 2] * cz
        x[k, 0] = X0 + dx
        x[k, 1] = X1 + dy
        x[k, 2] = X2 + dz
        ux = vx + oy * dz - oz * dy
        uy = vy + oz * dx - ox * dz
        uz = vz + ox * dy - oy * dx
        v[k, 0] = vp[k, 0] = ux
        v[k, 1] = vp[k, 1] = uy
        v[k, 2] = vp[k, 2] = uz
        w[k, 0] = wp[k, 0] = ox
        w[k, 1] = wp[k, 1] = oy
        w[k, 2] = wp[k, 2] = oz
        ex = x[k, 0] - reference_x[k, 0]
        ey = x[k, 1] - reference_x[k, 1]
        ez = x[k, 2] - reference_x[k, 2]
        worst = max(worst, ex * ex + ey * ey + ez * ez)
    return worst

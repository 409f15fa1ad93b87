"""Wall geometry: the distance and the contact normal of an element and a rigid wall (docs/physics.md
section 5, "Container"; the contact law itself is section 4's, with the wall as body i).

Two kinds of wall: a plane through the point p with the unit normal n pointing into the domain, and
the inner surface of a cylinder of radius R about the axis through p along the unit vector a.  For an
element centre x:

    plane      distance  g = (x - p) . n
    cylinder   offset from the axis  q = (x - p) - ((x - p) . a) a,  rho = |q|,  distance g = R - rho

An element of radius r touches a wall where its overlap delta = r - g is positive; the contact normal
(from the wall to the element) is n for a plane and -q / rho for a cylinder (towards the axis).

Pure functions of scalars, kernels of their own that LLVM inlines into the kernels that loop over
elements and walls (like every law of ``physics/``, docs/speed.md "Compile time"): the wall
forces (engine/wall_pass.py), the reach marks (engine/wall_reach.py), the safety check
(engine/safety.py) and the energies (engine/energies.py).
"""
from __future__ import annotations

import math

from numba import njit

WALL_PLANE = 0
WALL_CYLINDER = 1


@njit(cache=True, error_model="numpy")
def plane_distance(x0, x1, x2, p0, p1, p2, n0, n1, n2):
    """Signed distance [m] of the point x from the plane through p with unit normal n,
    g = (x - p) . n, positive on the side n points to."""
    return (x0 - p0) * n0 + (x1 - p1) * n1 + (x2 - p2) * n2


@njit(cache=True, error_model="numpy")
def axis_offset(x0, x1, x2, p0, p1, p2, a0, a1, a2):
    """(q_x, q_y, q_z, |q|^2): the offset q [m] of the point x from the axis through p along the unit
    vector a, q = (x - p) - ((x - p) . a) a, and its square [m^2] (rho^2, no square root taken)."""
    qx = x0 - p0
    qy = x1 - p1
    qz = x2 - p2
    along = qx * a0 + qy * a1 + qz * a2
    qx -= along * a0
    qy -= along * a1
    qz -= along * a2
    return qx, qy, qz, qx * qx + qy * qy + qz * qz


@njit(cache=True, error_model="numpy")
def wall_distance(kind, x0, x1, x2, p0, p1, p2, n0, n1, n2, wall_radius):
    """Distance [m] from the point x to a wall, positive on the domain side: g = (x - p) . n for a
    plane (``kind`` WALL_PLANE), R - rho for the inner surface of a cylinder (negative once
    through it)."""
    if kind == WALL_PLANE:
        return plane_distance(x0, x1, x2, p0, p1, p2, n0, n1, n2)
    qx, qy, qz, rho2 = axis_offset(x0, x1, x2, p0, p1, p2, n0, n1, n2)
    return wall_radius - math.sqrt(rho2)


@njit(cache=True, error_model="numpy")
def wall_overlap(kind, x0, x1, x2, r, p0, p1, p2, n0, n1, n2, wall_radius):
    """Contact geometry of a sphere (centre x, radius r [m]) and a wall: (touching, delta [m],
    nx, ny, nz), the overlap delta = r - g and the unit normal from the wall to the sphere (n for a
    plane; -q / rho for a cylinder, towards the axis).  A sphere surely clear of a cylinder
    (rho^2 < (R - r)^2) takes no square root; the normal returned for a sphere that does not touch
    is not meaningful."""
    if kind == WALL_PLANE:
        delta = r - plane_distance(x0, x1, x2, p0, p1, p2, n0, n1, n2)
        return delta > 0.0, delta, n0, n1, n2
    qx, qy, qz, rho2 = axis_offset(x0, x1, x2, p0, p1, p2, n0, n1, n2)
    inner = wall_radius - r
    nx = 1.0
    ny = 0.0
    nz = 0.0
    delta = 0.0
    touching = False
    if inner <= 0.0 or rho2 >= inner * inner:  # else clear of the wall: no square root
        rho = math.sqrt(rho2)
        delta = r - (wall_radius - rho)
        touching = delta > 0.0
        if rho > 0.0:
            nx = -qx / rho
            ny = -qy / rho
            nz = -qz / rho
    return touching, delta, nx, ny, nz

"""Tangent-plane springs: carrying a stored shear vector along as the contact normal turns.

A shear spring (bond or contact) is a 3-vector in the plane normal to n.  When n turns between
steps, the stored vector is turned into the new plane by removing its n component and restoring its
length (docs/physics.md sections 2 and 4), which keeps the spring objective under rigid rotations.
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def rotate_into_plane(sx, sy, sz, nx, ny, nz):
    """Turn the vector s into the plane normal to the unit vector n, keeping its length.

    |s - (s.n) n|^2 = |s|^2 (1 - q) with q = (s.n)^2 / |s|^2, so the length is restored by
    1/sqrt(1 - q); for q < 1e-5 (every ordinary step) the series 1 + q/2 + 3q^2/8 is exact to
    round-off and saves a square root."""
    s2 = sx * sx + sy * sy + sz * sz
    proj = sx * nx + sy * ny + sz * nz
    if s2 == 0.0 or proj == 0.0:
        return sx, sy, sz
    q = proj * proj / s2
    if q < 1e-5:
        scale = 1.0 + q * (0.5 + 0.375 * q)
    elif q < 1.0:
        scale = 1.0 / math.sqrt(1.0 - q)
    else:
        return 0.0, 0.0, 0.0
    return (sx - proj * nx) * scale, (sy - proj * ny) * scale, (sz - proj * nz) * scale

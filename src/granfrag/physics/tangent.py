"""Tangent-plane springs: carrying a stored shear vector along as the contact normal turns.

A shear spring (bond or contact) is a 3-vector in the plane normal to n.  When n turns between
steps, the stored vector is turned into the new plane by removing its n component and restoring its
length (docs/physics.md sections 2 and 4), which keeps the spring objective under rigid rotations.
"""
from __future__ import annotations

import math

from numba import njit


@njit(cache=True, error_model="numpy")
def plane_series_scale(q):
    """1 / sqrt(1 - q) by its series 1 + q/2 + 3 q^2/8, exact to round-off for q < 1e-5: the
    factor that restores the length of a spring whose n component is removed (q = (s.n)^2 / |s|^2,
    see :func:`rotate_into_plane`; the bond lanes use it branch-free)."""
    return 1.0 + q * (0.5 + 0.375 * q)


@njit(cache=True, error_model="numpy")
def twist_series(theta, t2):
    """(cos theta, sin theta) by their series to t^4 and t^5 (t2 = theta^2 [rad^2]), exact to
    round-off for t2 < 1e-4 (next terms below 3e-18): see :func:`turn_about_normal`."""
    return (1.0 - t2 * (0.5 - t2 / 24.0),
            theta * (1.0 - t2 * (1.0 / 6.0 - t2 / 120.0)))


@njit(cache=True, error_model="numpy")
def turn_by(sx, sy, sz, nx, ny, nz, c, s):
    """Rodrigues' turn of the in-plane vector s about the unit normal n by the angle whose cosine
    and sine are c and s: s' = s c + (n x s) s_theta (s . n = 0 assumed)."""
    cx = ny * sz - nz * sy
    cy = nz * sx - nx * sz
    cz = nx * sy - ny * sx
    return sx * c + cx * s, sy * c + cy * s, sz * c + cz * s


@njit(cache=True, error_model="numpy")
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
        scale = plane_series_scale(q)
    elif q < 1.0:
        scale = 1.0 / math.sqrt(1.0 - q)
    else:
        return 0.0, 0.0, 0.0
    return (sx - proj * nx) * scale, (sy - proj * ny) * scale, (sz - proj * nz) * scale


@njit(cache=True, error_model="numpy")
def turn_about_normal(sx, sy, sz, nx, ny, nz, theta):
    """Turn the in-plane vector s by the angle theta [rad] about the unit normal n (Rodrigues):
    s' = s cos(theta) + (n x s) sin(theta), s . n = 0 assumed (as after :func:`rotate_into_plane`).

    This is the twist half of an objective shear spring (docs/physics.md section 2, amended): the
    spring turns with the pair's mean spin about n, theta = (w_i + w_j)/2 . n dt.  For
    |theta| < 1e-2 (every ordinary step) the series cos = 1 - t^2/2 + t^4/24 and
    sin = t - t^3/6 + t^5/120 are exact to round-off (next terms below 3e-18) and save the calls."""
    if theta == 0.0:
        return sx, sy, sz
    t2 = theta * theta
    if t2 < 1e-4:
        c, s = twist_series(theta, t2)
    else:
        c = math.cos(theta)
        s = math.sin(theta)
    return turn_by(sx, sy, sz, nx, ny, nz, c, s)

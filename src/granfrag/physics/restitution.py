"""The damping coefficient alpha(e) of the Tsuji-type Hertz dashpot for a target restitution e.

With the normal force F = K delta^1.5 + alpha sqrt(m* K) delta^0.25 d(delta)/dt (Tsuji et al. 1992)
the coefficient of restitution depends on alpha only.  Scaling delta by v0 T and time by
T = (m* / (K v0^0.5))^0.4 turns the collision into the parameter-free problem

    s'' = -max(s^1.5 + alpha s^0.25 s', 0),     s(0) = 0,  s'(0) = 1,

whose exit speed is e.  The max() is the no-attraction clipping of docs/physics.md section 4: once
the total force would pull, the spheres coast apart at constant speed.  We integrate this problem with
RK4 and invert e(alpha) by bisection; Thornton et al. (2013, Powder Technol. 233) tabulate the
same mapping, which this one reproduces.
"""
from __future__ import annotations

from functools import lru_cache

from numba import njit


@njit(cache=True)
def _acceleration(s: float, ds: float, alpha: float) -> float:
    if s <= 0.0:
        return 0.0
    force = s**1.5 + alpha * s**0.25 * ds
    return -force if force > 0.0 else 0.0


@njit(cache=True)
def restitution_of_alpha(alpha: float, h: float = 2e-4) -> float:
    """Coefficient of restitution produced by the damping coefficient ``alpha`` (dimensionless)."""
    s = 0.0
    ds = 1.0
    for _ in range(10_000_000):
        k1s, k1v = ds, _acceleration(s, ds, alpha)
        k2s, k2v = ds + 0.5 * h * k1v, _acceleration(s + 0.5 * h * k1s, ds + 0.5 * h * k1v, alpha)
        k3s, k3v = ds + 0.5 * h * k2v, _acceleration(s + 0.5 * h * k2s, ds + 0.5 * h * k2v, alpha)
        k4s, k4v = ds + h * k3v, _acceleration(s + h * k3s, ds + h * k3v, alpha)
        s_new = s + h / 6.0 * (k1s + 2 * k2s + 2 * k3s + k4s)
        ds_new = ds + h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v)
        if s_new <= 0.0:
            return -ds_new
        if ds_new < 0.0 and s_new**1.5 + alpha * s_new**0.25 * ds_new <= 0.0:
            return -ds_new  # clipped: coasting apart from here on
        s, ds = s_new, ds_new
    return 0.0


@lru_cache(maxsize=256)
def alpha_from_restitution(e: float) -> float:
    """Damping coefficient alpha [-] such that a Hertz collision rebounds with restitution ``e``.

    Parameters
    ----------
    e : float
        Target coefficient of restitution, 0 < e <= 1.

    >>> alpha_from_restitution(1.0)
    0.0
    >>> round(restitution_of_alpha(alpha_from_restitution(0.5)), 4)
    0.5
    """
    if not 0.0 < e <= 1.0:
        raise ValueError(f"restitution = {e!r}: must lie in (0, 1]")
    if e == 1.0:
        return 0.0
    lo, hi = 0.0, 1.0
    while restitution_of_alpha(hi) > e:
        hi *= 2.0
        if hi > 1e4:
            raise ValueError(f"restitution = {e!r}: too small to reach with a Hertz dashpot")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if restitution_of_alpha(mid) > e:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)

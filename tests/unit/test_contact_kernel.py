"""The hertz_mindlin pair kernel on hand-computed two-body fixtures, and the restitution mapping.

Kernel (docs/physics.md section 4), n from i to j, v the velocity of j's contact point relative to i's:

    F_n = max(K delta^1.5 + F_d, 0),   K = 4/3 E* sqrt(R*),   F_d the impulse over the step of the
          Tsuji dashpot alpha sqrt(m* K) delta^0.25 d(delta)/dt (module doc of physics.contact)
    xi <- rot(xi) + v_t dt,   F_t = -k_t xi - alpha sqrt(m* k_t) v_t,   k_t = 8 G* sqrt(R* delta)
    |F_t| > mu F_n  ->  F_t scaled to mu F_n, xi = -F_t / k_t
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from granfrag.physics import contact
from granfrag.physics.contact import TANGENTIAL_CONSTANT, TANGENTIAL_MINDLIN
from granfrag.physics.restitution import alpha_from_restitution, restitution_of_alpha

E_STAR, G_STAR, R_STAR, M_STAR = 2.0e9, 0.8e9, 5e-4, 2e-3  # Pa, Pa, m, kg
DELTA = 1e-6  # m
DT = 1e-7  # s
K = 4.0 / 3.0 * E_STAR * math.sqrt(R_STAR)
KT = 8.0 * G_STAR * math.sqrt(R_STAR * DELTA)


def _call(v, alpha=0.0, mu=0.5, xi=None, n=(0.0, 0.0, 1.0), dt=DT, model=TANGENTIAL_MINDLIN, kt=0.0,
          vp=None, f_old=0.0):
    """One kernel call (predicted velocity ``vp``, default v); returns (force on j, F_n,
    dissipated power, the spring after the step)."""
    xi = np.zeros(3) if xi is None else np.array(xi, dtype=float)
    vp = v if vp is None else vp
    args = (*n, DELTA, *v, *vp, f_old, E_STAR, G_STAR, R_STAR, M_STAR, alpha, mu, model, kt)
    fx, fy, fz, fn, power, *xi_new = contact.hertz_mindlin_step(*args, *xi, dt)
    return np.array([fx, fy, fz]), fn, power, np.array(xi_new)


def test_normal_force_at_rest():
    """No relative motion, no damping: F = K delta^1.5 n exactly (K delta^1.5 = 0.0596 N here),
    no tangential force, no dissipation, the spring stays zero."""
    f, fn, power, xi = _call((0.0, 0.0, 0.0))
    assert fn == pytest.approx(K * DELTA**1.5, rel=1e-14)
    assert f == pytest.approx([0.0, 0.0, K * DELTA**1.5], rel=1e-14)
    assert power == 0.0
    assert np.all(xi == 0.0)


def _impulse(delta):
    """D(delta) / alpha sqrt(m* K) = delta^1.25 / 1.25 (0 for delta <= 0)."""
    return max(delta, 0.0) ** 1.25 / 1.25


def _overlap_rate(vpn, alpha, f_old=0.0):
    """d(delta)/dt at the time of the forces: -(v_p.n - h F_old.n / m* + h K delta^1.5 / m*) /
    (1 + h c_n / m*), the prediction with the contact's own old force replaced by the new one."""
    h = 0.5 * DT
    c_n = alpha * math.sqrt(M_STAR * K) * DELTA**0.25
    return -(vpn - h * f_old / M_STAR + h * K * DELTA**1.5 / M_STAR) / (1.0 + h * c_n / M_STAR)


def test_normal_dashpot_while_approaching():
    """Approaching at 0.1 m/s (v.n = -0.1, predicted -0.12, an old force of 0.3 N): F_d =
    c0 (D(delta + r dt/2) - D(delta - r dt/2)) / dt with c0 = alpha sqrt(m* K) and r the overlap
    rate of _overlap_rate (0.1200 m/s here), to 1e-14; that is the Tsuji dashpot c_n r
    (c_n = c0 delta^0.25) to 2e-6 (-1.1e-6 = -(3/128) (dt r / delta)^2, the error of a centred
    difference); the dissipated power is F_d r to 1e-12."""
    alpha = 0.4
    _, fn, power, _ = _call((0.0, 0.0, -0.1), alpha=alpha, vp=(0.0, 0.0, -0.12), f_old=0.3)
    c0 = alpha * math.sqrt(M_STAR * K)
    rate = _overlap_rate(-0.12, alpha, 0.3)
    assert rate == pytest.approx(0.12, rel=1e-3)
    f_damp = c0 * (_impulse(DELTA + 0.5 * rate * DT) - _impulse(DELTA - 0.5 * rate * DT)) / DT
    assert fn == pytest.approx(K * DELTA**1.5 + f_damp, rel=1e-14)
    assert f_damp == pytest.approx(c0 * DELTA**0.25 * rate, rel=2e-6)
    assert power == pytest.approx(f_damp * rate, rel=1e-12)


def test_normal_dashpot_in_the_first_step_of_a_contact():
    """Approaching at 15 m/s, so that a step ago (delta - 15 dt = -5e-7 m) there was no overlap:
    the contact began within the step and its whole impulse since then is delivered, F_d =
    c0 D(delta + r dt/2) / dt (the lower end is 0, not delta - r dt/2 = 2.5e-7 m), to 1e-14."""
    alpha = 0.4
    _, fn, _, _ = _call((0.0, 0.0, -15.0), alpha=alpha)
    rate = _overlap_rate(-15.0, alpha)
    assert DELTA - 15.0 * DT < 0.0 < DELTA - 0.5 * rate * DT
    c0 = alpha * math.sqrt(M_STAR * K)
    assert fn == pytest.approx(K * DELTA**1.5 + c0 * _impulse(DELTA + 0.5 * rate * DT) / DT,
                               rel=1e-14)


def test_normal_force_clipped_at_zero():
    """Separating fast (v.n = +1 m/s, alpha = 0.4: the dashpot exceeds the spring): the total normal
    force is clipped to exactly 0 (no attraction), and the whole elastic force times the separation
    speed counts as dissipated: power = K delta^1.5 * |d(delta)/dt| (1 m/s less 1e-4, see
    _overlap_rate)."""
    c_n = 0.4 * math.sqrt(M_STAR * K) * DELTA**0.25
    assert c_n * 1.0 > K * DELTA**1.5  # the fixture is in the clipped regime
    f, fn, power, _ = _call((0.0, 0.0, 1.0), alpha=0.4)
    assert fn == 0.0
    assert np.all(f == 0.0)
    rate = _overlap_rate(1.0, 0.4)  # -0.99989 m/s: the implicit speed at t
    assert power == pytest.approx(-K * DELTA**1.5 * rate, rel=1e-12)


def test_tangential_spring_below_coulomb_limit():
    """Tangential slip 1e-3 m/s along x for one step, mu large, no damping: xi = v_t dt = 1e-10 m and
    F_t = -k_t xi with k_t = 8 G* sqrt(R* delta), to 1e-14; the normal force is unchanged."""
    f, fn, _, xi = _call((1e-3, 0.0, 0.0), mu=10.0)
    assert xi == pytest.approx([1e-3 * DT, 0.0, 0.0], rel=1e-14)
    assert f[0] == pytest.approx(-KT * 1e-3 * DT, rel=1e-14)
    assert f[2] == pytest.approx(K * DELTA**1.5, rel=1e-14)
    assert f[1] == 0.0


def test_tangential_dashpot_is_not_stored():
    """With alpha = 0.3, F_t = -k_t xi - alpha sqrt(m* k_t) v_t, but the stored spring is still
    v_t dt only (the dashpot is evaluated fresh, never accumulated); the tangential dashpot takes
    the half-step slip (the predicted one, 2e-3 m/s here, is for the normal dashpot only)."""
    f, _, _, xi = _call((1e-3, 0.0, 0.0), alpha=0.3, mu=10.0, vp=(2e-3, 0.0, 0.0))
    c_t = 0.3 * math.sqrt(M_STAR * KT)
    assert xi[0] == pytest.approx(1e-3 * DT, rel=1e-14)
    assert f[0] == pytest.approx(-KT * 1e-3 * DT - c_t * 1e-3, rel=1e-13)


def test_a_sticking_spring_dissipates_only_through_its_dashpot():
    """Below the Coulomb limit the tangential spring is conservative: over a step it stores what
    its mean force does on the slip, 1/2 k_t (|xi_new|^2 - |xi_old|^2) = k_t (xi_old + xi_new)/2 .
    v_t dt, so without damping the dissipated power is 0, and with alpha = 0.3 it is the dashpot's
    c_t |v_t|^2, c_t = alpha sqrt(m* k_t) (docs/physics.md section 4), beside the normal dashpot's
    own part (the same call without slip).  A stored spring of 1e-9 m is loaded further by a slip of 1e-3 m/s."""
    _, _, power, _ = _call((1e-3, 0.0, 0.0), mu=10.0, xi=(1e-9, 0.0, 0.0))
    assert abs(power) < 1e-12 * KT * 1e-9 * 1e-3
    _, _, power, _ = _call((1e-3, 0.0, 0.0), alpha=0.3, mu=10.0, xi=(1e-9, 0.0, 0.0))
    _, _, normal, _ = _call((0.0, 0.0, 0.0), alpha=0.3, mu=10.0)  # the normal dashpot's own part
    c_t = 0.3 * math.sqrt(M_STAR * KT)
    assert power - normal == pytest.approx(c_t * 1e-3**2, rel=1e-9)


def test_coulomb_cap_and_spring_reset():
    """A stored spring of 1e-5 m along x (k_t xi = 1.4 N >> mu F_n = 0.012 N) with mu = 0.2: the tangential
    force is capped to |F_t| = mu F_n, opposite to the spring, and the spring is reset to
    xi = -F_t / k_t (so |xi| = mu F_n / k_t), to 1e-12."""
    mu = 0.2
    f, fn, power, xi = _call((0.0, 0.0, 0.0), mu=mu, xi=(1e-5, 0.0, 0.0))
    assert KT * 1e-5 > 10 * mu * fn
    assert fn == pytest.approx(K * DELTA**1.5, rel=1e-14)
    assert f[0] == pytest.approx(-mu * fn, rel=1e-12)
    assert f[1] == 0.0
    assert xi == pytest.approx([mu * fn / KT, 0.0, 0.0], rel=1e-12)
    assert power > 0.0  # the released spring energy is dissipated by sliding


def test_spring_rotated_into_tangent_plane_keeping_length():
    """A stored spring (3, 0, 4) x 1e-12 m with n = z: after the call (no slip, dt = 0) it lies in the
    tangent plane with its length 5e-12 m kept: xi = (5e-12, 0, 0)."""
    _, _, _, xi = _call((0.0, 0.0, 0.0), xi=(3e-12, 0.0, 4e-12), dt=0.0)
    assert xi == pytest.approx([5e-12, 0.0, 0.0], rel=1e-14, abs=1e-30)


def test_constant_tangential_stiffness_model():
    """tangential = "constant": k_t is the given 1e5 N/m: F_t = -1e5 v_t dt."""
    f, _, _, _ = _call((1e-3, 0.0, 0.0), mu=10.0, model=TANGENTIAL_CONSTANT, kt=1e5)
    assert f[0] == pytest.approx(-1e5 * 1e-3 * DT, rel=1e-14)


def test_force_along_an_oblique_normal():
    """At rest with n = (1, 2, 2)/3 the force is K delta^1.5 n (the kernel is frame-independent)."""
    n = (1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0)
    f, _, _, _ = _call((0.0, 0.0, 0.0), n=n)
    assert f == pytest.approx(K * DELTA**1.5 * np.array(n), rel=1e-14)


def test_restitution_mapping():
    """alpha(1) = 0 exactly; alpha(e) decreases strictly as e grows (more damping, less rebound);
    restitution_of_alpha(alpha(e)) = e within 1e-6 for e in 0.1 ... 0.95 (the bisection inverts
    the scaled Tsuji collision)."""
    assert alpha_from_restitution(1.0) == 0.0
    es = [0.1, 0.2, 0.35, 0.5, 0.65, 0.8, 0.9, 0.95]
    alphas = [alpha_from_restitution(e) for e in es]
    assert all(a > b for a, b in zip(alphas, alphas[1:]))
    assert alphas[-1] > 0.0
    for e, a in zip(es, alphas):
        assert restitution_of_alpha(a) == pytest.approx(e, abs=1e-6)
    for bad in (0.0, -0.1, 1.5):
        with pytest.raises(ValueError, match="restitution"):
            alpha_from_restitution(bad)

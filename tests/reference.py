"""Slow, obviously-correct numpy references for the engine's pair forces and impact theory.

Everything here loops over *all* element pairs (no neighbour list, no cells) and is written to be
read against docs/physics.md section 4, not to be fast.  The tests feed it the engine's own positions and
velocities and compare the results.

Contact law (docs/physics.md section 4; Jiang 2014 eqs. 4-7; Tsuji et al. 1992), n the unit normal from
i to j, delta = r_i + r_j - d > 0:

    F_n  = max(K delta^1.5 + alpha sqrt(m* K) delta^0.25 d(delta)/dt, 0),   K = 4/3 E* sqrt(R*)
    xi  <- rot(xi) + v_t dt,   F_t = -k_t xi - alpha sqrt(m* k_t) v_t,       k_t = 8 G* sqrt(R* delta)

discretised as the engine does (granfrag.physics.contact, module doc): the springs and the
tangential dashpot take the half-step velocity v; the normal dashpot is the impulse
(D(delta + dt/2 ddelta_p) - D(delta - dt/2 ddelta_p)) / dt of D = alpha sqrt(m* K) delta^1.25 / 1.25
(overlaps below 0 taken as 0; the lower end 0 when there was no overlap a step ago), at the
normal speed v_n = (v_p.n - dt/2 F_old.n / m* + dt/2 K delta^1.5 / m*) / (1 + dt/2 c_n / m*), v_p
the predicted velocity and F_old the pair's force at the previous evaluation.
    |F_t| <= mu F_n, and when capped xi = -F_t / k_t

The contact point lies on the centre line and divides it in the ratio r_i : r_j, so the levers are
a_i = r_i d / (r_i + r_j) and a_j = r_j d / (r_i + r_j) (a_i + a_j = d: the torques balance the
moment of the pair forces and angular momentum is conserved).  The relative velocity of the contact
points uses the same levers: v_rel = (v_j - v_i) - (a_i w_i + a_j w_j) x n.
"""
from __future__ import annotations

import math

import numpy as np


def reduced(a, b):
    """a b / (a + b): the effective radius R* or mass m* of two bodies."""
    return a * b / (a + b)


def hertz_peak_overlap(m_star, v, e_star, r_star):
    """delta_max = (15 m* v^2 / (16 E* sqrt(R*)))^(2/5) [m] (Johnson 1985, eq. 11.24)."""
    return (15.0 * m_star * v**2 / (16.0 * e_star * math.sqrt(r_star))) ** 0.4


def hertz_peak_force(m_star, v, e_star, r_star):
    """F_max = 4/3 E* sqrt(R*) delta_max^(3/2) [N]."""
    return 4.0 / 3.0 * e_star * math.sqrt(r_star) * hertz_peak_overlap(m_star, v, e_star, r_star) ** 1.5


def hertz_contact_time(m_star, v, e_star, r_star):
    """t_c = 2.868 (m*^2 / (R* E*^2 v))^(1/5) [s] (Johnson 1985, eq. 11.25)."""
    return 2.868 * (m_star**2 / (r_star * e_star**2 * v)) ** 0.2


#: Jiang et al. 2014 eq. 8 (after Meguro & Hakuno 1991), restated from the paper:
#: phi(x) = c0 + c1 x + c2 x^2 with x = log10(strain rate / rate unit).
PHI_TENSION_PAPER = (0.8743, -0.02987, 0.04379)
PHI_COMPRESSION_PAPER = (1.021, -0.05076, 0.02583)
#: docs/physics.md section 3 DECISION: x = log10(rate / 1e-6 1/s).
RATE_UNIT = 1.0e-6


def rate_factor(coefficients, strain_rate, rate_unit=RATE_UNIT):
    """phi(x) of eq. 8 at the normal strain rate [1/s], x held at the parabola's vertex
    -c1 / (2 c2) below it (docs/physics.md section 3 DECISION: strength never grows as the rate
    falls; the vertices are x = 0.341 for phi_t and 0.983 for phi_c)."""
    c0, c1, c2 = coefficients
    x = max(math.log10(strain_rate / rate_unit), -c1 / (2.0 * c2))
    return c0 + c1 * x + c2 * x * x


def bond_stiffness_elastic(young_modulus, poisson_ratio, r):
    """(k_n, k_s) [N/m] of the energy-equivalent close-packed lattice (docs/physics.md section 2):
    k_n = E r / (sqrt2 (1 - 2 nu)), k_s = k_n (1 - 4 nu) / (1 + nu)."""
    kn = young_modulus * r / (math.sqrt(2.0) * (1.0 - 2.0 * poisson_ratio))
    return kn, kn * (1.0 - 4.0 * poisson_ratio) / (1.0 + poisson_ratio)


def bond_stiffness_ratio(young_modulus, shear_ratio, r):
    """(k_n, k_s) [N/m] at k_s / k_n = a keeping E (docs/physics.md section 2):
    k_n = E r (4 + a) / (sqrt2 (2 + 3 a)), k_s = a k_n."""
    a = shear_ratio
    kn = young_modulus * r * (4.0 + a) / (math.sqrt(2.0) * (2.0 + 3.0 * a))
    return kn, a * kn


def derived_friction_tangent(tensile, compressive):
    """tan(phi_b) with sin(phi_b) = (F_c - F_t) / (F_c + F_t) (docs/physics.md section 3 DECISION;
    1/sqrt(3), 30 degrees, for the paper's 1.2 and 3.6 kN)."""
    s = (compressive - tensile) / (compressive + tensile)
    return s / math.sqrt(1.0 - s * s)


def rayleigh_time(radius, density, young_modulus, poisson_ratio):
    """dt_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766) [s], G = E / (2 (1 + nu))
    (docs/physics.md section 5; the Rayleigh-wave time of Li, Xu & Thornton 2005)."""
    shear_modulus = young_modulus / (2.0 * (1.0 + poisson_ratio))
    return math.pi * radius * math.sqrt(density / shear_modulus) / (0.1631 * poisson_ratio + 0.8766)


def bond_time(mass, kn, ks):
    """dt_b = min(sqrt(m / k_n), sqrt(0.4 m / k_s)) [s] (docs/physics.md section 5, AMENDED)."""
    return min(math.sqrt(mass / kn), math.sqrt(0.4 * mass / ks) if ks > 0 else math.inf)


#: docs/physics.md section 5 and docs/scenario.md: a dt above 0.25 of the critical step is refused,
#: "auto" takes 0.1 of it.
SAFE_FRACTION_DOC = 0.25
AUTO_FRACTION_DOC = 0.1


def all_pairs_contact_forces(x, v, w, radius, mass, material, e_star, g_star, alpha, mu, history,
                             dt, gravity=(0.0, 0.0, 0.0), v_pred=None, w_pred=None,
                             old_pair_force=None):
    """Force and torque on every element from every overlapping pair, by brute force.

    Parameters
    ----------
    x, v, w : (n, 3) float arrays
        Positions [m], velocities [m/s] and angular velocities [rad/s] at which forces are evaluated.
    radius, mass : (n,) float arrays
        r [m] and m [kg].
    material : (n,) int array
        Material id of each element, indexing ``e_star`` and ``g_star``.
    e_star, g_star : (m, m) float arrays
        Effective Young's and shear moduli [Pa] for each pair of materials.
    alpha, mu : float
        Tsuji damping coefficient alpha(e) and Coulomb friction coefficient.
    history : (n, n, 3) float array
        Tangential spring xi [m] of pair (i, j), i < j, from the previous evaluation; not modified.
    dt : float
        Time step [s] of the spring increment v_t dt.
    gravity : 3 floats
        Gravitational acceleration [m/s^2].
    v_pred, w_pred : (n, 3) float arrays, optional
        Predicted velocities for the normal dashpot (default: v and w).
    old_pair_force : (n, n, 3) float array, optional
        Force on j of pair (i, j), i < j, at the previous evaluation (default 0).

    Returns
    -------
    force, torque : (n, 3) float arrays
        Total force [N] and torque [N m] on each element (gravity included).
    new_history : (n, n, 3) float array
        The updated tangential springs (zero for pairs not in contact).
    pair_force : (n, n, 3) float array
        The force on j of each pair (i, j), i < j (zero for pairs not in contact).
    """
    x = np.asarray(x, dtype=float)
    n = len(x)
    I, J = np.triu_indices(n, 1)
    rel = x[J] - x[I]
    d = np.sqrt(np.sum(rel * rel, axis=1))
    reach = radius[I] + radius[J]
    active = d < reach
    I, J, rel, d, reach = I[active], J[active], rel[active], d[active], reach[active]
    nrm = rel / d[:, None]
    delta = reach - d
    a_i = radius[I] * d / reach
    a_j = radius[J] * d / reach
    arm = a_i[:, None] * w[I] + a_j[:, None] * w[J]
    v_rel = v[J] - v[I] - np.cross(arm, nrm)
    vn = np.sum(v_rel * nrm, axis=1)
    vt = v_rel - vn[:, None] * nrm
    v_pred = v if v_pred is None or dt == 0 else v_pred
    w_pred = w if w_pred is None or dt == 0 else w_pred
    arm_p = a_i[:, None] * w_pred[I] + a_j[:, None] * w_pred[J]
    vp_rel = v_pred[J] - v_pred[I] - np.cross(arm_p, nrm)
    vpn = np.sum(vp_rel * nrm, axis=1)
    es = e_star[material[I], material[J]]
    gs = g_star[material[I], material[J]]
    r_star = reduced(radius[I], radius[J])
    m_star = reduced(mass[I], mass[J])
    # normal: Hertz spring + Tsuji dashpot, clipped at zero (no attraction)
    k_hertz = 4.0 / 3.0 * es * np.sqrt(r_star)
    c0 = alpha * np.sqrt(m_star * k_hertz)
    if dt > 0:
        f_old = np.zeros(len(I)) if old_pair_force is None else np.sum(old_pair_force[I, J] * nrm, axis=1)
        h = 0.5 * dt
        vpn = (vpn - h * f_old / m_star + h * k_hertz * delta**1.5 / m_star) / (
            1.0 + h * c0 * delta**0.25 / m_star)
        upper = np.maximum(delta - 0.5 * dt * vpn, 0.0)
        lower = np.where(delta + dt * vn <= 0.0, 0.0, np.maximum(delta + 0.5 * dt * vpn, 0.0))
        f_damp = c0 * (upper**1.25 - lower**1.25) / (1.25 * dt)
    else:
        f_damp = c0 * delta**0.25 * (-vn)
    fn = np.maximum(k_hertz * delta**1.5 + f_damp, 0.0)
    # tangential spring: rotate into the tangent plane keeping its length, then increment
    xi = history[I, J].copy()
    length = np.sqrt(np.sum(xi * xi, axis=1))
    xi = xi - np.sum(xi * nrm, axis=1)[:, None] * nrm
    projected = np.sqrt(np.sum(xi * xi, axis=1))
    scale = np.divide(length, projected, out=np.zeros_like(length), where=projected > 0.0)
    xi = xi * scale[:, None]
    k_t = 8.0 * gs * np.sqrt(r_star * delta)
    xi = xi + vt * dt
    ft = -k_t[:, None] * xi - (alpha * np.sqrt(m_star * k_t))[:, None] * vt
    ft_norm = np.sqrt(np.sum(ft * ft, axis=1))
    cap = mu * fn
    slide = ft_norm > cap
    ft[slide] *= (cap[slide] / ft_norm[slide])[:, None]
    xi[slide] = -ft[slide] / k_t[slide, None]
    f_pair = fn[:, None] * nrm + ft  # the force on j; i feels -f_pair
    force = np.asarray(mass)[:, None] * np.asarray(gravity, dtype=float)[None, :]
    np.add.at(force, J, f_pair)
    np.add.at(force, I, -f_pair)
    moment = np.cross(nrm, f_pair)
    torque = np.zeros((n, 3))
    np.add.at(torque, I, -a_i[:, None] * moment)  # lever +a_i n, force -f_pair
    np.add.at(torque, J, -a_j[:, None] * moment)  # lever -a_j n, force +f_pair
    new_history = np.zeros_like(history)
    new_history[I, J] = xi
    pair_force = np.zeros_like(history)
    pair_force[I, J] = f_pair
    return force, torque, new_history, pair_force


def history_matrix(n, pair_i, pair_j, pair_history):
    """The engine's per-pair tangential springs as a dense (n, n, 3) array indexed [i, j], i < j."""
    h = np.zeros((n, n, 3))
    h[pair_i, pair_j] = pair_history
    return h

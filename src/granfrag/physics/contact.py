"""Hertz-Mindlin contact with a Tsuji dashpot and Coulomb friction (docs/physics.md section 4).

For overlap delta = r_i + r_j - d > 0 along the unit normal n (from i to j):

    normal      F_n = max(K delta^1.5 + c_n d(delta)/dt, 0),  K = 4/3 E* sqrt(R*),
                c_n = alpha(e) sqrt(m* K) delta^0.25                 (Jiang 2014 eq. 4; Tsuji 1992)
    tangential  xi <- rot(xi) + v_t dt,  F_t = -k_t xi - c_t v_t,  k_t = 8 G* sqrt(R* delta),
                c_t = alpha(e) sqrt(m* k_t)                          (Jiang 2014 eq. 6, dashpot fresh)
    Coulomb     |F_t| <= mu F_n; when capped, F_t is scaled and xi reset to -F_t / k_t   (eq. 7)

xi is the stored elastic tangential displacement [m]; rot() turns it into the current tangent plane
keeping its length.  The dashpot term is never stored (eq. 6 read literally accumulates it).
A wall is the body i with r_i = 0, w_i = 0, and R* = r_j, m* = m_j.

The discrete dashpot (DECISION, issue 12).  Velocity Verlet evaluates forces at t with the
half-step velocity v(t - dt/2), half a step late for a dashpot, and samples c_n ~ delta^0.25,
which is not smooth where the contact begins: at the automatic step (30-50 steps a contact) the
measured restitution then depended on where within a step the first touch fell (-8 % to -2 % of
e = 0.1, -2.6 % to +0.1 % of e = 0.3).  Two changes make it phase-free and nearly exact:

* the normal dashpot takes the overlap rate at t, not at t - dt/2: the integrator keeps beside v
  the predicted velocity v_p = v(t - dt/2) + dt/2 a(t - dt) (a without Cundall damping, which
  flips with sign(v)), and this contact's own share of a(t - dt), its old force over m*, is
  replaced by its new force with the dashpot taken implicitly:
  v_n = (v_p.n - h F_old.n / m* + h K delta^1.5 / m*) / (1 + h c_n / m*), h = dt/2.  An explicit
  prediction alone would be stable only for c_n dt / m* < 1 (the half-step one for < 2); the
  implicit self-term is stable at any damping.  The springs are still incremented with the
  half-step velocity, the exact centred difference of the positions, and the tangential dashpot
  keeps it too (restitution is a normal matter);
* the normal dashpot delivers over the step's kick window [t - dt/2, t + dt/2] the impulse of the
  continuous law, D(delta) = alpha sqrt(m* K) delta^1.25 / 1.25 being the time integral of
  c_n d(delta)/dt:  F_d = (D(delta + h r) - D(delta - h r)) / dt with r = -v_n, each overlap taken
  as 0 where negative, and the lower end 0 in the first step of a contact (no overlap a step ago:
  the contact began within the step), so the impulse between the first touch and the window is
  not lost.  Inside a contact F_d = c_n r to O(dt^2).

Measured (tests/physics/test_restitution.py): a cast-iron sphere on a rigid plane at the
automatic step (36 steps a contact), 20 phases of the first touch: -0.8 % to -0.2 % of e = 0.1,
within 0.1 % of e = 0.3 and 0.03 % of e = 0.9 and 0.95.  The remaining error falls as dt^2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from .restitution import alpha_from_restitution
from .tangent import rotate_into_plane

TANGENTIAL_MINDLIN = 0
TANGENTIAL_CONSTANT = 1


@dataclass(frozen=True)
class ContactLaw:
    """Parameters of the element-element contact law.

    Parameters
    ----------
    restitution : float
        Normal coefficient of restitution e in (0, 1] (default 0.5, docs/physics.md section 4).
    friction : float
        Coulomb friction coefficient mu >= 0 between elements (the paper: 0.1).
    tangential : str
        ``"mindlin"`` (k_t = 8 G* sqrt(R* delta)) or ``"constant"`` (k_t = ``tangential_stiffness``).
    tangential_stiffness : float
        k_t [N/m] for the constant model.
    """

    restitution: float = 0.5
    friction: float = 0.1
    tangential: str = "mindlin"
    tangential_stiffness: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 < self.restitution <= 1.0:
            raise ValueError(f"restitution = {self.restitution!r}: must lie in (0, 1]")
        if not self.friction >= 0.0:
            raise ValueError(f"friction = {self.friction!r}: must be >= 0")
        if self.tangential not in ("mindlin", "constant"):
            raise ValueError(f"tangential = {self.tangential!r}: must be 'mindlin' or 'constant'")
        if self.tangential == "constant" and not self.tangential_stiffness > 0.0:
            raise ValueError("tangential_stiffness must be > 0 N/m with tangential = 'constant'")

    @property
    def alpha(self) -> float:
        """Dimensionless damping coefficient alpha(e) of the Tsuji dashpot."""
        return alpha_from_restitution(self.restitution)

    @property
    def tangential_model(self) -> int:
        return TANGENTIAL_MINDLIN if self.tangential == "mindlin" else TANGENTIAL_CONSTANT


@njit(cache=True, error_model="numpy")
def hertz_mindlin_step(nx, ny, nz, delta, vx, vy, vz, vpx, vpy, vpz, f_old_n, e_star, g_star,
                       r_star, m_star, alpha, mu, kt_model, kt_const, xi_x, xi_y, xi_z, dt):
    """Force on body j of one Hertz-Mindlin contact, and the updated tangential spring.

    A pure function of scalars (the kernels keep their springs in arrays and store the result).

    Parameters
    ----------
    nx, ny, nz : float
        Unit normal from i to j.
    delta : float
        Overlap [m], > 0.
    vx, vy, vz : float
        Velocity of j's contact point relative to i's [m/s] at the half step (springs).
    vpx, vpy, vpz : float
        The same, predicted at the time of the forces [m/s] (dashpots; see the module doc).
    f_old_n : float
        This contact's normal force on j at the previous evaluation, along n [N] (0 if none): it
        is taken out of the prediction and replaced by the new force, the dashpot implicitly.
    e_star, g_star, r_star, m_star : float
        Effective modulus [Pa], shear modulus [Pa], radius [m] and mass [kg].
    alpha, mu : float
        Dashpot coefficient alpha(e) and friction coefficient.
    kt_model, kt_const : int, float
        Tangential stiffness model id and the constant k_t [N/m].
    xi_x, xi_y, xi_z : float
        Stored tangential displacement [m] before this step.
    dt : float
        Time step [s].

    Returns
    -------
    fx, fy, fz : float
        Force on j [N] (i feels the opposite).
    fn : float
        Normal force magnitude [N] (>= 0).
    power : float
        Power dissipated by the dashpots, the clipping and sliding [W].
    xi_x, xi_y, xi_z : float
        The tangential spring after this step [m].
    """
    if dt == 0.0:  # a force evaluation without a step (t = 0): no prediction to use
        vpx, vpy, vpz = vx, vy, vz
    vn = vx * nx + vy * ny + vz * nz
    vpn = vpx * nx + vpy * ny + vpz * nz
    sqrt_rd = math.sqrt(r_star * delta)
    # normal: Hertz spring + Tsuji dashpot, no attraction
    k_hertz = 4.0 / 3.0 * e_star * math.sqrt(r_star)
    f_elastic = k_hertz * delta * math.sqrt(delta)
    c0 = alpha * math.sqrt(m_star * k_hertz)
    ddelta = -vpn
    if dt > 0.0 and c0 > 0.0:
        # normal speed at t: the prediction with this contact's own old force replaced by its new
        # one, v_n = v_other + h (f_elastic - c_n v_n) / m*, solved for v_n (trapezoidal in the
        # dashpot, so stable at any c_n dt / m*; an explicit prediction is stable only below 1)
        h = 0.5 * dt
        c_n = c0 * math.sqrt(math.sqrt(delta))
        ddelta = -(vpn - h * f_old_n / m_star + h * f_elastic / m_star) / (1.0 + h * c_n / m_star)
        # the impulse of the continuous dashpot over the kick window, D = 0.8 c0 delta^1.25
        upper = delta + h * ddelta
        lower = delta - h * ddelta
        if delta + dt * vn <= 0.0:  # no overlap a step ago: the contact began within this step
            lower = 0.0
        f_damp = 0.0
        if upper > 0.0:
            f_damp = 0.8 * c0 * upper * math.sqrt(math.sqrt(upper))
        if lower > 0.0:
            f_damp -= 0.8 * c0 * lower * math.sqrt(math.sqrt(lower))
        f_damp /= dt
    else:
        f_damp = c0 * math.sqrt(math.sqrt(delta)) * ddelta
    fn = f_elastic + f_damp
    if fn < 0.0:
        fn = 0.0
    power = (fn - f_elastic) * ddelta
    # tangential relative velocity: half step (spring increment) and predicted (dashpot)
    tx = vx - vn * nx
    ty = vy - vn * ny
    tz = vz - vn * nz
    # rotate the stored spring into the current tangent plane, keeping its length
    xi_x, xi_y, xi_z = rotate_into_plane(xi_x, xi_y, xi_z, nx, ny, nz)
    if kt_model == TANGENTIAL_MINDLIN:
        k_t = 8.0 * g_star * sqrt_rd
    else:
        k_t = kt_const
    u_before = 0.5 * k_t * (xi_x * xi_x + xi_y * xi_y + xi_z * xi_z)
    xi_x += tx * dt
    xi_y += ty * dt
    xi_z += tz * dt
    c_t = alpha * math.sqrt(m_star * k_t)
    ftx = -k_t * xi_x - c_t * tx
    fty = -k_t * xi_y - c_t * ty
    ftz = -k_t * xi_z - c_t * tz
    ft = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
    cap = mu * fn
    sliding = ft > cap
    if sliding:
        scale = cap / ft if ft > 0.0 else 0.0
        ftx *= scale
        fty *= scale
        ftz *= scale
        xi_x = -ftx / k_t
        xi_y = -fty / k_t
        xi_z = -ftz / k_t
    u_after = 0.5 * k_t * (xi_x * xi_x + xi_y * xi_y + xi_z * xi_z)
    if dt > 0.0:
        if sliding:
            # the work rate of the capped force on j, -F_t . v_t, less what the spring stored
            power += -(ftx * tx + fty * ty + ftz * tz) - (u_after - u_before) / dt
        else:
            # sticking: the spring's work over the step, k_t (xi_old + xi_new) / 2 . v_t dt, is
            # exactly what it stored; only the dashpot dissipates.  (-F_t . v_t with the new
            # spring force alone would book k_t |v_t|^2 dt / 2 more every step.)
            power += c_t * (tx * tx + ty * ty + tz * tz)
    return fn * nx + ftx, fn * ny + fty, fn * nz + ftz, fn, power, xi_x, xi_y, xi_z


@njit(cache=True, error_model="numpy")
def hertz_mindlin(nx, ny, nz, delta, vx, vy, vz, e_star, g_star, r_star, m_star,
                  alpha, mu, kt_model, kt_const, xi, dt):
    """:func:`hertz_mindlin_step` with the tangential spring ``xi`` (float64[3]) updated in place
    and the predicted velocity equal to the half-step one.

    Returns (fx, fy, fz, fn, power): the force on j [N], the normal force [N], the dissipated
    power [W]."""
    fx, fy, fz, fn, power, xi[0], xi[1], xi[2] = hertz_mindlin_step(
        nx, ny, nz, delta, vx, vy, vz, vx, vy, vz, 0.0, e_star, g_star, r_star, m_star, alpha, mu,
        kt_model, kt_const, xi[0], xi[1], xi[2], dt)
    return fx, fy, fz, fn, power


@njit(cache=True, error_model="numpy")
def hertz_elastic_energy(delta, e_star, r_star):
    """Elastic energy [J] of a Hertz contact of overlap ``delta`` [m] > 0, E* [Pa] and R* [m]:
    U = 2/5 K delta^2.5, K = 4/3 E* sqrt(R*) (the integral of the force K delta^1.5; docs/physics.md
    sections 4 and 7), evaluated as delta^2 sqrt(delta).  The energies' bookkeeping and a breaking
    bond (the energy of the contact that takes over) both use it."""
    return 0.4 * 4.0 / 3.0 * e_star * math.sqrt(r_star) * delta * delta * math.sqrt(delta)

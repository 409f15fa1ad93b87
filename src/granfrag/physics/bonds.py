"""Breakable spring bonds between the elements of a grain (docs/physics.md sections 2 and 3).

A bond joins elements i and j (n from i to j, d = |x_j - x_i|, rest length d0) with

    normal   F_n = k_n (d - d0), positive in tension                         (Jiang 2014 eq. 3)
    shear    F_s <- twist(rot(F_s)) - k_s v_t dt, a 3-vector in the plane normal to n: the force
             j feels; rot() turns it into the new tangent plane, twist() about n by the pair's
             mean spin (w_i + w_j)/2 . n dt, and v_t is the tangential part of
             v_rel = (v_j - v_i) - s (r_i w_i + r_j w_j) x n
    torques  M_i = s r_i n x F_on_i,  M_j = -s r_j n x F_on_j,  s = d / (r_i + r_j)

(levers and twist as amended in docs/physics.md section 2: the levers add up to d, so a strained bond
conserves angular momentum to round-off, and a rigidly spinning bond carries its spring along)

and fails by the Mohr-Coulomb rule with a tension cut-off and a compression cap (section 3):

    tension      F_n >= F_t,    compression  -F_n >= F_c,    shear  |F_s| >= F_coh + tan(phi_b) max(-F_n, 0)

with the strain-rate factors of Jiang 2014 eq. 8 (after Meguro & Hakuno 1991), x = log10(rate/unit):

    phi_t = 0.8743 - 0.02987 x + 0.04379 x^2,   phi_c = 1.021 - 0.05076 x + 0.02583 x^2,
    F_t = phi_t F_t0,   F_c = phi_c F_c0,   F_coh = sqrt(phi_t phi_c) F_coh0,

x held at each polynomial's minimum below it.  Stiffness from (E, nu) by energy equivalence for a
close-packed lattice (12 bonds per element):

    k_n = E r / (sqrt(2) (1 - 2 nu)),   k_s = k_n (1 - 4 nu) / (1 + nu)          ("elastic", nu <= 1/4)
    k_n = E r (4 + a) / (sqrt(2) (2 + 3 a)),  k_s = a k_n,  nu_eff = (1 - a)/(4 + a)   ("ratio")
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

MODE_INTACT = 0
MODE_TENSION = 1
MODE_COMPRESSION = 2
MODE_SHEAR = 3
MODE_NAMES = {MODE_INTACT: "intact", MODE_TENSION: "tension",
              MODE_COMPRESSION: "compression", MODE_SHEAR: "shear"}

#: Coefficients (c0, c1, c2) of the rate factors phi = c0 + c1 x + c2 x^2 (Jiang 2014 eq. 8).
PHI_TENSION = (0.8743, -0.02987, 0.04379)
PHI_COMPRESSION = (1.021, -0.05076, 0.02583)


@dataclass(frozen=True)
class BondLaw:
    """Stiffness, strength and rate dependence of the bonds of one material.

    Parameters
    ----------
    stiffness : str
        ``"elastic"`` (k from E, nu), ``"ratio"`` (k_n from E and a = k_s/k_n) or ``"explicit"``.
    young_modulus, poisson_ratio : float
        E [Pa] and nu [-] of the bonded solid (modes "elastic" and "ratio").
    shear_ratio : float
        a = k_s / k_n > 0 (mode "ratio").
    normal_stiffness, shear_stiffness : float
        k_n, k_s [N/m] (mode "explicit").
    tensile_strength, compressive_strength, cohesion : float
        Static bond strengths F_t0, F_c0, F_coh0 [N] (the paper: 1.2, 3.6, 1.8 kN).
    friction_angle : float or None
        phi_b [rad]; None derives sin(phi_b) = (F_c0 - F_t0)/(F_c0 + F_t0) (DECISION, section 3).
    rate_dependent : bool
        Apply the strain-rate factors of eq. 8; False sets phi = 1.
    rate_unit : float
        Strain rate [1/s] at which x = 0 (DECISION: 1e-6 1/s).
    phi_tension, phi_compression : tuple of 3 floats
        Polynomial coefficients of phi_t(x), phi_c(x).
    damping_ratio : float
        Bond dashpot as a fraction of critical damping (default 0), never stored in the springs.
    """

    stiffness: str = "elastic"
    young_modulus: float = 1.0e9
    poisson_ratio: float = 0.2
    shear_ratio: float = 0.1
    normal_stiffness: float = 0.0
    shear_stiffness: float = 0.0
    tensile_strength: float = 1.2e3
    compressive_strength: float = 3.6e3
    cohesion: float = 1.8e3
    friction_angle: float | None = None
    rate_dependent: bool = True
    rate_unit: float = 1.0e-6
    phi_tension: tuple[float, float, float] = PHI_TENSION
    phi_compression: tuple[float, float, float] = PHI_COMPRESSION
    damping_ratio: float = 0.0

    def __post_init__(self) -> None:
        if self.stiffness not in ("elastic", "ratio", "explicit"):
            raise ValueError(f"stiffness = {self.stiffness!r}: must be 'elastic', 'ratio' or 'explicit'")
        if self.stiffness == "elastic" and self.poisson_ratio > 0.25:
            raise ValueError(
                f"poisson_ratio = {self.poisson_ratio!r} with stiffness = 'elastic': a lattice of "
                "normal and shear springs cannot exceed nu = 0.25 (k_s = k_n (1 - 4 nu)/(1 + nu) "
                "turns negative); use stiffness = 'ratio' with a shear_ratio > 0")
        if self.stiffness == "elastic" and not -1.0 < self.poisson_ratio:
            raise ValueError(f"poisson_ratio = {self.poisson_ratio!r}: must be > -1")
        if self.stiffness in ("elastic", "ratio") and not self.young_modulus > 0:
            raise ValueError(f"young_modulus = {self.young_modulus!r}: must be > 0 Pa")
        if self.stiffness == "ratio" and not self.shear_ratio > 0:
            raise ValueError(f"shear_ratio = {self.shear_ratio!r}: must be > 0")
        if self.stiffness == "explicit" and not (self.normal_stiffness > 0 and self.shear_stiffness > 0):
            raise ValueError("normal_stiffness and shear_stiffness must be > 0 N/m with stiffness = 'explicit'")
        for name in ("tensile_strength", "compressive_strength", "cohesion"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} = {getattr(self, name)!r}: must be > 0 N")
        if not self.rate_unit > 0:
            raise ValueError(f"rate_unit = {self.rate_unit!r}: must be > 0 1/s")
        if not 0 <= self.damping_ratio < 1:
            raise ValueError(f"damping_ratio = {self.damping_ratio!r}: must lie in [0, 1)")
        if self.rate_dependent:
            for name, c in (("phi_tension", self.phi_tension), ("phi_compression", self.phi_compression)):
                x = polynomial_minimum(c)
                if len(c) != 3 or not (c[2] > 0 and c[0] + c[1] * x + c[2] * x * x > 0):
                    raise ValueError(
                        f"{name} = {tuple(c)!r}: the strain-rate factor c0 + c1 x + c2 x^2 must "
                        "have c2 > 0 and a positive minimum (strength is held at that minimum "
                        "below it and may never vanish)")
        if self.friction_angle is not None and not 0 <= self.friction_angle < math.pi / 2:
            raise ValueError(f"friction_angle = {self.friction_angle!r}: must lie in [0, pi/2) rad")

    def stiffnesses(self, element_radius: float) -> tuple[float, float]:
        """(k_n, k_s) [N/m] for elements of radius ``element_radius`` [m]."""
        r = element_radius
        if self.stiffness == "explicit":
            return self.normal_stiffness, self.shear_stiffness
        if self.stiffness == "elastic":
            nu = self.poisson_ratio
            kn = self.young_modulus * r / (math.sqrt(2.0) * (1.0 - 2.0 * nu))
            return kn, kn * (1.0 - 4.0 * nu) / (1.0 + nu)
        a = self.shear_ratio
        kn = self.young_modulus * r * (4.0 + a) / (math.sqrt(2.0) * (2.0 + 3.0 * a))
        return kn, a * kn

    def effective_elasticity(self, element_radius: float) -> tuple[float, float]:
        """(E_eff [Pa], nu_eff) of a close-packed lattice with these springs (energy equivalence)."""
        kn, ks = self.stiffnesses(element_radius)
        a = ks / kn
        e_eff = kn * math.sqrt(2.0) * (2.0 + 3.0 * a) / (element_radius * (4.0 + a))
        return e_eff, (1.0 - a) / (4.0 + a)

    @property
    def tan_friction_angle(self) -> float:
        """tan(phi_b); by default sin(phi_b) = (F_c0 - F_t0) / (F_c0 + F_t0)."""
        if self.friction_angle is not None:
            return math.tan(self.friction_angle)
        s = (self.compressive_strength - self.tensile_strength) / (
            self.compressive_strength + self.tensile_strength)
        s = max(s, 0.0)
        return s / math.sqrt(1.0 - s * s)


    def strength_floors(self) -> tuple[float, float, float]:
        """Lowest F_t, F_c, F_coh [N] that any strain rate can give.

        With rate dependence the factors are held at their minima below x_min, so the floors are
        phi_t(x_min_t) F_t0, phi_c(x_min_c) F_c0 and sqrt of their product times F_coh0."""
        if not self.rate_dependent:
            return self.tensile_strength, self.compressive_strength, self.cohesion
        c, x = self.phi_tension, polynomial_minimum(self.phi_tension)
        phi_t = c[0] + c[1] * x + c[2] * x * x
        c, x = self.phi_compression, polynomial_minimum(self.phi_compression)
        phi_c = c[0] + c[1] * x + c[2] * x * x
        return (phi_t * self.tensile_strength, phi_c * self.compressive_strength,
                math.sqrt(phi_t * phi_c) * self.cohesion)


def polynomial_minimum(c: tuple[float, float, float]) -> float:
    """x at which c0 + c1 x + c2 x^2 is smallest (-inf when it has no minimum)."""
    return -c[1] / (2.0 * c[2]) if c[2] > 0 else -math.inf


@njit(cache=True, error_model="numpy")
def rate_factor(x, c0, c1, c2, x_min):
    """phi(x) = c0 + c1 x + c2 x^2 with x held at x_min below it (strength never grows as rate falls)."""
    if x < x_min:
        x = x_min
    return c0 + c1 * x + c2 * x * x


@njit(cache=True, error_model="numpy")
def rate_factors(rate, rate_unit, ct0, ct1, ct2, x_min_t, cc0, cc1, cc2, x_min_c):
    """(phi_t, phi_c) of Jiang 2014 eq. 8 at the bond strain rate ``rate`` = |d(d)/dt| / d0 [1/s]
    (docs/physics.md section 3, "Strain-rate dependence"): x = log10(rate / rate_unit), each
    polynomial c0 + c1 x + c2 x^2 held at its minimum x_min below it; a rate of 0 takes x at
    the minima."""
    xr = math.log10(rate / rate_unit) if rate > 0.0 else -1e300
    return (rate_factor(xr, ct0, ct1, ct2, x_min_t), rate_factor(xr, cc0, cc1, cc2, x_min_c))


@njit(cache=True, error_model="numpy")
def bond_strengths(phi_t, phi_c, f_t0, f_c0, f_coh0):
    """(F_t, F_c, F_coh) [N] = (phi_t F_t0, phi_c F_c0, sqrt(phi_t phi_c) F_coh0), the strengths
    at the rate factors phi_t, phi_c (docs/physics.md section 3; 1 and 1 give the static ones)."""
    return phi_t * f_t0, phi_c * f_c0, math.sqrt(phi_t * phi_c) * f_coh0


@njit(cache=True, error_model="numpy")
def shear_limit(fn, f_coh, tan_phi):
    """The Mohr-Coulomb shear strength [N] at the normal force ``fn`` [N, tension > 0]:
    F_coh + tan(phi_b) max(-F_n, 0), compression adding friction, tension none
    (docs/physics.md section 3)."""
    return f_coh + tan_phi * max(-fn, 0.0)


@njit(cache=True, error_model="numpy")
def failure_mode(fn, fs, f_t, f_c, f_coh, tan_phi):
    """Mohr-Coulomb failure with tension cut-off and compression cap (docs/physics.md section 3):
    tension F_n >= F_t, compression -F_n >= F_c, shear F_s >= :func:`shear_limit`, the first
    that applies, forces [N]; returns a MODE_* code."""
    if fn >= f_t:
        return MODE_TENSION
    if -fn >= f_c:
        return MODE_COMPRESSION
    if fs >= shear_limit(fn, f_coh, tan_phi):
        return MODE_SHEAR
    return MODE_INTACT


@njit(cache=True, error_model="numpy")
def may_fail(fn, fs2, f_t, f_c, f_coh, tan_phi):
    """False when a bond with normal force fn [N] and squared shear force fs2 [N^2] is surely
    inside the envelope of :func:`failure_mode` with these strengths [N] (the same test without
    a square root, a hair inside, 1e-12, so that sqrt(fs2) >= limit is never missed; False for a
    NaN force: the lanes test for one themselves).  Written without branches, so that a loop
    over vector lanes stays packed."""
    limit = shear_limit(fn, f_coh, tan_phi)
    return (fn >= f_t) | (-fn >= f_c) | (fs2 >= limit * limit * (1.0 - 1e-12))


@njit(cache=True, error_model="numpy")
def bond_springs(kn, ks, d, d0, sx, sy, sz, tx, ty, tz, dt):
    """The springs of an intact bond (Jiang 2014 eq. 3; docs/physics.md section 2): the normal
    force F_n = k_n (d - d0) [N, tension > 0] and the shear spring F_s <- F_s - k_s v_t dt [N],
    from the stored spring (sx, sy, sz) already turned into the current tangent plane and about n,
    the tangential relative velocity (tx, ty, tz) [m/s] and the step dt [s].

    Returns (F_n, F_s x, y, z, |F_s|^2 [N^2])."""
    fn = kn * (d - d0)  # Jiang 2014 eq. 3, total form, tension > 0
    sx -= ks * tx * dt
    sy -= ks * ty * dt
    sz -= ks * tz * dt
    return fn, sx, sy, sz, sx * sx + sy * sy + sz * sz


@njit(cache=True, error_model="numpy")
def bond_force(fn, nx, ny, nz, sx, sy, sz):
    """Force [N] of a bond's springs on j: -F_n n + F_s (the normal spring pulls j back towards i
    in tension, n from i to j; docs/physics.md section 2)."""
    return -fn * nx + sx, -fn * ny + sy, -fn * nz + sz


@njit(cache=True, error_model="numpy")
def bond_twist(wix, wiy, wiz, wjx, wjy, wjz, nx, ny, nz, dt):
    """The angle [rad] by which a bond's shear spring turns about n in a step dt [s], the pair's
    mean spin about n: theta = (w_i + w_j)/2 . n dt (docs/physics.md section 2, amended)."""
    return 0.5 * ((wix + wjx) * nx + (wiy + wjy) * ny + (wiz + wjz) * nz) * dt


@njit(cache=True, error_model="numpy")
def lever_moment(lever, nx, ny, nz, fx, fy, fz):
    """s n x F [N m / m]: the moment of a pair force F on j about the contact point per unit
    radius, with s = d / (r_i + r_j) (each element's torque is -r_k times it; docs/physics.md
    section 2, amended)."""
    return lever * (ny * fz - nz * fy), lever * (nz * fx - nx * fz), lever * (nx * fy - ny * fx)

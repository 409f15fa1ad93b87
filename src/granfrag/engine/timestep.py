"""The critical time step of an explicit DEM integration (docs/physics.md section 5).

Two limits: the Rayleigh-wave time of an element (Li et al. 2005; Thornton 2015, 2.6)

    dt_R = pi r sqrt(rho / G) / (0.1631 nu + 0.8766),

with rho the element's own density m / (4/3 pi r^3), and the period scale of the stiffest bond,
dt_b = min(sqrt(m / k_n), sqrt(I / (k_s r^2))) = min(sqrt(m / k_n), sqrt(0.4 m / k_s)) with m the
lighter element: the second term is the rotation of an element against its shear springs, which
is the fastest mode once k_s > 0.4 k_n (the AMENDED bond time of docs/physics.md section 5; an
element whose 12 bonds all twist it in phase has omega^2 = 40 k_s / m).  A dt above SAFE_FRACTION
of the smaller is refused; ``"auto"`` picks AUTO_FRACTION of it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SAFE_FRACTION = 0.25
AUTO_FRACTION = 0.1


@dataclass(frozen=True)
class TimeStepLimits:
    """The two critical time scales [s] of a system (inf where absent)."""

    rayleigh: float
    bond: float

    @property
    def critical(self) -> float:
        return min(self.rayleigh, self.bond)

    @property
    def stable_limit(self) -> float:
        """Largest dt accepted [s]."""
        return SAFE_FRACTION * self.critical

    @property
    def auto(self) -> float:
        """The dt chosen by ``dt = "auto"`` [s]."""
        return AUTO_FRACTION * self.critical


def time_step_limits(radius, mass, young_modulus, poisson_ratio, bond_i=None, bond_j=None,
                     bond_kn=None, bond_ks=None) -> TimeStepLimits:
    """Critical time scales for elements (per-element E [Pa], nu) and bonds (k_n, k_s [N/m])."""
    radius = np.asarray(radius, dtype=float)
    if radius.size == 0:
        return TimeStepLimits(math.inf, math.inf)
    rho = np.asarray(mass) / (4.0 / 3.0 * math.pi * radius**3)
    nu = np.asarray(poisson_ratio, dtype=float)
    shear = np.asarray(young_modulus, dtype=float) / (2.0 * (1.0 + nu))
    rayleigh = float(np.min(math.pi * radius * np.sqrt(rho / shear) / (0.1631 * nu + 0.8766)))
    bond = math.inf
    if bond_kn is not None and len(bond_kn) > 0:
        m = np.minimum(np.asarray(mass)[bond_i], np.asarray(mass)[bond_j])
        bond = float(np.min(np.sqrt(m / np.asarray(bond_kn))))
        if bond_ks is not None:
            ks = np.asarray(bond_ks, dtype=float)
            stiff = ks > 0
            if np.any(stiff):
                bond = min(bond, float(np.min(np.sqrt(0.4 * m[stiff] / ks[stiff]))))
    return TimeStepLimits(rayleigh, bond)


def resolve_time_step(dt, limits: TimeStepLimits) -> float:
    """Check a requested dt [s] (or ``"auto"``) against the limits; return the dt to use."""
    if isinstance(dt, str):
        if dt != "auto":
            raise ValueError(f"dt = {dt!r}: must be a positive number of seconds or 'auto'")
        return limits.auto
    dt = float(dt)
    if not dt > 0:
        raise ValueError(f"dt = {dt!r}: must be > 0 s")
    if dt > limits.stable_limit:
        raise ValueError(
            f"dt = {dt:.4g} s is above the stable limit {limits.stable_limit:.4g} s "
            f"({SAFE_FRACTION} x min(Rayleigh time {limits.rayleigh:.4g} s, "
            f"bond time min(sqrt(m/k_n), sqrt(0.4 m/k_s)) {limits.bond:.4g} s)); use a smaller dt or "
            "dt = 'auto'")
    return dt

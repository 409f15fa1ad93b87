"""Breakage energy: the specific energy given to a bed and the breakage index it buys
(docs/physics.md section 6).

The specific energy is the work done on the bed (the ``work`` of
:func:`granfrag.engine.energies.energies`: by the piston's load, or by walls driven at a
prescribed velocity) over the bed's mass, E = W / M [J/kg]; comminution quotes it in kWh/t:
1 kWh/t = 3.6e6 J / 1000 kg = 3600 J/kg (= 3.6 J/g).

The breakage index t grows with it as the JKMRC form (Narayanan & Whiten 1988; Napier-Munn et
al. 1996, eq. 4.5), t = A (1 - exp(-b E)), A [-] the index's limit and b [t/kWh] the rate
(E in kWh/t); :func:`fit_jkmrc` fits A and b by least squares.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: J/kg in one kWh/t.
J_PER_KG_PER_KWH_PER_T = 3.6e6 / 1000.0


def specific_energy(work: float, mass: float) -> float:
    """E = W / M [J/kg] (``work`` [J], ``mass`` [kg]; nan for a massless bed).

    >>> specific_energy(7.2, 2e-3)
    3600.0
    """
    return float(work) / float(mass) if mass > 0 else math.nan


def kwh_per_tonne(j_per_kg):
    """E [kWh/t] of E [J/kg].

    >>> kwh_per_tonne(3600.0)
    1.0
    """
    v = np.asarray(j_per_kg, dtype=float) / J_PER_KG_PER_KWH_PER_T
    return float(v) if v.ndim == 0 else v


@dataclass(frozen=True)
class JKMRCFit:
    """t = A (1 - exp(-b E)), E in kWh/t: A, b [t/kWh], their standard errors, A b (the slope at
    E = 0), the points used and the root-mean-square residual."""

    A: float
    b: float
    A_se: float
    b_se: float
    n: int
    rms: float

    @property
    def slope(self) -> float:
        return self.A * self.b

    def __call__(self, energy_kwh_t):
        return self.A * (1.0 - np.exp(-self.b * np.asarray(energy_kwh_t, dtype=float)))


def fit_jkmrc(energy_kwh_t, index) -> JKMRCFit | None:
    """Least-squares A, b of t = A (1 - exp(-b E)) over the finite pairs (E [kWh/t], t); A is held
    in (0, 1] (a mass fraction), b > 0.  None with fewer than 3 points or no spread in E."""
    from scipy.optimize import curve_fit

    e = np.asarray(energy_kwh_t, dtype=float)
    t = np.asarray(index, dtype=float)
    ok = np.isfinite(e) & np.isfinite(t) & (e > 0)
    e, t = e[ok], t[ok]
    if len(e) < 3 or np.ptp(e) <= 0:
        return None

    def model(x, a, b):
        return a * (1.0 - np.exp(-b * x))

    a0 = min(max(float(t.max()) * 1.2, 1e-3), 1.0)
    slope = float(np.sum(e * t) / np.sum(e * e))  # t ~ A b E at small E
    b0 = max(slope / a0, 1e-6)
    try:
        p, cov = curve_fit(model, e, t, p0=[a0, b0], bounds=([1e-9, 1e-12], [1.0, np.inf]),
                           maxfev=20000)
    except (RuntimeError, ValueError):
        return None
    se = np.sqrt(np.diag(cov)) if np.all(np.isfinite(cov)) else np.array([math.nan, math.nan])
    rms = float(np.sqrt(np.mean((model(e, *p) - t) ** 2)))
    return JKMRCFit(A=float(p[0]), b=float(p[1]), A_se=float(se[0]), b_se=float(se[1]),
                    n=len(e), rms=rms)

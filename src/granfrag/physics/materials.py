"""Elastic materials and the effective moduli of a Hertz contact.

A :class:`Material` is a frozen record of Young's modulus E [Pa], Poisson's ratio nu [-] and density
rho [kg/m^3].  Contacts use the effective moduli of Hertz-Mindlin theory (Johnson 1985, ch. 4 and 7):

    1/E* = (1 - nu_i^2)/E_i + (1 - nu_j^2)/E_j,
    1/G* = (2 - nu_i)/G_i + (2 - nu_j)/G_j,     G = E / (2 (1 + nu)).

A rigid body (E = inf) contributes nothing to either sum.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Material:
    """An isotropic elastic material.

    Parameters
    ----------
    young_modulus : float
        E [Pa], > 0; ``math.inf`` for a rigid wall.
    poisson_ratio : float
        nu [-], in (-1, 0.5).
    density : float
        rho [kg/m^3], > 0 (unused for walls).
    """

    young_modulus: float
    poisson_ratio: float
    density: float = 1.0

    def __post_init__(self) -> None:
        if not self.young_modulus > 0:
            raise ValueError(f"young_modulus = {self.young_modulus!r}: must be > 0 Pa")
        if not -1.0 < self.poisson_ratio < 0.5:
            raise ValueError(f"poisson_ratio = {self.poisson_ratio!r}: must lie in (-1, 0.5)")
        if not self.density > 0:
            raise ValueError(f"density = {self.density!r}: must be > 0 kg/m^3")

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.young_modulus / (2.0 * (1.0 + self.poisson_ratio))

    def hertz_compliance(self) -> float:
        """(1 - nu^2) / E [1/Pa], this body's share of 1/E*."""
        if math.isinf(self.young_modulus):
            return 0.0
        return (1.0 - self.poisson_ratio**2) / self.young_modulus

    def mindlin_compliance(self) -> float:
        """(2 - nu) / G [1/Pa], this body's share of 1/G*."""
        if math.isinf(self.young_modulus):
            return 0.0
        return (2.0 - self.poisson_ratio) / self.shear_modulus


def effective_moduli(a: Material, b: Material) -> tuple[float, float]:
    """Return (E*, G*) [Pa] for a contact between bodies of materials ``a`` and ``b``.

    >>> glass = Material(48e9, 0.20, 2800.0)
    >>> round(effective_moduli(glass, glass)[0] / 1e9, 3)
    25.0
    """
    ce = a.hertz_compliance() + b.hertz_compliance()
    cg = a.mindlin_compliance() + b.mindlin_compliance()
    if ce == 0.0 or cg == 0.0:
        raise ValueError("a contact between two rigid bodies has no finite stiffness")
    return 1.0 / ce, 1.0 / cg


def pair_tables(materials: list[Material]) -> tuple[np.ndarray, np.ndarray]:
    """E* and G* for every pair of material ids, as two (m, m) float64 tables [Pa]."""
    m = len(materials)
    e_star = np.zeros((m, m))
    g_star = np.zeros((m, m))
    for p in range(m):
        for q in range(m):
            e_star[p, q], g_star[p, q] = effective_moduli(materials[p], materials[q])
    return e_star, g_star

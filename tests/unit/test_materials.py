"""The effective moduli of a contact (docs/physics.md section 4), by hand.

    1/E* = (1 - nu_i^2)/E_i + (1 - nu_j^2)/E_j,   1/G* = (2 - nu_i)/G_i + (2 - nu_j)/G_j,
    G = E / (2 (1 + nu))   (Johnson 1985, eqs. 4.22 and 7.42; Mindlin 1949).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from granfrag.physics.materials import Material, effective_moduli, pair_tables

GLASS = Material(48e9, 0.20, 2800.0)
STEEL = Material(210e9, 0.30, 7850.0)


def test_glass_on_glass_by_hand():
    """E* = 48e9 / (2 x 0.96) = 25.0 GPa; G = 48e9 / 2.4 = 20 GPa, G* = 20e9 / (2 x 1.8) =
    5.556 GPa (to 1e-12)."""
    e_star, g_star = effective_moduli(GLASS, GLASS)
    assert e_star == pytest.approx(48e9 / (2.0 * 0.96), rel=1e-12)
    assert g_star == pytest.approx(20e9 / (2.0 * 1.8), rel=1e-12)


def test_glass_on_steel_and_on_a_rigid_wall_by_hand():
    """Unequal bodies: each side's share added (the same whichever side is first); a rigid wall
    (E = inf) adds nothing: E* = E / (1 - nu^2), G* = G / (2 - nu) of the glass alone."""
    g_glass, g_steel = 48e9 / 2.4, 210e9 / 2.6
    e_star, g_star = effective_moduli(GLASS, STEEL)
    assert e_star == pytest.approx(1.0 / (0.96 / 48e9 + 0.91 / 210e9), rel=1e-12)
    assert g_star == pytest.approx(1.0 / (1.8 / g_glass + 1.7 / g_steel), rel=1e-12)
    assert effective_moduli(STEEL, GLASS) == pytest.approx((e_star, g_star), rel=1e-15)
    rigid = Material(math.inf, 0.3, 7850.0)
    assert effective_moduli(GLASS, rigid) == pytest.approx((48e9 / 0.96, g_glass / 1.8), rel=1e-12)
    with pytest.raises(ValueError, match="rigid"):
        effective_moduli(rigid, rigid)


def test_pair_tables_are_symmetric_and_hold_each_pair():
    e_star, g_star = pair_tables([GLASS, STEEL])
    assert np.array_equal(e_star, e_star.T) and np.array_equal(g_star, g_star.T)
    assert (e_star[0, 1], g_star[0, 1]) == effective_moduli(GLASS, STEEL)
    assert (e_star[1, 1], g_star[1, 1]) == effective_moduli(STEEL, STEEL)

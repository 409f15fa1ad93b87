"""Specific energy units and the JKMRC fit (granfrag.analysis.breakage)."""
import numpy as np
import pytest

from granfrag.analysis.breakage import (J_PER_KG_PER_KWH_PER_T, fit_jkmrc, kwh_per_tonne,
                                        specific_energy)


def test_units_of_specific_energy():
    """1 kWh = 3.6e6 J and 1 t = 1000 kg, so 1 kWh/t = 3600 J/kg = 3.6 J/g."""
    assert J_PER_KG_PER_KWH_PER_T == 3600.0
    assert specific_energy(3.6, 1e-3) == pytest.approx(3600.0, rel=1e-15)  # 3.6 J on 1 g
    assert kwh_per_tonne(3600.0) == 1.0
    np.testing.assert_allclose(kwh_per_tonne(np.array([0.0, 36.0, 7200.0])), [0.0, 0.01, 2.0])
    assert np.isnan(specific_energy(1.0, 0.0))


def test_jkmrc_parameters_recovered():
    """t = 0.45 (1 - exp(-0.9 E)) on E = 0.1 .. 5 kWh/t with 0.002 of noise: A and b within
    3 standard errors and within 2 %; noiseless points give them to 1e-6."""
    e = np.linspace(0.1, 5.0, 12)
    t = 0.45 * (1 - np.exp(-0.9 * e))
    exact = fit_jkmrc(e, t)
    assert exact.A == pytest.approx(0.45, rel=1e-6) and exact.b == pytest.approx(0.9, rel=1e-6)
    rng = np.random.default_rng(2)
    fit = fit_jkmrc(e, t + rng.normal(0, 0.002, len(e)))
    assert abs(fit.A - 0.45) < 3 * fit.A_se and abs(fit.b - 0.9) < 3 * fit.b_se
    assert fit.A == pytest.approx(0.45, rel=0.02) and fit.b == pytest.approx(0.9, rel=0.02)
    assert fit.slope == pytest.approx(fit.A * fit.b)
    assert fit(0.0) == 0.0


def test_jkmrc_needs_three_points_with_spread():
    assert fit_jkmrc([1.0, 2.0], [0.1, 0.2]) is None
    assert fit_jkmrc([1.0, 1.0, 1.0], [0.1, 0.2, 0.3]) is None
    assert fit_jkmrc([0.0, np.nan, 1.0, 2.0], [0.0, 0.1, 0.2, 0.3]) is None

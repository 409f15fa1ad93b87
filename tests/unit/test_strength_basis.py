"""Strength bases of Jiang 2014 eq. 8 (docs/physics.md section 3): F0 = f, f r or f r^2, and what
validate shows of them (forces, failure strains with shear against k_s, rate factors)."""
import math
import tomllib

import pytest
from scenarios import TINY_BED

from granfrag.physics.bonds import BondLaw
from granfrag.scenario import derived_quantities, parse_scenario
from granfrag.scenario.derived import rate_factors
from granfrag.scenario.records import bond_law

TAIL = "[piston]\nmass = 0.01\ntable = [[0.0, 0.0]]\n[run]\nduration = 1e-4\n"


def scenario(basis: str):
    text = TINY_BED.replace('[bond]\n', f'[bond]\nstrength_basis = "{basis}"\n') + TAIL
    return parse_scenario(tomllib.loads(text))


@pytest.mark.parametrize("basis, power", [("force", 0), ("per_radius", 1), ("per_area", 2)])
def test_bases_give_the_stated_forces(basis, power):
    """TINY_BED prints f_t = 12, f_c = 36, f_coh = 18 with r = 1 mm."""
    law = bond_law(scenario(basis))
    r = 1e-3
    assert law.tensile_strength == pytest.approx(12.0 * r ** power, rel=1e-15)
    assert law.compressive_strength == pytest.approx(36.0 * r ** power, rel=1e-15)
    assert law.cohesion == pytest.approx(18.0 * r ** power, rel=1e-15)


def test_paper_reading_per_radius():
    """The paper's 1200 / 3600 / 1800 per metre of r = 1.08 mm: 1.296, 3.888, 1.944 N, failing at
    a tensile strain F_t0 / (k_n 2r) = 4.4e-4 with k_n = E r (4 + a)/(sqrt2 (2 + 3a)), a = 0.1."""
    from pathlib import Path

    from granfrag.scenario import load_scenario

    scn = load_scenario(Path(__file__).resolve().parents[2] / "examples" / "paper_2014.toml")
    law = bond_law(scn)
    assert (law.tensile_strength, law.compressive_strength, law.cohesion) == pytest.approx(
        (1.296, 3.888, 1.944), rel=1e-12)
    d = derived_quantities(scn)
    r, a = 1.08e-3, 0.1
    kn = 1e9 * r * (4 + a) / (math.sqrt(2) * (2 + 3 * a))
    assert d.failure_strain["tension"] == pytest.approx(1.296 / (kn * 2 * r), rel=1e-12)
    assert d.failure_strain["tension"] == pytest.approx(4.4e-4, rel=0.01)
    assert d.failure_strain["shear"] == pytest.approx(1.944 / (a * kn * 2 * r), rel=1e-12)
    assert d.strength_basis == "per_radius"


def test_rate_factors_shown_by_validate():
    """phi at 1, 10, 100 1/s with x = log10(rate / 1e-6 1/s) = 6, 7, 8."""
    law = BondLaw()
    for rate, x in ((1.0, 6.0), (10.0, 7.0), (100.0, 8.0)):
        pt, pc, ps = rate_factors(law, rate)
        assert pt == pytest.approx(0.8743 - 0.02987 * x + 0.04379 * x * x, rel=1e-12)
        assert pc == pytest.approx(1.021 - 0.05076 * x + 0.02583 * x * x, rel=1e-12)
        assert ps == pytest.approx(math.sqrt(pt * pc), rel=1e-12)
    d = derived_quantities(scenario("per_area"))
    assert set(d.rate_factors) == {1.0, 10.0, 100.0}
    text = dict(d.lines())
    assert any("per_area: F0 = f r^2" in k for k in text)

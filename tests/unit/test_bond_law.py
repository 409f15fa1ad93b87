"""BondLaw: the three stiffness modes, the effective (E, nu) they imply, strengths, rate factors."""
import math

import numpy as np
import pytest

from granfrag.physics.bonds import (MODE_COMPRESSION, MODE_INTACT, MODE_SHEAR, MODE_TENSION,
                                    PHI_COMPRESSION, PHI_TENSION, BondLaw, failure_mode,
                                    polynomial_minimum, rate_factor)

R = 1e-3


def _voigt_moduli(kn, ks, r, samples=40000):
    """Independent check of the energy equivalence: a close-packed lattice (12 bonds of length
    2 r per element, volume 4 sqrt(2) r^3 per element) under a uniform strain, bond directions
    averaged over the sphere (Fibonacci points).  W = (N L^2 / 4 V) <k_n (n.e.n)^2 + k_s |e n -
    (n.e.n) n|^2>.  Uniaxial strain e = e1 e1 gives W = lambda/2 + mu; shear e = (e1 e2 + e2 e1)/2
    gives W = mu/2."""
    k = np.arange(samples) + 0.5
    z = 1 - 2 * k / samples
    phi = math.pi * (1 + 5 ** 0.5) * k
    n = np.column_stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z])
    pref = 12 * (2 * r) ** 2 / (4 * 4 * math.sqrt(2) * r ** 3)

    def energy(eps):
        en = n @ eps
        nn = np.einsum("ij,ij->i", en, n)
        return pref * np.mean(kn * nn ** 2 + ks * (np.einsum("ij,ij->i", en, en) - nn ** 2))

    uni = np.zeros((3, 3))
    uni[0, 0] = 1.0
    shear = np.zeros((3, 3))
    shear[0, 1] = shear[1, 0] = 0.5
    mu = 2 * energy(shear)
    lam = 2 * (energy(uni) - mu)
    return mu * (3 * lam + 2 * mu) / (lam + mu), lam / (2 * (lam + mu))


def test_elastic_mode_formulas_and_round_trip():
    """k_n = E r / (sqrt 2 (1 - 2 nu)), k_s = k_n (1 - 4 nu)/(1 + nu); effective (E, nu) returns
    the input to 1e-12; the independent Voigt average agrees to 1e-4."""
    law = BondLaw(stiffness="elastic", young_modulus=30e9, poisson_ratio=0.2)
    kn, ks = law.stiffnesses(R)
    assert kn == pytest.approx(30e9 * R / (math.sqrt(2) * 0.6), rel=1e-14)
    assert ks == pytest.approx(kn * 0.2 / 1.2, rel=1e-14)
    e, nu = law.effective_elasticity(R)
    assert e == pytest.approx(30e9, rel=1e-12) and nu == pytest.approx(0.2, rel=1e-12)
    e_v, nu_v = _voigt_moduli(kn, ks, R)
    assert e_v == pytest.approx(30e9, rel=1e-4) and nu_v == pytest.approx(0.2, rel=1e-4)


def test_elastic_mode_refuses_nu_above_quarter():
    """nu > 0.25 would make k_s < 0: refused with a message naming the lattice limit and the fix."""
    with pytest.raises(ValueError, match=r"0\.25.*ratio"):
        BondLaw(stiffness="elastic", young_modulus=30e9, poisson_ratio=0.26)
    kn, ks = BondLaw(stiffness="elastic", young_modulus=30e9, poisson_ratio=0.25).stiffnesses(R)
    assert ks == 0.0 and kn > 0


@pytest.mark.parametrize("a", [0.1, 0.5, 1.0, 2.0])
def test_ratio_mode_keeps_E(a):
    """k_n = E r (4 + a) / (sqrt 2 (2 + 3 a)), k_s = a k_n: E_eff = E, nu_eff = (1 - a)/(4 + a)
    (a = 0.1: 0.2195, the paper's scenario); the Voigt average agrees to 1e-4."""
    law = BondLaw(stiffness="ratio", young_modulus=30e9, shear_ratio=a)
    kn, ks = law.stiffnesses(R)
    assert ks == pytest.approx(a * kn, rel=1e-14)
    assert kn == pytest.approx(30e9 * R * (4 + a) / (math.sqrt(2) * (2 + 3 * a)), rel=1e-14)
    e, nu = law.effective_elasticity(R)
    assert e == pytest.approx(30e9, rel=1e-12)
    assert nu == pytest.approx((1 - a) / (4 + a), rel=1e-12)
    e_v, nu_v = _voigt_moduli(kn, ks, R)
    assert e_v == pytest.approx(30e9, rel=1e-4) and nu_v == pytest.approx(nu, abs=1e-4)
    if a == 0.1:
        assert nu == pytest.approx(0.2195, abs=1e-4)


def test_explicit_mode_and_validation():
    """Explicit k_n, k_s are returned as given, whatever r; bad parameters are refused."""
    law = BondLaw(stiffness="explicit", normal_stiffness=2e6, shear_stiffness=5e5)
    assert law.stiffnesses(R) == (2e6, 5e5) == law.stiffnesses(7 * R)
    e, nu = law.effective_elasticity(R)
    assert nu == pytest.approx(0.75 / 4.25)
    assert e == pytest.approx(2e6 * math.sqrt(2) * 2.75 / (R * 4.25))
    for bad in (dict(stiffness="stiff"), dict(stiffness="explicit"),
                dict(stiffness="ratio", shear_ratio=0.0), dict(tensile_strength=0.0),
                dict(rate_unit=0.0), dict(damping_ratio=1.0), dict(friction_angle=2.0)):
        with pytest.raises(ValueError):
            BondLaw(**bad)


def test_friction_angle_default_from_strengths():
    """sin(phi_b) = (F_c - F_t)/(F_c + F_t): 1.2 / 3.6 kN give 30 deg, tan = 1/sqrt 3; 0 is pure
    cohesion; an explicit angle is used as given."""
    assert BondLaw().tan_friction_angle == pytest.approx(1 / math.sqrt(3), rel=1e-12)
    assert BondLaw(friction_angle=0.0).tan_friction_angle == 0.0
    assert BondLaw(friction_angle=0.3).tan_friction_angle == pytest.approx(math.tan(0.3))


def test_rate_factors():
    """phi_t = 0.8743 - 0.02987 x + 0.04379 x^2 held at its minimum x = 0.341 below it; phi_c
    likewise at x = 0.983.  Values at x = 0, 3, 6 (1, 1e3, 1e6 x the microstrain/s unit)."""
    xt = polynomial_minimum(PHI_TENSION)
    xc = polynomial_minimum(PHI_COMPRESSION)
    assert xt == pytest.approx(0.02987 / (2 * 0.04379)) and xt == pytest.approx(0.341, abs=1e-3)
    assert xc == pytest.approx(0.05076 / (2 * 0.02583)) and xc == pytest.approx(0.983, abs=1e-3)
    pt = lambda x: 0.8743 - 0.02987 * x + 0.04379 * x * x
    for x in (-5.0, 0.0, 0.2):
        assert rate_factor(x, *PHI_TENSION, xt) == pytest.approx(pt(xt), rel=1e-14)
    for x in (3.0, 6.0):
        assert rate_factor(x, *PHI_TENSION, xt) == pytest.approx(pt(x), rel=1e-14)
    assert rate_factor(6.0, *PHI_TENSION, xt) == pytest.approx(2.2715, abs=1e-4)
    assert rate_factor(0.0, *PHI_COMPRESSION, xc) == pytest.approx(
        1.021 - 0.05076 * xc + 0.02583 * xc * xc, rel=1e-14)


def test_failure_mode_cases():
    """Mohr-Coulomb with tension cut-off (F_t = 1.2 kN), compression cap (3.6 kN) and shear line
    F_s = 1.8 kN + tan(30 deg) max(-F_n, 0); each limit is reached exactly at its value (>=)."""
    t = 1 / math.sqrt(3)
    args = (1.2e3, 3.6e3, 1.8e3, t)
    assert failure_mode(1.2e3, 0.0, *args) == MODE_TENSION
    assert failure_mode(1.19e3, 0.0, *args) == MODE_INTACT
    assert failure_mode(-3.6e3, 0.0, *args) == MODE_COMPRESSION
    assert failure_mode(0.0, 1.8e3, *args) == MODE_SHEAR
    assert failure_mode(500.0, 1.8e3, *args) == MODE_SHEAR       # tension gives no friction
    assert failure_mode(-1e3, 1.8e3 + 1e3 * t - 1.0, *args) == MODE_INTACT
    assert failure_mode(-1e3, 1.8e3 + 1e3 * t, *args) == MODE_SHEAR

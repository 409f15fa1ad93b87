"""What a scenario implies before any run: counts, stiffnesses, masses, the time step, failure measures.

:func:`derived_quantities` gives what ``granfrag validate`` prints: element and bond counts, the
spring stiffnesses, the lattice's effective E and nu, masses, the time step and its stable limit,
the bond strain at each failure limit F / (k_n d0) and the Hertz overlap at each bond strength
relative to r, with warnings where they are physically doubtful.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..engine.builder import SystemBuilder
from ..engine.timestep import resolve_time_step, time_step_limits
from ..geometry.grains import add_grains
from ..physics.bonds import polynomial_minimum, rate_factor
from ..physics.materials import effective_moduli
from . import records
from .schema import Scenario

#: Warning thresholds of :func:`derived_quantities`.
MAX_FAILURE_STRAIN = 0.10   # bond strain at a failure limit above this is doubtful for a brittle solid
MAX_OVERLAP_RATIO = 0.30    # Hertz overlap / r above this is beyond the small-strain Hertz theory


@dataclass
class Derived:
    """What a scenario implies, before any run (all SI)."""

    elements_per_grain: int
    bonds_per_grain: int
    elements: int
    bonds: int
    k_n: float
    k_s: float
    e_eff: float
    nu_eff: float
    grain_mass: float
    element_mass: float
    dt: float
    dt_stable_limit: float
    dt_rayleigh: float
    dt_bond: float
    steps: int
    failure_strain: dict[str, float]
    overlap_ratio: dict[str, float]
    load_peak: float
    load_unit: str
    strength_basis: str = "force"
    strengths: dict[str, float] = field(default_factory=dict)
    rate_factors: dict[float, tuple[float, float, float]] = field(default_factory=dict)
    disorder: str = ""
    warnings: list[str] = field(default_factory=list)
    rate_dependent: bool = False

    def lines(self) -> list[tuple[str, str]]:
        """(label, formatted value) pairs for printing."""
        f = self.failure_strain
        o = self.overlap_ratio
        return [
            ("elements", f"{self.elements} ({self.elements_per_grain} per grain)"),
            ("bonds", f"{self.bonds} ({self.bonds_per_grain} per grain)"),
            ("k_n, k_s", f"{self.k_n:.4g} N/m, {self.k_s:.4g} N/m (k_s/k_n = {self.k_s / self.k_n:.3g})"),
            ("E_eff, nu_eff", f"{self.e_eff:.4g} Pa, {self.nu_eff:.4g} (close-packed lattice)"),
            ("grain mass, element mass", f"{self.grain_mass:.4g} kg, {self.element_mass:.4g} kg"),
            ("dt", f"{self.dt:.4g} s (stable limit {self.dt_stable_limit:.4g} s; Rayleigh "
                   f"{self.dt_rayleigh:.4g} s, bond min(sqrt(m/k_n), sqrt(0.4 m/k_s)) "
                   f"{self.dt_bond:.4g} s)"),
            ("steps", f"{self.steps}"),
            ("bond strengths F0 (" + BASIS_TEXT[self.strength_basis] + ")",
             ", ".join(f"{k} {v:.4g} N" for k, v in self.strengths.items())),
            ("bond strain at failure F0/(k d0)",
             ", ".join(f"{k} {v:.3g}" for k, v in f.items()) + " (shear against k_s)"),
            ("rate factors phi_t, phi_c, sqrt(phi_t phi_c)",
             "; ".join(f"{rate:g}/s: {pt:.3g}, {pc:.3g}, {ps:.3g}"
                       for rate, (pt, pc, ps) in self.rate_factors.items())
             + (RATE_STEP_NOTE if self.rate_dependent else "")),
            ("Hertz overlap at bond strength / r",
             ", ".join(f"{k} {v:.3g}" for k, v in o.items())),
            ("peak piston drive", f"{self.load_peak:.4g} {self.load_unit}"),
        ] + ([("strength disorder", self.disorder)] if self.disorder else [])


def disorder_text(scn: Scenario) -> str:
    """What ``bond.disorder`` draws (docs/physics.md section 3): the mean-1 Weibull factors'
    standard deviation sd = (Gamma(1 + 2/m) / Gamma(1 + 1/m)^2 - 1)^(1/2) and their 5th and 95th
    percentiles (-ln(1 - p))^(1/m) / Gamma(1 + 1/m); "" without disorder."""
    b = scn.bond
    if b.disorder == "none":
        return ""
    m = b.disorder_modulus
    g1 = math.gamma(1.0 + 1.0 / m)
    sd = math.sqrt(math.gamma(1.0 + 2.0 / m) / g1 ** 2 - 1.0)
    lo, hi = ((-math.log(1.0 - p)) ** (1.0 / m) / g1 for p in (0.05, 0.95))
    where = "each bond its own" if b.disorder == "bond" else "one per grain, on all its bonds"
    return (f"{where} strength factor, Weibull m_b = {m:g}: mean 1, sd {sd:.3g}, 5-95 % "
            f"{lo:.3g} to {hi:.3g} (disordered grains leave the vector lanes: the same bits, "
            "slower)")


BASIS_TEXT = {"force": "strength_basis = force: F0 = f",
              "per_radius": "strength_basis = per_radius: F0 = f r",
              "per_area": "strength_basis = per_area: F0 = f r^2"}

#: Bond strain rates [1/s] at which ``validate`` shows the rate factors of eq. 8.
SHOWN_RATES = (1.0, 10.0, 100.0)
#: What ``validate`` adds to the rate factors of a rate-dependent law (measured 2026-12-25).
RATE_STEP_NOTE = (" (at each bond's instantaneous rate, so results move with dt: the paper's "
                  "broken bonds by about 4 % a halving; docs/physics.md section 3)")


def rate_factors(law, rate: float) -> tuple[float, float, float]:
    """(phi_t, phi_c, sqrt(phi_t phi_c)) of Jiang 2014 eq. 8 at bond strain rate ``rate`` [1/s]
    (1 each when the law is rate independent)."""
    if not law.rate_dependent:
        return 1.0, 1.0, 1.0
    x = math.log10(rate / law.rate_unit)
    pt = rate_factor(x, *law.phi_tension, polynomial_minimum(law.phi_tension))
    pc = rate_factor(x, *law.phi_compression, polynomial_minimum(law.phi_compression))
    return float(pt), float(pc), math.sqrt(pt * pc)


def hertz_overlap(force: float, e_star: float, r_star: float) -> float:
    """Overlap delta [m] at which a Hertz contact carries ``force`` [N]:
    F = 4/3 E* sqrt(R*) delta^1.5  (Johnson 1985, eq. 4.22)."""
    return (force / (4.0 / 3.0 * e_star * math.sqrt(r_star))) ** (2.0 / 3.0)


def one_grain(scn: Scenario):
    """A scratch builder holding one grain of the scenario at the origin, and its GrainSet."""
    b = SystemBuilder(gravity=(0.0, 0.0, 0.0), contact=records.contact_law(scn))
    mat = b.add_material(records.material_record(scn))
    g = scn.grains
    gs = add_grains(b, np.zeros((1, 3)), g.radius, g.element_radius, mat, records.bond_law(scn),
                    lattice=g.lattice, orientation="aligned", seed=0,
                    element_density=g.element_density)
    return b, gs


def derived_quantities(scn: Scenario) -> Derived:
    """Counts, stiffnesses, masses, time step and failure measures implied by ``scn``."""
    b, _ = one_grain(scn)
    el = b._elements()
    bonds = b._bonds[0][0] if b._bonds else np.zeros((0, 2), dtype=int)
    n_e, n_b = el.count, len(bonds)
    law = records.bond_law(scn)
    r = scn.grains.element_radius
    kn, ks = law.stiffnesses(r)
    e_eff, nu_eff = law.effective_elasticity(r)
    limits = time_step_limits(el.radius, el.mass, [scn.material.young_modulus] * n_e,
                              [scn.material.poisson_ratio] * n_e, bonds[:, 0], bonds[:, 1],
                              np.full(n_b, kn), np.full(n_b, ks))
    dt = resolve_time_step(scn.run.dt, limits)
    mat = records.material_record(scn)
    e_star, _ = effective_moduli(mat, mat)
    d0 = 2.0 * r
    strengths = {"tension": law.tensile_strength, "compression": law.compressive_strength,
                 "shear": law.cohesion}
    strain = {k: v / (kn * d0) for k, v in strengths.items()}
    strain["shear"] = law.cohesion / (ks * d0)
    overlap = {k: hertz_overlap(v, e_star, r / 2.0) / r for k, v in strengths.items()}
    gm = float(el.mass.sum()) if scn.grains.element_density == "material" else (
        scn.material.density * 4.0 / 3.0 * math.pi * scn.grains.radius ** 3)
    _, values = records.load_table(scn)
    d = Derived(n_e, n_b, n_e * scn.grains.count, n_b * scn.grains.count, kn, ks, e_eff, nu_eff,
                gm, float(el.mass.mean()), dt, limits.stable_limit, limits.rayleigh, limits.bond,
                int(math.ceil(scn.run.duration / dt - 1e-9)), strain, overlap,
                float(np.max(np.abs(values))), "m/s" if scn.piston.drive == "velocity" else "N",
                scn.bond.strength_basis, strengths,
                {rate: rate_factors(law, rate) for rate in SHOWN_RATES}, disorder_text(scn),
                rate_dependent=bool(law.rate_dependent))
    for k, v in strain.items():
        if v > MAX_FAILURE_STRAIN:
            d.warnings.append(
                f"bond {k} limit reached at a strain of {v:.3g} (> {MAX_FAILURE_STRAIN:g}): far "
                "beyond the few 0.1 % at which brittle solids fail, and beyond small-strain springs")
    for k, v in overlap.items():
        if v > MAX_OVERLAP_RATIO:
            d.warnings.append(
                f"an element contact carries the bond {k} strength only at a Hertz overlap of "
                f"{v:.3g} r (> {MAX_OVERLAP_RATIO:g} r): beyond Hertz theory; contacts will "
                "interpenetrate before bonds break")
    if abs(nu_eff - scn.material.poisson_ratio) > 0.01:
        d.warnings.append(f"the bond lattice's Poisson ratio is nu_eff = {nu_eff:.3g}, not "
                          f"material.poisson_ratio = {scn.material.poisson_ratio:g} "
                          f"(bond.stiffness = {scn.bond.stiffness!r})")
    return d

"""The numbers a study keeps of one run: damage, fragments and cost, read from the final state.

Damage is the fraction of the bed's bonds broken, in all and by failure mode (of all bonds), and
per third of the bed by height (broken bonds of the grains whose centre is in the bottom, middle
or top third / those grains' bonds; :func:`granfrag.analysis.layers.layer_of`).  Fragments
(:mod:`granfrag.analysis.fragments`): grains fragmented (with a detached element, the paper's
broken grain), grains damaged (any bond broken), fragments in all, t2, t3 and t10 (mass fraction
in fragments of size <= D/n; empty where one element is coarser than D/n), and the largest
fragment's mass fraction of its grain, averaged over grains.  Breakage (issue 33): the specific
energy W / M in J/kg and kWh/t (analysis.breakage), the surface S / S0 (analysis.surface), the
breakage index t_n at the largest n <= 10 the grains resolve (``breakage_n``), and the fit of the
pieces' sizes (analysis.size_fit): the power-law exponent with its 95 % interval and cut-off, the
pieces fitted, the preferred form (``power_law``, ``lognormal``, or ``undecided`` where no log-normal
could be fitted) and its p-value; the same
for the debris (every fragment but each grain's largest).  Cost: the work, element-steps
(elements x steps, the same on any machine), the wall time, and element-steps per second.
"""
from __future__ import annotations

import numpy as np

from ..analysis.fragments import analyse_fragments
from ..analysis.layers import layer_of
from ..physics.bonds import MODE_COMPRESSION, MODE_SHEAR, MODE_TENSION

#: Columns of :func:`run_metrics`, in table order.
METRICS = ["elements", "bonds", "grains", "dt_s", "steps", "sim_time_s", "element_steps", "wall_s",
           "element_steps_per_s", "broken_fraction", "broken_tension", "broken_compression",
           "broken_shear", "broken_bottom", "broken_middle", "broken_top", "fragmented_grains",
           "damaged_grains", "fragments", "t2", "t3", "t10", "largest_fraction",
           "specific_energy_J_kg", "specific_energy_kWh_t", "surface_ratio", "breakage_n",
           "breakage_index", "size_exponent", "size_exponent_low", "size_exponent_high",
           "size_k_min", "size_fragments", "size_preferred", "size_form_p", "debris_exponent",
           "debris_preferred", "debris_form_p"]

#: Metrics summarised per point (mean, sd, 95 % CI) in the statistics and study.md.
SUMMARISED = ["broken_fraction", "broken_tension", "broken_compression", "broken_shear",
              "broken_bottom", "broken_middle", "broken_top", "fragmented_grains", "fragments",
              "t2", "t3", "t10", "largest_fraction", "specific_energy_kWh_t", "surface_ratio",
              "breakage_index", "size_exponent", "element_steps", "wall_s", "element_steps_per_s"]


def run_metrics(setup, wall_time: float, steps: int) -> tuple[dict, np.ndarray]:
    """(metrics, fragments) of a run's final state.

    ``fragments`` is an (f, 3) array: grain row, elements, mass fraction m / M of its grain."""
    sim = setup.simulation
    rep = analyse_fragments(sim)
    bonds = sim.bonds
    nb = int(bonds.count)
    modes = np.bincount(bonds.break_mode.astype(np.int64), minlength=4)
    layers = layer_of(setup.packing.centres)
    broken_per_grain = rep.bond_count - rep.intact_bonds
    out = {"elements": int(sim.elements.count), "bonds": nb, "grains": int(rep.grain_count),
           "dt_s": float(sim.dt), "steps": int(steps), "sim_time_s": float(sim.time),
           "element_steps": int(sim.elements.count * steps),
           "wall_s": float(wall_time),
           "element_steps_per_s": (float(sim.elements.count * steps / wall_time)
                                   if wall_time > 0 else None),
           "broken_fraction": float(modes[1:].sum() / nb) if nb else None,
           "broken_tension": float(modes[MODE_TENSION] / nb) if nb else None,
           "broken_compression": float(modes[MODE_COMPRESSION] / nb) if nb else None,
           "broken_shear": float(modes[MODE_SHEAR] / nb) if nb else None}
    for third in ("bottom", "middle", "top"):
        sel = layers[: rep.grain_count] == third
        total = int(rep.bond_count[sel].sum())
        out[f"broken_{third}"] = float(broken_per_grain[sel].sum() / total) if total else None
    out["fragmented_grains"] = int(rep.broken_grains)
    out["damaged_grains"] = int(np.count_nonzero(rep.intact_bonds < rep.bond_count))
    out["fragments"] = int(rep.fragment_count.sum())
    for n in (2, 3, 10):
        out[f"t{n}"] = rep.t_n(n)
    out["largest_fraction"] = float(np.mean(rep.largest_fraction)) if rep.grain_count else None
    out.update(breakage_metrics(setup, rep))
    frags = np.column_stack([rep.fragment_grain, rep.fragment_elements,
                             rep.fragment_masses(relative=True)])
    return out, frags


def resolvable_n(report, largest: int = 10) -> int | None:
    """The largest integer n <= ``largest`` whose t_n the grains resolve (None: not even t2)."""
    ok = [n for n in range(2, largest + 1) if report.resolvable(n)]
    return max(ok) if ok else None


def breakage_metrics(setup, report) -> dict:
    """Specific energy, S / S0, the breakage index and the size fit of the final state."""
    from ..analysis.breakage import kwh_per_tonne, specific_energy
    from ..analysis.size_fit import debris, fit_sizes
    from ..analysis.surface import grain_surfaces
    from ..engine.energies import energies

    sim = setup.simulation
    e = specific_energy(energies(sim)["work"], float(report.grain_mass.sum()))
    n = resolvable_n(report)
    K = int(report.element_count.max()) if report.grain_count else 0
    fit = fit_sizes(report.fragment_elements, K - 1) if K > 1 else None
    chips = fit_sizes(report.fragment_elements[debris(report)], K - 1) if K > 1 else None
    surf = grain_surfaces(report, sim.elements.radius, setup.grains.lattice)
    return {"specific_energy_J_kg": e, "specific_energy_kWh_t": kwh_per_tonne(e),
            "surface_ratio": surf.total_ratio(), "breakage_n": n,
            "breakage_index": None if n is None else report.t_n(n),
            "size_exponent": None if fit is None else fit.alpha,
            "size_exponent_low": None if fit is None else fit.alpha_low,
            "size_exponent_high": None if fit is None else fit.alpha_high,
            "size_k_min": None if fit is None else fit.k_min,
            "size_fragments": None if fit is None else fit.n,
            "size_preferred": None if fit is None else fit.preferred,
            "size_form_p": None if fit is None else fit.p_value,
            "debris_exponent": None if chips is None else chips.alpha,
            "debris_preferred": None if chips is None else chips.preferred,
            "debris_form_p": None if chips is None else chips.p_value}

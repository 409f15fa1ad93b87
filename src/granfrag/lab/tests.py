"""The three tests of the grain laboratory, one sample each: what is built, pressed and read off
(docs/physics.md section 9).

* ``crush``: one grain between platens.  The crushing force F_c (the peak before the first load
  drop, :mod:`granfrag.protocols.platens`), the travel at F_c, the force at the first broken bond,
  the crushing strength sigma_c = 0.9 F_c / d^2 (Hiramatsu & Oka 1966, the tensile stress at the
  centre of an irregular lump between platens; d = 2 R), the grain's effective modulus
  E_g / (1 - nu_g^2) from a Hertz fit of its first loading (before any bond breaks) of
  F = (4/3) E* R^(1/2) (delta/2)^(3/2), delta the platens' approach (two contacts in series),
  the platens' own compliance taken out of E* (:func:`grain_modulus`),
  and the fragments after the test (their sizes and the new surface S / S0: lab/fragments.py).  A drop counts as failure only once the grain has broken
  apart (a fifth of its bonds broken: :data:`BROKEN_APART`).
* ``compression``: a bonded cylinder (:func:`~.setups.cylinder_piece`).  Stress sigma = F / A
  (A = pi D^2 / 4), axial strain from a gauge on the middle half (the change of the distance
  between the mean heights of the elements near H/4 and 3H/4: the platens' contact compliance
  stays out, as with a strain gauge), lateral strain from the outer elements at mid-height (their
  mean radial position); the uniaxial compressive strength UCS = the peak stress, Young's modulus
  E the secant modulus at half the peak, the Poisson ratio nu = -lateral / axial strain there, and
  the average E and nu of the linear part (ISRM: least squares between 10 and 40 % of the peak).
* ``tension``: a Brazilian disc (:func:`~.setups.disc_piece`) loaded across a diameter: the
  tensile strength sigma_t = 2 F_c / (pi D t) (ISRM 1978; Hondros 1959), F_c its failure force.
"""
from __future__ import annotations

import math

import numpy as np

from ..analysis.fragments import analyse_fragments
from ..protocols.platens import press
from .fragments import crush_fragments
from .setups import cylinder_piece, disc_piece, grain_piece

TESTS = ("crush", "compression", "tension")
#: The headline result of each test (the one compared between speeds and summarised first).
MAIN = {"crush": "strength_Pa", "compression": "ucs_Pa", "tension": "tensile_strength_Pa"}
#: Samples of the force-travel curve kept per sample for figures and lab.csv's curves.
CURVE_POINTS = 400
#: Local damping of the loading (DECISION, docs/physics.md section 9): Potyondy & Cundall's 0.7 for
#: quasi-static tests, which damps the elastic waves of the loading without changing an
#: equilibrium, so a test's elastic response does not depend on its speed.
LAB_DAMPING = 0.7


def _curve(record) -> dict:
    step = max(1, len(record.travel) // CURVE_POINTS)
    return {"travel_m": record.travel[::step].tolist(), "force_N": record.force[::step].tolist()}


def _first_break_force(record) -> float:
    hit = np.flatnonzero(record.broken > 0)
    return float(np.max(record.force[: hit[0] + 1])) if hit.size else math.nan


def hertz_modulus(travel: np.ndarray, force: np.ndarray, broken: np.ndarray,
                  radius: float) -> float:
    """E* [Pa] of a sphere of ``radius`` [m] pressed between two rigid platens, fitted to the
    first loading (every sample before the first broken bond) by least squares on
    F = K (delta - delta_0)^(3/2) (delta_0: where the platens close on the grain):
    E* = 3 K 2^(3/2) / (4 R^(1/2)) (module doc); nan with fewer than 5 loaded samples."""
    from scipy.optimize import curve_fit

    first = int(np.argmax(broken > 0)) if np.any(broken > 0) else len(force)
    d, f = travel[:first], force[:first]
    if np.count_nonzero(f > 0.01 * max(float(f.max(initial=0.0)), 1e-300)) < 5:
        return math.nan

    def hertz(x, k, d0):
        return k * np.clip(x - d0, 0.0, None) ** 1.5

    k0 = float(f.max()) / max(float(d.max()), 1e-12) ** 1.5
    try:
        (k, _), _ = curve_fit(hertz, d, f, p0=(k0, 0.0),
                              bounds=([0.0, -np.inf], [np.inf, d.max()]))
    except (RuntimeError, ValueError):
        return math.nan
    return 3.0 * float(k) * 2.0 ** 1.5 / (4.0 * math.sqrt(radius))


def grain_modulus(scn, contact_modulus: float) -> float:
    """E_g / (1 - nu_g^2) [Pa] of the grain from the contact modulus E* [Pa] of its Hertz fit, the
    platens' compliance taken out: 1 / E* = (1 - nu_g^2) / E_g + (1 - nu_p^2) / E_p (Johnson
    1985), the platens those of the scenario's floor (rigid: E* itself)."""
    from ..scenario import records

    platen = records.wall_material(scn, "bottom")
    if not math.isfinite(platen.young_modulus) or not math.isfinite(contact_modulus):
        return contact_modulus
    inverse = 1.0 / contact_modulus - (1.0 - platen.poisson_ratio ** 2) / platen.young_modulus
    return 1.0 / inverse if inverse > 0 else math.nan


#: A grain has broken apart once this share of its bonds is broken (a contact element crushed
#: off breaks a few per cent; the grain's collapse, a third to a half).
BROKEN_APART = 0.2


def _broken_apart(sim) -> bool:
    return sim.broken_bond_count >= BROKEN_APART * sim.bonds.count


def crush_sample(scn, sample: int, speed: float, platen_friction: float = 0.0,
                 max_strain: float = 0.2, time_step: float = 1.0) -> dict:
    """Crush sample ``sample`` of the scenario's grain at ``speed`` [m/s] (module doc), at
    ``time_step`` times the largest stable step (:func:`~granfrag.protocols.platens.press`)."""
    piece = grain_piece(scn, sample, speed, platen_friction)
    d = piece.diameter
    rec = press(piece.sim, piece.plate, piece.floor, speed, max_strain * d, d * 2e-4,
                split=_broken_apart, damping=LAB_DAMPING, time_step=time_step)
    f_c = rec.failure_force if rec.failed else float(np.max(rec.force))
    frag = analyse_fragments(piece.sim)
    pieces = crush_fragments(frag, piece.sim.elements.radius, scn.grains.lattice)
    return {"failed": rec.failed, "crushing_force_N": f_c,
            "travel_at_failure_m": float(rec.travel[rec.peak]) if rec.failed else math.nan,
            "first_break_N": _first_break_force(rec), "strength_Pa": 0.9 * f_c / d ** 2,
            "effective_modulus_Pa": grain_modulus(scn, hertz_modulus(rec.travel, rec.force,
                                                                      rec.broken, 0.5 * d)),
            "fragments": int(frag.fragment_count[0]),
            "largest_fraction": float(frag.largest_fraction[0]),
            "broken_bonds": int(rec.broken[-1]), "bonds": int(piece.sim.bonds.count),
            "elements": int(piece.sim.elements.count), "steps": rec.steps,
            "dt_s": rec.dt,
            "wall_time_s": rec.wall_time, "curve": _curve(rec), **pieces}


class _Gauges:
    """Strain gauges on a standing cylinder (module doc): (axial, lateral) strain, compression
    and expansion positive."""

    def __init__(self, sim, height: float, radius: float, r: float):
        x = sim.elements.x
        z, rho = x[:, 2], np.hypot(x[:, 0], x[:, 1])
        self.lower = np.flatnonzero(np.abs(z - 0.25 * height) <= 1.1 * r)
        self.upper = np.flatnonzero(np.abs(z - 0.75 * height) <= 1.1 * r)
        self.outer = np.flatnonzero((np.abs(z - 0.5 * height) <= 0.15 * height)
                                    & (rho >= radius - 2.5 * r))
        self.length0 = self._length(x)
        self.rho0 = rho[self.outer]

    def _length(self, x) -> float:
        return float(x[self.upper, 2].mean() - x[self.lower, 2].mean())

    def __call__(self, sim) -> tuple[float, float]:
        x = sim.elements.x
        rho = np.hypot(x[self.outer, 0], x[self.outer, 1])
        return 1.0 - self._length(x) / self.length0, float(np.mean(rho / self.rho0) - 1.0)


def _linear_part(stress, axial, lateral, peak: float) -> tuple[float, float]:
    """(E, nu): the slopes of stress and lateral strain against axial strain by least squares
    between 10 % and 40 % of ``peak`` (ISRM's average modulus of the linear part; below 10 % the
    start of the loading is still a transient)."""
    use = (stress >= 0.1 * peak) & (stress <= 0.4 * peak)
    if np.count_nonzero(use) < 3:
        return math.nan, math.nan
    return (float(np.polyfit(axial[use], stress[use], 1)[0]),
            float(np.polyfit(axial[use], lateral[use], 1)[0]))


def elastic_constants(scn, speed: float, platen_friction: float = 0.0, across: int = 12,
                      strain: float = 5e-4, time_step: float = 1.0) -> tuple[float, float, int]:
    """(E [Pa], nu, bonds broken) of the compression specimen of ``scn`` pressed to ``strain`` at
    ``speed`` [m/s] and ``time_step`` times the largest stable step: the slopes of stress and
    lateral strain against the gauge's axial strain, by least squares over the second half of the
    loading (its start is a transient)."""
    piece = cylinder_piece(scn, 0, speed, platen_friction, across)
    gauges = _Gauges(piece.sim, piece.height, 0.5 * piece.diameter, scn.grains.element_radius)
    rec = press(piece.sim, piece.plate, piece.floor, speed, strain * piece.height,
                piece.height * 2e-6, gauges, damping=LAB_DAMPING, time_step=time_step)
    stress = rec.force / (math.pi * piece.diameter ** 2 / 4.0)
    late = slice(len(stress) // 2, None)
    axial, lateral = rec.measured[late, 0], rec.measured[late, 1]
    return (float(np.polyfit(axial, stress[late], 1)[0]),
            float(np.polyfit(axial, lateral, 1)[0]), int(rec.broken[-1]))


def compression_sample(scn, sample: int, speed: float, platen_friction: float = 0.0,
                       max_strain: float = 0.05, across: int = 12,
                       time_step: float = 1.0) -> dict:
    """Uniaxial compression of sample ``sample`` of a bonded cylinder at ``speed`` [m/s], at
    ``time_step`` times the largest stable step."""
    piece = cylinder_piece(scn, sample, speed, platen_friction, across)
    r = scn.grains.element_radius
    h, d = piece.height, piece.diameter
    gauges = _Gauges(piece.sim, h, 0.5 * d, r)
    rec = press(piece.sim, piece.plate, piece.floor, speed, max_strain * h, h * 2e-6, gauges,
                damping=LAB_DAMPING, time_step=time_step)
    stress = rec.force / (math.pi * d * d / 4.0)
    axial, lateral = rec.measured[:, 0], rec.measured[:, 1]
    end = rec.peak if rec.failed else int(np.argmax(stress))
    ucs = float(stress[end])
    half = int(np.argmax(stress[: end + 1] >= 0.5 * ucs))
    e_lin, nu_lin = _linear_part(stress[: end + 1], axial[: end + 1], lateral[: end + 1], ucs)
    return {"failed": rec.failed, "ucs_Pa": ucs, "failure_force_N": float(rec.force[end]),
            "young_modulus_Pa": float(stress[half] / axial[half]) if axial[half] > 0 else math.nan,
            "poisson_ratio": float(lateral[half] / axial[half]) if axial[half] > 0 else math.nan,
            "linear_young_modulus_Pa": e_lin, "linear_poisson_ratio": nu_lin,
            "axial_strain_at_peak": float(axial[end]), "diameter_m": d, "height_m": h,
            "broken_bonds": int(rec.broken[-1]), "bonds": int(piece.sim.bonds.count),
            "elements": int(piece.sim.elements.count), "steps": rec.steps,
            "dt_s": rec.dt,
            "wall_time_s": rec.wall_time,
            "curve": {"strain": axial[:: max(1, len(axial) // CURVE_POINTS)].tolist(),
                      "stress_Pa": stress[:: max(1, len(axial) // CURVE_POINTS)].tolist()}}


def tension_sample(scn, sample: int, speed: float, platen_friction: float = 0.0,
                   max_strain: float = 0.05, across: int = 12, time_step: float = 1.0) -> dict:
    """The Brazilian test of sample ``sample`` of a bonded disc at ``speed`` [m/s], at
    ``time_step`` times the largest stable step."""
    piece = disc_piece(scn, sample, speed, platen_friction, across)
    d, t = piece.diameter, piece.thickness
    rec = press(piece.sim, piece.plate, piece.floor, speed, max_strain * d, d * 2e-5,
                damping=LAB_DAMPING, time_step=time_step)
    f_c = rec.failure_force if rec.failed else float(np.max(rec.force))
    return {"failed": rec.failed, "failure_force_N": f_c,
            "tensile_strength_Pa": 2.0 * f_c / (math.pi * d * t), "diameter_m": d,
            "thickness_m": t, "broken_bonds": int(rec.broken[-1]),
            "bonds": int(piece.sim.bonds.count), "elements": int(piece.sim.elements.count),
            "steps": rec.steps, "dt_s": rec.dt,
            "wall_time_s": rec.wall_time, "curve": _curve(rec)}


SAMPLERS = {"crush": crush_sample, "compression": compression_sample, "tension": tension_sample}

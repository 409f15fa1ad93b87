"""The bed's capacity: a prepared bed crushed quasi-statically by a piston at a constant slow speed.

This module is the scenario's side (the velocity-driven scenario, the levels, the summaries); the
crush itself is the protocol :func:`granfrag.protocols.crush.crush_at_speed`.

The piston of the scenario is driven at a prescribed speed v [m/s] (downward) instead of its load
table, from its start on the highest element, and the bed's reaction on it is recorded against the
piston's travel until a given fraction of the bonds has broken (or a travel limit).  The loads at
which the first bond, 0.1 %, 1 % and 10 % of the bonds have broken characterise the bed; the
impact load of a scenario is then set relative to them (docs/physics.md section 5, AMENDED).  A
load that does not depend on v (compare two speeds) is quasi-static; what remains of a dependence
is the strain rate factor of eq. 8, which the model keeps at any speed.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from ..geometry.bed import Bed
from ..engine.checkpoint import copy_simulation
from ..protocols.crush import CrushRecord, Seating, crush_at_speed, seat_plate
from .build import build_simulation
from .schema import Scenario

#: Fractions of broken bonds at which the capacity reports the load (0.1 %: where a bed whose weight
#: already loads a few bonds near their strength starts to break as a bed, see README).
LEVELS = (("first break", 0.0), ("0.1 % broken", 0.001), ("1 % broken", 0.01),
          ("10 % broken", 0.10))


@dataclass
class CapacityCurve:
    """One quasi-static crush: piston travel [m], reaction [N], broken-bond fraction, time [s]; its
    seating phase (the plate at ``seat_speed`` [m/s] to ``seat_load`` [N] over ``seat_steps`` and
    its first ``seat_samples`` samples; all 0 without one)."""

    speed: float
    travel: np.ndarray
    reaction: np.ndarray
    broken_fraction: np.ndarray
    time: np.ndarray
    bonds: int
    wall_time: float
    steps: int
    loads: dict = field(default_factory=dict)
    travels: dict = field(default_factory=dict)
    seat_load: float = 0.0
    seat_speed: float = 0.0
    seat_steps: int = 0
    seat_samples: int = 0
    time_step: float = 1.0

    # which samples seated, and the travel there: derived from seat_samples as the record's are
    seating = CrushRecord.seating
    seat_travel = CrushRecord.seat_travel

    def summary(self) -> dict:
        return {"speed_m_s": self.speed, "bonds": self.bonds, "steps": self.steps,
                "wall_time_s": self.wall_time, "time_step": self.time_step,
                "seat": {"load_N": self.seat_load, "speed_m_s": self.seat_speed,
                         "travel_m": self.seat_travel, "steps": self.seat_steps},
                "load_N": dict(self.loads), "travel_m": dict(self.travels),
                "peak_reaction_N": float(np.max(self.reaction)) if len(self.reaction) else 0.0}


def _levels(curve: CapacityCurve) -> None:
    """The reaction [N] (the largest so far, the bed's strength up to there) and travel [m] at the
    sample where each fraction of :data:`LEVELS` is first exceeded (nan if never)."""
    peak = np.maximum.accumulate(curve.reaction) if len(curve.reaction) else curve.reaction
    for name, level in LEVELS:
        hit = np.flatnonzero(curve.broken_fraction > level)
        curve.loads[name] = float(peak[hit[0]]) if hit.size else math.nan
        curve.travels[name] = float(curve.travel[hit[0]]) if hit.size else math.nan


def velocity_driven(scn: Scenario, speed: float) -> Scenario:
    """``scn`` with its piston driven down at ``speed`` [m/s] (a constant prescribed velocity)."""
    piston = scn.piston.model_copy(update={"drive": "velocity", "table": [[0.0, float(speed)]],
                                           "file": None})
    out = scn.model_copy(update={"piston": piston})  # keeps the private source and raw tables
    out._load = (np.array([0.0]), np.array([float(speed)]))
    return out


@dataclass
class SeatedBed:
    """A prepared bed with the plate seated on it (:func:`seat`): the bed, the simulation at the
    end of the seating phase, its plate (wall ``piston_wall``, starting at ``piston_start`` [m])
    and the phase (:class:`~granfrag.protocols.crush.Seating`).  Each :func:`crush` from it
    steps a copy, so one seating serves every test speed."""

    bed: Bed
    simulation: object
    piston_wall: int
    piston_start: float
    seating: Seating


def _max_travel(max_travel: float | None, start: float) -> float:
    """The crush's travel limit [m]: ``max_travel``, by default a fifth of the plate's height."""
    return 0.2 * start if max_travel is None else float(max_travel)


def seat(scn: Scenario, bed: Bed, seat_load: float, seat_speed: float, speeds,
         until_broken: float = 0.10, max_travel: float | None = None,
         samples_per_mm: float = 200.0,
         progress: Optional[Callable[[object, float, float], None]] = None,
         time_step: float = 1.0) -> SeatedBed:
    """The seating phase of the crushes of the prepared ``bed`` of ``scn`` at ``speeds`` [m/s],
    done once (:func:`granfrag.protocols.crush.seat_plate`): the plate driven at ``seat_speed``
    [m/s] until the bed's reaction reaches ``seat_load`` [N].  The seating does not depend on the
    test speed; each :func:`crush` with ``seated`` goes on from a copy of its end, to the same
    bits as a crush that seats on its own, without crossing the seating again (on the paper's
    bed 11,556 steps a speed).  ``progress(sim, done, total)``: the reaction so far (its
    mean over the seating window) and ``seat_load``.  ``time_step``: a fraction of the largest
    stable step, the crushes' own."""
    setup = build_simulation(velocity_driven(scn, seat_speed), bed=bed)
    z0 = setup.piston_start
    seating = seat_plate(setup.simulation, setup.piston_wall, z0, seat_load, seat_speed, speeds,
                         until_broken, _max_travel(max_travel, z0), samples_per_mm, progress,
                         time_step)
    return SeatedBed(bed, setup.simulation, setup.piston_wall, z0, seating)


def crush(scn: Scenario, bed: Bed, speed: float, until_broken: float = 0.10,
          max_travel: float | None = None, samples_per_mm: float = 200.0,
          progress: Optional[Callable[[object, float, float], None]] = None,
          seat_load: float = 0.0, seat_speed: float | None = None,
          seated: SeatedBed | None = None, time_step: float = 1.0) -> CapacityCurve:
    """Crush the prepared ``bed`` of ``scn`` at ``speed`` [m/s] until ``until_broken`` of its bonds
    are broken or the piston has travelled ``max_travel`` [m] (default: a fifth of the bed's
    height), with the quasi-static crush protocol (:func:`granfrag.protocols.crush.crush_at_speed`,
    at the largest stable time step or ``time_step`` times it, not at ``[run] dt``; docs/physics.md
    section 5); ``progress(sim, done, total)`` is
    called at every sample with the travel so far and ``max_travel`` as seconds at ``speed``.
    ``seat_load`` [N] > 0: a seating phase at ``seat_speed`` [m/s] first (the protocol's docstring).
    ``seated`` (from :func:`seat` on this bed, for the same ``until_broken``, ``max_travel`` and
    ``samples_per_mm``): a copy of its simulation crushes on from the seating's end instead; the
    curve is the same, to the bit, as with its ``seat_load`` and ``seat_speed`` given here.
    """
    if seated is None:
        setup = build_simulation(velocity_driven(scn, speed), bed=bed)
        sim, plate, z0, seating = setup.simulation, setup.piston_wall, setup.piston_start, None
    elif seated.bed is not bed:
        raise ValueError("seated: the plate was seated on another bed (seat() on this one)")
    else:
        sim, plate, z0 = copy_simulation(seated.simulation), seated.piston_wall, seated.piston_start
        seating = seated.seating
    record = crush_at_speed(sim, plate, z0, speed, until_broken, _max_travel(max_travel, z0),
                            samples_per_mm, progress, seat_load, seat_speed, seating,
                            time_step)
    if seating is not None:
        seat_load, seat_speed = seating.seat_load, seating.seat_speed
    seated_now = record.seat_steps > 0
    curve = CapacityCurve(float(speed), record.travel, record.reaction, record.broken_fraction,
                          record.time, sim.bonds.count, record.wall_time, record.steps,
                          seat_load=float(seat_load) if seated_now else 0.0,
                          seat_speed=float(seat_speed) if seated_now else 0.0,
                          seat_steps=record.seat_steps, seat_samples=record.seat_samples,
                          time_step=float(time_step))
    _levels(curve)
    return curve


def speed_dependence(curves: list[CapacityCurve]) -> dict:
    """Relative spread (max - min) / mean of each level's load over the speeds."""
    out = {}
    for name, _ in LEVELS:
        loads = np.array([c.loads[name] for c in curves])
        out[name] = float(np.ptp(loads) / np.mean(loads)) if np.all(np.isfinite(loads)) else math.nan
    return out

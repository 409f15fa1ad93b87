"""The quasi-static crush: a bed pressed by a piston plate driven down at a constant slow speed.

The simulation's piston must be velocity-driven at ``speed`` [m/s] (the scenario layer builds it:
:func:`granfrag.scenario.capacity.velocity_driven`).  :func:`crush_at_speed` steps it on the one
loop (:func:`~granfrag.engine.loop.step_until`), sampling the plate's travel, the bed's reaction on
it and the fraction of broken bonds every ``samples_per_mm`` per millimetre of travel, until a
fraction of the bonds has broken or a travel limit.  It steps at the largest time step the engine
accepts (0.25 of the critical one, through :func:`~granfrag.engine.overrides.engine_overrides`, so
the simulation's own dt is back afterwards): a quasi-static crush has no impact wave to resolve.

A seating phase may come first, as a laboratory press seats its platen before the test proper
(ASTM C39 permits a higher loading rate over the first half of the anticipated load; ASTM D7012
applies a seating load): the plate is driven at ``seat_speed`` (faster than ``speed``, below
:data:`MAX_SPEED`) until the bed's reaction, averaged over the last :data:`SEAT_WINDOW` of travel,
reaches ``seat_load`` [N], until a bond breaks or the travel limit, and then at ``speed`` for the
rest.  The average, because the reaction of a loose top is a train of spikes (6 N on the paper's
bed 5 um after the plate meets its highest element, at 0.025 m/s).  The plate crosses faster the
millimetres over which it only pushes the bed's loose top into place (a few N on the paper's bed,
docs/physics.md section 5); every sample of them is kept, marked as seating.  The seating does
not depend on the test speed, so crushes at several speeds seat once: :func:`seat_plate`, then
each speed from a copy of the seated simulation (``crush_at_speed(seated=...)``, the same bits as
a crush that seats on its own).
"""
from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..engine.loop import step_until
from ..engine.overrides import engine_overrides
from .loop import stable_step, time_step_problem
from ..engine.state import PISTON_VELOCITY

#: Travel [m] over which the reaction is averaged for the end of a seating phase.
SEAT_WINDOW = 1e-4


@dataclass
class CrushRecord:
    """The samples of one crush: piston travel [m], the bed's upward push on the plate [N], the
    fraction of bonds broken, time [s]; the steps taken and the wall time of the loop [s]; the
    steps and samples of the seating phase (0 when there was none), included in the above: the
    first ``seat_samples`` samples, the one at rest and those taken while the plate seated."""

    travel: np.ndarray
    reaction: np.ndarray
    broken_fraction: np.ndarray
    time: np.ndarray
    steps: int
    wall_time: float
    seat_steps: int = 0
    seat_samples: int = 0

    @property
    def seating(self) -> np.ndarray:
        """True for each sample of the seating phase."""
        return np.arange(len(self.travel)) < self.seat_samples

    @property
    def seat_travel(self) -> float:
        """The plate's travel when the seating ended [m] (0 without one)."""
        return float(self.travel[self.seat_samples - 1]) if self.seat_samples else 0.0


class _Samples:
    """Observer: one sample of travel, reaction, broken fraction and time per call; ``seated``
    (a :class:`Seating`): the seating's samples first."""

    def __init__(self, sim, plate: int, start_z: float, seated: Optional["Seating"] = None):
        self.plate, self.start_z = plate, start_z
        self.bonds = max(sim.bonds.count, 1)
        if seated is not None:
            self.travel, self.reaction = list(seated.travel), list(seated.reaction)
            self.broken, self.time = list(seated.broken_fraction), list(seated.time)
            return
        # the bed's upward push on the plate [N] (the engine's reaction is along the plate's
        # normal, which points down into the bed)
        self.travel, self.reaction = [0.0], [-sim.piston.reaction]
        self.broken, self.time = [0.0], [0.0]

    def __call__(self, sim) -> None:
        self.travel.append(self.start_z - float(sim.walls.point[self.plate, 2]))
        self.reaction.append(-sim.piston.reaction)
        self.broken.append(sim.broken_bond_count / self.bonds)
        self.time.append(sim.time)

    def going_on(self, max_travel: float, until_broken: float) -> bool:
        """True while the plate is short of ``max_travel`` [m] and the broken share of
        ``until_broken``."""
        return self.travel[-1] < max_travel and self.broken[-1] < until_broken

    def seated(self, seat_load: float, window: int) -> bool:
        """True once a bond has broken, or the mean reaction of the last ``window`` samples
        (the sample at rest not among them) reaches ``seat_load`` [N]."""
        return self.broken[-1] > 0.0 or (len(self.reaction) > window
                                          and sum(self.reaction[-window:]) >= window * seat_load)


@dataclass(frozen=True)
class Seating:
    """A plate seated on its bed by :func:`seat_plate`: the samples taken up to the end of the
    seating (the one at rest first; travel [m], reaction [N], broken fraction, time [s]), the
    steps it took and their wall time [s], the crush's ends it was seated for (``until_broken``,
    ``max_travel`` [m], ``samples_per_mm``), and where it ended: the plate (wall ``plate``, from
    ``start_z`` [m]), the simulation's step count and time [s].  The simulation it seated, or a
    copy of it (:func:`granfrag.engine.checkpoint.copy_simulation`), crushes on at a test speed
    with :func:`crush_at_speed` (``seated``), to the same bits as a crush that seats on its own;
    a simulation elsewhere is refused."""

    travel: tuple
    reaction: tuple
    broken_fraction: tuple
    time: tuple
    steps: int
    wall_time: float
    seat_load: float
    seat_speed: float
    until_broken: float
    max_travel: float
    samples_per_mm: float
    plate: int
    start_z: float
    end_step: int
    end_time: float
    time_step: float = 1.0

    def problem_with(self, sim, plate: int, start_z: float) -> Optional[str]:
        """Why ``sim`` (its plate wall ``plate`` from ``start_z`` [m]) is not at the end of this
        seating, or None."""
        if (plate, start_z) != (self.plate, self.start_z):
            return (f"the plate (wall {plate} from z = {start_z!r} m) is not the one seated "
                    f"(wall {self.plate} from z = {self.start_z!r} m)")
        if (sim.step_count, sim.time) != (self.end_step, self.end_time):
            return (f"the simulation is at step {sim.step_count} (t = {sim.time!r} s), not where "
                    f"the seating ended (step {self.end_step}, t = {self.end_time!r} s): crush a "
                    "copy of the seated one (granfrag.engine.checkpoint.copy_simulation)")
        return None


def _speed_problem(speed: float) -> Optional[tuple[str, object, str]]:
    """(key, value, rule) when ``speed`` [m/s] is not a plate speed in (0, MAX_SPEED), or None."""
    if not 0.0 < speed < MAX_SPEED:
        return "speed", speed, f"must be a plate speed in (0, {MAX_SPEED:g}) m/s"
    return None


def _refuse(problem: Optional[tuple[str, object, str]]) -> None:
    """Raise a ValueError naming the key, the value and the rule of ``problem``, if any."""
    if problem is not None:
        key, value, rule = problem
        raise ValueError(f"{key} = {value!r}: {rule}")


def _drive(sim, speed: float) -> None:
    """Drive the velocity-driven piston of ``sim`` at ``speed`` [m/s] from now on."""
    if sim.piston.mode != PISTON_VELOCITY:
        raise ValueError("crush: the piston must be velocity-driven "
                         "(granfrag.scenario.capacity.velocity_driven)")
    sim.piston.times = np.array([sim.time])
    sim.piston.values = np.array([float(speed)])


#: Upper bound of a plate speed [m/s], of the test and of the seating (granfrag capacity's
#: --speed and --seat-speed).
MAX_SPEED = 1e3


def seating_problem(seat_load: float, seat_speed: Optional[float], speeds,
                    speed_name: str = "speed") -> Optional[tuple[str, object, str]]:
    """The first problem of a seating phase to ``seat_load`` [N] at ``seat_speed`` [m/s] before
    crushes at ``speeds`` [m/s], as (key, value, rule), or None: the load finite and >= 0 (0: no
    seating), and with a load a seating speed faster than every test speed and below
    :data:`MAX_SPEED`.  ``speed_name`` names the test speeds in the rule ("speed", or the CLI's
    "every --speed")."""
    if not (math.isfinite(seat_load) and seat_load >= 0.0):
        return "seat_load", seat_load, "must be a finite load in N, >= 0 (0: no seating)"
    if seat_load == 0.0:
        return None
    if len(speeds) == 0:
        return "speeds", list(speeds), "must name at least one test speed to seat the plate for"
    fastest = max(speeds)
    if not (seat_speed is not None and fastest < seat_speed < MAX_SPEED):
        return ("seat_speed", seat_speed, f"must be faster than {speed_name} "
                f"({fastest:g} m/s) and below {MAX_SPEED:g} m/s")
    return None


def _crush_on(sim, samples: _Samples, v: float, max_travel: float, until_broken: float,
              samples_per_mm: float, progress, seated: Callable[[], bool]) -> None:
    """Step ``sim`` at plate speed ``v`` [m/s], a sample every ``1 / samples_per_mm`` mm of
    travel, until the crush ends (``max_travel`` [m], ``until_broken``) or ``seated()``."""
    if not samples.going_on(max_travel, until_broken) or seated():
        return
    _drive(sim, v)
    every = max(1, int(round(1e-3 / samples_per_mm / v / sim.dt)))
    step_until(sim, every=every, observers=[samples], progress=progress,
               stop=lambda s: not samples.going_on(max_travel, until_broken) or seated())


def seat_plate(sim, plate: int, start_z: float, seat_load: float, seat_speed: float, speeds,
               until_broken: float, max_travel: float, samples_per_mm: float = 200.0,
               progress: Optional[Callable[[object, float, float], None]] = None,
               time_step: float = 1.0) -> Seating:
    """The seating phase of :func:`crush_at_speed` alone, for crushes at the test ``speeds``
    [m/s] to come: the plate of ``sim`` (wall ``plate``, starting at ``start_z`` [m]) driven at
    ``seat_speed`` [m/s] until the reaction averaged over :data:`SEAT_WINDOW` reaches
    ``seat_load`` [N] (> 0), a bond breaks, ``until_broken`` of the bonds are broken or it has
    travelled ``max_travel`` [m].  The seating does not depend on the test speed, so one seating
    serves every speed (:class:`Seating`), at the same ``time_step`` (a fraction of the largest
    stable step).  ``progress(sim, done, total)``: the mean reaction of the last window and
    ``seat_load``, at every sample."""
    problem = next(filter(None, map(_speed_problem, speeds)), None) or seating_problem(
        seat_load, seat_speed, speeds) or time_step_problem(time_step)
    if problem is None and seat_load == 0.0:
        problem = ("seat_load", seat_load, "must be > 0 N for a seating phase")
    _refuse(problem)
    first_step = sim.step_count
    window = max(1, int(round(SEAT_WINDOW * 1e3 * samples_per_mm)))
    with engine_overrides(sim, dt=stable_step(sim, time_step)):
        samples = _Samples(sim, plate, start_z)
        clock = wallclock.perf_counter()
        shown = None if progress is None else (lambda s, done, _: progress(
            s, min(max(sum(samples.reaction[-window:]) / window, 0.0), seat_load), seat_load))
        _crush_on(sim, samples, seat_speed, max_travel, until_broken, samples_per_mm, shown,
                  lambda: samples.seated(seat_load, window))
        wall_time = wallclock.perf_counter() - clock
    return Seating(tuple(samples.travel), tuple(samples.reaction), tuple(samples.broken),
                   tuple(samples.time), sim.step_count - first_step, wall_time,
                   float(seat_load), float(seat_speed), float(until_broken), float(max_travel),
                   float(samples_per_mm), int(plate), float(start_z), sim.step_count, sim.time,
                   float(time_step))


def crush_at_speed(sim, plate: int, start_z: float, speed: float, until_broken: float,
                   max_travel: float, samples_per_mm: float = 200.0,
                   progress: Optional[Callable[[object, float, float], None]] = None,
                   seat_load: float = 0.0, seat_speed: Optional[float] = None,
                   seated: Optional[Seating] = None, time_step: float = 1.0) -> CrushRecord:
    """Crush the bed of ``sim`` with its plate (wall ``plate``, starting at height ``start_z`` [m])
    moving down at ``speed`` [m/s] until ``until_broken`` of its bonds are broken or the plate has
    travelled ``max_travel`` [m], sampled ``samples_per_mm`` times per mm of travel (module
    docstring).  With ``seat_load`` > 0 [N] the plate first moves at ``seat_speed`` [m/s] (faster
    than ``speed``, below :data:`MAX_SPEED`; :func:`seating_problem`) until the reaction averaged
    over :data:`SEAT_WINDOW` reaches ``seat_load``, a bond breaks or the travel limit
    (:func:`seat_plate`).  ``seated``: ``sim`` was seated already (by :func:`seat_plate`, or is a
    copy of one it seated, for these ``until_broken``, ``max_travel`` and ``samples_per_mm``, and
    for a seating speed faster than ``speed``): the crush goes on from its end, and its record
    starts with the seating's samples, steps and wall time, as if it had seated itself.
    ``progress(sim, done, total)``: the travel so far and ``max_travel`` as the seconds they take at
    ``speed``, at every sample.  It steps at ``time_step`` times the largest stable step (1 by
    default; a smaller fraction measures how far the loads move with the step).  Every bad
    argument is refused before a step."""
    _refuse(_speed_problem(speed) or time_step_problem(time_step))
    if seated is not None:
        for key, value in (("seat_load", seat_load), ("seat_speed", seat_speed)):
            if value not in (0.0, None):
                raise ValueError(f"{key} = {value!r}: a crush from a seated plate (seated) "
                                 "seats no more; leave it out")
        where = seated.problem_with(sim, plate, start_z)
        if where is not None:
            raise ValueError(f"seated: {where}")
        for key, value in (("until_broken", until_broken), ("max_travel", max_travel),
                           ("samples_per_mm", samples_per_mm)):
            if value != getattr(seated, key):
                raise ValueError(f"{key} = {value!r}: the plate was seated for "
                                 f"{getattr(seated, key)!r}; a crush from it must end alike")
        if seated.time_step != time_step:
            raise ValueError(f"time_step = {time_step!r}: the plate was seated at "
                             f"{seated.time_step!r}; a crush from it must step alike")
        if not seated.seat_speed > speed:
            raise ValueError(f"speed = {speed!r}: must be slower than the seating's "
                             f"{seated.seat_speed:g} m/s")
    elif seat_load != 0.0:  # (seat_plate refuses a load that is not a finite one > 0)
        seated = seat_plate(sim, plate, start_z, seat_load, seat_speed, [speed], until_broken,
                            max_travel, samples_per_mm, time_step=time_step)
    seat_steps = seated.steps if seated is not None else 0
    first_step = sim.step_count - seat_steps
    with engine_overrides(sim, dt=stable_step(sim, time_step)):
        samples = _Samples(sim, plate, start_z, seated)
        clock = wallclock.perf_counter()
        span = max_travel / speed
        # done: the travel so far as the time it takes at ``speed`` (the seating phase is faster)
        shown = None if progress is None else (
            lambda s, done, _: progress(s, samples.travel[-1] / speed, span))
        _crush_on(sim, samples, speed, max_travel, until_broken, samples_per_mm, shown,
                  lambda: False)
        wall_time = wallclock.perf_counter() - clock
    seat_samples = len(seated.travel) if seat_steps else 0
    if seated is not None:
        wall_time += seated.wall_time
    return CrushRecord(np.array(samples.travel), np.array(samples.reaction),
                       np.array(samples.broken), np.array(samples.time),
                       sim.step_count - first_step, wall_time, seat_steps, seat_samples)


__all__ = ["CrushRecord", "MAX_SPEED", "Seating", "crush_at_speed", "seat_plate",
           "seating_problem"]

"""A specimen pressed between two rigid platens: the floor at rest and a plate moving down at a
constant speed, the loading of every grain-laboratory test (single-grain crush, uniaxial
compression, Brazilian disc).

:func:`press` steps the simulation on the one loop (:func:`~granfrag.engine.loop.step_until`) at
the largest stable time step (as the quasi-static crush does), samples the plate's travel, the
force on each platen and the broken bonds every ``resolution`` of travel, finds the specimen's
failure and stops a little after it.

Failure (DECISION, issue 34; docs/physics.md section 9): the failure force F_c is the peak before
the first load drop, a drop being a force below (1 - :data:`DROP`) times the largest force so far
once a bond has broken and, when the test gives a ``split(sim)`` test, once the piece has broken
apart (a grain: a fifth of its bonds broken, :data:`granfrag.lab.tests.BROKEN_APART`).  Bond by bond a brittle
specimen sheds a little load at each break, and a grain crushed at a contact element loses that
element and, for a moment, the contact (the force falls to nothing, the grain is whole): neither is
its failure.  The test goes on until the force is below :data:`AFTER` F_c or the travel is 1.2
times the travel at F_c, or ``max_travel``.
"""
from __future__ import annotations

import time as wallclock
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..engine.loop import step_until
from ..engine.overrides import engine_overrides
from .loop import stable_step

#: A load drop is a force below (1 - DROP) times the peak so far (module doc).
DROP = 0.5
#: The test stops once the force is below AFTER times the failure force.
AFTER = 0.25


@dataclass
class PressRecord:
    """The samples of one platen test: plate travel [m], the force on the plate and on the floor
    [N] (each the push of the specimen, compressive positive), the broken bonds, time [s], and what
    ``measure(sim)`` returned at each sample (a row of numbers, e.g. strains from gauges on the
    specimen; no columns without ``measure``); ``peak`` is the sample of the
    failure force (-1 when the specimen did not fail within ``max_travel``); ``dt`` the time step
    it was loaded at [s]."""

    travel: np.ndarray
    force: np.ndarray
    floor_force: np.ndarray
    broken: np.ndarray
    time: np.ndarray
    measured: np.ndarray
    peak: int
    steps: int
    wall_time: float
    dt: float

    @property
    def failed(self) -> bool:
        return self.peak >= 0

    @property
    def failure_force(self) -> float:
        """F_c [N] (nan if the specimen did not fail)."""
        return float(self.force[self.peak]) if self.failed else float("nan")


class _Samples:
    """Observer: one sample per call, and the failure test of the module doc."""

    def __init__(self, sim, plate: int, floor: int, measure, split):
        self.sim, self.plate, self.floor = sim, plate, floor
        self.measure, self.split = measure, split
        self.z0 = float(sim.walls.point[plate, 2])
        self.rows: list[tuple] = []
        self.peak_force, self.peak_row, self.failed_at = 0.0, -1, -1
        self(sim)

    def __call__(self, sim) -> None:
        f = sim.wall_forces()
        force = -float(f[self.plate, 2])  # the plate pushes the specimen down
        row = (self.z0 - float(sim.walls.point[self.plate, 2]), force, float(f[self.floor, 2]),
               sim.broken_bond_count, sim.time,
               () if self.measure is None else tuple(map(float, self.measure(sim))))
        self.rows.append(row)
        if self.failed_at < 0:
            if force > self.peak_force:
                self.peak_force, self.peak_row = force, len(self.rows) - 1
            elif (sim.broken_bond_count > 0 and force < (1.0 - DROP) * self.peak_force
                  and (self.split is None or self.split(sim))):
                self.failed_at = self.peak_row

    def done(self, max_travel: float) -> bool:
        travel, force = self.rows[-1][0], self.rows[-1][1]
        if travel >= max_travel:
            return True
        if self.failed_at < 0:
            return False
        return force < AFTER * self.peak_force or travel >= 1.2 * self.rows[self.failed_at][0]


def press(sim, plate: int, floor: int, speed: float, max_travel: float, resolution: float,
          measure: Optional[Callable[[object], tuple]] = None,
          split: Optional[Callable[[object], bool]] = None, damping: float = 0.0,
          progress: Optional[Callable[[object, float, float], None]] = None,
          time_step: float = 1.0) -> PressRecord:
    """Press the specimen of ``sim`` between the floor (wall ``floor``) and the plate (wall
    ``plate``, a plane already moving down at ``speed`` [m/s]) until it has failed (module doc) or
    the plate has travelled ``max_travel`` [m]; a sample every ``resolution`` [m] of travel.
    ``measure(sim)`` adds a row of numbers to each sample; ``split(sim)``, if given, must hold for
    a load drop to count as failure (module doc); ``damping`` is the local (non-viscous) damping
    coefficient of the loading (Cundall 1987; 0.7 in Potyondy & Cundall's quasi-static tests); ``progress(sim, done, total)`` gets simulated
    seconds and the time to travel ``max_travel``.  The test steps at ``time_step`` times the
    largest stable time step (default 1; a smaller fraction checks a result's convergence in
    the step, docs/physics.md section 9)."""
    dt = stable_step(sim, time_step)
    first_step = sim.step_count
    clock = wallclock.perf_counter()
    with engine_overrides(sim, dt=dt, local_damping=damping):
        every = max(1, int(round(resolution / speed / sim.dt)))
        samples = _Samples(sim, plate, floor, measure, split)
        span = max_travel / speed
        shown = None if progress is None else (lambda s, done, _: progress(s, done, span))
        step_until(sim, every=every, observers=[samples], progress=shown,
                   stop=lambda s: samples.done(max_travel))
    cols = [np.array(c) for c in zip(*[row[:5] for row in samples.rows])]
    measured = np.array([row[5] for row in samples.rows], dtype=np.float64)
    measured = measured.reshape(len(samples.rows), -1)
    return PressRecord(cols[0], cols[1], cols[2], cols[3].astype(np.int64), cols[4], measured,
                       samples.failed_at, sim.step_count - first_step,
                       wallclock.perf_counter() - clock, dt)


__all__ = ["DROP", "AFTER", "PressRecord", "press"]

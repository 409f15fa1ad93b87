"""Softened compaction: a loose bed collapses under raised gravity with softened springs, then is
stiffened back to the model in stages.

The fastest settling of a loose bed is its collapse, a fall of millimetres driven by gravity:
softened springs (:func:`~granfrag.engine.overrides.engine_overrides`, ``stiffness_factor``) make
its steps larger, more gravity makes it shorter, and neither is left in the bed once restored
(docs/physics.md section 5).  Bonds are held unbreakable meanwhile (``hold_bonds``), as a
bonded-particle model installs its bonds only once the assembly is at rest (Potyondy & Cundall
2004): the fast path to rest has transients that a bed set down gently would not have.  Kinetic damping
(:class:`~granfrag.protocols.settle.KineticDamping`) is the observer of every check.  What the
compaction leaves is settled with the model itself by :mod:`granfrag.protocols.settle`.
"""
from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..engine.loop import step_until
from ..engine.overrides import engine_overrides
from .settle import KineticDamping


@dataclass
class CompactionResult:
    """How the softened compaction ended: simulated time [s], steps, resets, the sinking of the
    bed's centre of mass over the last window [m], wall time [s], and whether it stopped sinking."""

    time: float
    steps: int
    resets: int
    sinking: float
    wall_time: float
    converged: bool


class _Sinking:
    """The stop test of the collapse: every ``checks`` chunks, the height of the centre of mass
    [m] is recorded; True once it moved less than ``limit`` [m] over each of two windows of
    ``window`` [s] in a row (after ``min_time`` [s]), or once ``max_time`` [s] has passed."""

    def __init__(self, sim, checks: int, window: float, limit: float, min_time: float,
                 max_time: float):
        el = sim.elements
        self.mass = el.mass / el.mass.sum()
        self.start, self.checks, self.window, self.limit = sim.time, checks, window, limit
        self.min_time, self.max_time = min_time, max_time
        self.heights = [(sim.time, self.height(sim))]
        self.calls, self.sinking, self.converged = 0, math.inf, False

    def height(self, sim) -> float:
        return float(self.mass @ sim.elements.x[:, 2])

    def __call__(self, sim) -> bool:
        self.calls += 1
        if self.calls % self.checks:
            return False
        now = sim.time
        self.heights.append((now, self.height(sim)))
        past = [z for t, z in self.heights if t <= now - self.window]
        older = [z for t, z in self.heights if t <= now - 2.0 * self.window]
        if older and now - self.start >= self.min_time:
            self.sinking = past[-1] - self.heights[-1][1]
            if max(abs(self.sinking), abs(older[-1] - past[-1])) < self.limit:
                self.converged = True  # two windows in a row, so a rebound is not taken for rest
                return True
        return not now - self.start < self.max_time


def compact_softened(sim, factor: float, gravity_factor: float, max_time: float,
                     min_time: float = 1.0e-2, window: float = 5.0e-3, sink: float = 5.0e-3,
                     ramp_stages: int = 10, ramp_time: float = 2.0e-3, check_steps: int = 25,
                     hold_bonds: bool = True,
                     progress: Optional[Callable[[object, float, float], None]] = None
                     ) -> CompactionResult:
    """Let a bed compact under ``gravity_factor`` g with springs softened by ``factor``, no local
    damping and kinetic damping at every check (every ``check_steps`` steps), until its centre of
    mass moves less than ``sink`` element radii over each of two windows of ``window`` [s] in a
    row (tested every ~1 ms, after ``min_time`` [s]; at the latest after ``max_time`` [s]); then
    bring stiffness and gravity back to the model's in ``ramp_stages`` geometric stages of
    ``ramp_time`` [s] each (with the simulation's local damping), and restore every engine table
    bit for bit.  Bonds are held throughout when ``hold_bonds``.  ``progress(sim, done, total)``:
    simulated seconds of compaction done and ``max_time``, at every check of the collapse and of
    the ramp."""
    clock, start, start_step = wallclock.perf_counter(), sim.time, sim.step_count
    r = float(np.min(sim.elements.radius))
    with engine_overrides(sim, stiffness_factor=factor, gravity_factor=gravity_factor,
                          local_damping=0.0, hold_bonds=hold_bonds) as overrides:
        damper = KineticDamping(sim)
        # the collapse is judged on chunks of about 1 ms, whole numbers of checks
        checks = max(1, int(round(1.0e-3 / sim.dt / check_steps)))
        sinking = _Sinking(sim, checks, window, sink * r, min_time, max_time)
        shown = None if progress is None else (lambda s, done, _: progress(s, done, max_time))
        if max_time > 0:
            step_until(sim, every=check_steps, observers=[damper], stop=sinking, progress=shown)
        bond_factor = overrides.bond_factor(factor)
        for stage in range(1, ramp_stages + 1):
            left = 1.0 - stage / ramp_stages  # geometric in the stiffness, linear in gravity
            overrides.set(stiffness_factor=factor ** left, bond_factor=bond_factor ** left,
                          gravity_factor=1.0 + (gravity_factor - 1.0) * left,
                          hold_bonds=hold_bonds)
            step_until(sim, steps=max(1, int(ramp_time / sim.dt)), every=check_steps,
                       observers=[damper], progress=None if progress is None else (
                           lambda s, done, _: progress(s, s.time - start, max_time)))
    return CompactionResult(sim.time - start, sim.step_count - start_step, damper.resets,
                            sinking.sinking, wallclock.perf_counter() - clock, sinking.converged)


__all__ = ["CompactionResult", "compact_softened"]

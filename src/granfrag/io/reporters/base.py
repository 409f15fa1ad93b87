"""What every output of a run has in common: the :class:`Reporter` interface, the :class:`Run` it
writes for, the :class:`Moment` handed to the reporters due at one time, and the :class:`Periodic`
schedule most of them keep.

A reporter is one output (the time series, the per-grain table, results.h5, the ParaView frames,
the figures, the checkpoint, run.json, or one a user adds).  The
:class:`~granfrag.io.scheduler.Scheduler` asks each for the time it is next :meth:`~Reporter.due`,
lets the simulation run to the step nearest to the earliest, and hands every reporter due there
the same :class:`Moment`, on which what several of them read (the fragments, the energies, the
time-series row) is computed once.  Output times (DECISION, issue 12): a time T is due from the
step nearest to T on (ties to the earlier step), so the state written is a real state of the run,
at most dt/2 from T, and a schedule's next time is T + interval, never the time reached +
interval, so the offset does not accumulate.
"""
from __future__ import annotations

import math
import time as wallclock
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ...analysis.damage import element_bond_counts, element_damage
from ...analysis.fragments import analyse_fragments
from ...analysis.surface import grain_surfaces
from ...engine.energies import energies


class Reporter:
    """One output of a run.  Every method has a default that does nothing, so a reporter names
    only what it does.

    ``name`` is its group in a checkpoint (``/extra/reporters/<name>``); :meth:`state` returns what
    a resumed run needs to continue it bit for bit (a dict of numpy arrays, numbers, strings and
    lists of such dicts), :meth:`restore` takes it back and cuts its files back to it."""

    name: str = ""

    def start(self, run: "Run") -> None:
        """The run starts (t = 0, or a checkpoint's time for a resumed run after :meth:`restore`)."""

    def due(self) -> float:
        """The next simulated time [s] at which this reporter wants a :class:`Moment`."""
        return math.inf

    def at(self, moment: "Moment") -> None:
        """Called at each moment from :meth:`due` on; advances its own schedule."""

    def flush(self) -> None:
        """Write what is buffered (before a checkpoint)."""

    def finish(self, ending: "Ending") -> None:
        """The run ended (finished, stopped or failed): complete the files."""

    def info(self) -> dict:
        """What this reporter adds to run.json."""
        return {}

    def state(self) -> dict:
        return {}

    def restore(self, state: dict) -> None:
        """Continue from ``state`` (what :meth:`state` returned when the checkpoint was written)."""


@dataclass
class Run:
    """The run the reporters write for: the set-up, the folder, what to write, the progress display
    and the stop flag, and the run-level clock (wall time since start, steps at start)."""

    setup: object
    out: Path
    progress: object  # a granfrag.io.progress.Reporter
    stop: object = None  # a granfrag.io.signals.StopFlag
    until: float = 0.0
    started: float = field(default_factory=wallclock.time)
    steps0: int = 0

    @property
    def sim(self):
        return self.setup.simulation

    @property
    def scenario(self):
        return self.setup.scenario

    @property
    def kinds(self) -> set[str]:
        """The output kinds asked for (``output.outputs``: csv, hdf5, vtk, figures)."""
        return set(self.scenario.output.outputs)

    def is_due(self, t: float) -> bool:
        """True from the step nearest to ``t`` [s] on (ties go to the earlier step)."""
        sim = self.sim
        return sim.time >= t - 0.5 * sim.dt

    @property
    def wall_time(self) -> float:
        return wallclock.time() - self.started


class Moment:
    """The state of the run at one output time, with what several reporters read computed once:
    the fragments (:func:`~granfrag.analysis.fragments.analyse_fragments`), the energies
    (:func:`~granfrag.engine.energies.energies`) and each element's intact bonds."""

    def __init__(self, run: Run):
        self.run = run
        self.sim = run.sim
        self.time = run.sim.time

    @cached_property
    def fragments(self):
        return analyse_fragments(self.sim)

    @cached_property
    def surfaces(self):
        """The grains' surfaces S and S0 (:func:`~granfrag.analysis.surface.grain_surfaces`)."""
        return grain_surfaces(self.fragments, self.sim.elements.radius,
                              self.run.setup.grains.lattice)

    @cached_property
    def energies(self) -> dict[str, float]:
        return energies(self.sim)

    @cached_property
    def intact_bonds(self) -> np.ndarray:
        """(n,) intact bonds of each element."""
        b, n = self.sim.bonds, self.sim.elements.count
        ok = b.intact.astype(bool)
        return np.bincount(b.i[ok], minlength=n) + np.bincount(b.j[ok], minlength=n)

    @cached_property
    def damage(self) -> np.ndarray:
        """(n,) the share of each element's bonds broken (0 for an element without bonds)."""
        b = self.sim.bonds
        bonds = element_bond_counts(b.i, b.j, self.sim.elements.count)
        return element_damage(self.intact_bonds, bonds)

    def piston(self) -> tuple[float, float]:
        """(height [m], velocity along the piston's normal [m/s]) of the piston plate."""
        w, walls = self.run.setup.piston_wall, self.sim.walls
        return float(walls.point[w, 2]), float(walls.velocity[w] @ walls.normal[w])


@dataclass
class Ending:
    """How a run ended, handed to every reporter's :meth:`Reporter.finish`.

    ``status`` is "finished", "interrupted", "terminated" or "failed"; ``sane`` is False when the
    state is no longer finite (then nothing is measured on it); ``moment`` is the state to write
    last (the final one, or the last one measured when the state is not sane; None before any);
    ``sample`` says a final sample is due on it; ``stopped_at`` is the time [s] a run that did not
    finish stopped at.  Reporters add to ``notes`` what run.json's message must say."""

    status: str
    message: str
    sane: bool
    moment: Moment | None
    sample: bool
    stopped_at: float | None
    notes: list[str] = field(default_factory=list)

    @property
    def full_message(self) -> str:
        return "; ".join([m for m in [self.message] + self.notes if m])


class Periodic:
    """Times ``first``, ``first + interval``, ... [s] (``interval`` None: never)."""

    def __init__(self, interval: float | None, first: float = 0.0):
        self.interval = interval
        self.next = math.inf if interval is None else float(first)

    def advance(self, run: Run) -> None:
        """Past every time already due (the schedule never drifts: module doc)."""
        while run.is_due(self.next):
            self.next += self.interval

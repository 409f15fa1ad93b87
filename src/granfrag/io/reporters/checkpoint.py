"""checkpoint.h5: every ``output.checkpoint_interval`` of simulated time, and when a stop signal
arrives, every reporter flushes its files (durably) and the simulation's whole state is written
(:mod:`granfrag.engine.checkpoint`) with, under /extra, the set-up (:mod:`granfrag.io.setup_state`)
and each reporter's own state in its group ``/extra/reporters/<name>``.
:func:`granfrag.io.resume.resume_with_outputs` continues such a run and its outputs bit for bit.

The last two checkpoints are kept (DECISION, issue 29): checkpoint.h5 and checkpoint.previous.h5,
which :func:`granfrag.io.resume.load_latest` falls back to when the last one is damaged.  A new
one is written whole and made durable under a temporary name first; only then does the current
one become the previous one (a hard link, so that checkpoint.h5 exists at every moment) and the
new one checkpoint.h5.  The last good checkpoint is never removed before the new one is on the
disk: when the new one does not fit, the previous (older) one is removed and the write tried once
more, and if it still does not fit the run stops with checkpoint.h5 as it was.
"""
from __future__ import annotations

import os
from pathlib import Path

from ...atomic import temporary_name
from ...diskspace import DiskFull
from ..setup_state import setup_state
from .base import Moment, Periodic, Reporter, Run

CHECKPOINT = "checkpoint.h5"
PREVIOUS = "checkpoint.previous.h5"


def rotate_in(new: Path, path: Path) -> None:
    """Make the complete file ``new`` the checkpoint ``path``, its current one the previous one."""
    previous = path.with_name(PREVIOUS)
    if path.exists():
        link = temporary_name(previous)
        try:
            os.link(path, link)
            os.replace(link, previous)
        except OSError:  # a file system without hard links: a moment without checkpoint.h5
            link.unlink(missing_ok=True)
            os.replace(path, previous)
    os.replace(new, path)
    try:
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass


class Checkpoint(Reporter):
    """Writes checkpoint.h5 (module doc) for the reporters of ``scheduler``; ``saved_time`` is
    the simulated time [s] of the last one this run wrote or resumed from."""

    name = "checkpoint"

    def __init__(self, run: Run, scheduler):
        self.run, self.scheduler = run, scheduler
        interval = getattr(run.scenario.output, "checkpoint_interval", None)
        self.times = Periodic(interval, first=interval or 0.0)
        self.path: Path | None = None
        self.saved_time: float | None = None

    def due(self) -> float:
        return self.times.next

    def at(self, moment: Moment) -> None:
        self.times.advance(self.run)
        self.write()

    def write(self) -> Path:
        """Flush every output, then write checkpoint.h5 for this moment (module doc)."""
        self.scheduler.flush()
        extra = {"run": setup_state(self.run.setup), "reporters": self.scheduler.state()}
        path = self.run.out / CHECKPOINT
        new = path.with_name(f".{CHECKPOINT}.{os.getpid()}.new.tmp")
        try:
            try:
                self.run.sim.save(new, extra=extra)
            except DiskFull:
                older = path.with_name(PREVIOUS)
                if not (older.exists() and path.exists()):
                    raise
                older.unlink()  # room for the new one; the last good one stays
                self.run.sim.save(new, extra=extra)
        except DiskFull as exc:  # named as the user knows it
            raise DiskFull(path, exc.needed, exc.free, exc.reason) from None
        rotate_in(new, path)
        self.path, self.saved_time = path, self.run.sim.time
        return self.path

    def info(self) -> dict:
        return {"checkpoint": self.path.name if self.path else None,
                "checkpoint_time_s": self.saved_time}

    def state(self) -> dict:
        return {"next": self.times.next}

    def restore(self, state: dict) -> None:
        self.times.next = state["next"]
        self.path = self.run.out / CHECKPOINT
        self.saved_time = self.run.sim.time

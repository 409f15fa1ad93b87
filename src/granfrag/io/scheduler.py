"""One scheduler drives a run's reporters (:mod:`granfrag.io.reporters`).

Between compiled chunks the :class:`Scheduler` is called as the loop's observer: every reporter
due from that step on (:meth:`~granfrag.io.reporters.base.Run.is_due`) gets the same
:class:`~granfrag.io.reporters.base.Moment`, in the order of the list, so what several read is
computed once; :meth:`Scheduler.next_due` tells the loop where the next chunk must end.  At the
end :meth:`Scheduler.finish` builds the :class:`~granfrag.io.reporters.base.Ending` and finishes
every reporter, and run.json (the last of them) says how the run ended.  A reporter that cannot
finish its files for lack of space (:class:`~granfrag.diskspace.DiskFull`) does not stop the others;
the run's status becomes "disk full" and run.json names the file.
"""
from __future__ import annotations

import numpy as np

from ..diskspace import DiskFull, no_room_reason
from .reporters.base import Ending, Moment, Reporter, Run


class Scheduler:
    """Drives ``reporters`` for ``run``; ``samples`` is the reporter whose ``last_time`` says when
    the last sample was taken (the time series), so that the end takes one only if it is new."""

    def __init__(self, run: Run, reporters: list[Reporter], samples):
        self.run = run
        self.reporters = list(reporters)
        names = [r.name for r in self.reporters if r.name]
        if len(set(names)) != len(names):
            raise ValueError(f"two reporters share a checkpoint name: {sorted(names)}")
        self.samples = samples
        self.last: Moment | None = None

    def start(self) -> None:
        for r in self.reporters:
            r.start(self.run)

    def next_due(self) -> float:
        """The earliest time [s] any reporter is due."""
        return min(r.due() for r in self.reporters)

    def __call__(self, sim) -> None:
        if self.run.stop is not None:
            self.run.stop.check()
        due = [r for r in self.reporters if self.run.is_due(r.due())]
        if not due:
            return
        moment = self.last = Moment(self.run)
        for r in due:
            r.at(moment)

    def flush(self) -> None:
        for r in self.reporters:
            r.flush()

    def state(self) -> dict:
        """Each reporter's state by its name (a checkpoint's /extra/reporters)."""
        return {r.name: r.state() for r in self.reporters if r.name}

    def restore(self, states: dict) -> None:
        """Continue from a checkpoint's /extra/reporters; a reporter of this run that the
        checkpoint does not know is refused (the two runs would not be the same)."""
        missing = [r.name for r in self.reporters if r.name and r.name not in states]
        if missing:
            raise KeyError(f"the checkpoint holds no state for the reporters {missing}")
        for r in self.reporters:
            if r.name:
                try:
                    r.restore(states[r.name])
                except KeyError as exc:
                    raise KeyError(f"the checkpoint's state of the {r.name!r} reporter lacks "
                                   f"{exc.args[0]} (written by another granfrag, or damaged)"
                                   ) from None

    @staticmethod
    def _finish_one(r: Reporter, ending: Ending, unfinished: list[str]) -> None:
        try:
            r.finish(ending)
        except OSError as exc:
            reason = no_room_reason(exc)
            if reason is None:
                raise
            if ending.status != "disk full":  # the run ended; its last writes did not fit
                ending.status = "disk full"
                text = str(exc) if isinstance(exc, DiskFull) else f"disk full: {exc}"
                ending.message = "; ".join(m for m in (ending.message, text) if m)
            unfinished.append(exc.path.name if isinstance(exc, DiskFull) else r.name)

    def finish(self, status: str, message: str = "") -> Ending:
        """Finish every reporter for a run that ended with ``status`` (see
        :class:`~granfrag.io.reporters.base.Ending`); returns the ending."""
        sim = self.run.sim
        sane = bool(np.all(np.isfinite(sim.elements.x)))
        last = self.samples.last_time
        moment = Moment(self.run) if sane else self.last
        stopped_at = None
        if status != "finished":
            stopped_at = float(sim.time if sane or last is None else last)
        ending = Ending(status, message, sane, moment, sane and (last is None or last < sim.time),
                        stopped_at)
        unfinished: list[str] = []
        *others, last = self.reporters
        for r in others:
            self._finish_one(r, ending, unfinished)
        if unfinished:  # said in run.json, which the last reporter writes
            ending.notes.append("not completed for lack of space: "
                                + ", ".join(dict.fromkeys(unfinished)))
        self._finish_one(last, ending, unfinished)
        return ending

"""results.h5 (the ``hdf5`` output): the set-up's geometry, every sample of the time series and of
the per-grain measures, the frames (positions, velocities, fragments, intact bonds of every
element at ``output.frame_interval``), and at the end the bond failures and the run's status
(:class:`~granfrag.io.hdf5.HDF5Writer`, which appends to the file in place).  Before each
checkpoint its flush is made durable (``fsync``), so a checkpoint never counts a sample the disk
does not hold."""
from __future__ import annotations

from ..hdf5 import Declared, HDF5Writer
from .base import Ending, Moment, Periodic, Reporter, Run
from .series import SERIES, Series


class ResultsH5(Reporter):
    name = "results_h5"

    def __init__(self, run: Run, series: Series):
        self.run, self.series = run, series
        self.samples = Periodic(run.scenario.series_interval)
        self.frames = Periodic(run.scenario.frame_interval)
        self.sample_count = 0
        self.frame_count = 0
        self.writer: HDF5Writer | None = None
        self.declared: list[Declared] = []

    def declare(self, dataset: Declared) -> None:
        """Have the file hold another reporter's ``dataset`` from its creation (so appending to
        it never copies the file); call before the run starts."""
        self.declared.append(dataset)

    def start(self, run: Run) -> None:
        if self.writer is None:
            from ..._version import __version__

            self.writer = HDF5Writer(run.out / "results.h5", run.setup, __version__,
                                     columns=dict(SERIES), datasets=tuple(self.declared))

    def due(self) -> float:
        return min(self.samples.next, self.frames.next)

    def at(self, moment: Moment) -> None:
        if self.run.is_due(self.samples.next):
            self.sample(moment)
            self.samples.advance(self.run)
        if self.run.is_due(self.frames.next):
            self.writer.frame(self.frame_count, moment.sim, moment.fragments, moment.intact_bonds)
            self.frame_count += 1
            self.frames.advance(self.run)

    def sample(self, moment: Moment) -> None:
        self.writer.sample(self.series.row(moment), dict(SERIES), moment.fragments)
        self.sample_count += 1

    def flush(self) -> None:
        self.writer.flush(durable=True)

    def finish(self, ending: Ending) -> None:
        if self.writer is None:  # the file could not be created
            return
        if ending.sample:
            self.sample(ending.moment)
        # the buffered samples hold finite values even when the state does not
        self.writer.finish(self.run.sim, ending.status, breaks=ending.sane)

    def info(self) -> dict:
        return {"frames": self.frame_count}

    def state(self) -> dict:
        return {"samples": self.sample_count, "frames": self.frame_count,
                "next_sample": self.samples.next, "next_frame": self.frames.next}

    def restore(self, state: dict) -> None:
        self.sample_count, self.frame_count = int(state["samples"]), int(state["frames"])
        self.samples.next, self.frames.next = state["next_sample"], state["next_frame"]
        self.writer = HDF5Writer.reopen(self.run.out / "results.h5", self.sample_count,
                                        self.frame_count, columns=dict(SERIES),
                                        datasets=tuple(self.declared))

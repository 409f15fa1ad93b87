"""The outputs of a run, one reporter each (:class:`~.base.Reporter`), driven by one
:class:`~granfrag.io.scheduler.Scheduler`.

To add an output, write a :class:`~.base.Reporter` (its :meth:`~.base.Reporter.due` time, what it
does :meth:`~.base.Reporter.at` a moment and at the :meth:`~.base.Reporter.finish`, its
:meth:`~.base.Reporter.state` for a checkpoint) and pass it to
:func:`granfrag.io.run.run_with_outputs` (``reporters=[...]``); docs/architecture.md shows one.
"""
from __future__ import annotations

from .base import Ending, Moment, Periodic, Reporter, Run
from .checkpoint import CHECKPOINT, Checkpoint
from .figures import Figures
from .fragment_sizes import FragmentSizes
from .frames import Frames
from .grains import Grains
from .results_h5 import ResultsH5
from .run_info import RunInfo, versions
from .series import SERIES, Series
from .viewer import Viewer

__all__ = ["Reporter", "Run", "Moment", "Ending", "Periodic", "Series", "Grains", "ResultsH5",
           "Frames", "Figures", "FragmentSizes", "Viewer", "Checkpoint", "RunInfo", "CHECKPOINT",
           "SERIES", "versions", "standard_reporters", "EverySample"]


class EverySample(Reporter):
    """Calls ``callback(moment)`` at every sample the time series takes (so once a sample, also
    across a resume: the series' schedule is the checkpointed one)."""

    def __init__(self, run: Run, series: Series, callback):
        self.run, self.series, self.callback = run, series, callback

    def due(self) -> float:
        return self.series.samples.next

    def at(self, moment: Moment) -> None:
        if self.series.last_time == moment.time:  # the series sampled this moment
            self.callback(moment)


def standard_reporters(run: Run, scheduler, extra=(), on_sample=None) -> dict[str, Reporter]:
    """The reporters of the outputs ``run`` asks for (``output.outputs``), in the order they are
    called at a moment: the records first, the caller's ``extra`` after the standard outputs, the
    checkpoint after everything it saves, run.json last (it reports every other)."""
    kinds = run.kinds
    series, grains = Series(run), Grains(run)
    results = ResultsH5(run, series) if "hdf5" in kinds else None
    figures = Figures(run, series, grains) if "figures" in kinds else None
    named: dict[str, Reporter] = {"grains": grains, "series": series}
    if kinds & {"csv", "hdf5", "figures"}:
        # before results.h5: its rows of a moment are buffered before that moment's flush
        named["fragment_sizes"] = FragmentSizes(run, results, figures)
    if results is not None:
        named["results_h5"] = results
    if "vtk" in kinds:
        named["frames"] = Frames(run)
    if figures is not None:
        named["figures"] = figures
    if "viewer" in kinds:  # after results_h5, which it reads (the schema asks for both)
        named["viewer"] = Viewer(run)
    reserved = {"grains", "series", "results_h5", "frames", "figures", "fragment_sizes",
                "viewer", "checkpoint", "run_info", "on_sample"}
    for k, r in enumerate(extra):
        name = r.name or f"extra_{k}"
        if name in reserved or name in named:
            raise ValueError(f"reporter name = {name!r}: taken by another output (a reporter's "
                             f"name is its checkpoint group; the standard ones are "
                             f"{', '.join(sorted(reserved))})")
        named[name] = r
    if on_sample is not None:
        named["on_sample"] = EverySample(run, series, on_sample)
    named["checkpoint"] = Checkpoint(run, scheduler)
    named["run_info"] = RunInfo(run, [r for r in named.values()])
    return named

"""Parameter studies: ``granfrag sweep`` over any scenario keys and seeds, run on Dask distributed.

A study file (:mod:`.schema`) names a base scenario, axes and seeds; :mod:`.expand` makes its runs;
:mod:`.cluster` and :mod:`.execute` run them on a local Dask cluster or a scheduler's workers,
each with :mod:`.runner` in its own folder, recording one row per run in study.csv
(:mod:`.table`, metrics of :mod:`.metrics`); :mod:`.stats`, :mod:`.figures` and :mod:`.report`
summarise it (mean, sd and 95 % CI over seeds; tests between packings; study.md).
"""
from .execute import StudyOutcome, run_study
from .expand import RunSpec, expand
from .schema import SIZE_RATIO, Study, StudyError, load_study

__all__ = ["run_study", "StudyOutcome", "load_study", "Study", "StudyError", "expand", "RunSpec",
           "SIZE_RATIO"]

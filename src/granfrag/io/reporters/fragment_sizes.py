"""The fragment size distribution of a run: at every sample (``output.interval``) the number and
mass of the fragments of each size k = 1..K elements, for the bed and for each third of it
(analysis.layers), and for the debris (every fragment but each grain's largest); at the end the
fits of the sizes of the pieces broken off (k <= K - 1: analysis.size_fit) for each of them.

Files: fragment_sizes.csv (``csv``: time_s, scope (bed, bottom, middle, top, debris), elements,
fragments, mass_kg, the sizes present only) and fragment_fits.csv (``csv``: a row a scope), rewritten at every frame time and at the
end; in results.h5 (``hdf5``, appended in place with its other samples) ``/fragment_sizes``:
time (T,), count_<scope> and mass_<scope> (T, K), and at the end elements (K,: the sizes 1..K),
and ``/fragment_fits``: a row a scope of the columns of fragment_fits.csv (NaN where a fit has no
value); and figures/fragment_distribution.png (``figures``: analysis.size_fit's data and fits).
"""
from __future__ import annotations

import numpy as np

from ...analysis.layers import LAYERS, layer_of
from ...analysis.size_fit import debris, fit_sizes
from ..csv import write_table
from ..hdf5 import Declared
from .base import Ending, Moment, Periodic, Reporter, Run

#: The scopes of the distribution: the bed, its thirds, and the bed's debris: every fragment but
#: the largest of each grain (the residue of a chipped grain).
SCOPES = ("bed",) + LAYERS + ("debris",)
SIZE_COLUMNS = ["time_s", "scope", "elements", "fragments", "mass_kg"]
FIT_COLUMNS = ["scope", "time_s", "fragments", "whole_grains", "n", "k_max", "k_min", "n_tail",
               "alpha", "alpha_low", "alpha_high", "ks_distance", "alpha_whole", "lognormal_mu",
               "lognormal_sigma", "ratio", "p_value", "preferred", "decided", "tail_ratio",
               "tail_p_value", "lognormal_mode", "lognormal_note", "tail_note"]
#: The text columns of the fits, with their HDF5 type (the others are numbers).
FIT_TEXT = {"scope": "S8", "preferred": "S16", "lognormal_note": "S160", "tail_note": "S160"}


def size_histogram(report, layers: np.ndarray, elements: int) -> tuple[np.ndarray, np.ndarray]:
    """(counts, masses): (5, K) fragments and their mass [kg] by size k = 1..K (column k - 1) for
    the bed, its bottom, middle and top thirds (``layers``: the third of each grain row) and the
    debris (:data:`SCOPES`)."""
    k = report.fragment_elements
    third = np.asarray(layers)[report.fragment_grain]
    counts = np.zeros((len(SCOPES), elements), dtype=np.int64)
    masses = np.zeros((len(SCOPES), elements))
    chips = debris(report)
    for s, scope in enumerate(SCOPES):
        sel = (slice(None) if scope == "bed" else chips if scope == "debris"
               else third == scope)
        counts[s] = np.bincount(k[sel] - 1, minlength=elements)[:elements]
        masses[s] = np.bincount(k[sel] - 1, weights=report.fragment_mass[sel],
                                minlength=elements)[:elements]
    return counts, masses


def fits_of(counts: np.ndarray, elements: int) -> dict:
    """{scope: the fit of its pieces (k <= K - 1) as a dict, or None}."""
    sizes = np.arange(1, elements + 1)
    out = {}
    for s, scope in enumerate(SCOPES):
        fit = fit_sizes(np.repeat(sizes, counts[s]), elements - 1)
        out[scope] = None if fit is None else fit.as_dict()
    return out


class FragmentSizes(Reporter):
    """The fragment size distribution (module doc); ``results`` is the run's
    :class:`~.results_h5.ResultsH5` (None without the ``hdf5`` output), ``figures`` its
    :class:`~.figures.Figures` (which lists the figure for run.json)."""

    name = "fragment_sizes"

    def __init__(self, run: Run, results=None, figures=None):
        self.run, self.results, self.figures = run, results, figures
        scn = run.scenario
        self.elements = int(np.max(run.setup.grains.element_count))
        self.layers = layer_of(run.setup.packing.centres)
        self.times: list[float] = []
        self.counts: list[np.ndarray] = []
        self.masses: list[np.ndarray] = []
        self.fits: dict = {}
        self.samples = Periodic(scn.series_interval)
        self.tables = Periodic(scn.frame_interval if run.kinds & {"vtk", "hdf5"} else None)
        if results is not None:
            for d in self.declared():
                results.declare(d)

    def declared(self) -> list[Declared]:
        """The datasets this output adds to results.h5."""
        k = (self.elements,)
        out = [Declared("fragment_sizes", "time", (), np.float64, "s")]
        for scope in SCOPES:
            out += [Declared("fragment_sizes", f"count_{scope}", k, np.int64),
                    Declared("fragment_sizes", f"mass_{scope}", k, np.float64, "kg")]
        out.append(Declared("fragment_sizes", "elements", (), np.int64, per_sample=False))
        for column in FIT_COLUMNS:
            out.append(Declared("fragment_fits", column, (), FIT_TEXT.get(column, np.float64),
                                "s" if column == "time_s" else "", per_sample=False))
        return out

    @property
    def writer(self):
        """results.h5's writer (None without the ``hdf5`` output or before the run starts)."""
        return None if self.results is None else self.results.writer

    def due(self) -> float:
        return min(self.samples.next, self.tables.next)

    def at(self, moment: Moment) -> None:
        if self.run.is_due(self.samples.next):
            self.sample(moment)
            self.samples.advance(self.run)
        if self.run.is_due(self.tables.next):
            self.write(final=False)
            self.tables.advance(self.run)

    def sample(self, moment: Moment) -> None:
        c, m = size_histogram(moment.fragments, self.layers[: moment.fragments.grain_count],
                              self.elements)
        self.times.append(moment.time)
        self.counts.append(c)
        self.masses.append(m)
        if self.writer is not None:
            self.writer.append("fragment_sizes", "time", [moment.time], "s")
            for s, scope in enumerate(SCOPES):
                self.writer.append("fragment_sizes", f"count_{scope}", c[s][None])
                self.writer.append("fragment_sizes", f"mass_{scope}", m[s][None], "kg")

    def finish(self, ending: Ending) -> None:
        if ending.status == "disk full":  # no room for the tables: the resumed run writes them
            return
        if ending.sample and ending.moment is not None:
            self.sample(ending.moment)
        if not self.times:
            return
        try:  # a fit that fails must never cost the files or hide the run's own outcome
            self.fits = fits_of(self.counts[-1], self.elements)
        except Exception as exc:  # noqa: BLE001
            ending.notes.append(f"fragment size fits failed: {exc!r}")
        self.write(final=True, ending=ending)

    def write(self, final: bool, ending: Ending | None = None) -> None:
        """The files of the samples so far (the fits and the figure only at the end)."""
        if not self.times:
            return
        kinds = self.run.kinds
        if "csv" in kinds:
            self._write_csv(final)
        if final and self.writer is not None:
            self._write_fits_h5()
        if final and "figures" in kinds:
            self._figure(ending)

    def _figure(self, ending: Ending | None) -> None:
        from ...viz.size_fit import plot_size_distribution

        name = "figures/fragment_distribution.png"
        try:
            (self.run.out / "figures").mkdir(exist_ok=True)
            plot_size_distribution(dict(zip(SCOPES, self.counts[-1])), self.fits,
                                   self.elements - 1, self.run.out / name,
                                   title=f"fragments at {self.times[-1] * 1e3:.3g} ms")
        except Exception as exc:  # noqa: BLE001 - as every figure (reporters/figures.py)
            if ending is not None:
                ending.notes.append(f"figures failed: fragment_distribution.png: {exc!r}")
            return
        if self.figures is not None and name not in self.figures.files:
            self.figures.files.append(name)

    def _fit_rows(self) -> list[dict]:
        """A row a scope: its fragments at the last sample and its fit (module doc)."""
        last = self.counts[-1]
        return [{"scope": scope, "time_s": self.times[-1], "fragments": int(last[s].sum()),
                 "whole_grains": int(last[s, -1]), **(self.fits.get(scope) or {})}
                for s, scope in enumerate(SCOPES)]

    def _write_fits_h5(self) -> None:
        """The sizes and the fits into results.h5 (written with its final flush)."""
        self.writer.append("fragment_sizes", "elements", np.arange(1, self.elements + 1))
        rows = self._fit_rows()
        for column in FIT_COLUMNS:
            dtype = FIT_TEXT.get(column)
            values = [row.get(column) for row in rows]
            if dtype is not None:
                data = np.array(["" if v is None else str(v) for v in values], dtype=dtype)
            else:
                data = np.array([np.nan if v is None else float(v) for v in values])
            self.writer.append("fragment_fits", column, data, "s" if column == "time_s" else "")

    def _write_csv(self, final: bool) -> None:
        rows = []
        for t, c, m in zip(self.times, self.counts, self.masses):
            for s, scope in enumerate(SCOPES):
                for k in np.flatnonzero(c[s]):
                    rows.append([t, scope, int(k + 1), int(c[s, k]), m[s, k]])
        write_table(self.run.out / "fragment_sizes.csv", SIZE_COLUMNS, rows)
        if final:
            fit_rows = [[_cell(row.get(c)) for c in FIT_COLUMNS] for row in self._fit_rows()]
            write_table(self.run.out / "fragment_fits.csv", FIT_COLUMNS, fit_rows)

    def info(self) -> dict:
        return {"fragment_fit": self.fits.get("bed")} if self.fits else {}

    def state(self) -> dict:
        shape = (-1, len(SCOPES), self.elements)
        return {"times": np.array(self.times, dtype=np.float64),
                "counts": np.array(self.counts, dtype=np.int64).reshape(shape),
                "masses": np.array(self.masses, dtype=np.float64).reshape(shape),
                "next_sample": self.samples.next, "next_table": self.tables.next}

    def restore(self, state: dict) -> None:
        shape = np.shape(state["counts"])[1:]
        if shape != (len(SCOPES), self.elements):
            raise KeyError(f"counts of {len(SCOPES)} scopes x {self.elements} sizes "
                           f"(it holds {shape})")
        self.times = np.asarray(state["times"]).tolist()
        self.counts = list(np.asarray(state["counts"]))
        self.masses = list(np.asarray(state["masses"]))
        self.samples.next, self.tables.next = state["next_sample"], state["next_table"]


def _cell(v):
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    return v

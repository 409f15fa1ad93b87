"""The per-grain history and table: at each sample every grain's intact share of bonds and fragment
count, the time of its first broken bond and of its fragmentation (the first sample at which a
piece has come off); grains.csv (a row per grain) and layers.csv (breakage per third of the bed at
sixths of the duration), the ``csv`` output, rewritten at every frame time and at the end."""
from __future__ import annotations

import numpy as np

from ...analysis.fragments import analyse_fragments
from ...analysis.layers import breakage_by_layer, layer_of
from ...analysis.surface import grain_surfaces
from ..csv import write_table
from .base import Ending, Moment, Periodic, Reporter, Run

GRAIN_COLUMNS = ["grain", "x0_m", "y0_m", "z0_m", "layer", "elements", "bonds", "intact_fraction",
                 "fragments", "largest_fraction", "detached", "first_break_s", "broken_s",
                 "surface_ratio"]
LAYER_COLUMNS = ["time_s", "layer", "grains", "fragmented_grains", "bonds", "broken_bonds",
                 "broken_fraction"]


class Grains(Reporter):
    """Per-grain histories (module doc): ``times`` [s], ``intact`` and ``fragments`` (a row a
    sample), ``first_break`` and ``broken_at`` [s] (NaN: not yet) per grain."""

    name = "grains"

    def __init__(self, run: Run):
        self.run = run
        scn, count = run.scenario, run.setup.grains.count
        self.layers = layer_of(run.setup.packing.centres)
        self.times: list[float] = []
        self.intact: list[np.ndarray] = []
        self.fragments: list[np.ndarray] = []
        self.first_break = np.full(count, np.nan)
        self.broken_at = np.full(count, np.nan)
        self.samples = Periodic(scn.series_interval)
        frames = bool(run.kinds & {"vtk", "hdf5"})
        self.tables = Periodic(scn.frame_interval if "csv" in run.kinds and frames else None)
        self.last = None  # the fragments of the last moment measured
        self.surface_ratio = None  # S / S0 of each grain at that moment (analysis.surface)

    def due(self) -> float:
        return min(self.samples.next, self.tables.next)

    def at(self, moment: Moment) -> None:
        if self.run.is_due(self.samples.next):
            self.sample(moment)
            self.samples.advance(self.run)
        if self.run.is_due(self.tables.next):
            self.last = moment.fragments
            self.surface_ratio = moment.surfaces.ratio
            self.write_tables()
            self.tables.advance(self.run)

    def sample(self, moment: Moment) -> None:
        rep, t = moment.fragments, moment.time
        self.last = rep
        self.surface_ratio = moment.surfaces.ratio
        self.times.append(t)
        self.intact.append(rep.intact_fraction.copy())
        self.fragments.append(rep.fragment_count.copy())
        new_break = np.isnan(self.first_break) & (rep.intact_bonds < rep.bond_count)
        self.first_break[new_break] = t
        new_broken = np.isnan(self.broken_at) & (rep.detached > 0)
        self.broken_at[new_broken] = t

    def finish(self, ending: Ending) -> None:
        if ending.sample:
            self.sample(ending.moment)
        if "csv" in self.run.kinds and self.last is not None:
            self.write_tables()

    def write_tables(self) -> None:
        rep, c, layers = self.last, self.run.setup.packing.centres, self.layers
        rows = [[int(rep.grain_ids[q]), c[q, 0], c[q, 1], c[q, 2], str(layers[q]),
                 int(rep.element_count[q]), int(rep.bond_count[q]), rep.intact_fraction[q],
                 int(rep.fragment_count[q]), rep.largest_fraction[q], int(rep.detached[q]),
                 self.first_break[q], self.broken_at[q], self.surface_ratio[q]]
                for q in range(rep.grain_count)]
        write_table(self.run.out / "grains.csv", GRAIN_COLUMNS, rows)
        self.write_layers()

    def write_layers(self) -> None:
        """layers.csv: broken bonds and fragmented grains per third of the bed at a sixth, two
        sixths, ... of the run's duration (up to the time reached)."""
        sim = self.run.sim
        el, bonds = sim.elements, sim.bonds
        times = [k * self.run.scenario.run.duration / 6.0 for k in range(1, 7)]
        times = [t for t in times if t <= sim.time + 0.5 * sim.dt]  # the nearest step
        grain = el.grain[bonds.i]
        own = grain >= 0
        rows = breakage_by_layer(self.layers, grain[own], bonds.break_time[own], self.broken_at,
                                 times)
        write_table(self.run.out / "layers.csv", LAYER_COLUMNS,
                    [[r[c] for c in LAYER_COLUMNS] for r in rows])

    def info(self) -> dict:
        broken = ~np.isnan(self.broken_at)
        return {"broken_grains": int(np.count_nonzero(broken)),
                "broken_grain_ids": [int(i) for i in self.run.setup.grains.grain_ids[broken]]}

    def state(self) -> dict:
        count = self.run.setup.grains.count
        return {"times": np.array(self.times, dtype=np.float64),
                "intact": np.array(self.intact, dtype=np.float64).reshape(-1, count),
                "fragments": np.array(self.fragments, dtype=np.int64).reshape(-1, count),
                "first_break": self.first_break, "broken_at": self.broken_at,
                "next_sample": self.samples.next, "next_table": self.tables.next}

    def restore(self, state: dict) -> None:
        self.times = np.asarray(state["times"]).tolist()
        self.intact = list(state["intact"])
        self.fragments = list(state["fragments"])
        self.first_break = np.array(state["first_break"])
        self.broken_at = np.array(state["broken_at"])
        self.samples.next, self.tables.next = state["next_sample"], state["next_table"]
        self.last = analyse_fragments(self.run.sim)
        self.surface_ratio = grain_surfaces(self.last, self.run.sim.elements.radius,
                                            self.run.setup.grains.lattice).ratio

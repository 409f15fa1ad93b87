"""The time series: one row a sample (``output.interval``) kept for the figures and run.json, and
timeseries.csv (the ``csv`` output), rewritten whole every :data:`~granfrag.io.hdf5.FLUSH_EVERY`
rows, at every frame time and at the end."""
from __future__ import annotations

import math

import numpy as np

from ...analysis.breakage import kwh_per_tonne, specific_energy
from ...analysis.layers import LAYERS, layer_of
from ...engine.energies import kinetic_energy
from ...physics.bonds import MODE_COMPRESSION, MODE_SHEAR, MODE_TENSION
from ...scenario.build import WALL_BOTTOM
from ...scenario.records import piston_load
from ..csv import SeriesCSV
from ..hdf5 import FLUSH_EVERY
from .base import Ending, Moment, Periodic, Reporter, Run

#: (column, unit) of the time series, in the order of timeseries.csv.
SERIES = [("time", "s"), ("load", "N"), ("piston_velocity", "m/s"), ("piston_z", "m"),
          ("piston_displacement", "m"), ("reaction", "N"), ("floor", "N"), ("broken_bonds", ""),
          ("broken_tension", ""), ("broken_compression", ""), ("broken_shear", ""),
          ("broken_grains", ""), ("fragments", ""), ("intact_fraction", ""),
          ("kinetic_energy", "J"), ("max_overlap", "r"), ("work", "J"), ("dissipated", "J"),
          ("released", "J"), ("energy_error", "J"), ("specific_energy", "J/kg"),
          ("specific_energy_kwh", "kWh/t"), ("new_surface", "m2"), ("surface_ratio", ""),
          ("surface_ratio_bottom", ""), ("surface_ratio_middle", ""), ("surface_ratio_top", "")]


def csv_columns() -> list[str]:
    """timeseries.csv's header: each column with its unit (``reaction_N``, ``piston_velocity_m_s``)."""
    return [f"{k}_{u.replace('/', '_')}" if u else k for k, u in SERIES]


class Series(Reporter):
    """The time series of a run (module doc).  ``rows[column]`` holds every sample so far."""

    name = "series"

    def __init__(self, run: Run):
        self.run = run
        scn = run.scenario
        self.rows: dict[str, list] = {k: [] for k, _ in SERIES}
        self.energy0: float | None = None  # the energy balance's total at the first sample [J]
        self.layers = layer_of(run.setup.packing.centres)
        self.samples = Periodic(scn.series_interval)
        self.csv: SeriesCSV | None = None
        frames = bool(run.kinds & {"vtk", "hdf5"})
        self.flushes = Periodic(scn.frame_interval if "csv" in run.kinds and frames else None)

    def start(self, run: Run) -> None:
        if "csv" in run.kinds and self.csv is None:
            self.csv = SeriesCSV(run.out / "timeseries.csv", csv_columns())

    def due(self) -> float:
        return min(self.samples.next, self.flushes.next)

    @property
    def last_time(self) -> float | None:
        return self.rows["time"][-1] if self.rows["time"] else None

    def row(self, moment: Moment) -> dict:
        """The time-series row of ``moment`` (computed once a moment)."""
        if "series_row" not in moment.__dict__:
            moment.__dict__["series_row"] = self._row(moment)
        return moment.__dict__["series_row"]

    def _row(self, m: Moment) -> dict:
        sim, rep, scn, setup = m.sim, m.fragments, self.run.scenario, self.run.setup
        z, vp = m.piston()
        modes = np.bincount(sim.bonds.break_mode.astype(np.int64), minlength=4)
        drive = float(piston_load(scn, sim.time))
        ke = sum(kinetic_energy(sim.elements))
        # the energy balance (engine.energies): work done on the bed, dissipated, released by
        # broken bonds, and the balance's error, its total's change since the first sample
        en = m.energies
        if self.energy0 is None:
            self.energy0 = en["total"]
        floor = float(sim.wall_forces()[WALL_BOTTOM] @ sim.walls.normal[WALL_BOTTOM])
        return {"time": sim.time, "load": drive if scn.piston.drive != "velocity" else math.nan,
                "piston_velocity": vp, "piston_z": z,
                "piston_displacement": setup.piston_start - z, "reaction": -sim.piston.reaction,
                "floor": floor,
                "broken_bonds": int(modes[1:].sum()), "broken_tension": int(modes[MODE_TENSION]),
                "broken_compression": int(modes[MODE_COMPRESSION]),
                "broken_shear": int(modes[MODE_SHEAR]), "broken_grains": rep.broken_grains,
                "fragments": int(rep.fragment_count.sum()),
                "intact_fraction": float(rep.intact_bonds.sum() / max(rep.bond_count.sum(), 1)),
                "kinetic_energy": ke, "max_overlap": sim.largest_overlap()[0],
                "work": en["work"], "dissipated": en["dissipated"], "released": en["released"],
                "energy_error": en["total"] - self.energy0, **self._breakage(m)}

    def _breakage(self, m: Moment) -> dict:
        """The specific energy W / M of the bed (analysis.breakage) and the surface S / S0 of its
        grains, in all and per third (analysis.surface)."""
        rep, surf = m.fragments, m.surfaces
        e = specific_energy(m.energies["work"], float(rep.grain_mass.sum()))
        row = {"specific_energy": e, "specific_energy_kwh": kwh_per_tonne(e),
               "new_surface": surf.new, "surface_ratio": surf.total_ratio()}
        layers = self.layers[: rep.grain_count]
        for third in LAYERS:
            row[f"surface_ratio_{third}"] = surf.total_ratio(layers == third)
        return row

    def at(self, moment: Moment) -> None:
        if self.run.is_due(self.samples.next):
            self.sample(moment)
            self.samples.advance(self.run)
        if self.run.is_due(self.flushes.next):
            self.flush()
            self.flushes.advance(self.run)

    def sample(self, moment: Moment) -> None:
        row = self.row(moment)
        for k, v in row.items():
            self.rows[k].append(v)
        if self.csv is not None:
            self.csv.append({c: row[k] for c, (k, _) in zip(self.csv.columns, SERIES)})
            if len(self.csv.lines) % FLUSH_EVERY == 0:
                self.csv.flush()

    def flush(self) -> None:
        if self.csv is not None:
            self.csv.flush()

    def finish(self, ending: Ending) -> None:
        if ending.sample:
            self.sample(ending.moment)
        self.flush()

    def state(self) -> dict:
        return {"rows": {k: np.array(v) for k, v in self.rows.items()},
                "energy0": math.nan if self.energy0 is None else self.energy0,
                "next_sample": self.samples.next, "next_flush": self.flushes.next}

    def restore(self, state: dict) -> None:
        missing = [k for k, _ in SERIES if k not in state["rows"]]
        if missing:
            raise KeyError(f"the columns {missing}")
        self.rows = {k: np.asarray(state["rows"][k]).tolist() for k, _ in SERIES}
        self.energy0 = None if math.isnan(state["energy0"]) else float(state["energy0"])
        self.samples.next, self.flushes.next = state["next_sample"], state["next_flush"]
        if "csv" in self.run.kinds:
            self.csv = SeriesCSV(self.run.out / "timeseries.csv", csv_columns())
            count = len(self.rows["time"])
            self.csv.restore([{c: self.rows[k][q] for c, (k, _) in zip(self.csv.columns, SERIES)}
                              for q in range(count)])

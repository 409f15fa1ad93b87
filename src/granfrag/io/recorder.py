"""The observer that writes a run's outputs, and :func:`run_with_outputs` around ``Simulation.run``.

A :class:`Recorder` is called between compiled chunks.  At each sample (``output.interval``) it
analyses the fragments and appends a row to timeseries.csv and results.h5; at each frame
(``output.frame_interval``) it writes frames/bed_<k>.vtp, frames/piston_<k>.vtp and the frame into
results.h5, and rewrites bed.pvd, container.pvd and grains.csv; at each snapshot time it keeps a
copy of the positions and damage, drawn as figures/snapshot_<t>ms.png at the end (<t> the time
asked for; matplotlib never holds up the run).  :meth:`Recorder.finish` writes the last sample,
grains.csv, the bond failures, the figures and run.json, and is called even when the run stops
early (Ctrl-C, SIGTERM, an unstable run), so every output written before the stop stays readable: the
figures mark the stop on their time axes, the bed is drawn as it was at the stop, and run.json
lists the snapshots the run never reached.

Output times (DECISION, issue 12).  A sample, frame or snapshot asked for at time T is taken at the
step nearest to T: :func:`run_with_outputs` runs the simulation in chunks that end on the step
whose time is nearest to the next time due, so the state written is a real state of the run,
at most dt/2 from T, and the offset never accumulates (the next time due is T + interval, not the
time reached + interval); the run ends on the step nearest to its duration.  The row's ``time``
column is the state's own time.  Neither shortening
a step to land exactly on T (it would change the trajectory with the output settings) nor
interpolating between steps (an interpolated state is no state of the run: its bonds, fragments and
overlaps would not belong together) was taken.

Every file is written atomically (a temporary file renamed over the old one).

Checkpoints: every ``output.checkpoint_interval`` of simulated time, and when a stop signal
arrives, the recorder writes checkpoint.h5: the simulation's whole state
(:mod:`granfrag.engine.checkpoint`) with, under /extra, what this layer needs to continue (the
scenario, the packing and grains, and the recorder's own state: samples, frames, schedules).
:func:`granfrag.io.resume.resume_with_outputs` continues such a run and its outputs bit for bit.
"""
from __future__ import annotations

import dataclasses
import json
import math
import platform
import sys
import time as wallclock
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import threads
from ..analysis.fragments import analyse_fragments
from ..analysis.layers import breakage_by_layer, layer_of
from ..engine.clusters import LANES
from ..engine.energies import energies, kinetic_energy
from ..engine.simulation import SimulationError
from ..physics.bonds import MODE_COMPRESSION, MODE_SHEAR, MODE_TENSION
from ..scenario.build import WALL_BOTTOM
from ..scenario.records import piston_load
from . import vtk
from .csv import SeriesCSV, write_table
from .hdf5 import FLUSH_EVERY, HDF5Writer
from .outdir import check_output_dir, clear_previous_run
from .progress import Reporter, SimulationProgress
from .signals import StopFlag, StopRequested, catch_stop_signals

CHECKPOINT = "checkpoint.h5"

SERIES = [("time", "s"), ("load", "N"), ("piston_velocity", "m/s"), ("piston_z", "m"),
          ("piston_displacement", "m"), ("reaction", "N"), ("floor", "N"), ("broken_bonds", ""),
          ("broken_tension", ""), ("broken_compression", ""), ("broken_shear", ""),
          ("broken_grains", ""), ("fragments", ""), ("intact_fraction", ""),
          ("kinetic_energy", "J"), ("max_overlap", "r"), ("work", "J"), ("dissipated", "J"),
          ("released", "J"), ("energy_error", "J")]
GRAIN_COLUMNS = ["grain", "x0_m", "y0_m", "z0_m", "layer", "elements", "bonds", "intact_fraction",
                 "fragments", "largest_fraction", "detached", "first_break_s", "broken_s"]
LAYER_COLUMNS = ["time_s", "layer", "grains", "fragmented_grains", "bonds", "broken_bonds",
                 "broken_fraction"]


def versions() -> dict:
    import h5py
    import numba
    import pydantic

    from .._version import __version__

    return {"granfrag": __version__, "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "h5py": h5py.__version__, "pydantic": pydantic.VERSION,
            "platform": platform.platform()}


@dataclass
class RunResult:
    """How a run ended: ``status`` is "finished", "interrupted" (SIGINT, Ctrl-C), "terminated"
    (SIGTERM) or "failed"; ``message`` says why; ``signal`` names a stop signal that arrived
    (also one that only cut the figures short), else None."""

    status: str
    message: str
    out_dir: Path
    wall_time: float
    steps: int
    sim_time: float
    files: list[str] = field(default_factory=list)
    signal: str | None = None
    checkpoint: Path | None = None


def _fields(obj) -> dict:
    """The dataclass fields of ``obj`` as a dict (every field: new ones are carried)."""
    return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}


class Recorder:
    """Writes the outputs of a :class:`~granfrag.scenario.Setup` into ``out_dir`` (see module doc)."""

    def __init__(self, setup, out_dir, on_sample=None, reporter: Reporter | None = None,
                 stop: StopFlag | None = None, state: dict | None = None):
        from .._version import __version__

        self.setup = setup
        self.scn = scn = setup.scenario
        self.sim = setup.simulation
        self.out = Path(out_dir)
        self.kinds = set(scn.output.outputs)
        self.on_sample = on_sample
        self.reporter = reporter or Reporter(quiet=True)
        self.stop = stop
        self.out.mkdir(parents=True, exist_ok=True)
        self.started = wallclock.time()
        self.steps0 = self.sim.step_count
        self.checkpoint_interval = getattr(scn.output, "checkpoint_interval", None)
        self.next_checkpoint = self.checkpoint_interval or math.inf
        self.checkpoint_path: Path | None = None
        self.until = scn.run.duration
        if "figures" in self.kinds:
            (self.out / "figures").mkdir(exist_ok=True)
        if "vtk" in self.kinds:
            (self.out / "frames").mkdir(exist_ok=True)
        self.series: dict[str, list] = {k: [] for k, _ in SERIES}
        self.grain_times: list[float] = []
        self.grain_intact: list[np.ndarray] = []
        self.grain_fragments: list[np.ndarray] = []
        self.next_sample = 0.0
        self.next_frame = 0.0
        self.snapshots = sorted(scn.snapshot_times)
        self.snapshot_states: list[dict] = []  # drawn at the end
        self.snapshots_drawn: list[dict] = []
        self.snapshots_missing: list[float] = []
        self.stopped_at: float | None = None
        self.figure_files: list[str] = []
        self.chosen_grains: dict = {}
        self.layers = layer_of(setup.packing.centres)
        self.frames: list[tuple[float, int]] = []
        self.report = None
        self.energy0 = None  # the energy balance at the first sample [J]
        el = self.sim.elements
        b = self.sim.bonds
        self.bonds_per_element = np.bincount(b.i, minlength=el.count) + np.bincount(b.j, minlength=el.count)
        g = setup.grains
        self.first_break = np.full(g.count, np.nan)
        self.broken_at = np.full(g.count, np.nan)
        if state is not None:
            self._restore(state)
            return
        self.h5 = HDF5Writer(self.out / "results.h5", setup, __version__) if "hdf5" in self.kinds else None
        self.csv = SeriesCSV(self.out / "timeseries.csv", self._csv_columns()) if "csv" in self.kinds else None
        self.write_run_json("running", "")
        if "vtk" in self.kinds:
            z1 = setup.piston_start * 1.2
            pts, quads = vtk.cylinder_surface(scn.container.diameter / 2.0, 0.0, z1)
            vtk.write_vtp(self.out / "frames" / "cylinder.vtp", pts, polys=quads)

    @staticmethod
    def _csv_columns() -> list[str]:
        return [f"{k}_{u.replace('/', '_')}" if u else k for k, u in SERIES]

    # --- checkpoints ------------------------------------------------------------------------
    def state(self) -> dict:
        """What a resumed recorder needs (stored in the checkpoint's /extra/recorder)."""
        g = self.setup.grains.count
        snaps = self.snapshot_states
        return {
            "series": {k: np.array(v) for k, v in self.series.items()},
            "grain_times": np.array(self.grain_times, dtype=np.float64),
            "grain_intact": np.array(self.grain_intact, dtype=np.float64).reshape(-1, g),
            "grain_fragments": np.array(self.grain_fragments, dtype=np.int64).reshape(-1, g),
            "next_sample": self.next_sample, "next_frame": self.next_frame,
            "next_checkpoint": self.next_checkpoint,
            "snapshots": np.array(self.snapshots, dtype=np.float64),
            "snapshot_states": [dict(snap) for snap in snaps],
            "frame_times": np.array([f[0] for f in self.frames], dtype=np.float64),
            "first_break": self.first_break, "broken_at": self.broken_at,
            "wall_time": wallclock.time() - self.started, "steps0": self.steps0,
            "until": self.until,
            "energy0": math.nan if self.energy0 is None else self.energy0,
        }

    def setup_state(self) -> dict:
        """The scenario and what was built from it, to rebuild the Setup without packing again."""
        times, values = self.scn._load
        return {"scenario": json.dumps(self.scn.raw),
                "scenario_file": str(self.scn.source) if self.scn.source else "",
                "load_times": times, "load_values": values,
                "packing": _fields(self.setup.packing), "grains": _fields(self.setup.grains),
                "piston_wall": self.setup.piston_wall, "piston_start": self.setup.piston_start}

    def write_checkpoint(self) -> Path:
        """Flush every output, then write checkpoint.h5 (atomically) for this moment."""
        if self.h5 is not None:
            self.h5.flush()
        if self.csv is not None:
            self.csv.flush()
        self.checkpoint_path = self.sim.save(
            self.out / CHECKPOINT, extra={"run": self.setup_state(), "recorder": self.state()})
        return self.checkpoint_path

    def _restore(self, st: dict) -> None:
        """Continue from the recorder state ``st`` of a checkpoint: the samples, frames and
        schedules come back, and the files are cut back to what the checkpoint knew."""
        samples = len(st["grain_times"])  # one series row and one grain row a sample
        # a column added since the checkpoint was written (floor) comes back as NaN rows
        self.series = {k: (np.asarray(st["series"][k]).tolist() if k in st["series"]
                           else [math.nan] * samples) for k, _ in SERIES}
        self.grain_times = st["grain_times"].tolist()
        self.grain_intact = list(st["grain_intact"])
        self.grain_fragments = list(st["grain_fragments"])
        self.next_sample, self.next_frame = st["next_sample"], st["next_frame"]
        self.next_checkpoint = st["next_checkpoint"]
        self.snapshots = st["snapshots"].tolist()
        self.snapshot_states = [dict(snap) for snap in st["snapshot_states"]]
        for stale in (self.out / "figures").glob("snapshot_stopped_*"):  # of the stopped run
            stale.unlink()
        self.frames = [(t, k) for k, t in enumerate(st["frame_times"].tolist())]
        self.first_break, self.broken_at = st["first_break"], st["broken_at"]
        self.started = wallclock.time() - st["wall_time"]
        self.steps0 = st["steps0"]
        energy0 = float(st.get("energy0", math.nan))
        self.energy0 = None if math.isnan(energy0) else energy0
        self.report = analyse_fragments(self.sim)
        self.h5 = (HDF5Writer.reopen(self.out / "results.h5", samples, len(self.frames),
                                     columns=dict(SERIES))
                   if "hdf5" in self.kinds else None)
        self.csv = None
        if "csv" in self.kinds:
            self.csv = SeriesCSV(self.out / "timeseries.csv", self._csv_columns())
            self.csv.restore([{c: self.series[k][q] for c, (k, _) in zip(self.csv.columns, SERIES)}
                              for q in range(samples)])
        if "vtk" in self.kinds:
            k = len(self.frames)
            for p in (self.out / "frames").glob("*_*.vtp"):
                stem = p.stem.rpartition("_")[2]
                if stem.isdigit() and int(stem) >= k:
                    p.unlink()
            self._write_collections()
        self.write_run_json("running", "")

    # --- what is due ------------------------------------------------------------------------
    def _due(self, t_next: float) -> bool:
        """True from the step nearest to ``t_next`` on (ties go to the earlier step)."""
        return self.sim.time >= t_next - 0.5 * self.sim.dt

    def next_due(self) -> float:
        """The earliest time [s] at which a sample, frame or snapshot is due."""
        times = [self.next_sample]
        if "vtk" in self.kinds or "hdf5" in self.kinds:
            times.append(self.next_frame)
        if "figures" in self.kinds and self.snapshots:
            times.append(self.snapshots[0])
        if self.next_checkpoint is not None:
            times.append(self.next_checkpoint)
        return min(times)

    def __call__(self, sim) -> None:
        if self.stop is not None:
            self.stop.check()
        take_sample = self._due(self.next_sample)
        take_frame = "vtk" in self.kinds or "hdf5" in self.kinds
        take_frame = take_frame and self._due(self.next_frame)
        take_snap = "figures" in self.kinds and self.snapshots and self._due(self.snapshots[0])
        take_checkpoint = self._due(self.next_checkpoint)
        if not (take_sample or take_frame or take_snap or take_checkpoint):
            return
        self.report = analyse_fragments(sim)
        if take_sample:
            self._sample()
            while self._due(self.next_sample):
                self.next_sample += self.scn.series_interval
        if take_frame:
            self._frame()
            while self._due(self.next_frame):
                self.next_frame += self.scn.frame_interval
        while take_snap and self.snapshots and self._due(self.snapshots[0]):
            self._snapshot(self.snapshots.pop(0))
        if take_checkpoint:
            while self._due(self.next_checkpoint):
                self.next_checkpoint += self.checkpoint_interval
            self.write_checkpoint()
        if self.on_sample is not None and take_sample:
            self.on_sample(self)

    # --- writers ----------------------------------------------------------------------------
    def intact_bonds_per_element(self) -> np.ndarray:
        b = self.sim.bonds
        n = self.sim.elements.count
        ok = b.intact.astype(bool)
        return np.bincount(b.i[ok], minlength=n) + np.bincount(b.j[ok], minlength=n)

    def damage(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            d = 1.0 - self.intact_bonds_per_element() / self.bonds_per_element
        return np.nan_to_num(d, nan=0.0)

    def piston_state(self) -> tuple[float, float]:
        w = self.setup.piston_wall
        walls = self.sim.walls
        return float(walls.point[w, 2]), float(walls.velocity[w] @ walls.normal[w])

    def floor_force(self) -> float:
        """The floor's push on the bed along its normal [N]: the load the bed passes down to the
        bottom (at rest the weight of bed and plate; it lags the piston's reaction by the time a
        compression wave takes to cross the bed)."""
        return float(self.sim.wall_forces()[WALL_BOTTOM] @ self.sim.walls.normal[WALL_BOTTOM])

    def row(self) -> dict:
        sim, rep, scn = self.sim, self.report, self.scn
        z, vp = self.piston_state()
        modes = np.bincount(sim.bonds.break_mode.astype(np.int64), minlength=4)
        drive = float(piston_load(scn, sim.time))
        ke = sum(kinetic_energy(sim.elements))
        # the energy balance (engine.energies): work done on the bed, dissipated, released by
        # broken bonds, and the balance's error, its total's change since the first sample
        en = energies(sim)
        if self.energy0 is None:
            self.energy0 = en["total"]
        return {"time": sim.time, "load": drive if scn.piston.drive != "velocity" else math.nan,
                "piston_velocity": vp, "piston_z": z,
                "piston_displacement": self.setup.piston_start - z, "reaction": -sim.piston.reaction,
                "floor": self.floor_force(),
                "broken_bonds": int(modes[1:].sum()), "broken_tension": int(modes[MODE_TENSION]),
                "broken_compression": int(modes[MODE_COMPRESSION]),
                "broken_shear": int(modes[MODE_SHEAR]), "broken_grains": rep.broken_grains,
                "fragments": int(rep.fragment_count.sum()),
                "intact_fraction": float(rep.intact_bonds.sum() / max(rep.bond_count.sum(), 1)),
                "kinetic_energy": ke, "max_overlap": sim.largest_overlap()[0],
                "work": en["work"], "dissipated": en["dissipated"], "released": en["released"],
                "energy_error": en["total"] - self.energy0}

    def _sample(self) -> None:
        rep, t = self.report, self.sim.time
        row = self.row()
        for k, v in row.items():
            self.series[k].append(v)
        self.grain_times.append(t)
        self.grain_intact.append(rep.intact_fraction.copy())
        self.grain_fragments.append(rep.fragment_count.copy())
        new_break = np.isnan(self.first_break) & (rep.intact_bonds < rep.bond_count)
        self.first_break[new_break] = t
        new_broken = np.isnan(self.broken_at) & (rep.detached > 0)
        self.broken_at[new_broken] = t
        if self.h5 is not None:
            self.h5.sample(row, dict(SERIES), rep)
        if self.csv is not None:
            self.csv.append({c: row[k] for c, (k, _) in zip(self.csv.columns, SERIES)})
            if len(self.csv.lines) % FLUSH_EVERY == 0:
                self.csv.flush()

    def write_grains_csv(self) -> None:
        rep, c, layers = self.report, self.setup.packing.centres, self.layers
        rows = [[int(rep.grain_ids[q]), c[q, 0], c[q, 1], c[q, 2], str(layers[q]),
                 int(rep.element_count[q]), int(rep.bond_count[q]), rep.intact_fraction[q],
                 int(rep.fragment_count[q]), rep.largest_fraction[q], int(rep.detached[q]),
                 self.first_break[q], self.broken_at[q]] for q in range(rep.grain_count)]
        write_table(self.out / "grains.csv", GRAIN_COLUMNS, rows)
        self.write_layers_csv()

    def write_layers_csv(self) -> None:
        """layers.csv: broken bonds and fragmented grains per third of the bed at a sixth, two
        sixths, ... of the run's duration (up to the time reached)."""
        el, bonds = self.sim.elements, self.sim.bonds
        times = [k * self.setup.scenario.run.duration / 6.0 for k in range(1, 7)]
        times = [t for t in times if t <= self.sim.time + 0.5 * self.sim.dt]  # the nearest step
        grain = el.grain[bonds.i]
        own = grain >= 0
        rows = breakage_by_layer(self.layers, grain[own], bonds.break_time[own], self.broken_at,
                                 times)
        write_table(self.out / "layers.csv", LAYER_COLUMNS, [[r[c] for c in LAYER_COLUMNS]
                                                             for r in rows])

    def _frame(self) -> None:
        k = len(self.frames)
        sim, rep = self.sim, self.report
        intact = self.intact_bonds_per_element()
        self.frames.append((sim.time, k))
        if self.h5 is not None:
            self.h5.frame(k, sim, rep, intact)
        if self.csv is not None:
            self.csv.flush()
            self.write_grains_csv()
        if "vtk" not in self.kinds:
            return
        el = sim.elements
        fd = {"TimeValue": sim.time}
        vtk.write_vtp(self.out / "frames" / f"bed_{k:05d}.vtp", el.x,
                      {"radius": el.radius, "grain": el.grain, "fragment": rep.element_fragment,
                       "intact_bonds": intact, "damage": self.damage(), "velocity": el.v},
                      field_data=fd)
        z, _ = self.piston_state()
        pts, poly = vtk.disc_surface(self.scn.container.diameter / 2.0, z)
        vtk.write_vtp(self.out / "frames" / f"piston_{k:05d}.vtp", pts, polys=poly, field_data=fd)
        self._write_collections()

    def _write_collections(self) -> None:
        vtk.write_pvd(self.out / "bed.pvd", [(t, 0, f"frames/bed_{j:05d}.vtp") for t, j in self.frames])
        entries = []
        for t, j in self.frames:
            entries += [(t, 0, f"frames/piston_{j:05d}.vtp"), (t, 1, "frames/cylinder.vtp")]
        vtk.write_pvd(self.out / "container.pvd", entries)

    def _snapshot(self, requested: float, name: str | None = None, stopped: str = "") -> None:
        """Keep the state for the snapshot asked for at ``requested`` [s] (drawn at the end)."""
        from ..viz.snapshots import snapshot_name

        z, _ = self.piston_state()
        rep, b = self.report, self.sim.bonds
        broken = int(np.count_nonzero(b.intact == 0))
        note = (f"{rep.broken_grains} of {rep.grain_count} grains broken, "
                f"{100.0 * broken / max(b.count, 1):.1f} % of {b.count} bonds broken")
        self.snapshot_states.append({"requested": requested, "time": self.sim.time,
                                     "x": self.sim.elements.x.copy(), "damage": self.damage(),
                                     "piston_z": z, "note": note, "stopped": stopped,
                                     "file": name or snapshot_name(requested)})

    # --- the end ----------------------------------------------------------------------------
    def write_run_json(self, status: str, message: str) -> None:
        wall = wallclock.time() - self.started
        steps = self.sim.step_count - self.steps0
        info = {"status": status, "message": message, "title": self.scn.title,
                "scenario_file": str(self.scn.source) if self.scn.source else None,
                "scenario": self.scn.raw, "seed": self.scn.run.seed,
                "packing_seed": self.scn.packing_seed, "versions": versions(),
                "threading": threads.describe(),
                "command": " ".join(sys.argv), "elements": self.sim.elements.count,
                "bonds": self.sim.bonds.count, "grains": self.setup.grains.count,
                # bonded clusters, and those whose bonds the bond pass computes eight at a time
                "bond_pass": {"clusters": self.sim.clusters.count,
                              "clusters_in_lanes": LANES * self.sim.clusters.lane_items},
                "packing": {"kind": self.setup.packing.kind,
                            "fraction": self.setup.packing.fraction,
                            "height_m": self.setup.packing.height, "note": self.setup.packing.note},
                "bed": (None if getattr(self.setup, "bed", None) is None
                        else self.setup.bed.statistics),
                "dt_s": self.sim.dt, "steps": steps, "simulated_time_s": self.sim.time,
                "wall_time_s": wall,
                "element_steps_per_s": self.sim.elements.count * steps / wall if wall > 0 else None,
                "broken_bonds": int(np.count_nonzero(self.sim.bonds.intact == 0)),
                "broken_grains": int(np.count_nonzero(~np.isnan(self.broken_at))),
                "broken_grain_ids": [int(i) for i in self.setup.grains.grain_ids[
                    ~np.isnan(self.broken_at)]],
                "frames": len(self.frames),
                "stopped_at_s": self.stopped_at,
                "snapshots": {"requested_s": sorted(self.scn.snapshot_times),
                              "drawn": self.snapshots_drawn,
                              "missing_s": self.snapshots_missing},
                "figure_grains": self.chosen_grains,
                "figures": self.figure_files}
        info["until_s"] = self.until
        info["checkpoint"] = self.checkpoint_path.name if self.checkpoint_path else None
        self.last_message = message
        path = self.out / "run.json"
        tmp = path.with_name(".run.json.tmp")
        tmp.write_text(json.dumps(info, indent=2, default=float))
        tmp.replace(path)

    def finish(self, status: str, message: str = "") -> None:
        """Final sample (if the state is finite), bond failures, figures, run.json.

        results.h5 and run.json get the same status whatever happens meanwhile: a stop signal
        during the figures cuts them short and says so in run.json's message."""
        sane = bool(np.all(np.isfinite(self.sim.elements.x)))
        if sane and (not self.grain_times or self.grain_times[-1] < self.sim.time):
            self.report = analyse_fragments(self.sim)
            self._sample()
        if self.csv is not None:
            self.csv.flush()
            if self.report is not None:
                self.write_grains_csv()
        if self.h5 is not None:
            # the buffered samples hold finite values even when the state does not
            self.h5.finish(self.sim, status, breaks=sane)
        if status != "finished":
            self.stopped_at = float(self.sim.time if sane or not self.grain_times
                                    else self.grain_times[-1])
        if "figures" in self.kinds:
            if sane and self.report is not None:
                while self.snapshots and self._due(self.snapshots[0]):
                    self._snapshot(self.snapshots.pop(0))
                if self.stopped_at is not None:  # the bed as it was when the run stopped
                    from ..viz.style import ms_label

                    name = f"snapshot_stopped_{ms_label(self.sim.time)}ms.png"
                    self._snapshot(self.sim.time, name, stopped=status)
            self.snapshots_missing = [float(t) for t in self.snapshots]
            if self.grain_times:
                try:
                    with self.reporter.phase("figures"):
                        failed = self.figures()
                except KeyboardInterrupt:  # a second stop signal: run.json still agrees
                    failed = []
                    message = ((message + "; " if message else "")
                               + "figures cut short by a stop signal")
                except Exception as exc:  # a figure must never hide the run's own outcome
                    failed = [repr(exc)]
                if failed:
                    message = ((message + "; " if message else "") + "figures failed: "
                               + "; ".join(failed))
        self.write_run_json(status, message)

    def figures(self) -> list[str]:
        """Draw every figure into figures/ (each written atomically); returns what failed."""
        from ..viz import figures as fg

        fig_dir = self.out / "figures"
        duration, stop = self.scn.run.duration, self.stopped_at
        failed: list[str] = []

        def draw(name, fn, *args, **kw):
            try:
                out = fn(*args, **kw)
            except Exception as exc:  # one figure's failure must not cost the others
                failed.append(f"{name}: {exc!r}")
                return None
            self.figure_files.append(f"figures/{name}")
            return out

        draw("load_piston.png", fg.plot_load, self.series, fig_dir / "load_piston.png", duration,
             self.scn.piston.drive, self.sim.max_overlap, stop=stop)
        b = self.sim.broken_bonds()
        draw("broken_bonds.png", fg.plot_broken_bonds, b["time"], b["mode"], self.sim.bonds.count,
             duration, fig_dir / "broken_bonds.png", stop=stop)
        reps = draw("grain_fragmentation.png", fg.plot_grain_fragmentation, self.grain_times,
                    np.array(self.grain_intact), np.array(self.grain_fragments),
                    self.setup.packing.centres, self.layers, fig_dir / "grain_fragmentation.png",
                    duration, grain_ids=self.setup.grains.grain_ids, stop=stop)
        ids = self.setup.grains.grain_ids
        self.chosen_grains = {k: {"grain": int(ids[row]), "fragmented": bool(broke)}
                              for k, (row, broke) in (reps or {}).items()}
        if self.report is not None:
            draw("fragment_sizes.png", fg.plot_fragment_sizes, self.report,
                 fig_dir / "fragment_sizes.png", time=self.grain_times[-1],
                 stopped=stop is not None)
        radius = self.sim.elements.radius
        for snap in self.snapshot_states:
            draw(snap["file"], fg.plot_snapshot, snap["x"], radius, snap["damage"],
                 snap["requested"], self.scn.container.diameter / 2.0, self.setup.piston_start,
                 snap["piston_z"], fig_dir / snap["file"], sample_time=snap["time"],
                 note=snap["note"], stopped=snap["stopped"])
            if f"figures/{snap['file']}" in self.figure_files:
                self.snapshots_drawn.append({"requested_s": snap["requested"],
                                             "sampled_s": snap["time"],
                                             "file": f"figures/{snap['file']}"})
        return failed


def run_with_outputs(setup, out_dir, on_sample=None, reporter: Reporter | None = None, *,
                     overwrite: bool = False, stop: StopFlag | None = None,
                     handle_signals: bool = True, check_folder: bool = True) -> RunResult:
    """Run ``setup`` for the scenario's duration, writing every output into ``out_dir``.

    ``on_sample(recorder)`` is called after each sample; ``reporter`` (a
    :class:`~granfrag.io.progress.Reporter`) shows the progress of the run and of the figures.
    The folder is checked first (:func:`granfrag.io.outdir.check_output_dir`: a folder holding a
    previous run is refused unless ``overwrite``, which clears that run's files).  SIGINT
    (Ctrl-C) and SIGTERM stop the run at the next chunk with a checkpoint (``handle_signals``,
    in the main thread; or set ``stop`` yourself); a :class:`~granfrag.engine.simulation.SimulationError`
    stops it too.  The outputs written so far are completed (figures, run.json) and the result
    says how it ended.  ``check_folder=False`` leaves the folder to the caller (a parameter
    study keeps its own files there and clears the rest itself)."""
    out = Path(out_dir)
    if check_folder:
        check_output_dir(out, overwrite)
        clear_previous_run(out)
    with _signals(stop, handle_signals) as flag:
        rec = Recorder(setup, out, on_sample, reporter, stop=flag)
        return drive(rec, setup.scenario.run.duration, flag)


def _signals(stop, handle_signals):
    if handle_signals:
        return catch_stop_signals(stop)
    from contextlib import nullcontext

    return nullcontext(stop or StopFlag())


def drive(rec: Recorder, until: float, flag: StopFlag | None = None) -> RunResult:
    """Run ``rec.sim`` up to time ``until`` [s] with ``rec`` observing, then finish the outputs.

    Chunks end on the step nearest to each output time due (module doc); a resumed run restores
    the recorder's schedule, so it stops on the same steps as the run it continues."""
    sim = rec.sim
    rec.until = until
    status, message, signal_name = "finished", "", None
    try:
        rec(sim)  # t = 0, or whatever was due when a checkpoint was written
        t0 = sim.time
        with rec.reporter.phase("run", total=until) as phase:
            shown = SimulationProgress(phase, extra=lambda s: {
                "grains fragmented": rec.series["broken_grains"][-1]}, start_step=sim.step_count)

            def progress(s, done, total):  # the fraction of the time left at the start
                shown(s, s.time - t0, until - t0)

            # chunks that end on the step nearest to the next output time (module doc); the run
            # ends on the step nearest to ``until`` too, where its last sample is due
            end = sim.step_count + max(0, int(math.ceil((until - sim.time) / sim.dt - 0.5 - 1e-9)))
            while sim.step_count < end:
                # the nearest step, the earlier one on a tie (as Recorder._due decides)
                ahead = int(math.ceil((rec.next_due() - sim.time) / sim.dt - 0.5 - 1e-9))
                sim.run(steps=min(max(ahead, 1), end - sim.step_count), observers=[rec])
                progress(sim, 0, 0)
    except StopRequested as exc:
        status, signal_name = exc.status, exc.signal_name
        message = f"{exc.status} by {signal_name} at t = {sim.time:.6g} s"
        try:
            rec.write_checkpoint()
            message += f"; checkpoint written: continue with `granfrag resume {rec.out}`"
        except Exception as err:  # the outputs must still be closed
            message += f"; no checkpoint: {err}"
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t = {sim.time:.6g} s"
        if rec.checkpoint_path is not None:
            message += f"; the last checkpoint ({rec.checkpoint_path.name}) can be resumed"
    except SimulationError as exc:
        status, message = "failed", str(exc)
    finally:
        rec.finish(status, message)
    if flag is not None and flag.signal_name and signal_name is None:
        signal_name = flag.signal_name
    files = sorted(str(p.relative_to(rec.out)) for p in rec.out.rglob("*") if p.is_file())
    return RunResult(status, rec.last_message, rec.out, wallclock.time() - rec.started,
                     sim.step_count - rec.steps0, sim.time, files, signal_name, rec.checkpoint_path)

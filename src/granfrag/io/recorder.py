"""The observer that writes a run's outputs, and :func:`run_with_outputs` around ``Simulation.run``.

A :class:`Recorder` is called between compiled chunks.  At each sample (``output.interval``) it
analyses the fragments and appends a row to timeseries.csv and results.h5; at each frame
(``output.frame_interval``) it writes frames/bed_<k>.vtp, frames/piston_<k>.vtp and the frame into
results.h5, and rewrites bed.pvd, container.pvd and grains.csv; at each snapshot time it keeps a
copy of the positions and damage, drawn as figures/snapshot_<t>ms.png at the end (<t> the time
asked for; matplotlib never holds up the run).  :meth:`Recorder.finish` writes the last sample,
grains.csv, the bond failures, the figures and run.json, and is called even when the run stops
early (Ctrl-C, an unstable run), so every output written before the stop stays readable: the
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
"""
from __future__ import annotations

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
from ..analysis.layers import layer_of
from ..engine.energies import energies, kinetic_energy
from ..engine.simulation import SimulationError
from ..physics.bonds import MODE_COMPRESSION, MODE_SHEAR, MODE_TENSION
from ..scenario.records import piston_load
from . import vtk
from .csv import SeriesCSV, write_table
from .hdf5 import HDF5Writer
from .progress import Reporter, SimulationProgress

SERIES = [("time", "s"), ("load", "N"), ("piston_velocity", "m/s"), ("piston_z", "m"),
          ("piston_displacement", "m"), ("reaction", "N"), ("broken_bonds", ""),
          ("broken_tension", ""), ("broken_compression", ""), ("broken_shear", ""),
          ("broken_grains", ""), ("fragments", ""), ("intact_fraction", ""),
          ("kinetic_energy", "J"), ("max_overlap", "r"), ("work", "J"), ("dissipated", "J"),
          ("released", "J"), ("energy_error", "J")]
GRAIN_COLUMNS = ["grain", "x0_m", "y0_m", "z0_m", "layer", "elements", "bonds", "intact_fraction",
                 "fragments", "largest_fraction", "detached", "first_break_s", "broken_s"]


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
    """How a run ended: ``status`` is "finished", "interrupted" or "failed"; ``message`` says why."""

    status: str
    message: str
    out_dir: Path
    wall_time: float
    steps: int
    sim_time: float
    files: list[str] = field(default_factory=list)


class Recorder:
    """Writes the outputs of a :class:`~granfrag.scenario.Setup` into ``out_dir`` (see module doc)."""

    def __init__(self, setup, out_dir, on_sample=None, reporter: Reporter | None = None):
        from .._version import __version__

        self.setup = setup
        self.scn = scn = setup.scenario
        self.sim = setup.simulation
        self.out = Path(out_dir)
        self.kinds = set(scn.output.outputs)
        self.on_sample = on_sample
        self.reporter = reporter or Reporter(quiet=True)
        self.out.mkdir(parents=True, exist_ok=True)
        self.started = wallclock.time()
        self.steps0 = self.sim.step_count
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
        self.h5 = HDF5Writer(self.out / "results.h5", setup, __version__) if "hdf5" in self.kinds else None
        self.csv = SeriesCSV(self.out / "timeseries.csv", [f"{k}_{u.replace('/', '_')}" if u else k
                                                           for k, u in SERIES]) if "csv" in self.kinds else None
        self.write_run_json("running", "")
        if "vtk" in self.kinds:
            z1 = setup.piston_start * 1.2
            pts, quads = vtk.cylinder_surface(scn.container.diameter / 2.0, 0.0, z1)
            vtk.write_vtp(self.out / "frames" / "cylinder.vtp", pts, polys=quads)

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
        return min(times)

    def __call__(self, sim) -> None:
        take_sample = self._due(self.next_sample)
        take_frame = "vtk" in self.kinds or "hdf5" in self.kinds
        take_frame = take_frame and self._due(self.next_frame)
        take_snap = "figures" in self.kinds and self.snapshots and self._due(self.snapshots[0])
        if not (take_sample or take_frame or take_snap):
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

    def write_grains_csv(self) -> None:
        rep, c, layers = self.report, self.setup.packing.centres, self.layers
        rows = [[int(rep.grain_ids[q]), c[q, 0], c[q, 1], c[q, 2], str(layers[q]),
                 int(rep.element_count[q]), int(rep.bond_count[q]), rep.intact_fraction[q],
                 int(rep.fragment_count[q]), rep.largest_fraction[q], int(rep.detached[q]),
                 self.first_break[q], self.broken_at[q]] for q in range(rep.grain_count)]
        write_table(self.out / "grains.csv", GRAIN_COLUMNS, rows)

    def _frame(self) -> None:
        k = len(self.frames)
        sim, rep = self.sim, self.report
        intact = self.intact_bonds_per_element()
        self.frames.append((sim.time, k))
        if self.h5 is not None:
            self.h5.frame(k, sim, rep, intact)
        if self.csv is not None:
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
                "packing": {"kind": self.setup.packing.kind,
                            "fraction": self.setup.packing.fraction,
                            "height_m": self.setup.packing.height, "note": self.setup.packing.note},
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
        path = self.out / "run.json"
        tmp = path.with_name("run.json.tmp")
        tmp.write_text(json.dumps(info, indent=2, default=float))
        tmp.replace(path)

    def finish(self, status: str, message: str = "") -> None:
        """Final sample (if the state is finite), bond failures, figures, run.json."""
        sane = bool(np.all(np.isfinite(self.sim.elements.x)))
        if sane and (not self.grain_times or self.grain_times[-1] < self.sim.time):
            self.report = analyse_fragments(self.sim)
            self._sample()
        if self.csv is not None and self.report is not None:
            self.write_grains_csv()
        if self.h5 is not None:
            self.h5.flush()  # the buffered samples hold finite values even when the state does not
            if sane:
                self.h5.finish(self.sim, status)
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


def run_with_outputs(setup, out_dir, on_sample=None, reporter: Reporter | None = None) -> RunResult:
    """Run ``setup`` for the scenario's duration, writing every output into ``out_dir``.

    ``on_sample(recorder)`` is called after each sample; ``reporter`` (a
    :class:`~granfrag.io.progress.Reporter`) shows the progress of the run and of the figures.
    Ctrl-C and :class:`~granfrag.engine.simulation.SimulationError` stop the run; the outputs
    written so far are completed (figures, run.json) and the result says how it ended."""

    sim, scn = setup.simulation, setup.scenario
    rec = Recorder(setup, out_dir, on_sample, reporter)
    status, message = "finished", ""
    try:
        rec(sim)  # t = 0
        with rec.reporter.phase("run", total=scn.run.duration) as phase:
            progress = SimulationProgress(phase, extra=lambda s: {
                "grains fragmented": rec.series["broken_grains"][-1]}, start_step=sim.step_count)
            # chunks that end on the step nearest to the next output time (module doc); the run
            # ends on the step nearest to the duration too, where its last sample is due
            start = sim.step_count
            end = start + max(0, int(math.ceil((scn.run.duration - sim.time) / sim.dt
                                               - 0.5 - 1e-9)))
            while sim.step_count < end:
                # the nearest step, the earlier one on a tie (as Recorder._due decides)
                ahead = int(math.ceil((rec.next_due() - sim.time) / sim.dt - 0.5 - 1e-9))
                sim.run(steps=min(max(ahead, 1), end - sim.step_count), observers=[rec])
                progress(sim, sim.step_count - start, end - start)
    except KeyboardInterrupt:
        status, message = "interrupted", f"interrupted at t = {sim.time:.6g} s"
    except SimulationError as exc:
        status, message = "failed", str(exc)
    finally:
        rec.finish(status, message)
    files = sorted(str(p.relative_to(rec.out)) for p in rec.out.rglob("*") if p.is_file())
    return RunResult(status, message, rec.out, wallclock.time() - rec.started,
                     sim.step_count - rec.steps0, sim.time, files)

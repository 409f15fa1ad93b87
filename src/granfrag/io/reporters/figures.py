"""The figures (the ``figures`` output), drawn into figures/ when the run ends, whatever its end:
the load and the piston, the broken bonds against time, the fragmentation of chosen grains, the
fragment sizes, and a 3-D snapshot of the bed at each time of ``output.snapshots`` (the state is
kept when it is due and drawn at the end: matplotlib never holds up the run) and at the time a run
that did not finish stopped.  A figure that fails costs only itself; run.json says which."""
from __future__ import annotations

import numpy as np

from ...diskspace import DiskFull
from .base import Ending, Moment, Reporter, Run
from .grains import Grains
from .series import Series


class Figures(Reporter):
    name = "figures"

    def __init__(self, run: Run, series: Series, grains: Grains):
        self.run, self.series, self.grains = run, series, grains
        self.pending = sorted(run.scenario.snapshot_times)  # snapshot times not yet reached [s]
        self.kept: list[dict] = []  # the states of the snapshots, drawn at the end
        self.drawn: list[dict] = []
        self.missing: list[float] = []
        self.files: list[str] = []
        self.chosen_grains: dict = {}
        self.folder = run.out / "figures"

    def start(self, run: Run) -> None:
        self.folder.mkdir(exist_ok=True)

    def due(self) -> float:
        return self.pending[0] if self.pending else float("inf")

    def at(self, moment: Moment) -> None:
        while self.pending and self.run.is_due(self.pending[0]):
            self.keep(moment, self.pending.pop(0))

    def keep(self, moment: Moment, requested: float, name: str | None = None,
             stopped: str = "") -> None:
        """Keep the state of the snapshot asked for at ``requested`` [s] (drawn at the end)."""
        from ...viz.snapshots import snapshot_name

        z, _ = moment.piston()
        rep, b = moment.fragments, moment.sim.bonds
        broken = int(np.count_nonzero(b.intact == 0))
        note = (f"{rep.broken_grains} of {rep.grain_count} grains broken, "
                f"{100.0 * broken / max(b.count, 1):.1f} % of {b.count} bonds broken")
        self.kept.append({"requested": requested, "time": moment.time,
                          "x": moment.sim.elements.x.copy(), "damage": moment.damage,
                          "piston_z": z, "note": note, "stopped": stopped,
                          "file": name or snapshot_name(requested)})

    def finish(self, ending: Ending) -> None:
        m = ending.moment
        if ending.status == "disk full":  # no room for them: drawn by the resumed run
            self.missing = [float(t) for t in self.pending]
            return
        if ending.sane and m is not None:
            self.at(m)
            if ending.stopped_at is not None:  # the bed as it was when the run stopped
                from ...viz.style import ms_label

                name = f"snapshot_stopped_{ms_label(m.time)}ms.png"
                self.keep(m, m.time, name, stopped=ending.status)
        self.missing = [float(t) for t in self.pending]
        if not self.grains.times:
            return
        try:
            with self.run.progress.phase("figures"):
                failed = self.draw(m, ending.stopped_at)
        except KeyboardInterrupt:  # a second stop signal: run.json still agrees
            ending.notes.append("figures cut short by a stop signal")
            return
        except DiskFull:
            raise
        except Exception as exc:  # a figure must never hide the run's own outcome
            failed = [repr(exc)]
        if failed:
            ending.notes.append("figures failed: " + "; ".join(failed))

    def draw(self, moment: Moment | None, stop: float | None) -> list[str]:
        """Draw every figure into figures/ (each written atomically); returns what failed."""
        from ...viz import figures as fg

        run, sim, folder = self.run, self.run.sim, self.folder
        scn, grains = run.scenario, self.grains
        duration = scn.run.duration
        failed: list[str] = []

        def draw(name, fn, *args, **kw):
            try:
                out = fn(*args, **kw)
            except DiskFull:  # no room for this one nor for the others: the run says so
                raise
            except Exception as exc:  # one figure's failure must not cost the others
                failed.append(f"{name}: {exc!r}")
                return None
            self.files.append(f"figures/{name}")
            return out

        draw("load_piston.png", fg.plot_load, self.series.rows, folder / "load_piston.png",
             duration, scn.piston.drive, sim.max_overlap, stop=stop)
        b = sim.broken_bonds()
        draw("broken_bonds.png", fg.plot_broken_bonds, b["time"], b["mode"], sim.bonds.count,
             duration, folder / "broken_bonds.png", stop=stop)
        ids = run.setup.grains.grain_ids
        reps = draw("grain_fragmentation.png", fg.plot_grain_fragmentation, grains.times,
                    np.array(grains.intact), np.array(grains.fragments),
                    run.setup.packing.centres, grains.layers, folder / "grain_fragmentation.png",
                    duration, grain_ids=ids, stop=stop)
        self.chosen_grains = {k: {"grain": int(ids[row]), "fragmented": bool(broke)}
                              for k, (row, broke) in (reps or {}).items()}
        if grains.last is not None:
            draw("fragment_sizes.png", fg.plot_fragment_sizes, grains.last,
                 folder / "fragment_sizes.png", time=grains.times[-1], stopped=stop is not None)
        radius = sim.elements.radius
        for snap in self.kept:
            draw(snap["file"], fg.plot_snapshot, snap["x"], radius, snap["damage"],
                 snap["requested"], scn.container.diameter / 2.0, run.setup.piston_start,
                 snap["piston_z"], folder / snap["file"], sample_time=snap["time"],
                 note=snap["note"], stopped=snap["stopped"])
            if f"figures/{snap['file']}" in self.files:
                self.drawn.append({"requested_s": snap["requested"], "sampled_s": snap["time"],
                                   "file": f"figures/{snap['file']}"})
        return failed

    def info(self) -> dict:
        return {"snapshots": {"requested_s": sorted(self.run.scenario.snapshot_times),
                              "drawn": self.drawn, "missing_s": self.missing},
                "figure_grains": self.chosen_grains, "figures": self.files}

    def state(self) -> dict:
        return {"pending": np.array(self.pending, dtype=np.float64),
                "kept": [dict(snap) for snap in self.kept]}

    def restore(self, state: dict) -> None:
        self.pending = np.asarray(state["pending"]).tolist()
        self.kept = [dict(snap) for snap in state["kept"]]
        for stale in self.folder.glob("snapshot_stopped_*"):  # of the stopped run
            stale.unlink()

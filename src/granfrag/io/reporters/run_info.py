"""run.json: what the run was and how it ended, written when it starts ("running") and when it
ends: the scenario, seeds, versions, threading, sizes, time step, steps, wall time and speed, the
breakage, the status and its message, and what each reporter adds (:meth:`Reporter.info`)."""
from __future__ import annotations

import platform
import sys

import numpy as np

from ... import threads
from ...atomic import write_json
from .base import Ending, Reporter, Run


def versions() -> dict:
    """The versions of granfrag, Python and the libraries a result depends on."""
    import h5py
    import numba
    import pydantic

    from ..._version import __version__

    return {"granfrag": __version__, "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "h5py": h5py.__version__, "pydantic": pydantic.VERSION,
            "platform": platform.platform()}


class RunInfo(Reporter):
    """run.json (module doc); ``contributors`` are the reporters whose :meth:`~Reporter.info` it
    adds; it also keeps the run's clock across a checkpoint."""

    name = "run_info"

    def __init__(self, run: Run, contributors=()):
        self.run = run
        self.contributors = list(contributors)
        self.message = ""
        self.stopped_at: float | None = None

    def start(self, run: Run) -> None:
        self.write("running", "")

    def finish(self, ending: Ending) -> None:
        self.stopped_at = ending.stopped_at
        self.write(ending.status, ending.full_message)

    def write(self, status: str, message: str) -> None:
        run, sim, setup = self.run, self.run.sim, self.run.setup
        scn = run.scenario
        wall = run.wall_time
        steps = sim.step_count - run.steps0
        info = {"status": status, "message": message, "title": scn.title,
                "scenario_file": str(scn.source) if scn.source else None,
                "scenario": scn.raw, "seed": scn.run.seed,
                "packing_seed": scn.packing_seed, "versions": versions(),
                "threading": threads.describe(),
                "command": " ".join(sys.argv), "elements": sim.elements.count,
                "bonds": sim.bonds.count, "grains": setup.grains.count,
                # bonded clusters, and those whose bonds the bond pass computes eight at a time
                "bond_pass": {"clusters": sim.clusters.count,
                              "clusters_in_lanes": sim.clusters.lane_clusters},
                "packing": {"kind": setup.packing.kind, "fraction": setup.packing.fraction,
                            "height_m": setup.packing.height, "note": setup.packing.note},
                "bed": None if getattr(setup, "bed", None) is None else setup.bed.statistics,
                "dt_s": sim.dt, "steps": steps, "simulated_time_s": sim.time,
                "wall_time_s": wall,
                "element_steps_per_s": sim.elements.count * steps / wall if wall > 0 else None,
                "broken_bonds": int(np.count_nonzero(sim.bonds.intact == 0))}
        info["stopped_at_s"] = self.stopped_at
        # what the outputs not asked for would have said
        info.update({"frames": 0, "figures": [], "figure_grains": {}, "checkpoint": None,
                     "snapshots": {"requested_s": sorted(scn.snapshot_times), "drawn": [],
                                   "missing_s": []}})
        for reporter in self.contributors:
            info.update(reporter.info())
        info["until_s"] = run.until
        self.message = message
        write_json(run.out / "run.json", info)

    def state(self) -> dict:
        return {"wall_time": self.run.wall_time, "steps0": self.run.steps0,
                "until": self.run.until}

    def restore(self, state: dict) -> None:
        import time

        self.run.started = time.time() - float(state["wall_time"])
        self.run.steps0 = int(state["steps0"])
        self.run.until = float(state["until"])

"""The 3-D viewer (the ``viewer`` output): viewer.html, one self-contained page that plays the run
in a browser (:mod:`granfrag.viz.viewer`), written when the run ends, whatever its end, from
results.h5 (so the ``hdf5`` output must be on; the scenario's validation says so).  A viewer that
fails costs only itself; run.json says why."""
from __future__ import annotations

from .base import Ending, Reporter, Run

FILE = "viewer.html"


class Viewer(Reporter):
    # no name: it keeps no state in a checkpoint (everything it writes comes from results.h5)
    def __init__(self, run: Run):
        self.run = run
        self.written: str | None = None
        self.size = 0

    def finish(self, ending: Ending) -> None:
        from ...viz.viewer import read_viewer_data, write_viewer

        results = self.run.out / "results.h5"
        try:
            with self.run.progress.phase("viewer"):
                data = read_viewer_data(results)
                self.size = write_viewer(data, self.run.out / FILE)
            self.written = FILE
        except KeyboardInterrupt:  # a second stop signal: run.json still agrees
            ending.notes.append("viewer cut short by a stop signal")
        except Exception as exc:  # the viewer must never hide the run's own outcome
            ending.notes.append(f"viewer failed: {exc!r}")

    def info(self) -> dict:
        return {"viewer": self.written, "viewer_bytes": self.size}

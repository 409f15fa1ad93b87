"""The 3-D viewer (the ``viewer`` output): viewer.html, one self-contained page that plays the run
in a browser (:mod:`granfrag.viz.viewer`), written when the run ends, whatever its end, from
results.h5 (so the ``hdf5`` output must be on; the scenario's validation says so), of about
:data:`MAX_PAGE_BYTES` at most.  A viewer that fails costs only itself; run.json says why."""
from __future__ import annotations

from .base import Ending, Reporter, Run

FILE = "viewer.html"
#: The page a run writes stays about this small [bytes]: a run with more frames than fit shows
#: every K-th frame (and the last); ``granfrag view --serve`` shows them all.
MAX_PAGE_BYTES = 100e6


class Viewer(Reporter):
    # no name: it keeps no state in a checkpoint (everything it writes comes from results.h5)
    def __init__(self, run: Run):
        self.run = run
        self.written: str | None = None
        self.size = 0
        self.every = 1

    def finish(self, ending: Ending) -> None:
        from ...viz.viewer import read_viewer_data, write_viewer
        from ...viz.viewer.encode import every_for_size

        results = self.run.out / "results.h5"
        if ending.status == "disk full":  # no room for it: the resumed run writes it
            ending.notes.append("viewer not written: the disk is full")
            return
        try:
            with self.run.progress.phase("viewer"):
                self.every = every_for_size(results, MAX_PAGE_BYTES)
                data = read_viewer_data(results, every=self.every)
                self.size = write_viewer(data, self.run.out / FILE)
            self.written = FILE
            if self.every > 1:
                ending.notes.append(f"viewer.html shows every {self.every}th frame (to stay under "
                                    f"{MAX_PAGE_BYTES / 1e6:g} MB; granfrag view --serve shows all)")
        except KeyboardInterrupt:  # a second stop signal: run.json still agrees
            ending.notes.append("viewer cut short by a stop signal")
        except Exception as exc:  # the viewer must never hide the run's own outcome
            ending.notes.append(f"viewer failed: {exc!r}")

    def info(self) -> dict:
        return {"viewer": self.written, "viewer_bytes": self.size, "viewer_every": self.every}

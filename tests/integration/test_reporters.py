"""An output added from outside the package: a toy reporter, written here and handed to
``run_with_outputs`` (no other file edited), is called at the step nearest to each of its times,
reads the moment's shared fragments (computed once a moment for every reporter), keeps its state
in its own checkpoint group, and continues bit for bit when the run is stopped and resumed.

The tiny crushing bed of test_resume (4 grains of 13 elements, piston at 20 m/s) runs 300 us.
"""
from __future__ import annotations

import math

import h5py
import numpy as np
import pytest

import granfrag as gf
from granfrag.io.results_read import read_attributes
from granfrag.io import reporters
from granfrag.io.reporters import Reporter
from granfrag.io.resume import resume_with_outputs
from granfrag.io.run import run_with_outputs
from granfrag.io.signals import StopFlag
from scenarios import crushed_tiny_bed

TINY = crushed_tiny_bed(output="interval = 2e-5\nframe_interval = 1e-4")
EVERY = 3.0e-5  # the toy's own interval [s], not a multiple of the others


class LargestFragment(Reporter):
    """Every 30 us: the largest fragment's share of its grain and the broken bonds, written to
    largest.csv at the end."""

    name = "largest_fragment"

    def __init__(self):
        self.next = 0.0
        self.rows: list[list[float]] = []

    def start(self, run):
        self.run = run

    def due(self):
        return self.next

    def at(self, moment):
        self.rows.append([moment.time, float(moment.fragments.largest_fraction.min()),
                          float(np.count_nonzero(moment.sim.bonds.intact == 0))])
        while self.run.is_due(self.next):
            self.next += EVERY

    def finish(self, ending):
        lines = ["time_s,smallest_largest_fraction,broken_bonds"]
        lines += [",".join(repr(v) for v in row) for row in self.rows]
        (self.run.out / "largest.csv").write_text("\n".join(lines) + "\n")

    def state(self):
        return {"rows": np.array(self.rows, dtype=np.float64).reshape(-1, 3), "next": self.next}

    def restore(self, state):
        self.rows = [list(map(float, r)) for r in state["rows"]]
        self.next = float(state["next"])


@pytest.fixture(scope="module")
def runs(tmp_path_factory, request):
    d = tmp_path_factory.mktemp("toy")
    (d / "tiny.toml").write_text(TINY)
    scn = gf.load_scenario(d / "tiny.toml")
    calls: list[float] = []
    analyse = reporters.base.analyse_fragments

    def counted(sim):
        calls.append(sim.time)
        return analyse(sim)

    mp = pytest.MonkeyPatch()
    mp.setattr(reporters.base, "analyse_fragments", counted)
    try:
        straight = run_with_outputs(gf.build_simulation(scn), d / "straight",
                                    reporters=[LargestFragment()], handle_signals=False)
    finally:
        mp.undo()
    assert straight.status == "finished", straight.message
    flag = StopFlag()

    def stop_late(moment):
        if moment.time > 1.9e-4:
            flag.request("SIGTERM")

    stopped = run_with_outputs(gf.build_simulation(scn), d / "stopped", stop_late, stop=flag,
                               reporters=[LargestFragment()], handle_signals=False)
    assert stopped.status == "terminated", stopped.message
    with h5py.File(d / "stopped" / "checkpoint.h5") as f:
        kept = f["extra/reporters/largest_fragment/rows"][()]
    resumed = resume_with_outputs(d / "stopped", reporters=[LargestFragment()],
                                  handle_signals=False)
    assert resumed.status == "finished", resumed.message
    return d, calls, kept, gf.build_simulation(scn).simulation.dt


def _rows(path):
    return np.loadtxt(path, delimiter=",", skiprows=1)


def test_the_toy_reporter_is_called_at_its_own_times(runs):
    d, _, _, dt = runs
    rows = _rows(d / "straight" / "largest.csv")
    asked = np.arange(11) * EVERY  # 0, 30, ..., 300 us
    assert rows.shape == (11, 3)
    assert np.all(np.abs(rows[:, 0] - asked) <= 0.5 * dt * (1 + 1e-9))  # the nearest step
    assert rows[0, 2] == 0 and rows[-1, 2] > 0 and np.all(np.diff(rows[:, 2]) >= 0)
    assert rows[-1, 1] < 1.0  # a grain lost a piece by the end


def test_fragments_are_analysed_once_a_moment(runs):
    """Samples every 20 us, frames every 100 us, the toy every 30 us: the moments are the union
    of those times, and at each the fragments are analysed once for every reporter due."""
    d, calls, _, dt = runs
    assert len(calls) == len(set(calls))
    times = sorted({round(t / dt) for t in list(np.arange(16) * 2e-5) + list(np.arange(11) * EVERY)})
    assert len(calls) == len(times)


def test_the_toy_state_is_checkpointed_and_resumes_bit_for_bit(runs):
    d, _, kept, _ = runs
    assert kept.shape[1] == 3 and 0 < kept.shape[0] < 11 and math.isfinite(kept[-1, 0])
    straight = (d / "straight" / "largest.csv").read_bytes()
    assert (d / "stopped" / "largest.csv").read_bytes() == straight


def test_a_reporter_that_fails_leaves_a_failed_run(tmp_path):
    """A reporter's own error (a bug, not a full disk: tests/integration/test_disk_full.py)
    propagates, and the outputs written so far say the run failed, naming the error, not that it
    finished."""
    import json

    class Broken(Reporter):
        name = "broken"

        def due(self):
            return 1e-4

        def at(self, moment):
            raise OSError(5, "Input/output error")

    (tmp_path / "tiny.toml").write_text(TINY)
    scn = gf.load_scenario(tmp_path / "tiny.toml")
    with pytest.raises(OSError, match="Input/output error"):
        run_with_outputs(gf.build_simulation(scn), tmp_path / "out", reporters=[Broken()],
                         handle_signals=False)
    info = json.loads((tmp_path / "out" / "run.json").read_text())
    assert info["status"] == "failed" and "Input/output error" in info["message"]
    assert read_attributes(tmp_path / "out" / "results.h5")["status"] == "failed"


def test_reporter_names_must_be_their_own(tmp_path):
    (tmp_path / "tiny.toml").write_text(TINY)
    setup = gf.build_simulation(gf.load_scenario(tmp_path / "tiny.toml"))
    impostor = LargestFragment()
    impostor.name = "series"
    with pytest.raises(ValueError, match="reporter name = 'series': taken"):
        run_with_outputs(setup, tmp_path / "a", reporters=[impostor], handle_signals=False)
    with pytest.raises(ValueError, match="'largest_fragment': taken"):
        run_with_outputs(setup, tmp_path / "b", reporters=[LargestFragment(), LargestFragment()],
                         handle_signals=False)


def test_on_sample_is_called_once_a_sample_across_a_resume(tmp_path):
    """The callback follows the time series' checkpointed schedule: a resumed run calls it at the
    samples after the checkpoint only, never again at the checkpoint's own time."""
    (tmp_path / "tiny.toml").write_text(TINY)
    scn = gf.load_scenario(tmp_path / "tiny.toml")
    flag, before, after = StopFlag(), [], []

    def stop_late(moment):
        before.append(moment.time)
        if moment.time > 1.9e-4:
            flag.request("SIGTERM")

    run_with_outputs(gf.build_simulation(scn), tmp_path / "run", stop_late, stop=flag,
                     handle_signals=False)
    resume_with_outputs(tmp_path / "run", on_sample=lambda m: after.append(m.time),
                        handle_signals=False)
    rows = np.loadtxt(tmp_path / "run" / "timeseries.csv", delimiter=",", skiprows=1)[:, 0]
    assert len(before) + len(after) == len(rows) == 16
    assert before + after == sorted(before + after) and len(set(before + after)) == 16

"""`granfrag sweep` on a real local Dask cluster (2 worker processes) with tiny beds.

The base scenario: 4 grains of R/r = 3 (13 elements) or 4 (19), weak bonds, a piston pushed down at
12 m/s for 400 us (bonds break), only timeseries.csv and grains.csv written.

A run is caught in flight without a clock: the workers load :data:`HOLD` (a Dask worker preload),
which stops the chosen runs at their first sample, leaves a mark naming the worker's process and
waits for ever; the test waits for the mark, then kills the worker or interrupts the sweep, so
how fast the machine steps never decides what is caught.  Time limits only turn a hang into a
failure.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import dask
import distributed  # noqa: F401 - its config defaults exist before dask.config.set below
import pytest
from typer.testing import CliRunner

import granfrag as gf
from granfrag.cli import app
from granfrag.studies import run_study
from granfrag.studies.metrics import METRICS, run_metrics
from granfrag.studies.table import read_table
from scenarios import crushed_tiny_bed

BASE = crushed_tiny_bed(12.0, seed=1, title="tiny sweep", duration="4e-4",
                        output='interval = 2.5e-5\noutputs = ["csv"]')

STUDY = """
title = "2 x 2"
scenario = "base.toml"
seeds = 2
first_seed = 3
[axes]
"grains.R_over_r" = [3, 4]
"""


#: Worker preload: hold the first attempt of each run whose folder name holds $GRANFRAG_HOLD_MATCH
#: at its first sample (with $GRANFRAG_HOLD_PASS = 1 the first such run is let through), after
#: writing the worker's pid to $GRANFRAG_HOLD_DIR/held.pid.  A retry (attempts 2) runs through.
HOLD = '''
import os, threading
from pathlib import Path

from granfrag.io.reporters.series import Series

# distributed imports a preload file, then reloads it: patch the original method only once
sample = getattr(Series, "unheld_sample", Series.sample)
Series.unheld_sample = sample


def _hold(folder):
    if os.environ["GRANFRAG_HOLD_MATCH"] not in folder.name:
        return False
    if (folder / "attempts").read_text().strip() != "1":
        return False
    marks = Path(os.environ["GRANFRAG_HOLD_DIR"])
    if os.environ.get("GRANFRAG_HOLD_PASS") == "1":
        try:
            os.close(os.open(marks / "passed", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
            return False
        except FileExistsError:
            pass
    (marks / "held.tmp").write_text(str(os.getpid()))
    os.replace(marks / "held.tmp", marks / "held.pid")
    return True


def held_sample(self, moment):
    sample(self, moment)
    if not getattr(self, "_hold_checked", False):
        self._hold_checked = True
        if _hold(self.run.out):
            threading.Event().wait()


Series.sample = held_sample
'''
#: Seconds after which a wait that should end counts as a hang (a failure guard, never a delay).
GUARD = 300.0


def hold_runs(tmp_path, monkeypatch, match, let_first_through=False):
    """Write the preload; set its environment (read by worker processes started from now on);
    returns (preload path, the mark file to wait for)."""
    marks = tmp_path / "marks"
    marks.mkdir()
    (marks / "hold.py").write_text(HOLD)
    monkeypatch.setenv("GRANFRAG_HOLD_DIR", str(marks))
    monkeypatch.setenv("GRANFRAG_HOLD_MATCH", match)
    monkeypatch.setenv("GRANFRAG_HOLD_PASS", "1" if let_first_through else "0")
    return marks / "hold.py", marks / "held.pid"


def wait_for(ready, what, alive=lambda: True):
    """Poll until ``ready()``; fail if ``alive()`` turns false first or after GUARD seconds."""
    deadline = time.monotonic() + GUARD
    while not ready():
        assert alive(), f"{what}: ended before it was seen"
        assert time.monotonic() < deadline, f"{what}: not seen in {GUARD:g} s"
        time.sleep(0.05)


def metrics_one_by_one(folder):
    """The study's numbers for a run made alone from the run's scenario.toml."""
    scn = gf.load_scenario(folder / "scenario.toml")
    setup = gf.build_simulation(scn)
    res = gf.run_with_outputs(setup, folder.parent.parent / "alone" / folder.name)
    assert res.status == "finished"
    return run_metrics(setup, res.wall_time, res.steps)[0]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    (d / "base.toml").write_text(BASE)
    (d / "study.toml").write_text(STUDY)
    outcome = run_study(d / "study.toml", d / "out", workers=2)
    return d, outcome


def test_two_by_two_matches_runs_made_one_by_one(study):
    d, outcome = study
    assert outcome.plan.workers == 2 and outcome.plan.threads == 1
    assert outcome.total == 4 and outcome.statuses == {"finished": 4}
    header, rows = read_table(d / "out" / "study.csv")
    assert [r["run"] for r in rows] == ["R_over_r=3__seed=3", "R_over_r=3__seed=4",
                                        "R_over_r=4__seed=3", "R_over_r=4__seed=4"]
    assert len({r["worker"] for r in rows}) == 2  # both workers took runs
    for r in rows:
        folder = d / "out" / "runs" / r["run"]
        for name in ("scenario.toml", "timeseries.csv", "grains.csv", "run.json", "fragments.csv"):
            assert (folder / name).is_file(), name
        assert json.loads((folder / "run.json").read_text())["status"] == "finished"
        alone = metrics_one_by_one(folder)
        for m in METRICS:
            if m not in ("wall_s", "element_steps_per_s"):
                assert r[m] == alone[m], (r["run"], m, r[m], alone[m])  # the same bits
    assert rows[0]["elements"] == 4 * 13
    assert all(r["broken_fraction"] > 0 for r in rows)
    # the seed sets the orientations: the two seeds of a point differ
    assert rows[0]["broken_fraction"] != rows[1]["broken_fraction"] or \
        rows[0]["fragments"] != rows[1]["fragments"]
    md = (d / "out" / "study.md").read_text()
    assert "| R_over_r | runs | bonds broken %" in md and (d / "out" / "figures" / "resolution.png").is_file()
    # issue 33: the breakage index against the specific energy, the exponent against R/r
    assert all(r["specific_energy_kWh_t"] == pytest.approx(r["specific_energy_J_kg"] / 3600.0,
                                                           rel=1e-12) for r in rows)
    assert all(r["surface_ratio"] > 1.0 and r["breakage_n"] == 2 for r in rows)  # t2 at R/r = 3
    assert "## Breakage index t2 against specific energy" in md
    assert "## Fragment sizes and new surface against resolution" in md
    for name in ("breakage_energy.png", "size_resolution.png"):
        assert (d / "out" / "figures" / name).is_file(), name


def test_rerun_skips_finished_runs(study):
    d, _ = study
    before = (d / "out" / "study.csv").read_bytes()
    stamps = {p: p.stat().st_mtime_ns for p in (d / "out" / "runs").glob("*/timeseries.csv")}
    res = CliRunner().invoke(app, ["sweep", str(d / "study.toml"), "-o", str(d / "out")])
    assert res.exit_code == 0, res.output
    assert "0 runs in" in res.output and "4 skipped" in res.output
    assert (d / "out" / "study.csv").read_bytes() == before
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps


def test_failing_points_are_recorded_and_the_others_run(tmp_path):
    """piston.mass = -1 is refused by the scenario loader (never sent); max_overlap = 1e-6 stops
    the run as unstable on the worker; the fourth point finishes."""
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text("""
scenario = "base.toml"
[axes]
"piston.mass" = [0.01, -1.0]
"run.max_overlap" = [0.5, 1e-6]
""")
    out = run_study(tmp_path / "s.toml", tmp_path / "out", workers=2)
    _, rows = read_table(tmp_path / "out" / "study.csv")
    status = {(r["piston.mass"], r["run.max_overlap"]): r for r in rows}
    assert status[(0.01, 0.5)]["status"] == "finished"
    bad = status[(0.01, 1e-6)]
    assert bad["status"] == "failed" and "overlap" in bad["message"]
    for ov in (0.5, 1e-6):
        r = status[(-1.0, ov)]
        assert r["status"] == "invalid" and "piston.mass = -1.0: must be greater than 0" in r["message"]
    assert out.statuses == {"finished": 1, "failed": 1, "invalid": 2}
    assert "Runs that did not finish" in (tmp_path / "out" / "study.md").read_text()


def test_a_killed_worker_has_its_run_retried(tmp_path, monkeypatch):
    """SIGKILL the worker process running the run; the nanny restarts it, the scheduler
    (allowed-failures = 1) runs the task again, and the row is the same as without the kill.
    The run is held at its first sample until the kill (HOLD), so it is always caught in flight."""
    from granfrag.studies.cluster import local_client, plan_local

    # the piston slows to rest at 400 us, then the run goes on to 2 ms
    longer = BASE.replace("[[0.0, 12.0]]", "[[0.0, 12.0], [4e-4, 0.0]]").replace("duration = 4e-4", "duration = 2e-3")
    assert "duration = 2e-3" in longer
    (tmp_path / "base.toml").write_text(longer)
    (tmp_path / "s.toml").write_text(STUDY.replace("seeds = 2", "seeds = 1"))
    preload, held = hold_runs(tmp_path, monkeypatch, "R_over_r=3__")
    with dask.config.set({"distributed.worker.preload": [str(preload)]}):  # read by the nannies
        client = local_client(plan_local(1, workers=2, threads=1))
    address = client.scheduler.address
    box = {}
    t = threading.Thread(target=lambda: box.update(out=run_study(
        tmp_path / "s.toml", tmp_path / "out", scheduler=address, summarise=False)))
    t.start()
    try:
        wait_for(held.is_file, "the run held on its worker", t.is_alive)
        pid = int(held.read_text())
        assert pid in client.run(os.getpid).values()
        os.kill(pid, signal.SIGKILL)
        t.join(timeout=GUARD)
        assert not t.is_alive()
    finally:
        client.close()
        client.cluster.close()
    _, rows = read_table(tmp_path / "out" / "study.csv")
    r = next(r for r in rows if r["run"] == "R_over_r=3__seed=3")
    assert r["status"] == "finished" and r["attempts"] == 2
    assert int(r["worker"].split(":")[1]) != pid
    assert r["steps"] > 0 and r["sim_time_s"] == pytest.approx(2e-3, abs=1e-6)


def test_ctrl_c_leaves_a_consistent_table_and_the_rerun_completes(tmp_path, monkeypatch):
    """SIGINT to `granfrag sweep` once a row is written and the next run is in flight (held at its
    first sample by HOLD): exit status 130, study.csv parses and holds the one ended run only;
    the same command (without the hold) then runs the rest.  The sweep is started with SIGINT
    ignored, as a shell starts a job with ``&`` from a script: it must still stop on it."""
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(STUDY.replace("seeds = 2", "seeds = 3"))
    cmd = [sys.executable, "-m", "granfrag.cli", "sweep", str(tmp_path / "s.toml"), "-o",
           str(tmp_path / "out"), "--workers", "1"]
    preload, held = hold_runs(tmp_path, monkeypatch, "", let_first_through=True)
    env = dict(os.environ, DASK_DISTRIBUTED__WORKER__PRELOAD=json.dumps([str(preload)]))
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    table = tmp_path / "out" / "study.csv"
    try:
        wait_for(lambda: held.is_file() and table.is_file() and len(read_table(table)[1]) >= 1,
                 "a row written and the next run held", lambda: proc.poll() is None)
        proc.send_signal(signal.SIGINT)
        output, _ = proc.communicate(timeout=GUARD)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, output
    _, rows = read_table(table)
    assert len(rows) == 1 and rows[0]["status"] == "finished", output
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=GUARD)
    assert again.returncode == 0, again.stdout + again.stderr
    _, rows2 = read_table(table)
    assert len(rows2) == 6 and all(r["status"] == "finished" for r in rows2)
    assert [r for r in rows2 if r["run"] in {x["run"] for x in rows}] == rows  # kept as they were
    assert all(r["attempts"] == 1 for r in rows2)  # an interrupted run starts its count again


def test_a_bad_study_file_exits_2_before_any_run(tmp_path):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text('scenario = "base.toml"\nseeds = -2\n[axes]\n"piston.mass" = 3\n')
    res = CliRunner().invoke(app, ["sweep", str(tmp_path / "s.toml"), "-o", str(tmp_path / "out")])
    assert res.exit_code == 2
    assert "seeds = -2: must be a count >= 1" in res.output
    assert "axes.piston.mass = 3: must be a non-empty list" in res.output
    assert not (tmp_path / "out").exists()

"""`granfrag sweep` on a real local Dask cluster (2 worker processes) with tiny beds.

The base scenario: 4 grains of R/r = 3 (13 elements) or 4 (19), weak bonds, a piston pushed down at
12 m/s for 400 us (bonds break), only timeseries.csv and grains.csv written.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from typer.testing import CliRunner

import granfrag as gf
from granfrag.cli import app
from granfrag.studies import run_study
from granfrag.studies.metrics import METRICS, run_metrics
from granfrag.studies.table import read_table
from scenarios import TINY_BED

BASE = 'title = "tiny sweep"\n' + TINY_BED + """
[piston]
mass = 0.01
drive = "velocity"
table = [[0.0, 12.0]]
[run]
duration = 4e-4
seed = 1
[output]
interval = 2.5e-5
outputs = ["csv"]
"""

STUDY = """
title = "2 x 2"
scenario = "base.toml"
seeds = 2
first_seed = 3
[axes]
"grains.R_over_r" = [3, 4]
"""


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


def test_a_killed_worker_has_its_run_retried(tmp_path):
    """SIGKILL the worker process running the run; the nanny restarts it, the scheduler
    (allowed-failures = 1) runs the task again, and the row is the same as without the kill."""
    from granfrag.studies.cluster import local_client, plan_local

    # the piston slows to rest at 400 us, then the run goes on to 2 ms: long enough to be caught
    longer = BASE.replace("[[0.0, 12.0]]", "[[0.0, 12.0], [4e-4, 0.0]]").replace("duration = 4e-4", "duration = 2e-3")
    assert "duration = 2e-3" in longer
    (tmp_path / "base.toml").write_text(longer)
    (tmp_path / "s.toml").write_text(STUDY.replace("seeds = 2", "seeds = 1"))
    client = local_client(plan_local(1, workers=2, threads=1))
    address = client.scheduler.address
    box = {}
    t = threading.Thread(target=lambda: box.update(out=run_study(
        tmp_path / "s.toml", tmp_path / "out", scheduler=address, summarise=False)))
    t.start()
    try:
        folder = tmp_path / "out" / "runs" / "R_over_r=3__seed=3"
        deadline = time.time() + 120
        victim = None
        while victim is None and time.time() < deadline:
            time.sleep(0.05)
            if not (folder / "timeseries.csv").is_file():
                continue  # not started yet
            busy = {w for w, keys in client.processing().items() for k in keys if "R_over_r=3__" in str(k)}
            if busy:
                (victim,) = busy
        assert victim is not None, "the run never started"
        pid = client.run(os.getpid, workers=[victim])[victim]
        os.kill(pid, signal.SIGKILL)
        t.join(timeout=240)
        assert not t.is_alive()
    finally:
        client.close()
        client.cluster.close()
    _, rows = read_table(tmp_path / "out" / "study.csv")
    r = next(r for r in rows if r["run"] == "R_over_r=3__seed=3")
    assert r["status"] == "finished" and r["attempts"] == 2
    assert int(r["worker"].split(":")[1]) != pid
    assert r["steps"] > 0 and r["sim_time_s"] == pytest.approx(2e-3, abs=1e-6)


def test_ctrl_c_leaves_a_consistent_table_and_the_rerun_completes(tmp_path):
    """SIGINT to `granfrag sweep` once a row is written: exit status 130, study.csv parses and
    holds only ended runs; the same command then runs the rest.  The sweep is started with SIGINT
    ignored, as a shell starts a job with ``&`` from a script: it must still stop on it."""
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "s.toml").write_text(STUDY.replace("seeds = 2", "seeds = 3"))
    cmd = [sys.executable, "-m", "granfrag.cli", "sweep", str(tmp_path / "s.toml"), "-o",
           str(tmp_path / "out"), "--workers", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    table = tmp_path / "out" / "study.csv"
    deadline = time.time() + 180
    while time.time() < deadline and not (table.is_file() and len(read_table(table)[1]) >= 1):
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, output
    _, rows = read_table(table)
    assert 1 <= len(rows) < 6 and all(r["status"] == "finished" for r in rows), output
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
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

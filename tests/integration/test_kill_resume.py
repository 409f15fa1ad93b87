"""`granfrag run` killed with SIGKILL after a periodic checkpoint, then `granfrag resume DIR`, gives
the outputs of a run never stopped, in every output file (issue 32, 4.2).

kill -9 gives the run no chance to write anything: what it left is its last periodic checkpoint
(``[output] checkpoint_interval``) and outputs written on after it.  ``granfrag resume`` must cut
those back to the checkpoint (io/resume.py, each reporter's restore) and run on, so that
timeseries.csv, grains.csv, layers.csv, the ParaView files and every dataset of results.h5 come out
as those of a straight run, byte for byte and bit for bit.

The run: 10 grains of 13 elements in three layers (the tiny bed of tests/scenarios.py, six more
grains) crushed at 40 m/s for 300 us.  By the checkpoint at 150 us the top grain has fragmented
and bonds of the other top grain and of a middle one have broken; after it the other top grain
fragments and middle grains break, so that grains.csv's break times and layers.csv's counts are
carried across the checkpoint.  dt is set small (2 ns, 150,000 steps, a few seconds) only so that
the run is still going when it is killed: the process is killed once its checkpoint of t = 150 us
is on disk and its frame of t = 175 us has been written after it (waited for on the files), with
42 % of the run still to come.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time

import h5py
import numpy as np
from typer.testing import CliRunner

from granfrag.cli import app
from granfrag.io.csv import read_csv
from scenarios import TINY_BED
from outputs import h5_datasets

RUN = 'title = "killed crush"\n' + TINY_BED.replace("count = 4", "count = 10") + """
[piston]
mass = 0.01
drive = "velocity"
table = [[0.0, 40.0]]
[run]
duration = 3e-4
dt = 2e-9
seed = 5
[output]
interval = 1e-5
frame_interval = 2.5e-5
checkpoint_interval = 1.5e-4
outputs = ["hdf5", "csv", "vtk"]
"""
FILES = ("timeseries.csv", "grains.csv", "layers.csv", "bed.pvd", "container.pvd")



def _wait_for(path, proc, what: str, limit_s: float = 300.0) -> None:
    """Wait until ``path`` exists (the run is polled, never timed: no sleep decides anything)."""
    deadline = time.monotonic() + limit_s
    while not path.exists():
        assert proc.poll() is None, f"the run ended before {what}: {proc.communicate()[0]}"
        assert time.monotonic() < deadline, f"no {what} within {limit_s:g} s"
        time.sleep(0.02)


def test_killed_run_resumes_to_the_outputs_of_a_straight_run(tmp_path):
    (tmp_path / "crush.toml").write_text(RUN)
    killed = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "granfrag.cli", "run", "crush.toml", "-o",
                             "killed", "-q"], cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for(killed / "checkpoint.h5", proc, "its first periodic checkpoint (t = 150 us)")
        _wait_for(killed / "frames" / "bed_00007.vtp", proc, "its frame of t = 175 us")
        assert proc.poll() is None, "the run ended before it could be killed"
    finally:
        proc.kill()  # SIGKILL
        proc.communicate(timeout=60)
    assert proc.returncode == -9

    # what the kill left: a checkpoint at 150 us and outputs written on beyond it
    with h5py.File(killed / "checkpoint.h5") as f:
        samples = len(f["extra/reporters/grains/times"][()])
        frames = len(f["extra/reporters/frames/times"][()])
    assert (samples, frames) == (16, 7)  # t = 0, 10, ..., 150 us; frames at 0, 25, ..., 150 us
    left = h5_datasets(killed / "results.h5")
    assert left["status"] == "running"
    assert left["frames/time"].size > frames
    assert len(read_csv(killed / "timeseries.csv")[1]) > samples
    assert (killed / "grains.csv").is_file() and (killed / "layers.csv").is_file()

    runner = CliRunner()
    res = runner.invoke(app, ["resume", str(killed), "-q"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(app, ["run", str(tmp_path / "crush.toml"), "-o", str(tmp_path / "straight"),
                              "-q"])
    assert res.exit_code == 0, res.output
    straight = tmp_path / "straight"

    a, b = h5_datasets(straight / "results.h5"), h5_datasets(killed / "results.h5")
    assert a["status"] == b["status"] == "finished"
    assert len(a["series/time"]) == 31 and a["breaks/time"].size > 50  # the bed breaks
    header, rows = read_csv(straight / "grains.csv")
    first = np.array([float(r[header.index("first_break_s")]) for r in rows])
    broken = np.array([float(r[header.index("broken_s")]) for r in rows])
    for times in (first, broken):  # grains break, and fragment, before and after the checkpoint
        assert np.any(times < 1.5e-4) and np.any((times > 1.5e-4) & (times <= 3e-4)), times
    assert sorted(a) == sorted(b)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=np.asarray(a[k]).dtype.kind == "f"), k
    for name in FILES:
        assert (straight / name).read_bytes() == (killed / name).read_bytes(), name
    names = sorted(p.name for p in (straight / "frames").iterdir())
    assert len(names) == 2 * 13 + 1  # bed and piston at 0, 25, ..., 300 us, and the cylinder
    assert names == sorted(p.name for p in (killed / "frames").iterdir())
    for name in names:
        assert ((straight / "frames" / name).read_bytes()
                == (killed / "frames" / name).read_bytes()), name
    info = [json.loads((d / "run.json").read_text()) for d in (straight, killed)]
    assert info[0]["status"] == info[1]["status"] == "finished"
    assert info[0]["steps"] == info[1]["steps"] == 150000
    assert info[0]["broken_bonds"] == info[1]["broken_bonds"] == a["breaks/time"].size
    assert not list(killed.rglob("*.tmp"))

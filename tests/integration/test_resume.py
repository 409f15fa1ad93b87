"""Stop a run, resume it, and get the outputs of a run that was never stopped, bit for bit.

The tiny crushing bed of test_cli_run (4 grains of 13 elements, piston at 10 m/s, bonds break
from about 150 us) runs 300 us straight, with a checkpoint every 100 us.  A second run is stopped
as SIGTERM would stop it (its stop flag set at the sample after t = 190 us, between two bond failures): status "terminated" in run.json and
results.h5, a checkpoint at the stop; it is then resumed, with one numba thread, to the end.
results.h5 (series, per-grain histories, frames, breaks), timeseries.csv, grains.csv and every
ParaView file must then equal the straight run's byte for byte or bit for bit.
"""
from __future__ import annotations

import json
import shutil

import h5py
import numba
import numpy as np
import pytest
from typer.testing import CliRunner

import granfrag as gf
from granfrag.io.results_read import read_attributes
from granfrag.cli import app
from granfrag.io.run import run_with_outputs
from granfrag.io.resume import resume_with_outputs
from granfrag.io.signals import StopFlag
from scenarios import crushed_tiny_bed
from outputs import h5_datasets

TINY = crushed_tiny_bed(title="tiny crush", output="interval = 2e-5\nframe_interval = 1e-4\n"
                        "snapshot_times = [3e-4]\ncheckpoint_interval = 1e-4")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("resume")
    (d / "tiny.toml").write_text(TINY)
    scn = gf.load_scenario(d / "tiny.toml")
    straight = run_with_outputs(gf.build_simulation(scn), d / "straight", handle_signals=False)
    assert straight.status == "finished"
    with h5py.File(d / "straight" / "results.h5") as f:
        breaks = np.sort(f["breaks/time"][()])
    assert breaks.size >= 2 and breaks[0] < breaks[-1]
    t_stop = float(breaks[breaks.size // 2 - 1])  # a stop with bonds breaking on both sides
    flag = StopFlag()

    def stop_at(rec):
        if rec.sim.time > t_stop:
            flag.request("SIGTERM")

    stopped = run_with_outputs(gf.build_simulation(scn), d / "resumed", stop_at, stop=flag,
                               handle_signals=False)
    info = json.loads((d / "resumed" / "run.json").read_text())
    h5_status = read_attributes(d / "resumed" / "results.h5")["status"]
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        resumed = resume_with_outputs(d / "resumed", handle_signals=False)
    finally:
        numba.set_num_threads(before)
    return d, straight, stopped, info, h5_status, resumed, t_stop


def test_stop_writes_a_checkpoint(runs):
    _, _, stopped, info, h5_status, _, t_stop = runs
    assert stopped.status == "terminated" and stopped.signal == "SIGTERM"
    assert info["status"] == h5_status == "terminated"
    assert "granfrag resume" in info["message"] and info["checkpoint"] == "checkpoint.h5"
    assert t_stop < stopped.sim_time < t_stop + 4e-5  # at the next sample (every 2e-5 s)



def test_resumed_outputs_equal_the_straight_run(runs):
    d, straight, _, _, _, resumed, t_stop = runs
    assert resumed.status == "finished" and resumed.sim_time == straight.sim_time
    a, b = h5_datasets(d / "straight" / "results.h5"), h5_datasets(d / "resumed" / "results.h5")
    assert sorted(a) == sorted(b)
    assert len(a["series/time"]) == 16 and a["breaks/time"].size > 0
    assert b["breaks/time"].min() <= t_stop < b["breaks/time"].max()  # breaks on both sides
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=np.asarray(a[k]).dtype.kind == "f"), k
    for name in ("timeseries.csv", "grains.csv", "bed.pvd", "container.pvd"):
        assert (d / "straight" / name).read_bytes() == (d / "resumed" / name).read_bytes(), name
    frames = sorted(p.name for p in (d / "straight" / "frames").iterdir())
    assert frames == sorted(p.name for p in (d / "resumed" / "frames").iterdir())
    for name in frames:
        assert ((d / "straight" / "frames" / name).read_bytes()
                == (d / "resumed" / "frames" / name).read_bytes()), name
    info = json.loads((d / "resumed" / "run.json").read_text())
    assert info["status"] == "finished" and info["steps"] == json.loads(
        (d / "straight" / "run.json").read_text())["steps"]


def test_resume_refuses_another_scenario_and_version(runs, tmp_path):
    d = runs[0]
    other = tmp_path / "other"
    shutil.copytree(d / "resumed", other)
    info = json.loads((other / "run.json").read_text())
    info["scenario"]["run"]["seed"] = 6
    (other / "run.json").write_text(json.dumps(info))
    res = CliRunner().invoke(app, ["resume", str(other), "-q"])
    assert res.exit_code == 2
    assert "different scenario" in res.output
    shutil.copy(d / "resumed" / "run.json", other / "run.json")
    with h5py.File(other / "checkpoint.h5", "a") as f:
        f.attrs["format_version"] = 7
    res = CliRunner().invoke(app, ["resume", str(other), "-q"])
    assert res.exit_code == 2 and "format version 7" in res.output
    res = CliRunner().invoke(app, ["resume", str(tmp_path), "-q"])
    assert res.exit_code == 2 and "no such checkpoint" in res.output


def test_resume_until_extends_the_run(runs, tmp_path):
    """--until beyond the duration: the run goes on from its last checkpoint (t = 300 us) to
    400 us, sampling on its grid of 20 us (16 + 5 samples), and run.json records the new end."""
    d = runs[0]
    ext = tmp_path / "ext"
    shutil.copytree(d / "straight", ext)
    res = CliRunner().invoke(app, ["resume", str(ext), "--until", "4e-4", "-q"])
    assert res.exit_code == 0, res.output
    with h5py.File(ext / "results.h5") as f:
        t = f["series/time"][:]
    assert read_attributes(ext / "results.h5")["status"] == "finished"
    dt = json.loads((ext / "run.json").read_text())["dt_s"]
    assert abs(t[-1] - 4e-4) <= 0.5 * dt * (1 + 1e-9) and len(t) == 21  # the step nearest 4e-4
    assert np.all(np.diff(t) > 0) and t[15] == pytest.approx(3e-4, abs=dt)
    assert json.loads((ext / "run.json").read_text())["until_s"] == 4e-4


def test_a_checkpoint_without_a_column_is_refused_and_changes_nothing(runs, tmp_path):
    """A checkpoint whose time series lacks a column this granfrag writes (``floor``: one written
    by an older version, or damaged) is refused with the column's name and exit status 2, before
    any file of the run is cut back or rewritten."""
    d = runs[0]
    old = tmp_path / "old"
    shutil.copytree(d / "straight", old)
    with h5py.File(old / "checkpoint.h5", "a") as f:
        del f["extra/reporters/series/rows/floor"]
        del f.attrs["content_sha256"]  # as a granfrag before issue 29 wrote it (else: damaged)
    before = {p.name: p.read_bytes() for p in old.iterdir() if p.is_file()}
    res = CliRunner().invoke(app, ["resume", str(old), "--until", "4e-4", "-q"])
    assert res.exit_code == 2, res.output
    assert "floor" in res.output and "series" in res.output
    assert {p.name: p.read_bytes() for p in old.iterdir() if p.is_file()} == before

"""`granfrag run` on a tiny crushing scenario: every output is written and the files agree."""
from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import granfrag as gf
from granfrag.cli import app
from granfrag.io import results_read
from granfrag.io.csv import read_csv
from granfrag.io.vtk import read_pvd, read_vtp
from scenarios import TINY_BED

# 4 grains of 13 elements (R/r = 3), weak bonds (strain 0.5 % in tension), crushed by a piston
# pushed down at 10 m/s: bonds break within the 300 us simulated.
TINY = 'title = "tiny crush"\n' + TINY_BED + """
[piston]
mass = 0.01
drive = "velocity"
table = [[0.0, 10.0]]
[run]
dt = "auto"
duration = 3e-4
seed = 5
[output]
interval = 2e-5
frame_interval = 1e-4
snapshot_times = [3e-4]
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("tiny")
    (d / "tiny.toml").write_text(TINY)
    res = CliRunner().invoke(app, ["run", str(d / "tiny.toml"), "-o", str(d / "out"), "-q"])
    assert res.exit_code == 0, res.output
    return d / "out"


def test_every_output_written(run_dir):
    for name in ("results.h5", "timeseries.csv", "grains.csv", "bed.pvd", "container.pvd", "run.json",
                 "frames/cylinder.vtp", "figures/load_piston.png", "figures/broken_bonds.png",
                 "figures/grain_fragmentation.png", "figures/fragment_sizes.png",
                 "figures/fragment_distribution.png"):
        assert (run_dir / name).is_file() and (run_dir / name).stat().st_size > 0, name
    assert list((run_dir / "figures").glob("snapshot_*.png"))


def test_series_agree(run_dir):
    """HDF5 series = CSV rows (16 samples: t = 0, 20 us, ... 300 us); broken bonds agree with the
    failure records; the run broke bonds."""
    header, rows = read_csv(run_dir / "timeseries.csv")
    csv_t = np.array([float(r[header.index("time_s")]) for r in rows])
    with h5py.File(run_dir / "results.h5") as f:
        t = f["series/time"][:]
        broken = f["series/broken_bonds"][:]
        n_breaks = len(f["breaks/time"])
        modes = f["breaks/mode"][:]
        gi = f["grains/intact_fraction"][:]
    assert results_read.read_attributes(run_dir / "results.h5")["status"] == "finished"
    assert len(t) == len(csv_t) == 16
    assert np.allclose(t, csv_t, rtol=1e-8)
    assert np.allclose(broken, [float(r[header.index("broken_bonds")]) for r in rows])
    assert broken[-1] == n_breaks > 0
    assert set(np.unique(modes)) <= {1, 2, 3}
    assert gi.shape == (16, 4)


def test_frames_agree(run_dir):
    """pvd lists every frame (t = 0, 100, 200, 300 us); each vtp has one point per element and the
    HDF5 frame's fragment ids and intact-bond counts."""
    entries = read_pvd(run_dir / "bed.pvd")
    assert len(entries) == 4
    path = run_dir / "results.h5"
    assert results_read.frame_count(path) == len(entries)
    assert np.allclose(results_read.frame_times(path), [t for t, _part, _name in entries])
    n = len(results_read.read_geometry(path)["element_grain"])
    for k, (t, _part, name) in enumerate(entries):
        v, frame = read_vtp(run_dir / name), results_read.read_frame(path, k)
        assert v["n_points"] == n == len(v["points"])
        assert v["TimeValue"] == pytest.approx(t) == pytest.approx(frame.time)
        assert np.array_equal(v["fragment"], frame.fragment)
        assert np.array_equal(v["intact_bonds"], frame.intact_bonds)
        assert np.allclose(v["points"], frame.x)
        assert v["velocity"].shape == (n, 3) == frame.v.shape
    with pytest.raises(IndexError, match="frame 4 asked for, the file holds 4"):
        results_read.read_frame(path, len(entries))
    parts = read_pvd(run_dir / "container.pvd")
    assert len(parts) == 2 * len(entries)
    for _, _, name in parts:
        assert (run_dir / name).is_file()


def test_grains_csv_and_run_json(run_dir):
    """grains.csv: one row per grain, its fragments = HDF5's last; run.json: status, seed, rates."""
    header, rows = read_csv(run_dir / "grains.csv")
    assert len(rows) == 4
    with h5py.File(run_dir / "results.h5") as f:
        last = f["grains/fragment_count"][-1]
        n = len(f["geometry/element_grain"])
    assert [int(r[header.index("fragments")]) for r in rows] == list(last)
    info = json.loads((run_dir / "run.json").read_text())
    assert info["status"] == "finished" and info["seed"] == 5
    assert info["elements"] == n and info["element_steps_per_s"] > 0
    assert info["frames"] == 4 and "numba" in info["versions"]
    assert info["threading"]["in_use"] == info["threading"]["threading_layer"]  # issue 13


def test_layers_csv_counts_the_breaks_per_third(run_dir):
    """layers.csv: at a sixth, ..., six sixths of the 300 us run, the three thirds hold the 4 grains
    and all their bonds, and their broken bonds add up to the failures recorded by then."""
    header, rows = read_csv(run_dir / "layers.csv")
    col = {name: header.index(name) for name in header}
    with h5py.File(run_dir / "results.h5") as f:
        break_times = f["breaks/time"][:]
    times = sorted({float(r[col["time_s"]]) for r in rows})
    assert times == pytest.approx([k * 3e-4 / 6 for k in range(1, 7)])
    for t in times:
        at = [r for r in rows if float(r[col["time_s"]]) == t]
        assert [r[col["layer"]] for r in at] == ["bottom", "middle", "top"]
        assert sum(int(r[col["grains"]]) for r in at) == 4
        assert sum(int(r[col["bonds"]]) for r in at) == 4 * 36
        assert sum(int(r[col["broken_bonds"]]) for r in at) == int(np.sum(break_times <= t))
    assert sum(int(r[col["broken_bonds"]]) for r in rows if float(r[col["time_s"]]) == times[-1]) > 0


def test_python_api(tmp_path):
    """gf.load_scenario + gf.build_simulation give the CLI's bed: 4 x 13 elements, the piston
    plane on the top of the highest element (piston.gap = 0)."""
    (tmp_path / "tiny.toml").write_text(TINY)
    scn = gf.load_scenario(tmp_path / "tiny.toml")
    setup = gf.build_simulation(scn)
    sim = setup.simulation
    assert sim.elements.count == 4 * 13
    top = sim.elements.x[:, 2].max() + 1e-3
    assert sim.walls.point[setup.piston_wall, 2] == pytest.approx(top, rel=1e-15)


def test_interrupted_run_keeps_outputs(tmp_path, monkeypatch):
    """A KeyboardInterrupt mid-run: exit 130, run.json says 'interrupted', results.h5 and the pvd are
    readable and hold the samples written before the stop; every figure is written, the bed is drawn
    as it was at the stop, and run.json gives the stop time and the snapshot (3e-4 s) never reached."""
    from granfrag.engine.simulation import Simulation

    (tmp_path / "tiny.toml").write_text(TINY)
    original = Simulation.step
    calls = {"n": 0}

    def step(self, n=1):
        calls["n"] += 1
        if calls["n"] > 6:
            raise KeyboardInterrupt
        original(self, n)

    monkeypatch.setattr(Simulation, "step", step)
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(tmp_path / "tiny.toml"), "-o", str(out), "-q"])
    assert res.exit_code == 130, res.output
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "interrupted"
    with h5py.File(out / "results.h5") as f:
        assert 2 <= len(f["series/time"]) <= 8
    assert len(read_pvd(out / "bed.pvd")) >= 1
    header, rows = read_csv(out / "timeseries.csv")
    assert len(rows) >= 2
    stop = info["stopped_at_s"]
    assert 0.0 < stop < 3e-4
    assert info["snapshots"]["requested_s"] == [3e-4]
    assert info["snapshots"]["missing_s"] == [3e-4]
    [drawn] = info["snapshots"]["drawn"]
    assert drawn["requested_s"] == drawn["sampled_s"] == pytest.approx(stop)
    assert drawn["file"].startswith("figures/snapshot_stopped_")
    expected = {"figures/load_piston.png", "figures/broken_bonds.png",
                "figures/grain_fragmentation.png", "figures/fragment_sizes.png",
                "figures/fragment_distribution.png", drawn["file"]}
    assert set(info["figures"]) == expected
    on_disk = {str(p.relative_to(out)) for p in (out / "figures").iterdir()}
    assert on_disk == expected  # and no temporary file left behind
    for name in expected:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    # the 4 grains sit in one layer (all "bottom" by layer_of): one grain drawn
    assert list(info["figure_grains"]) == ["bottom"]


def test_outputs_on_the_step_nearest_to_the_times_asked(run_dir):
    """Samples every 20 us and frames every 100 us land on the step nearest to each time asked
    (|t - k interval| <= dt/2, never drifting with k), and none is skipped or doubled: 16 samples,
    4 frames (io/reporters/base.py, module doc)."""
    dt = json.loads((run_dir / "run.json").read_text())["dt_s"]
    assert abs(2e-5 / dt - round(2e-5 / dt)) > 0.05  # the interval is no whole number of steps
    with h5py.File(run_dir / "results.h5") as f:
        t = f["series/time"][:]
    assert len(t) == 16
    assert np.all(np.abs(t - 2e-5 * np.arange(16)) <= 0.5 * dt * (1 + 1e-6))
    frames = np.array([e[0] for e in read_pvd(run_dir / "bed.pvd")])
    assert len(frames) == 4
    assert np.all(np.abs(frames - 1e-4 * np.arange(4)) <= 0.5 * dt * (1 + 1e-6))

"""Damaged files are detected (issue 29): a checkpoint or bed file with one byte changed is refused
with a plain message naming the file (never a traceback, never loaded silently wrong), ``granfrag
resume`` falls back to the previous checkpoint when the last one is damaged, and kill -9 during an
appending flush of results.h5 leaves a file that opens with every frame up to its last flush.

The checkpoint is that of the tiny crushed bed of tests/scenarios.py at its end (300 us; about
100 kB); each of 400 offsets (the 48 bytes of the superblock and 352 drawn at random, seed 29) gets
its byte XOR-ed with a random non-zero value, and the file is loaded as ``granfrag resume`` loads
it.  A change is "harmless" only when what loads is identical, array for array, to the undamaged
checkpoint (a byte HDF5 never reads: padding, free space).
"""
from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from granfrag.cli import app
from granfrag.engine.checkpoint import CheckpointError
from granfrag.geometry.bed import ARRAYS, Bed, BedFileError, read_bed, write_bed
from granfrag.io import results_read
from granfrag.io.hdf5 import HDF5Writer
from granfrag.io.resume import load_setup
from granfrag.io.swmr import status_flags
from outputs import h5_datasets
from scenarios import crushed_tiny_bed

RUN = crushed_tiny_bed(title="damaged", output='interval = 2e-5\nframe_interval = 5e-5\n'
                       'checkpoint_interval = 1e-4\noutputs = ["hdf5", "csv", "vtk"]')


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    d = tmp_path_factory.mktemp("damaged")
    (d / "run.toml").write_text(RUN)
    res = CliRunner().invoke(app, ["run", str(d / "run.toml"), "-o", str(d / "out"), "-q"])
    assert res.exit_code == 0, res.output
    return d / "out"


def same(a, b) -> bool:
    """True when ``a`` and ``b`` (arrays, dataclasses, dicts, lists, scalars) hold the same bits."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        return type(a) is type(b) and all(same(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and np.isnan(a) and np.isnan(b):
        return True
    return type(a) is type(b) and a == b


def simulation_state(setup) -> dict:
    sim = setup.simulation
    return {k: v for k, v in vars(sim).items() if k != "_governor"}


def offsets(size: int, count: int = 400) -> np.ndarray:
    rng = np.random.default_rng(29)
    head = np.arange(48)
    rest = rng.choice(np.arange(48, size), count - len(head), replace=False)
    return np.concatenate([head, np.sort(rest)])


def flipped(data: bytes, at: int, rng) -> bytes:
    out = bytearray(data)
    out[at] ^= int(rng.integers(1, 256))
    return bytes(out)


def test_single_byte_changes_in_a_checkpoint_are_refused_or_harmless(finished, tmp_path):
    good = finished / "checkpoint.h5"
    setup, states = load_setup(good)
    want_sim, want_states = simulation_state(setup), states
    data = good.read_bytes()
    rng = np.random.default_rng(290)
    refused = harmless = 0
    damaged = tmp_path / "checkpoint.h5"
    for at in offsets(len(data)):
        damaged.write_bytes(flipped(data, int(at), rng))
        try:
            got, got_states = load_setup(damaged)
        except CheckpointError as exc:  # the plain message names the file
            assert str(damaged) in str(exc) and "\n" not in str(exc), exc
            refused += 1
            continue
        assert same(simulation_state(got), want_sim) and same(got_states, want_states), \
            f"a byte changed at offset {at} loaded a different state silently"
        harmless += 1
    assert refused + harmless == 400
    assert refused >= 300, (refused, harmless)  # most bytes of the file are read and checked


def test_resume_falls_back_to_the_previous_checkpoint_and_refuses_two_damaged(finished, tmp_path):
    """The last checkpoint (300 us) damaged inside a dataset's data: resume warns, continues from
    the previous one (200 us) and ends with the outputs of the run that was never stopped; both
    damaged: exit status 2, one plain line naming both."""
    run = tmp_path / "run"
    shutil.copytree(finished, run)
    with h5py.File(run / "checkpoint.h5", "r") as f:
        ds = f["simulation/elements/x"]
        at = ds.id.get_offset() if ds.chunks is None else ds.id.get_chunk_info(0).byte_offset
    data = bytearray((run / "checkpoint.h5").read_bytes())
    data[at + 3] ^= 0x10
    (run / "checkpoint.h5").write_bytes(bytes(data))
    res = CliRunner().invoke(app, ["resume", str(run), "-q"])
    assert res.exit_code == 0, res.output
    assert "damaged checkpoint" in res.output and "checksum" in res.output
    assert "Resuming from the previous checkpoint instead (t = 0.0002" in res.output
    assert (run / "checkpoint.damaged.h5").is_file()
    # the resumed run wrote its own checkpoint at 300 us, the one of 200 us became the previous
    sims = [load_setup(run / name)[0].simulation for name in ("checkpoint.h5",
                                                             "checkpoint.previous.h5")]
    assert [round(s.time, 6) for s in sims] == [3e-4, 2e-4]
    a, b = h5_datasets(finished / "results.h5"), h5_datasets(run / "results.h5")
    assert sorted(a) == sorted(b)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=np.asarray(a[k]).dtype.kind == "f"), k
    for name in ("timeseries.csv", "grains.csv", "layers.csv", "bed.pvd"):
        assert (finished / name).read_bytes() == (run / name).read_bytes(), name

    both = tmp_path / "both"
    shutil.copytree(finished, both)
    for name in ("checkpoint.h5", "checkpoint.previous.h5"):
        raw = bytearray((both / name).read_bytes())
        raw[len(raw) // 2] ^= 0xFF
        raw[len(raw) // 3] ^= 0xFF
        (both / name).write_bytes(bytes(raw))
    res = CliRunner().invoke(app, ["resume", str(both), "-q"])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and len(res.output.strip().splitlines()) == 1, res.output
    assert "checkpoint.h5: damaged" in res.output and "checkpoint.previous.h5" in res.output


def test_single_byte_changes_in_a_bed_file_are_refused_or_harmless(tmp_path):
    rng = np.random.default_rng(7)
    n, b, g, p = 60, 150, 5, 40
    bed = Bed(x=rng.random((n, 3)), v=rng.random((n, 3)), w=rng.random((n, 3)),
              grain=np.repeat(np.arange(g), n // g), rotations=rng.random((g, 3, 3)),
              rest_length=rng.random(b), bond_shear=rng.random((b, 3)),
              bond_mode=np.zeros(b, dtype=np.int8), pair_i=rng.integers(0, n, p),
              pair_j=rng.integers(0, n, p), pair_history=rng.random((p, 3)),
              wall_history=rng.random((n, 3, 3)), wall_touching=rng.integers(0, 8, n),
              piston_z=np.array([0.01]), key={"grains": {"count": g}},
              statistics={"coordination": 4.2})
    good = write_bed(bed, tmp_path / "good.h5")
    data = good.read_bytes()
    damaged = tmp_path / "bed.h5"
    refused = harmless = 0
    flips = np.random.default_rng(2900)
    for at in offsets(len(data), 300):
        damaged.write_bytes(flipped(data, int(at), flips))
        try:
            got = read_bed(damaged)
        except BedFileError as exc:
            assert str(damaged) in str(exc) and "\n" not in str(exc), exc
            refused += 1
            continue
        assert got.same_bits(bed) and got.statistics == bed.statistics, at
        assert all(getattr(got, a).dtype == getattr(bed, a).dtype for a in ARRAYS)
        harmless += 1
    assert refused + harmless == 300 and refused >= 200, (refused, harmless)


# --- kill -9 during an appending flush ------------------------------------------------------------
WRITER = """
import sys
from types import SimpleNamespace as NS
import numpy as np
from granfrag.io.hdf5 import HDF5Writer

path, n = sys.argv[1], int(sys.argv[2])
g = 10
el = NS(count=n, grain=np.repeat(np.arange(g), n // g), radius=np.full(n, 1e-3),
        mass=np.full(n, 1e-6), x=np.zeros((n, 3)), v=np.zeros((n, 3)))
bonds = NS(count=0, i=np.zeros(0, np.int64), j=np.zeros(0, np.int64), break_time=np.zeros(0),
           break_fn=np.zeros(0), break_fs=np.zeros(0))
setup = NS(simulation=NS(elements=el, bonds=bonds, time=0.0),
           grains=NS(count=g, grain_ids=np.arange(g), grain_radius=3e-3),
           packing=NS(centres=np.zeros((g, 3)), fraction=0.5),
           scenario=NS(raw={"title": "kill"}, container=NS(diameter=0.03)), piston_start=0.02)
w = HDF5Writer(path, setup, "test", columns={"time": "s", "k": ""})
report = NS(intact_fraction=np.ones(g), fragment_count=np.ones(g, np.int64),
            largest_fraction=np.ones(g), detached=np.zeros(g, np.int64),
            element_fragment=np.zeros(n, np.int64))
print("ready", flush=True)
for k in range(100000):
    el.x[:] = k
    el.v[:] = -k
    setup.simulation.time = 1e-3 * k
    w.sample({"time": 1e-3 * k, "k": float(k)}, {}, report)
    w.frame(k, setup.simulation, report, np.full(n, k, np.int64))
"""


def test_kill_during_appending_flushes_leaves_a_readable_results_h5(tmp_path):
    """A writer appending frames of 200,000 elements (12.8 MB a flush) is killed with SIGKILL at
    8 moments; each time results.h5 opens, every frame counted is whole (frame k holds x = k,
    v = -k, intact bonds k, at t = k ms, and sample k the same k), and a resume opens it for
    appending again and cuts it back (then any HDF5 reader opens it)."""
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    path = tmp_path / "results.h5"
    inside = 0  # kills that landed inside a flush (the file left open for writing)
    for trial in range(8):
        path.unlink(missing_ok=True)
        proc = subprocess.Popen([sys.executable, str(script), str(path), "200000"],
                                stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        deadline = time.monotonic() + 120
        while results_read.frame_count(path) < 1:  # polled, never timed: a frame is written
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.01)
        time.sleep(0.05 + 0.07 * trial)  # the kill lands at a different point of a flush
        proc.kill()
        proc.wait(timeout=60)
        inside += status_flags(path) != 0
        frames = results_read.frame_count(path)
        series = results_read.read_series(path)
        assert frames >= 1 and len(series["k"]) == frames
        times = results_read.frame_times(path)
        for k in sorted({0, frames // 2, frames - 1}):
            f = results_read.read_frame(path, k)
            assert np.all(f.x == k) and np.all(f.v == -k) and np.all(f.intact_bonds == k)
            assert f.time == times[k] == 1e-3 * k and series["k"][k] == k
        assert np.array_equal(series["k"], np.arange(frames))
        HDF5Writer.reopen(path, frames - 1, frames - 1)
        assert status_flags(path) == 0
        with h5py.File(path, "r") as f:
            assert f["frames/x"].shape[0] == frames - 1 and f["series/k"].shape == (frames - 1,)
    assert inside >= 2, inside  # the writer spends most of its time in flushes

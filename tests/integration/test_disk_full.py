"""A full disk is an ordinary stop (issue 29): one plain line naming the file with the space needed
and free, exit status 4, no traceback, no temporary file, every file written before intact, run.json
saying "disk full"; once space is freed ``granfrag resume`` ends bit for bit where a run never
stopped ends.

The run: the tiny crushed bed of tests/scenarios.py (4 grains of 13 elements, 300 us, 698 steps),
a sample every 20 us, a frame every 50 us, a checkpoint every 100 us.  The disk fills at the first
sample after 130 us, between the checkpoints of 100 and 200 us, so the run stops with its outputs
ahead of its last checkpoint, which the resume must cut back.

* On a 3 MB tmpfs (where this machine lets the test mount one) a ballast file fills it at that
  moment, as another job filling a shared scratch disk would; where mounting is not allowed the
  free space the run sees is set to 8 kB instead (``granfrag.diskspace.free_bytes``).
* At each kind of write (results.h5's appending flush, the checkpoint, a CSV file, a ParaView file,
  run.json) an ``OSError(ENOSPC)`` raised inside the write itself, as the kernel raises it.
"""
from __future__ import annotations

import errno
import json
import os
import subprocess
import uuid

import numpy as np
import pytest
from typer.testing import CliRunner

import granfrag.diskspace as diskspace
from granfrag.cli import app
from granfrag.io.csv import read_csv
from granfrag.io.reporters.series import Series
from granfrag.io.resume import resume_with_outputs
from granfrag.io.run import run_with_outputs
from outputs import h5_datasets
from scenarios import crushed_tiny_bed

import granfrag as gf

RUN = crushed_tiny_bed(title="full disk", output='interval = 2e-5\nframe_interval = 5e-5\n'
                       'checkpoint_interval = 1e-4\noutputs = ["hdf5", "csv", "vtk"]')
FULL_AT = 1.3e-4  # [s]
FILES = ("timeseries.csv", "grains.csv", "layers.csv", "bed.pvd", "container.pvd")


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    d = tmp_path_factory.mktemp("straight")
    (d / "run.toml").write_text(RUN)
    res = CliRunner().invoke(app, ["run", str(d / "run.toml"), "-o", str(d / "out"), "-q"])
    assert res.exit_code == 0, res.output
    return d / "out"


def assert_same_outputs(a, b) -> None:
    """Every output of the runs in folders ``a`` and ``b`` is the same, bit for bit."""
    ha, hb = h5_datasets(a / "results.h5"), h5_datasets(b / "results.h5")
    assert sorted(ha) == sorted(hb)
    for k in ha:
        assert np.array_equal(ha[k], hb[k], equal_nan=np.asarray(ha[k]).dtype.kind == "f"), k
    assert ha["status"] == "finished" and ha["series/time"].size == 16
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    names = sorted(p.name for p in (a / "frames").iterdir())
    assert len(names) == 2 * 7 + 1 and names == sorted(p.name for p in (b / "frames").iterdir())
    for name in names:
        assert (a / "frames" / name).read_bytes() == (b / "frames" / name).read_bytes(), name
    ia, ib = (json.loads((d / "run.json").read_text()) for d in (a, b))
    assert ia["status"] == ib["status"] == "finished" and ia["steps"] == ib["steps"] == 698


def assert_stopped_cleanly(out, message: str, checkpoint: float = 1e-4) -> None:
    """The stop left no temporary file and every file readable, the checkpoint of ``checkpoint``
    [s] kept (and named in the message, for a stop during the run)."""
    assert message.startswith("disk full: cannot write"), message
    if checkpoint < 2e-4:
        assert "the last checkpoint (checkpoint.h5, t = 0.0001" in message, message
        assert "granfrag resume" in message
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    sim = gf.Simulation.load(out / "checkpoint.h5")
    assert abs(sim.time - checkpoint) < 1e-6
    data = h5_datasets(out / "results.h5")  # opens, also if a flush was cut short
    assert data["series/time"].size >= 6 and data["frames/time"].size >= 3
    header, rows = read_csv(out / "timeseries.csv")
    assert rows and all(len(r) == len(header) for r in rows)


# --- a small file system --------------------------------------------------------------------------
def _mount_tmpfs(folder) -> bool:
    """Mount a 3 MB tmpfs on ``folder`` where allowed (GRANFRAG_TEST_NO_MOUNT=1 tries the
    simulated file system instead)."""
    if os.geteuid() != 0 or os.environ.get("GRANFRAG_TEST_NO_MOUNT") == "1":
        return False
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=3m", "tmpfs", str(folder)],
                         capture_output=True)
    return res.returncode == 0


@pytest.fixture
def small_fs(tmp_path, monkeypatch):
    """(folder, fill, free): a 3 MB file system (tmpfs, else simulated: module doc); ``fill()``
    leaves 8 kB free on it, ``free()`` frees the space again."""
    folder = tmp_path / "small"
    folder.mkdir()
    mounted = _mount_tmpfs(folder)
    ballast = folder / f"ballast-{uuid.uuid4().hex}"
    real_free = diskspace.free_bytes

    def fill():
        if mounted:
            room = real_free(folder) - 8192
            with open(ballast, "wb") as fh:
                fh.write(b"\0" * max(room, 0))
        else:
            monkeypatch.setattr(diskspace, "free_bytes", lambda p: 8192 if str(folder) in
                                str(os.path.abspath(p)) else real_free(p))

    def free():
        if mounted:
            ballast.unlink(missing_ok=True)
        else:
            monkeypatch.setattr(diskspace, "free_bytes", real_free)

    yield folder, fill, free, mounted
    if mounted:
        subprocess.run(["umount", "-l", str(folder)], capture_output=True)


def _fill_at(monkeypatch, fill, when: float = FULL_AT):
    """Call ``fill()`` at the first sample after ``when`` [s] (by wrapping Series.sample)."""
    sample = Series.sample
    done = []

    def sampled(self, moment):
        sample(self, moment)
        if moment.time > when and not done:
            done.append(moment.time)
            fill()

    monkeypatch.setattr(Series, "sample", sampled)
    return done


def test_a_full_file_system_stops_the_run_and_resume_ends_bit_for_bit(small_fs, straight,
                                                                     monkeypatch):
    folder, fill, free, mounted = small_fs
    (folder / "run.toml").write_text(RUN)
    out = folder / "out"
    done = _fill_at(monkeypatch, fill)
    res = CliRunner().invoke(app, ["run", str(folder / "run.toml"), "-o", str(out), "-q"])
    assert done, "the disk was never filled"
    assert res.exit_code == 4, res.output
    assert "Traceback" not in res.output
    lines = [line for line in res.output.splitlines() if line.startswith("disk full: cannot")]
    assert len(lines) == 1, res.output
    line = lines[0]
    assert str(out) in line and "needs about" in line and "free there" in line, line
    if mounted:
        assert "8.19 kB free there" in line or "kB free there" in line or "bytes free" in line
    assert_stopped_cleanly(out, line)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "disk full" and info["checkpoint"] == "checkpoint.h5"
    assert FULL_AT < info["stopped_at_s"] < 2e-4
    free()
    monkeypatch.undo()
    res = CliRunner().invoke(app, ["resume", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert_same_outputs(straight, out)


# --- ENOSPC raised by each kind of write ----------------------------------------------------------
def _no_space(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


def _break_results_h5(monkeypatch, full):
    """The appending flush fails after it has grown a dataset (a flush cut short)."""
    import granfrag.io.hdf5 as hdf5

    grow = hdf5._grow

    def grow_then_fail(ds, rows):
        if full:
            ds.resize(ds.shape[0] + rows.shape[0], axis=0)
            _no_space()
        grow(ds, rows)

    monkeypatch.setattr(hdf5, "_grow", grow_then_fail)
    return "results.h5"


def _break_checkpoint(monkeypatch, full):
    import granfrag.engine.checkpoint as ckpt

    write = ckpt._write_simulation

    def fail(group, sim):
        write(group, sim)
        if full:
            _no_space()

    monkeypatch.setattr(ckpt, "_write_simulation", fail)
    return "checkpoint.h5"


def _break_text(module, suffix):
    def breaker(monkeypatch, full):
        from granfrag import atomic

        write = getattr(module, "write_text")

        def fail(path, text, durable=False):
            if full and str(path).endswith(suffix):
                with atomic.replacing(path, durable) as tmp:
                    with open(tmp, "w") as fh:
                        fh.write(text[: len(text) // 2])
                    _no_space()
            return write(path, text, durable)

        monkeypatch.setattr(module, "write_text", fail)
        return suffix
    return breaker


def _break_run_json(monkeypatch, full):
    import granfrag.io.reporters.run_info as run_info

    write = run_info.write_json

    def fail(path, data, durable=False):
        if full:
            from granfrag import atomic

            with atomic.replacing(path, durable) as tmp:
                tmp.write_text("{")
                _no_space()
        return write(path, data, durable)

    monkeypatch.setattr(run_info, "write_json", fail)
    return "run.json"


def _kinds():
    import granfrag.io.csv as csv
    import granfrag.io.vtk as vtk

    return {"results.h5": _break_results_h5, "checkpoint": _break_checkpoint,
            "csv": _break_text(csv, ".csv"), "vtp": _break_text(vtk, ".vtp"),
            "run.json": _break_run_json}


@pytest.mark.parametrize("kind", ["results.h5", "checkpoint", "csv", "vtp", "run.json"])
def test_enospc_at_each_kind_of_write_stops_cleanly_and_resumes(kind, tmp_path, straight,
                                                                 monkeypatch):
    (tmp_path / "run.toml").write_text(RUN)
    full: list = []
    name = _kinds()[kind](monkeypatch, full)
    # the checkpoint of 200 us is the first write of a checkpoint after the disk fills
    _fill_at(monkeypatch, lambda: full.append(True))
    out = tmp_path / "out"
    scn = gf.load_scenario(tmp_path / "run.toml")
    result = run_with_outputs(gf.build_simulation(scn), out, handle_signals=False)
    assert result.status == "disk full", result.message
    assert name in result.message.split(";")[0] and "no space left on the device" in result.message
    # run.json is written at the start and the end only: the run reaches its end, run.json then
    # does not fit (the last checkpoint is that of 300 us, the end)
    assert_stopped_cleanly(out, result.message, 3e-4 if kind == "run.json" else 1e-4)
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == ("running" if kind == "run.json" else "disk full")
    full.clear()
    monkeypatch.undo()
    resumed = resume_with_outputs(out, handle_signals=False)
    assert resumed.status == "finished"
    assert_same_outputs(straight, out)


def test_a_full_disk_at_the_start_is_one_line_and_exit_4(tmp_path, monkeypatch):
    """No room for results.h5 at all: exit 4 before any step, one line, no traceback."""
    (tmp_path / "run.toml").write_text(RUN)
    real = diskspace.free_bytes
    out = tmp_path / "out"
    monkeypatch.setattr(diskspace, "free_bytes",
                        lambda p: 1000 if str(out) in str(os.path.abspath(p)) else real(p))
    res = CliRunner().invoke(app, ["run", str(tmp_path / "run.toml"), "-o", str(out), "-q"])
    assert res.exit_code == 4, res.output
    assert "Traceback" not in res.output
    assert "warning: the outputs of this run need about" in res.output, res.output
    assert "1 kB free" in res.output or "1000 bytes free" in res.output
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]


# --- HDF5 itself meets the full disk --------------------------------------------------------------
CHILD = """
import os, sys
import granfrag.diskspace as diskspace
from granfrag.io.reporters.series import Series

ballast, mounted = sys.argv[1], sys.argv[2] == "1"
diskspace.check_room = lambda path, needed: None  # no check before writing: the write meets it
sample = Series.sample

def sampled(self, moment):
    sample(self, moment)
    if moment.time > {when!r} and not os.path.exists(ballast):
        if mounted:  # fill the tmpfs but 8 kB
            room = diskspace.free_bytes(ballast) - 8192
            with open(ballast, "wb") as fh:
                fh.write(bytes(max(room, 0)))
        else:  # no tmpfs here: every write of HDF5 from now on fails as the kernel fails it
            open(ballast, "wb").close()
            import granfrag.io.hdf5 as hdf5
            def no_space(*args, **kwargs):
                raise RuntimeError("Can't write data (file write failed: errno = 28, "
                                   "error message = 'No space left on device')")
            hdf5._grow = no_space

Series.sample = sampled
sys.argv = ["granfrag", "run", sys.argv[3], "-o", sys.argv[4], "-q"]
from granfrag.cli import main
main()
"""


def test_hdf5_meeting_a_full_disk_is_still_a_clean_stop(small_fs, straight, tmp_path):
    """With the check before each write turned off, results.h5's appending flush itself meets the
    full tmpfs (HDF5 raises from inside its write): still exit 4, one line, no traceback, no
    crash (the process ends at once after it, never in HDF5's own shutdown), results.h5 readable,
    and the resume ends bit for bit."""
    import sys

    folder, _, free, mounted = small_fs
    (folder / "run.toml").write_text(RUN)
    out, ballast = folder / "out", folder / "ballast"
    script = tmp_path / "child.py"
    script.write_text(CHILD.replace("{when!r}", repr(FULL_AT)))
    proc = subprocess.run([sys.executable, str(script), str(ballast), "1" if mounted else "0",
                           str(folder / "run.toml"), str(out)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 4, proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and "Segmentation" not in proc.stderr, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if line.startswith("disk full: cannot")]
    # the first write that fails is named first; HDF5's own failure is among them
    assert len(lines) == 1 and "results.h5" in lines[0], proc.stderr
    assert_stopped_cleanly(out, lines[0])
    # run.json says so where it fits: on the full tmpfs its last write may not (it then still
    # says "running", as written at the start; never half a file)
    status = json.loads((out / "run.json").read_text())["status"]
    assert status == "disk full" or (mounted and status == "running")
    ballast.unlink()
    free()
    res = CliRunner().invoke(app, ["resume", str(out), "-q"])
    assert res.exit_code == 0, res.output
    assert_same_outputs(straight, out)


def test_the_space_estimate_matches_the_files_of_a_run(straight):
    """The estimate of io/space.py against the files the straight run wrote: results.h5 and the
    checkpoint within a factor of 2, the ParaView frames within 20 % (their size is known)."""
    from granfrag.io.space import output_space

    scn = gf.load_scenario(straight.parent / "run.toml")
    need = output_space(gf.build_simulation(scn))
    results = (straight / "results.h5").stat().st_size
    assert 0.5 < need["results.h5"] / results < 2.0, (need, results)
    checkpoint = (straight / "checkpoint.h5").stat().st_size
    assert 0.5 < need["checkpoints"] / (3 * checkpoint) < 2.0, (need, checkpoint)
    vtp = sum(p.stat().st_size for p in (straight / "frames").glob("*_0*.vtp"))
    assert 0.8 < need["frames"] / vtp < 1.2, (need, vtp)

"""The output folder: a previous run is never mixed with a new one, nor lost to a run that fails.

A 20 us run of the tiny bed (47 steps) writes into a folder; a second run into it is refused
unless --overwrite, and a run with --overwrite that fails its checks leaves the first run's files
byte for byte; --overwrite with fewer outputs leaves none of the old ones.  A file, a path below a
file, or an unwritable folder given to -o is refused before the bed is built.
"""
from __future__ import annotations

import json
import os

import pytest
from typer.testing import CliRunner

import granfrag.scenario
from granfrag.cli import app
from scenarios import TINY_BED

SHORT = 'title = "short"\n' + TINY_BED + """
[piston]
mass = 0.01
drive = "velocity"
table = [[0.0, 10.0]]
[run]
duration = 2e-5
[output]
interval = 1e-5
outputs = [{outputs}]
"""


def _files(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _run(*args):
    return CliRunner().invoke(app, ["run", *map(str, args), "-q"])


@pytest.fixture
def first(tmp_path):
    (tmp_path / "full.toml").write_text(SHORT.format(outputs='"hdf5", "csv", "vtk"'))
    (tmp_path / "csv.toml").write_text(SHORT.format(outputs='"csv"'))
    (tmp_path / "bad.toml").write_text(SHORT.format(outputs='"csv"').replace("2e-5", "-1"))
    res = _run(tmp_path / "full.toml", "-o", tmp_path / "out")
    assert res.exit_code == 0, res.output
    return tmp_path


def test_previous_run_is_kept(first):
    out = first / "out"
    before = _files(out)
    assert "results.h5" in before and "frames/bed_00000.vtp" in before
    res = _run(first / "csv.toml", "-o", out)
    assert res.exit_code == 2 and "holds a previous run" in res.output and "--overwrite" in res.output
    res = _run(first / "bad.toml", "-o", out, "--overwrite")
    assert res.exit_code == 2 and "run.duration = -1" in res.output
    assert _files(out) == before


def test_overwrite_clears_the_previous_run(first):
    out = first / "out"
    res = _run(first / "csv.toml", "-o", out, "--overwrite")
    assert res.exit_code == 0, res.output
    assert sorted(_files(out)) == ["grains.csv", "layers.csv", "run.json", "timeseries.csv"]
    run = json.loads((out / "run.json").read_text())
    assert run["title"] == "short"
    assert run["bond_pass"] == {"clusters": 4, "clusters_in_lanes": 0}  # 4 grains: no run of 8


def test_foreign_files_are_never_cleared(first):
    out = first / "out"
    (out / "notes.txt").write_text("mine")
    res = _run(first / "csv.toml", "-o", out, "--overwrite")
    assert res.exit_code == 2 and "notes.txt" in res.output
    assert (out / "notes.txt").read_text() == "mine" and (out / "results.h5").is_file()


def test_impossible_folders_refused_before_building(tmp_path, monkeypatch):
    (tmp_path / "csv.toml").write_text(SHORT.format(outputs='"csv"'))

    def no_build(*a, **k):
        raise AssertionError("the bed must not be built")

    monkeypatch.setattr(granfrag.scenario, "build_simulation", no_build)
    (tmp_path / "afile").write_text("x")
    res = _run(tmp_path / "csv.toml", "-o", tmp_path / "afile")
    assert res.exit_code == 2 and "exists and is not a folder" in res.output
    res = _run(tmp_path / "csv.toml", "-o", tmp_path / "afile" / "sub")
    assert res.exit_code == 2 and "is not a folder" in res.output
    if os.path.isdir("/proc/self"):  # no one, root included, creates files in /proc
        res = _run(tmp_path / "csv.toml", "-o", "/proc/granfrag_out")
        assert res.exit_code == 2 and "cannot write there" in res.output
    if os.geteuid() != 0:  # root writes anywhere else
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        try:
            res = _run(tmp_path / "csv.toml", "-o", ro / "out")
            assert res.exit_code == 2 and "cannot write there" in res.output
        finally:
            ro.chmod(0o700)
    assert (tmp_path / "afile").read_text() == "x"

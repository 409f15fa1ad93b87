"""The output folder: a previous run is never mixed with a new one, nor lost to a run that fails.

A 20 us run of the tiny bed (47 steps) writes into a folder; a second run into it is refused
unless --overwrite, and a run with --overwrite that fails its checks leaves the first run's files
byte for byte; --overwrite with fewer outputs leaves none of the old ones.  A file, a path below a
file, or an unwritable folder given to -o is refused before the bed is built.

The unwritable folder is made so for root too (root ignores permission bits): see
:func:`read_only_folder`.
"""
from __future__ import annotations

import contextlib
import errno
import json
import os
import subprocess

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


def _can_create_in(folder) -> bool:
    """Whether this process can create a file in ``folder`` (tried, then removed)."""
    try:
        os.close(os.open(folder / ".probe", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except OSError:
        return False
    os.unlink(folder / ".probe")
    return True


def _chattr(flag, folder) -> None:
    with contextlib.suppress(OSError):  # no chattr here
        subprocess.run(["chattr", flag, str(folder)], capture_output=True, timeout=60)


@contextlib.contextmanager
def read_only_folder(folder):
    """Make ``folder`` a place where no file can be created, for root as well; yields how.

    1. ``chmod 0o500``: the kernel refuses a user (EACCES), not root (CAP_DAC_OVERRIDE);
    2. else ``chattr +i``: an immutable folder, refused by the kernel to root too (EPERM), where
       the file system has the attribute and the process may set it (CAP_LINUX_IMMUTABLE);
    3. else (a container without that capability, tmpfs): every ``os.open`` that would create a
       file in it fails with EROFS, as on a read-only mount, at the call tempfile's probe makes.

    The first two exercise granfrag's check against the kernel itself; all three its handling of
    the refusal.  The folder is made writable again on the way out."""
    folder.chmod(0o500)
    how, tried_chattr = "mode 0o500", False
    try:
        with pytest.MonkeyPatch.context() as mp:
            if _can_create_in(folder):
                tried_chattr = True
                _chattr("+i", folder)
                how = "chattr +i"
            if _can_create_in(folder):
                real_open = os.open

                def read_only_open(path, flags, *args, **kwargs):
                    if flags & os.O_CREAT and os.path.dirname(os.path.abspath(path)) == str(folder):
                        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
                    return real_open(path, flags, *args, **kwargs)

                mp.setattr(os, "open", read_only_open)
                how = "os.open refused (EROFS)"
            assert not _can_create_in(folder), how
            yield how
    finally:
        if tried_chattr:
            _chattr("-i", folder)
        folder.chmod(0o700)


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
    assert sorted(_files(out)) == ["fragment_fits.csv", "fragment_sizes.csv", "grains.csv",
                                   "layers.csv", "run.json", "timeseries.csv"]
    run = json.loads((out / "run.json").read_text())
    assert run["title"] == "short"
    assert run["bond_pass"] == {"clusters": 4, "clusters_in_lanes": 4}  # 4 grains: one item of 4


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
    ro = tmp_path / "ro"
    ro.mkdir()
    with read_only_folder(ro) as how:  # root included
        for target in (ro, ro / "out"):  # the folder itself, and a new folder below it
            res = _run(tmp_path / "csv.toml", "-o", target)
            assert res.exit_code == 2 and "cannot write there" in res.output, (how, res.output)
        assert list(ro.iterdir()) == []
    assert (tmp_path / "afile").read_text() == "x"

"""`granfrag run FILE -o DIR --overwrite` onto a folder holding a good run, when the new run fails
after its scenario has passed validation (issue 32, 4.5).

What --overwrite promises (README, docs/cli.md; io/outdir.py): it "removes that run's files once
the new run has passed its checks and been built".  So:

(a) a bed that preparation refuses (``[bed] max_bond_load`` far below what the bed's weight puts
    on its bonds: BedPreparationError) and (b) a build error (a ``--bed`` file that is no bed; a
    poured packing that cannot settle within ``packing.settle_time``: PackingError) stop the
    command with exit status 2 before the new run is built: the old run's files stay, every byte;
(c) a run that goes unstable (a contact overlaps beyond ``run.max_overlap``: exit status 3) had
    passed its checks and been built, so the old run's files are gone and the folder holds the new
    run's outputs up to the instability, and nothing else (no checkpoint or frame of the old run
    left to mix with them).
"""
from __future__ import annotations

import json
import shutil

import h5py
import pytest
from typer.testing import CliRunner

from granfrag.io.results_read import read_attributes
from granfrag.cli import app
from granfrag.io.csv import read_csv
from scenarios import crushed_tiny_bed, prepared_bed

#: The previous, good run: the tiny bed crushed at 10 m/s, every output, checkpoints every 100 us.
OLD = crushed_tiny_bed(10.0, title="the good run",
                       output="interval = 2e-5\nframe_interval = 5e-5\n"
                              "snapshot_times = [1e-4, 3e-4]\ncheckpoint_interval = 1e-4")
#: (a): one grain settled as a bed, refused because its weight loads a bond beyond 1e-9 of its
#: strength (the bond_load_ratio of a resting grain is some 1e-3).
REFUSED_BED = prepared_bed(count=1, bed="cache = false\nmax_bond_load = 1e-9", title="refused bed")
#: (b): single spheres poured into the cylinder that cannot settle in 1 ms.
UNSETTLED_POUR = OLD.replace('kind = "lattice"', 'kind = "poured"\nsettle_time = 1e-3')
#: (c): the same crush stopped by an overlap of 0.01 r (the piston presses the top grain harder).
UNSTABLE = OLD.replace('title = "the good run"', 'title = "the unstable run"').replace(
    "seed = 5", "seed = 5\nmax_overlap = 0.01")


def _files(folder) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def old_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("old")
    (d / "old.toml").write_text(OLD)
    res = CliRunner().invoke(app, ["run", str(d / "old.toml"), "-o", str(d / "out"), "-q"])
    assert res.exit_code == 0, res.output
    files = _files(d / "out")
    assert {"results.h5", "timeseries.csv", "grains.csv", "layers.csv", "run.json",
            "checkpoint.h5", "bed.pvd", "frames/bed_00006.vtp", "figures/load_piston.png",
            "figures/snapshot_0.3ms.png"} <= set(files)
    return d / "out", files


def _overwrite(tmp_path, old_run, text: str, *extra: str):
    """Copy the good run into tmp_path/out and run ``text`` onto it with --overwrite."""
    folder, _ = old_run
    out = tmp_path / "out"
    shutil.copytree(folder, out)
    (tmp_path / "new.toml").write_text(text)
    res = CliRunner().invoke(app, ["run", str(tmp_path / "new.toml"), "-o", str(out),
                                   "--overwrite", "-q", *extra])
    return out, res


def test_a_refused_bed_keeps_the_old_run(tmp_path, old_run):
    out, res = _overwrite(tmp_path, old_run, REFUSED_BED)
    assert res.exit_code == 2, res.output
    assert "bed.max_bond_load = 1e-09" in res.output
    assert _files(out) == old_run[1]


@pytest.mark.parametrize("case", ["bed file that is no bed", "pour that cannot settle"])
def test_a_build_error_keeps_the_old_run(tmp_path, old_run, case):
    if case == "bed file that is no bed":
        (tmp_path / "junk.h5").write_bytes(b"not an HDF5 file\n")
        text, extra = REFUSED_BED.replace("max_bond_load = 1e-9", ""), ("--bed",
                                                                         str(tmp_path / "junk.h5"))
        message = "cannot be read as HDF5"
    else:
        text, extra, message = UNSETTLED_POUR, (), "packing.settle_time = 0.001"
    out, res = _overwrite(tmp_path, old_run, text, *extra)
    assert res.exit_code == 2, res.output
    assert "cannot build" in res.output and message in res.output
    assert _files(out) == old_run[1]


def test_an_unstable_run_replaces_the_old_run_by_its_outputs_up_to_the_stop(tmp_path, old_run):
    out, res = _overwrite(tmp_path, old_run, UNSTABLE)
    assert res.exit_code == 3, res.output
    assert "exceeds max_overlap = 0.01 r" in res.output
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["title"] == "the unstable run"
    stop = info["stopped_at_s"]
    assert 0.0 < stop < 3e-4
    assert read_attributes(out / "results.h5")["status"] == "failed"
    with h5py.File(out / "results.h5") as f:
        assert json.loads(f.attrs["scenario"])["title"] == "the unstable run"
        times = f["series/time"][()]
    header, rows = read_csv(out / "timeseries.csv")
    assert [float(r[header.index("time_s")]) for r in rows] == pytest.approx(times, rel=1e-8)
    assert times[-1] <= stop < 3e-4  # the samples up to the instability, none of the old run's
    # nothing of the old run is left: no checkpoint (the new run wrote none), only the new run's
    # frames and figures
    assert info["checkpoint"] is None and not (out / "checkpoint.h5").exists()
    frames = {p.name for p in (out / "frames").iterdir()}
    k = info["frames"]
    assert 1 <= k < 7
    assert frames == ({f"bed_{j:05d}.vtp" for j in range(k)}
                      | {f"piston_{j:05d}.vtp" for j in range(k)} | {"cylinder.vtp"})
    assert {f"figures/{p.name}" for p in (out / "figures").iterdir()} == set(info["figures"])
    assert "figures/snapshot_0.3ms.png" not in info["figures"]  # never reached
    assert not list(out.rglob("*.tmp"))
    old = old_run[1]
    new = _files(out)
    assert all(new[name] != old[name] for name in ("timeseries.csv", "grains.csv", "run.json"))

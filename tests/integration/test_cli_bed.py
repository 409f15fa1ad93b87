"""`granfrag prepare` writes a bed file, `granfrag run --bed` starts from it (its statistics in
run.json), and a bed file made for another scenario is refused with exit status 2, naming the key."""
import json
import sys
from pathlib import Path

from typer.testing import CliRunner

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "physics"))
from test_bed_preparation import REDUCED  # noqa: E402

from granfrag.cli import app  # noqa: E402

RUN = REDUCED.replace("duration = 1e-4", "duration = 2e-5") + "[output]\noutputs = [\"csv\"]\n"


def test_prepare_then_run_from_the_bed(tmp_path):
    scenario = tmp_path / "bed.toml"
    scenario.write_text(RUN)
    bed = tmp_path / "bed.h5"
    res = CliRunner().invoke(app, ["prepare", str(scenario), "-o", str(bed), "-q"])
    assert res.exit_code == 0, res.output
    assert bed.exists() and "mean coordination" in res.output
    res = CliRunner().invoke(app, ["run", str(scenario), "--bed", str(bed), "-o",
                                   str(tmp_path / "out"), "-q"])
    assert res.exit_code == 0, res.output
    assert "bed reused from" in res.output
    stats = json.loads((tmp_path / "out" / "run.json").read_text())["bed"]
    assert stats["loose_grains"] == 0 and stats["broken_bonds"] == 0
    other = tmp_path / "other.toml"
    other.write_text(RUN.replace("density = 2500", "density = 2600"))
    res = CliRunner().invoke(app, ["run", str(other), "--bed", str(bed), "-o",
                                   str(tmp_path / "out2"), "-q"])
    assert res.exit_code == 2
    assert "material.density" in res.output
    assert not (tmp_path / "out2" / "run.json").exists()


def test_a_bed_file_that_does_not_fit_or_is_damaged(tmp_path, monkeypatch):
    """`granfrag prepare -o BEDFILE` on a full disk: exit 4, one plain line naming the bed file
    and the space, no file and no temporary file left (issue 29).  A bed file with a byte of its
    positions changed: `granfrag run --bed` refuses it with exit 2, naming it, "damaged"."""
    import os

    import h5py

    import granfrag.diskspace as diskspace

    scenario = tmp_path / "bed.toml"
    scenario.write_text(RUN)  # [bed] cache = false
    full = tmp_path / "full"
    full.mkdir()
    real = diskspace.free_bytes
    monkeypatch.setattr(diskspace, "free_bytes",
                        lambda p: 5000 if str(full) in os.path.abspath(p) else real(p))
    res = CliRunner().invoke(app, ["prepare", str(scenario), "-o", str(full / "bed.h5"), "-q"])
    assert res.exit_code == 4, res.output
    assert "Traceback" not in res.output
    line = [x for x in res.output.splitlines() if "disk full" in x]
    assert len(line) == 1 and str(full / "bed.h5") in line[0] and "5 kB free there" in line[0]
    assert list(full.iterdir()) == []
    monkeypatch.undo()
    bed = tmp_path / "bed.h5"
    res = CliRunner().invoke(app, ["prepare", str(scenario), "-o", str(bed), "-q"])
    assert res.exit_code == 0, res.output
    with h5py.File(bed, "r") as f:
        at = f["x"].id.get_chunk_info(0).byte_offset
    raw = bytearray(bed.read_bytes())
    raw[at + 5] ^= 0x01
    bed.write_bytes(bytes(raw))
    res = CliRunner().invoke(app, ["run", str(scenario), "--bed", str(bed), "-o",
                                   str(tmp_path / "out"), "-q"])
    assert res.exit_code == 2, res.output
    assert "Traceback" not in res.output and f"bed file {bed}: damaged" in res.output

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

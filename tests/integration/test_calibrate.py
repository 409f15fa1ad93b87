"""``granfrag calibrate``: a known answer recovered, the calibrated scenario written with its
targets and results, and targets that cannot be met refused before any work.

Known answer: the quick example's solid on 13-element grains (R/r = 3), rate-independent, with
E_el = 5 GPa, shear ratio 0.3 and strengths 10 / 30 / 15 N.  Its grain crushing strength (8
samples at 0.02 m/s) and its specimen's E and nu (6 elements across) are the targets; the
calibration starts from E_el = 2 GPa, shear ratio 0.1 and twice the strengths, and must find the
known parameters within 5 % (it finds them within 0.5 %: measured 2026-12-24).
"""
from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from granfrag.cli import app
from granfrag.io.toml import dumps
from granfrag.lab.calibrate import _Evaluator
from granfrag.lab.targets import Targets
from granfrag.scenario import parse_scenario

ROOT = Path(__file__).resolve().parents[2]
TRUE = {"young_modulus": 5.0e9, "shear_ratio": 0.3, "tensile_strength": 10.0,
        "compressive_strength": 30.0, "cohesion": 15.0}


def _raw(**bond) -> dict:
    raw = tomllib.loads((ROOT / "examples" / "quick.toml").read_text())
    raw["grains"]["radius"] = 3 * raw["grains"]["element_radius"]
    raw["bond"].update(rate_dependent=False, stiffness="ratio", shear_ratio=0.3, **bond)
    return raw


@pytest.fixture(scope="module")
def known(tmp_path_factory):
    d = tmp_path_factory.mktemp("calibrate")
    raw = _raw()
    probe = Targets(crush={"strength": 1.0, "samples": 8, "speed": 0.02},
                    compression={"young_modulus": 1.0, "across": 6, "speed": 0.02})
    ev = _Evaluator(raw, probe, [])
    e, nu = ev.elastic()
    strength = float(np.mean(ev.samples("crush")))
    (d / "targets.toml").write_text(
        f"[crush]\nstrength = {strength!r}\nsamples = 8\nspeed = 0.02\n"
        f"[compression]\nyoung_modulus = {e!r}\npoisson_ratio = {nu!r}\nacross = 6\n"
        "speed = 0.02\n")
    start = copy.deepcopy(raw)
    start["material"]["young_modulus"] = 2.0e9
    start["bond"].update(shear_ratio=0.1, tensile_strength=20.0, compressive_strength=60.0,
                         cohesion=30.0)
    (d / "start.toml").write_text(dumps(start))
    res = CliRunner().invoke(app, ["calibrate", str(d / "start.toml"), str(d / "targets.toml"),
                                   "-o", str(d / "calibrated.toml")])
    return d, res


def test_a_known_parameter_set_is_recovered(known):
    d, res = known
    assert res.exit_code == 0, res.output
    cal = tomllib.loads((d / "calibrated.toml").read_text())
    assert cal["material"]["young_modulus"] == pytest.approx(TRUE["young_modulus"], rel=0.05)
    assert cal["bond"]["stiffness"] == "ratio"
    for key in ("shear_ratio", "tensile_strength", "compressive_strength", "cohesion"):
        assert cal["bond"][key] == pytest.approx(TRUE[key], rel=0.05), key
    parse_scenario(cal)  # the calibrated file is a valid scenario


def test_the_calibrated_file_says_what_was_asked_and_reached(known):
    d, _ = known
    text = (d / "calibrated.toml").read_text()
    head = [line for line in text.splitlines() if line.startswith("#")]
    assert "all targets met" in head[1] and "evaluations" in head[1]
    assert any(line.startswith("#   crush.strength: asked") and "samples" in line for line in head)
    md = (d / "calibration.md").read_text()
    assert "| crush.strength |" in md and "| compression.poisson_ratio |" in md
    assert "| bond.shear_ratio |" in md


@pytest.mark.parametrize("targets, words", [
    ("[compression]\npoisson_ratio = 0.3\n", "cannot exceed nu = 1/4"),
    ("[compression]\nstrength = 1e6\n[tension]\nstrength = 2e6\n", "weaker in compression"),
    ("[crush]\nstrenght = 1e6\n", "crush.strenght"),
    ("[crush]\nstrength = -1.0\n", "crush.strength = -1.0"),
    ("[crush]\nstrength = 1e6\ntime_step = 0\n", "crush.time_step = 0"),
])
def test_targets_that_cannot_be_met_are_refused(tmp_path, targets, words):
    (tmp_path / "s.toml").write_text(dumps(_raw()))
    (tmp_path / "t.toml").write_text(targets)
    res = CliRunner().invoke(app, ["calibrate", str(tmp_path / "s.toml"), str(tmp_path / "t.toml"),
                                   "-o", str(tmp_path / "c.toml")])
    assert res.exit_code == 2 and words in res.output, res.output
    assert not (tmp_path / "c.toml").exists()


def test_a_target_weibull_modulus_sets_the_disorder(tmp_path):
    """Known answer for the disorder: the 13-element grains with bond disorder m_b = 2 have a
    Weibull modulus m over 16 samples; calibrating a copy without disorder to that m (and to its
    mean strength) finds a disorder that gives m within the fit's interval and the strength within
    5 %, starting from twice the strengths."""
    from granfrag.lab.calibrate import calibrate
    from granfrag.lab.statistics import fit_weibull

    raw = _raw(disorder="bond", disorder_modulus=2.0)
    probe = Targets(crush={"strength": 1.0, "samples": 16, "speed": 0.02})
    values = _Evaluator(raw, probe, []).samples("crush")
    m = fit_weibull(values).modulus
    start = _raw(tensile_strength=20.0, compressive_strength=60.0, cohesion=30.0)
    targets = Targets(crush={"strength": float(values.mean()), "weibull_modulus": m,
                             "samples": 16, "speed": 0.02})
    cal = calibrate(parse_scenario(start, check_geometry=False), targets)
    got = cal.achieved
    assert cal.raw["bond"]["disorder"] == "bond"
    lo, hi = got["crush.weibull_modulus"]["interval"]
    assert lo <= m <= hi and got["crush.weibull_modulus"]["met"]
    assert got["crush.strength"]["achieved"] == pytest.approx(values.mean(), rel=0.05)


def test_an_evaluation_on_dask_gives_the_samples_of_this_process():
    """The strength samples of a calibration run on two local Dask workers (one cluster for every
    evaluation) and give each sample the same number, to the bit, as in this process."""
    from granfrag.lab.run import SampleRunner

    raw = _raw(disorder="bond", disorder_modulus=2.0)
    probe = Targets(crush={"strength": 1.0, "samples": 6, "speed": 0.02})
    here = _Evaluator(raw, probe, []).samples("crush")
    with SampleRunner(workers=2) as runner:
        ev = _Evaluator(raw, probe, [], runner)
        there = ev.samples("crush")
        client = runner._client
        again = ev.samples("crush", _raw(disorder="bond", disorder_modulus=4.0))
        assert runner._client is client  # the same cluster for the next evaluation
        assert len(client.nthreads()) == 2
    assert runner._client is None  # closed with the runner
    assert np.array_equal(here, there) and len(set(here)) == 6
    assert not np.array_equal(again, there)  # another disorder, other strengths

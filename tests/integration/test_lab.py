"""``granfrag lab``: the three tests run from the command line, write their files, and the files
agree with each other and with the definitions of docs/physics.md section 9.

The grains are the quick example's solid at R/r = 3 (13 hcp elements: the test's cost, not its
physics), rate-independent so that two speeds give the same crush (quasi-static: the strength at
0.02 and 0.04 m/s agrees within 2.4 % here, against the 5 % the report allows), and a rate-dependent
copy whose faster crush is stronger, which the report must call too fast.
"""
from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from granfrag.cli import app
from granfrag.io.csv import read_csv
from granfrag.lab.statistics import fit_weibull

ROOT = Path(__file__).resolve().parents[2]


def _scenario(tmp_path, name: str, **bond) -> Path:
    text = (ROOT / "examples" / "quick.toml").read_text()
    raw = tomllib.loads(text)
    path = tmp_path / f"{name}.toml"
    bond["radius"] = repr(3 * raw["grains"]["element_radius"])
    for key, value in bond.items():
        old = next(line for line in text.splitlines() if line.startswith(f"{key} ="))
        text = text.replace(old, f"{key} = {value}", 1)
    path.write_text(text)
    return path


def _run(*args):
    res = CliRunner().invoke(app, ["lab", *map(str, args)])
    return res


def _columns(path):
    header, rows = read_csv(path)
    return {h: np.array([float(r[k]) for r in rows]) for k, h in enumerate(header)}


@pytest.fixture(scope="module")
def crush(tmp_path_factory):
    d = tmp_path_factory.mktemp("lab")
    scn = _scenario(d, "plain", rate_dependent="false")
    res = _run(scn, "crush", "--samples", 8, "--speed", 0.02, "--speed", 0.04, "--workers", 0,
               "-o", d / "crush", "-q")
    assert res.exit_code == 0, res.output
    return d / "crush", res.output


def test_crush_files_agree(crush):
    out, _ = crush
    info = json.loads((out / "lab.json").read_text())
    col = _columns(out / "lab.csv")
    assert len(col["sample"]) == 16 and sorted(set(col["speed_m_s"])) == [0.02, 0.04]
    d = 2 * 3 * 0.8e-3  # the grain's diameter [m]
    assert np.allclose(col["strength_Pa"], 0.9 * col["crushing_force_N"] / d ** 2, rtol=1e-8)
    # failure is the load drop once the grain has broken apart: a fifth of its bonds or more
    assert np.all(col["failed"] == 1) and np.all(col["elements"] == 13)
    assert np.all(col["broken_bonds"] >= 0.2 * col["bonds"]) and np.all(col["travel_at_failure_m"] > 0)
    slow = col["speed_m_s"] == 0.02
    stats = info["by_speed"]["0.02"]
    assert stats["strength_Pa"]["mean"] == pytest.approx(col["strength_Pa"][slow].mean(), rel=1e-8)
    fit = fit_weibull(col["strength_Pa"][slow])
    assert stats["weibull"]["modulus"] == pytest.approx(fit.modulus, rel=1e-6)
    for name in ("lab.md", "curves.csv", "figures/force_travel.png", "figures/weibull.png"):
        assert (out / name).stat().st_size > 0, name


def test_crush_fragments_and_new_surface(crush):
    """Each crushed grain's fragments hold its 13 elements; its S / S0 counts two facets a broken
    bond: 13 hcp elements (a centre and its 12 neighbours) have 36 bonds and
    12 x 13 - 2 x 36 = 84 outer facets, so S / S0 = 1 + 2 (broken) / 84 (issue 33).  The pooled
    pieces are fitted per speed (lab.json, lab.md) and drawn."""
    out, _ = crush
    col = _columns(out / "lab.csv")
    assert np.all(col["bonds"] == 36)
    np.testing.assert_allclose(col["surface_ratio"], 1.0 + col["broken_bonds"] / 42.0, rtol=1e-8)
    sizes = _columns(out / "fragment_sizes.csv")
    for sample, speed, frags in zip(col["sample"], col["speed_m_s"], col["fragments"]):
        mine = (sizes["sample"] == sample) & (sizes["speed_m_s"] == speed)
        assert np.sum(sizes["elements"][mine] * sizes["fragments"][mine]) == 13
        assert np.sum(sizes["fragments"][mine]) == frags
    info = json.loads((out / "lab.json").read_text())
    assert set(info["fragment_fits"]) == {"0.02", "0.04"}
    fit = info["fragment_fits"]["0.02"]
    pieces = sizes["fragments"][(sizes["speed_m_s"] == 0.02) & (sizes["elements"] <= 12)].sum()
    assert fit is None or fit["n"] == pieces
    assert "Fragment sizes at 0.02 m/s" in (out / "lab.md").read_text()
    assert (out / "figures" / "fragment_distribution.png").stat().st_size > 0


def test_two_slow_speeds_agree(crush):
    out, output = crush
    q = json.loads((out / "lab.json").read_text())["quasi_static"]
    assert q["agree"] is True and q["spread"] < 0.05  # measured 2.4 %
    assert "Quasi-static" in (out / "lab.md").read_text() and "too fast" not in output


def test_a_rate_dependent_crush_at_speed_is_called_too_fast(tmp_path):
    scn = _scenario(tmp_path, "rate", rate_dependent="true")
    res = _run(scn, "crush", "--samples", 4, "--speed", 0.05, "--speed", 5.0, "--workers", 0,
               "-o", tmp_path / "fast", "-q")
    assert res.exit_code == 0, res.output
    info = json.loads((tmp_path / "fast" / "lab.json").read_text())
    slow, fast = (info["by_speed"][v]["strength_Pa"]["mean"] for v in ("0.05", "5"))
    assert fast > 1.05 * slow and info["quasi_static"]["agree"] is False
    assert "too fast" in res.output and "**Too fast**" in (tmp_path / "fast" / "lab.md").read_text()


@pytest.mark.parametrize("test, key", [("compression", "ucs_Pa"), ("tension", "tensile_strength_Pa")])
def test_specimen_tests_report_their_strength(tmp_path, test, key):
    scn = _scenario(tmp_path, "plain", rate_dependent="false")
    res = _run(scn, test, "--samples", 1, "--speed", 0.05, "--across", 6, "--workers", 0,
               "-o", tmp_path / test, "-q")
    assert res.exit_code == 0, res.output
    col = _columns(tmp_path / test / "lab.csv")
    assert col["failed"][0] == 1 and col[key][0] > 0 and col["broken_bonds"][0] > 0
    if test == "compression":  # E and nu at half the peak; nu within the lattice's bound
        assert 0 < col["poisson_ratio"][0] < 1 / 3 and col["young_modulus_Pa"][0] > 1e9
        figure = "figures/stress_strain.png"
    else:  # sigma_t = 2 F / (pi D t)
        expect = 2 * col["failure_force_N"] / (math.pi * col["diameter_m"] * col["thickness_m"])
        assert col[key][0] == pytest.approx(expect[0], rel=1e-8)
        figure = "figures/force_travel.png"
    assert (tmp_path / test / figure).stat().st_size > 0


def test_bad_options_are_refused_before_any_work(tmp_path):
    scn = _scenario(tmp_path, "plain")
    for args, words in ((["shear"], "must be one of crush"), (["crush", "--samples", "0"], "samples"),
                        (["crush", "--speed", "-1"], "speeds"),
                        (["crush", "--speed", "0.05", "--speed", "0.05"], "each speed once"),
                        (["crush", "--time-step", "0"], "time_step = 0.0: must be in (0, 1]"),
                        (["crush", "--time-step", "2"], "fraction of the largest stable")):
        res = _run(scn, *args, "-o", tmp_path / "x", "--workers", 0)
        assert res.exit_code == 2 and words in res.output, res.output
        assert not (tmp_path / "x").exists()


def _plain_crush(tmp_path, name: str, *options) -> dict:
    """lab.csv's columns of a crush of the rate-independent grains with ``options``, into
    ``tmp_path / name``."""
    scn = _scenario(tmp_path, "plain", rate_dependent="false")
    res = _run(scn, "crush", *options, "-o", tmp_path / name, "-q")
    assert res.exit_code == 0, res.output
    return _columns(tmp_path / name / "lab.csv")


def test_a_smaller_time_step_is_used_and_reported(tmp_path, crush):
    """``--time-step 0.5`` loads the same samples at half the step of the default run: each row's
    dt is half, lab.json and lab.md say so, and the samples take more steps."""
    out, _ = crush
    full = _columns(out / "lab.csv")
    half = _plain_crush(tmp_path, "half", "--samples", 2, "--speed", 0.02, "--time-step", 0.5,
                        "--workers", 0)
    assert np.allclose(half["dt_s"], 0.5 * full["dt_s"][:2], rtol=1e-12)
    assert np.all(half["steps"] > full["steps"][:2])
    assert json.loads((tmp_path / "half" / "lab.json").read_text())["settings"]["time_step"] == 0.5
    assert "at 0.5 of the largest stable time step" in (tmp_path / "half" / "lab.md").read_text()
    assert "at the largest stable time step" in (out / "lab.md").read_text()


def test_samples_on_dask_equal_samples_in_process(tmp_path, crush):
    """Two local Dask workers (the studies' cluster) give every sample the same numbers, to the
    CSV's last digit, as the same samples run one after another in this process."""
    out, _ = crush
    here = _columns(out / "lab.csv")
    there = _plain_crush(tmp_path, "dask", "--samples", 8, "--speed", 0.02, "--speed", 0.04,
                         "--workers", 2)
    for key in ("sample", "speed_m_s", "crushing_force_N", "strength_Pa", "broken_bonds"):
        assert np.array_equal(here[key], there[key]), key

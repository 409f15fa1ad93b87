"""What a comminution or ballistics user reads off a run (issue 33): the surface S / S0, the
specific energy, the fragment size distribution and its fits, in timeseries.csv, grains.csv,
fragment_sizes.csv, fragment_fits.csv, results.h5 and the figure.

The bed: eight weak grains of 57 elements (R = 2 mm, r = 0.4 mm, hcp) under a force-driven piston
(tests/physics/test_energy_columns.py's bed), 0.9 ms: about two thirds of the 1,824 bonds break.
Exact expectations, from the geometry alone:

* grain mass M = rho 4/3 pi R^3 (the grain-mass-conserving element mass), bed mass 8 M;
* hcp facet a = sqrt(2) r^2, each grain's S0 = a (12 x 57 - 2 x 228) = 228 a, so
  S / S0 = 1 + 2 a (broken bonds) / (8 x 228 a) = 1 + broken_bonds / 912 at every row;
* a grain's S / S0 = 1 + (its broken bonds) / 114.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from granfrag.cli import app
from granfrag.io import results_read
from outputs import csv_columns
from scenarios import breaking_bed

BED = breaking_bed("breakage outputs", outputs='["csv", "hdf5", "figures"]',
                  frame_interval="3e-4")
GRAIN_MASS = 2500.0 * 4.0 / 3.0 * math.pi * 2e-3 ** 3  # [kg]


@pytest.fixture(scope="module")
def out(tmp_path_factory):
    d = tmp_path_factory.mktemp("breakage")
    (d / "bed.toml").write_text(BED)
    res = CliRunner().invoke(app, ["run", str(d / "bed.toml"), "-o", str(d / "out"), "-q"])
    assert res.exit_code == 0, res.output
    return d / "out"


def test_surface_ratio_counts_the_facets_of_broken_bonds(out):
    c = csv_columns(out / "timeseries.csv")
    broken, ratio = c["broken_bonds"], c["surface_ratio"]
    assert broken[-1] > 900  # a breaking bed
    assert ratio[0] == 1.0 and c["new_surface_m2"][0] == 0.0
    assert np.all(np.diff(ratio) >= 0.0)
    np.testing.assert_allclose(ratio, 1.0 + broken / 912.0, rtol=1e-8, atol=0)
    a = math.sqrt(2.0) * 0.4e-3 ** 2
    np.testing.assert_allclose(c["new_surface_m2"], 2 * a * broken, rtol=1e-8, atol=1e-20)
    g = np.genfromtxt(out / "grains.csv", delimiter=",", names=True, dtype=None,
                      encoding="utf-8")
    layers = g["layer"]
    for third in ("bottom", "middle", "top"):  # NaN for a third without grains
        s = c[f"surface_ratio_{third}"]
        assert (np.isnan(s).all() and third not in layers) or (
            s[0] == 1.0 and np.all(np.diff(s) >= 0.0))
    assert len(set(layers)) >= 2
    broken_per_grain = g["bonds"] * (1.0 - g["intact_fraction"])
    np.testing.assert_allclose(g["surface_ratio"], 1.0 + broken_per_grain / 114.0, rtol=1e-8)


def test_specific_energy_is_work_over_bed_mass(out):
    c = csv_columns(out / "timeseries.csv")
    np.testing.assert_allclose(c["specific_energy_J_kg"], c["work_J"] / (8 * GRAIN_MASS),
                               rtol=2e-8)
    # 1 kWh/t = 3.6e6 J / 1000 kg = 3600 J/kg
    np.testing.assert_allclose(c["specific_energy_kwh_kWh_t"], c["specific_energy_J_kg"] / 3600.0,
                               rtol=2e-8)


def test_fragment_masses_sum_to_the_bed_mass_at_every_sample(out):
    rows = np.genfromtxt(out / "fragment_sizes.csv", delimiter=",", names=True, dtype=None,
                         encoding="utf-8")
    times = np.unique(rows["time_s"])
    assert len(times) == 91
    for t in times:
        for scope in ("bed", "bottom", "middle", "top"):
            sel = (rows["time_s"] == t) & (rows["scope"] == scope)
            if scope == "bed":
                assert rows["mass_kg"][sel].sum() == pytest.approx(8 * GRAIN_MASS, rel=1e-12)
                assert np.sum(rows["elements"][sel] * rows["fragments"][sel]) == 8 * 57
        thirds = (rows["time_s"] == t) & np.isin(rows["scope"], ["bottom", "middle", "top"])
        assert rows["mass_kg"][thirds].sum() == pytest.approx(8 * GRAIN_MASS, rel=1e-12)
        # the debris: every fragment but the largest of each of the 8 grains
        bed = (rows["time_s"] == t) & (rows["scope"] == "bed")
        chips = (rows["time_s"] == t) & (rows["scope"] == "debris")
        assert rows["fragments"][chips].sum() == rows["fragments"][bed].sum() - 8
    first = rows[rows["time_s"] == times[0]]
    assert set(first["elements"]) == {57}  # the bed starts as whole grains


def test_fits_in_csv_h5_and_figure(out):
    fits = np.genfromtxt(out / "fragment_fits.csv", delimiter=",", names=True, dtype=None,
                         encoding="utf-8")
    bed = fits[fits["scope"] == "bed"][0]
    assert bed["k_max"] == 56 and 1 <= bed["k_min"] <= 56
    assert bed["alpha_low"] < bed["alpha"] < bed["alpha_high"]
    assert bed["preferred"] in ("power_law", "lognormal", "undecided")
    if bed["preferred"] == "undecided":  # no log-normal fitted: its reason, NaN numbers
        assert "log-normal" in bed["lognormal_note"] or "sizes" in bed["lognormal_note"]
        assert np.isnan(bed["p_value"]) and np.isnan(bed["lognormal_mu"])
    else:
        assert 0.0 <= bed["p_value"] <= 1.0 and bed["lognormal_note"] in ("", "False")
    sizes = results_read.read_fragment_sizes(out / "results.h5")
    counts = sizes["count_bed"]
    assert counts.shape == (91, 57)
    assert np.array_equal(sizes["elements"], np.arange(1, 58))
    assert np.all(counts @ sizes["elements"] == 8 * 57)
    assert np.all(sizes["count_debris"].sum(axis=1) == counts.sum(axis=1) - 8)
    np.testing.assert_allclose(sizes["mass_bed"].sum(axis=1), 8 * GRAIN_MASS, rtol=1e-12)
    for scope in ("bottom", "middle", "top"):  # the thirds add up to the bed
        assert counts.shape == sizes[f"count_{scope}"].shape
    assert np.array_equal(sum(sizes[f"count_{s}"] for s in ("bottom", "middle", "top")), counts)
    h5_fits = {row["scope"]: row for row in results_read.read_fragment_fits(out / "results.h5")}
    assert list(h5_fits) == ["bed", "bottom", "middle", "top", "debris"]
    assert h5_fits["bed"]["alpha"] == pytest.approx(bed["alpha"], rel=1e-8)
    assert h5_fits["bed"]["preferred"] == bed["preferred"]
    assert h5_fits["bed"]["lognormal_note"] == (bed["lognormal_note"] or "")
    assert h5_fits["bed"]["n"] == counts[-1, :56].sum()
    assert results_read.read_series(out / "results.h5")["surface_ratio"].shape == (91,)
    assert (out / "figures" / "fragment_distribution.png").stat().st_size > 10_000
    info = json.loads((out / "run.json").read_text())
    assert "figures/fragment_distribution.png" in info["figures"]
    assert info["fragment_fit"]["alpha"] == pytest.approx(bed["alpha"], rel=1e-8)

"""`make demo`'s scenario, examples/quick.toml, run as the demo runs it: a bed prepared in contact
(docs/physics.md section 7, "a prepared bed is a bed") and crushed within Hertz theory.

The bed is the demo's own (30 grains of 57 elements, already small: about 17 s to prepare and 10 s
to crush on 2 cores), prepared here without the user cache so that the test measures it afresh.
Results are the same bits at any thread count, so this is the bed and the run ``make demo`` shows.
"""
from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest
from beds import assert_every_grain_touches
from outputs import csv_columns

import granfrag as gf
from granfrag.io.csv import read_csv
from granfrag.scenario import parse_scenario
from granfrag.scenario.bed import prepare_bed

QUICK = Path(__file__).resolve().parents[2] / "examples" / "quick.toml"

#: Hertz theory holds for overlaps small against the radius; docs/physics.md section 4 and
#: ``granfrag validate`` take 0.3 r as its limit.
HERTZ_LIMIT = 0.3


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    data = tomllib.loads(QUICK.read_text())
    data["bed"]["cache"] = False
    scn = parse_scenario(data, QUICK)
    bed = prepare_bed(scn)
    out = tmp_path_factory.mktemp("demo")
    setup = gf.build_simulation(scn, bed=bed)
    result = gf.run_with_outputs(setup, out / "demo_output")
    return scn, bed, setup, result, out / "demo_output"


def test_demo_prepares_its_bed():
    """The demo starts from a prepared bed, not from clusters floating in their packed spheres."""
    scn = gf.load_scenario(QUICK)
    assert scn.bed.prepare is True


def test_every_grain_of_the_demo_bed_touches_a_neighbour_or_a_wall(demo):
    """At t = 0 every one of the 30 grains has an element touching another grain's element or a
    wall, and the plate rests on the highest element (overlap between 0 and 0.05 r)."""
    scn, bed, _, _, _ = demo
    assert_every_grain_touches(scn, bed)
    assert 0.0 < bed.statistics["piston_on_highest"] < 0.05 * scn.grains.element_radius


def test_demo_crushes_the_bed_within_hertz_theory(demo):
    """Every sample of the run keeps the largest contact overlap below 0.3 r; the load breaks far
    more than a few bonds (over 5 % of the 6,840) and fragments grains in at least two of the
    three thirds of the bed (layers.csv, by the grains' initial height)."""
    scn, _, setup, result, out = demo
    assert result.status == "finished"
    series = csv_columns(out / "timeseries.csv")
    assert series["time_s"][-1] == pytest.approx(scn.run.duration, abs=setup.simulation.dt)
    assert np.max(series["max_overlap_r"]) < HERTZ_LIMIT
    bonds = setup.simulation.bonds.count
    assert bonds == 30 * 228  # 228 bonds in a 57-element hcp cluster (R/r = 5)
    assert series["broken_bonds"][-1] > 0.05 * bonds
    header, rows = read_csv(out / "layers.csv")
    end = max(float(row[header.index("time_s")]) for row in rows)
    fragmented = {row[header.index("layer")]: int(row[header.index("fragmented_grains")])
                  for row in rows if float(row[header.index("time_s")]) == end}
    assert set(fragmented) == {"bottom", "middle", "top"}
    assert sum(n > 0 for n in fragmented.values()) >= 2, fragmented

"""Study files, run expansion, the table and the statistics of `granfrag sweep` (no cluster)."""
from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from granfrag.io import toml
from granfrag.studies import SIZE_RATIO, StudyError, expand, load_study
from granfrag.studies.cluster import plan_local
from granfrag.studies.schema import expand_range
from granfrag.studies.stats import compare_levels, holm, summarise
from granfrag.studies.table import StudyTable, columns_for, read_table
from scenarios import TINY_BED

BASE = TINY_BED + """
[piston]
mass = 0.01
drive = "velocity"
table = [[0.0, 10.0]]
[run]
duration = 1e-4
seed = 9
"""


def write_study(tmp_path, text):
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "study.toml").write_text('scenario = "base.toml"\n' + text)
    return tmp_path / "study.toml"


def test_ranges():
    p = []
    assert expand_range("a", {"start": 0.01, "stop": 0.03, "num": 3}, p) == pytest.approx([0.01, 0.02, 0.03])
    assert expand_range("a", {"start": 1, "stop": 7, "step": 3}, p) == [1, 4, 7]
    assert expand_range("a", {"start": 0.0, "stop": 0.25, "step": 0.1}, p) == pytest.approx([0.0, 0.1, 0.2])
    v = expand_range("a", {"start": 1e-3, "stop": 1e-1, "num": 3, "log": True}, p)
    assert v[0] == 1e-3 and v[2] == 1e-1 and v[1] == pytest.approx(1e-2, rel=1e-12)
    assert p == []
    expand_range("a", {"start": 1, "stop": 2, "num": 2, "step": 1}, p)
    expand_range("a", {"start": 0, "stop": 1, "num": 3, "log": True}, p)
    expand_range("a", {"start": 0, "stop": 1, "step": -1}, p)
    assert [k for k, _, _ in p] == ["a", "a", "a.step"]


def test_expansion_product_names_and_overrides(tmp_path):
    """2 R/r x 2 bases x 3 seeds = 12 runs, first axis outermost, seeds innermost; R/r sets
    r = R / (R/r); the seed sets run.seed and packing.seed; [set] reaches every run."""
    study = load_study(write_study(tmp_path, """
seeds = 3
first_seed = 4
[set]
run.duration = 2e-4
[axes]
"grains.R_over_r" = [3, 2.5]
bond.cohesion = [18.0, 9.0]
"""))
    runs = expand(study)
    assert study.run_count == len(runs) == 12
    assert [r.seed for r in runs[:4]] == [4, 5, 6, 4]
    assert [r.point for r in runs[:4:3]] == [{SIZE_RATIO: 3, "bond.cohesion": 18.0},
                                              {SIZE_RATIO: 3, "bond.cohesion": 9.0}]
    r = runs[7]
    assert r.name == "R_over_r=2.5__cohesion=18.0__seed=5"
    s = r.scenario
    assert s["grains"]["element_radius"] == 3e-3 / 2.5 and s["grains"]["radius"] == 3e-3
    assert s["run"]["seed"] == s["packing"]["seed"] == 5
    assert s["run"]["duration"] == 2e-4 and s["bond"]["cohesion"] == 18.0
    assert s["material"] == study.base["material"]
    assert len({x.name for x in runs}) == 12
    assert study.base["run"]["seed"] == 9  # the base is not modified


def test_study_errors_name_key_value_rule(tmp_path):
    with pytest.raises(StudyError) as e:
        load_study(write_study(tmp_path, """
seeds = 0
colour = "red"
compare = ["packing.kind"]
[set]
"run.seed" = 3
[axes]
"grains.R_over_r" = [3, 0.5]
"bond.cohesion" = []
"""))
    text = str(e.value)
    for piece in ("seeds = 0: must be a count", "colour = 'red': unknown key",
                  "run.seed = 3: is a seed key", "axes.grains.R_over_r = [0.5]: R/r values must be",
                  "axes.bond.cohesion = []: must be a non-empty list",
                  "compare = 'packing.kind': is not an axis"):
        assert piece in text, (piece, text)
    assert len(e.value.problems) == 6


def test_toml_round_trip(tmp_path):
    data = tomllib.loads(BASE)
    data["title"] = 'a "quoted" title'
    data["run"]["gravity"] = [0.0, 0.0, -9.81]
    data["grains"]["element_radius"] = 3e-3 / 2.5
    toml.write(tmp_path / "x.toml", data)
    assert tomllib.loads((tmp_path / "x.toml").read_text()) == data


def test_table_rewrites_whole_and_refuses_another_study(tmp_path):
    cols = columns_for(["packing.kind"])
    t = StudyTable(tmp_path / "study.csv", cols)
    t.put({"run": "b", "index": 1, "packing.kind": "random", "seed": 2, "status": "finished",
           "broken_fraction": 1 / 3, "t10": None})
    t.put({"run": "a", "index": 0, "packing.kind": "lattice", "seed": 1, "status": "failed",
           "message": "line one\nline two"})
    header, rows = read_table(tmp_path / "study.csv")
    assert header == cols and [r["run"] for r in rows] == ["a", "b"]
    assert rows[1]["broken_fraction"] == 1 / 3 and rows[1]["t10"] is None  # same double back
    assert rows[0]["message"] == "line one\nline two"
    again = StudyTable(tmp_path / "study.csv", cols)
    again.put({"run": "c", "index": 2, "packing.kind": "poured", "seed": 1, "status": "lost"})
    assert again.done() == {"a", "b"} and again.done(retry_failed=True) == {"b"}
    assert not (tmp_path / "study.csv.tmp").exists()
    with pytest.raises(ValueError, match="another study"):
        StudyTable(tmp_path / "study.csv", columns_for(["piston.mass"]))


def test_summary_statistics():
    """n = 3: mean 2, s = 1, half-width t_{0.975,2} s / sqrt 3 = 4.302653 / sqrt 3."""
    s = summarise([1.0, 2.0, 3.0, None])
    assert s.n == 3 and s.mean == 2.0 and s.sd == 1.0
    assert s.ci_high - s.mean == pytest.approx(4.302652729749464 / math.sqrt(3), rel=1e-12)
    one = summarise([5.0])
    assert one.n == 1 and one.mean == 5.0 and math.isnan(one.sd) and math.isnan(one.ci_low)


def test_holm():
    # sorted p: 0.01 x 3 = 0.03, 0.02 x 2 = 0.04, 0.04 x 1 = 0.04 (kept monotone)
    assert holm([0.04, 0.01, 0.02]) == pytest.approx([0.04, 0.03, 0.04])
    assert holm([0.5, 0.6]) == pytest.approx([1.0, 1.0])


def test_comparison_finds_a_real_difference_and_not_a_fake_one():
    rng = np.random.default_rng(1)
    rows = []
    for kind, centre in (("lattice", 0.02), ("random", 0.03), ("poured", 0.0301)):
        for k, x in enumerate(centre + 0.001 * rng.standard_normal(6)):
            rows.append({"packing.kind": kind, "seed": k, "status": "finished",
                         "broken_fraction": float(x)})
    (c,) = compare_levels(rows, ["packing.kind"], "packing.kind")
    assert c.kruskal_p < 0.01
    sig = {(a, b) for a, b, *_ in c.significant_pairs()}
    assert sig == {("lattice", "random"), ("lattice", "poured")}


def test_thread_plan_fills_the_cores_without_oversubscribing():
    p = plan_local(runs=8, cores=2)
    assert (p.workers, p.threads) == (2, 1) and not p.oversubscribed
    assert "2 worker processes x 1 numba thread = 2 of 2 cores" in p.describe()
    assert (plan_local(runs=1, cores=4).workers, plan_local(runs=1, cores=4).threads) == (1, 4)
    assert (plan_local(8, threads=2, cores=2).workers) == 1
    assert plan_local(8, workers=4, cores=2).oversubscribed


def test_linked_axis_sets_its_keys_together(tmp_path):
    """A strength basis with the strengths in its own units: 2 R/r x 2 linked levels x 1 seed."""
    study = load_study(write_study(tmp_path, """
[axes]
"grains.R_over_r" = [3, 4]
basis = [{label = "per_radius", bond = {tensile_strength = 4e3, cohesion = 6e3}},
         {"bond.tensile_strength" = 1.3e6, "bond.cohesion" = 2e6}]
"""))
    runs = expand(study)
    assert study.axes["basis"] == ["per_radius", "tensile_strength=1300000.0,cohesion=2000000.0"]
    assert [r.point["basis"] for r in runs[:2]] == study.axes["basis"]
    assert runs[0].name == "R_over_r=3__basis=per_radius__seed=0"
    b = runs[1].scenario["bond"]
    assert (b["tensile_strength"], b["cohesion"], b["compressive_strength"]) == (1.3e6, 2e6, 36.0)
    assert "basis" not in runs[1].scenario
    with pytest.raises(StudyError, match="is set by another axis too"):
        load_study(write_study(tmp_path, """
[axes]
"bond.cohesion" = [1.0, 2.0]
basis = [{"bond.cohesion" = 3.0}]
"""))

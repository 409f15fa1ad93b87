"""Scenario files: every example validates, derived quantities match hand values, and each kind of
bad file fails before any work with a message naming the key, the value and the rule."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from granfrag.cli import app
from granfrag.scenario import (ScenarioError, derived_quantities, load_scenario, load_table,
                               parse_scenario)
from scenarios import TINY_BED

ROOT = Path(__file__).resolve().parents[2]

TINY = 'title = "tiny"\n' + TINY_BED + """
[piston]
mass = 0.01
drive = "force"
table = [[0.0, 0.0], [2e-4, 200.0]]
[run]
dt = "auto"
duration = 2e-4
"""


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def edit(text, old, new):
    assert old in text, old
    return text.replace(old, new, 1)


#: Every example scenario and the cylinder it is stated to have (docs/physics.md section 5,
#: AMENDED: the paper's experiment in a 90 mm cylinder; the 64 mm bed kept as the tall example).
EXAMPLES = {"quick.toml": 30e-3, "paper_2014.toml": 90e-3, "paper_2014_as_printed.toml": 90e-3,
            "paper_2014_tall.toml": 64e-3, "granite_lac_du_bonnet.toml": 90e-3}


def test_every_example_scenario_is_listed():
    others = {p.name for p in (ROOT / "examples").glob("study_*.toml")}
    others |= {p.name for p in (ROOT / "examples").glob("targets_*.toml")}
    assert {p.name for p in (ROOT / "examples").glob("*.toml")} - others == set(EXAMPLES)


def test_every_targets_file_reads():
    from granfrag.lab.targets import load_targets

    for path in sorted((ROOT / "examples").glob("targets_*.toml")):
        targets = load_targets(path)
        assert targets.strengths(), path


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_examples_validate(name):
    """Every example file validates, gives its stated size and prepares its bed (the paper's three
    files: 57 x 424 = 24,168 elements, the paper's count, at its dt of 1e-7 s)."""
    scn = load_scenario(ROOT / "examples" / name)
    d = derived_quantities(scn)
    assert d.elements_per_grain == 57
    assert scn.container.diameter == EXAMPLES[name]
    assert scn.bed.prepare is True
    if name.startswith("paper_2014"):
        assert d.elements == 24168
        assert scn.run.dt == 1e-7


def test_derived_quantities_by_hand(tmp_path):
    """k_n = E r / (sqrt2 (1 - 2 nu)) = 1e9 1e-3 / (sqrt2 0.6) = 1.1785e6 N/m; k_s = k_n 0.2/1.2;
    tension strain F_t / (k_n 2r) = 12 / 2357 = 5.09e-3; Hertz overlap at 12 N with
    E* = E / (2 (1 - nu^2)), R* = r/2: (12 / (4/3 E* sqrt(R*)))^(2/3) / r; rel. tol. 1e-9."""
    d = derived_quantities(load_scenario(write(tmp_path, TINY)))
    kn = 1e9 * 1e-3 / (math.sqrt(2) * 0.6)
    assert d.k_n == pytest.approx(kn, rel=1e-9)
    assert d.k_s == pytest.approx(kn * 0.2 / 1.2, rel=1e-9)
    assert d.failure_strain["tension"] == pytest.approx(12 / (kn * 2e-3), rel=1e-9)
    e_star = 1e9 / (2 * (1 - 0.04))
    delta = (12 / (4 / 3 * e_star * math.sqrt(0.5e-3))) ** (2 / 3)
    assert d.overlap_ratio["tension"] == pytest.approx(delta / 1e-3, rel=1e-9)
    assert d.elements == 4 * d.elements_per_grain
    assert d.dt <= d.dt_stable_limit
    assert d.warnings == []


def test_paper_warns():
    """The paper's strengths read as forces break bonds only at 41 % strain and 1.6 r overlaps:
    warned (examples/paper_2014_as_printed.toml; paper_2014.toml reads them per radius)."""
    d = derived_quantities(load_scenario(ROOT / "examples" / "paper_2014_as_printed.toml"))
    assert d.failure_strain["tension"] == pytest.approx(0.408, abs=0.002)
    assert d.overlap_ratio["tension"] > 1.5
    assert any("strain of 0.408" in w for w in d.warnings)
    assert any("nu_eff = 0.22" in w for w in d.warnings)


def test_validate_says_a_rate_law_makes_results_move_with_the_time_step():
    """eq. 8 at the instantaneous rate: the broken bonds of the paper's run move with dt
    (docs/physics.md section 3), which validate's rate-factor row says; a rate-independent law
    has factors 1 and no such note."""
    scn = load_scenario(ROOT / "examples" / "paper_2014.toml")
    row = dict(derived_quantities(scn).lines())["rate factors phi_t, phi_c, sqrt(phi_t phi_c)"]
    assert "results move with dt" in row and "section 3" in row
    raw = dict(scn.raw, bond=dict(scn.raw["bond"], rate_dependent=False))
    plain = derived_quantities(parse_scenario(raw, scn.source, check_geometry=False))
    row = dict(plain.lines())["rate factors phi_t, phi_c, sqrt(phi_t phi_c)"]
    assert "move with dt" not in row and row.startswith("1/s: 1, 1, 1")


BAD = [
    # (id, edit old, edit new, key, rule fragment)
    ("unknown key", "density = 2500", "density = 2500\ncolour = 'red'", "material.colour", "unknown key"),
    ("unknown table", "[run]", "[runn]\nx = 1\n[run]", "runn", "unknown key"),
    ("negative radius", "radius = 3e-3", "radius = -3e-3", "grains.radius", "greater than 0"),
    ("zero count", "count = 4", "count = 0", "grains.count", "greater than 0"),
    ("element radius not smaller", "element_radius = 1e-3", "element_radius = 3e-3",
     "grains.element_radius", "smaller than grains.radius"),
    ("grains wider than cylinder", "diameter = 14e-3", "diameter = 5e-3", "container.diameter",
     "must exceed a grain's diameter"),
    ("table not increasing", "table = [[0.0, 0.0], [2e-4, 200.0]]",
     "table = [[0.0, 0.0], [2e-4, 200.0], [1e-4, 300.0]]", "piston.table", "increase strictly"),
    ("table bad row", "table = [[0.0, 0.0], [2e-4, 200.0]]", "table = [[0.0, 0.0, 1.0]]",
     "piston.table[0]", "[time s, value]"),
    ("missing csv", "table = [[0.0, 0.0], [2e-4, 200.0]]", "file = 'nope.csv'", "piston.file",
     "cannot read"),
    ("dt too large", 'dt = "auto"', "dt = 1e-5", "run.dt", "above the stable limit"),
    ("dt word", 'dt = "auto"', 'dt = "fast"', "run.dt", "'auto' or a number of seconds"),
    ("bad lattice", "[packing]", "[packing]\n", "", ""),  # placeholder replaced below
    ("poisson elastic", "poisson_ratio = 0.2", "poisson_ratio = 0.3", "material.poisson_ratio",
     "cannot exceed nu = 1/4"),
    ("ratio without shear_ratio", 'stiffness = "elastic"', 'stiffness = "ratio"', "bond.shear_ratio",
     "required with bond.stiffness = 'ratio'"),
    ("missing key", "mass = 0.01\n", "", "piston.mass", "required key is missing"),
    ("wrong type", "count = 4", "count = 'four'", "grains.count", "valid integer"),
    ("bad drive", 'drive = "force"', 'drive = "push"', "piston.drive", "'force', 'pressure' or 'velocity'"),
    ("both table and file", "table = [[0.0, 0.0], [2e-4, 200.0]]",
     "table = [[0.0, 0.0]]\nfile = 'load.csv'", "piston", "exactly one of"),
    ("random does not fit", 'kind = "lattice"', 'kind = "random"\nheight = 7e-3', "packing.height",
     "fits only"),
    ("snapshot outside", "duration = 2e-4", "duration = 2e-4\n[output]\nsnapshot_times = [1.0]",
     "output.snapshot_times[0]", "must lie in [0, run.duration"),
    ("negative load", "[2e-4, 200.0]]", "[2e-4, -200.0]]", "piston.table", "must be >= 0"),
]
BAD[11] = ("bad lattice", 'lattice = "hcp"', 'lattice = "bcc"', "grains.lattice", "'hcp', 'fcc' or 'cubic'")
TINY = edit(TINY, "element_radius = 1e-3", 'element_radius = 1e-3\nlattice = "hcp"')


@pytest.mark.parametrize("case", BAD, ids=[b[0] for b in BAD])
def test_bad_scenarios(tmp_path, case):
    """Each bad file: the CLI exits 2 with 'key = value: rule' (or 'key: rule'), writes nothing."""
    _, old, new, key, rule = case
    path = write(tmp_path, edit(TINY, old, new))
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    text = str(info.value)
    assert any(line.strip().startswith(key) and rule in line for line in text.splitlines()), text
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["run", str(path), "-o", str(out), "-q"])
    assert res.exit_code == 2, res.output
    assert key in res.output and "Traceback" not in res.output
    assert not out.exists()


def test_all_problems_reported_at_once(tmp_path):
    """Two independent errors give two lines."""
    text = edit(edit(TINY, "radius = 3e-3", "radius = -1.0"), "mass = 0.01", "mass = -1")
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, text))
    assert len(info.value.problems) == 2


def test_csv_load_and_pressure(tmp_path):
    """A two-column CSV with a header is read; pressure is multiplied by pi D^2 / 4."""
    (tmp_path / "load.csv").write_text("time,pressure\n0,0\n1e-4,1e6\n")
    text = edit(TINY, "table = [[0.0, 0.0], [2e-4, 200.0]]", "file = 'load.csv'")
    text = edit(text, 'drive = "force"', 'drive = "pressure"')
    scn = load_scenario(write(tmp_path, text))
    t, v = load_table(scn)
    assert list(t) == [0.0, 1e-4]
    assert v[1] == pytest.approx(1e6 * math.pi * 14e-3 ** 2 / 4, rel=1e-12)


def test_csv_not_numeric(tmp_path):
    (tmp_path / "load.csv").write_text("time,load\n0,0\n1e-4,lots\n")
    text = edit(TINY, "table = [[0.0, 0.0], [2e-4, 200.0]]", "file = 'load.csv'")
    with pytest.raises(ScenarioError, match=r"piston.file = 'load.csv': line 3 .* not two numeric"):
        load_scenario(write(tmp_path, text))


def test_not_toml(tmp_path):
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(write(tmp_path, "[material\n"))


def test_validate_command(tmp_path):
    """`granfrag validate` prints the derived quantities and exits 0."""
    res = CliRunner().invoke(app, ["validate", str(write(tmp_path, TINY))])
    assert res.exit_code == 0, res.output
    for word in ("elements", "k_n", "stable limit", "strain at failure", "Hertz overlap"):
        assert word in res.output

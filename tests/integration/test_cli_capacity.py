"""`granfrag capacity FILE` end to end, as a user runs it (issue 32, 4.4; docs/cli.md).

The bed: one grain of 13 elements settled on the floor under the plate (the reduced bed of
tests/physics/test_bed_preparation.py's capacity test), prepared on the first command and reused
from the user cache on the second (XDG_CACHE_HOME points at a folder of this test's own).  Two
commands, each at the default speeds (0.025 and 0.05 m/s):

* ``capacity FILE -o DIR`` (the default --until 0.1): each crush stops at the first sample where
  more than 10 % of the 36 bonds (4) are broken, before the travel limit;
* ``capacity FILE --until 0.9`` (the default folder ``<stem>_capacity``): the grain never loses
  90 % of its bonds, and each crush stops at the travel limit, a fifth of the plate's starting
  height.

capacity.csv, capacity.json and capacity.png must be there and agree: each curve's load at each
level (the largest reaction up to the first sample past the level's fraction of broken bonds) and
travel there, its peak, the speeds' spread, all recomputed from the csv columns; the printed table
shows the same loads.
"""
from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from typer.testing import CliRunner

from granfrag.cli import app
from granfrag.io.csv import read_csv
from granfrag.scenario import parse_scenario
from granfrag.scenario.bed import obtain_bed
from granfrag.scenario.capacity import LEVELS
from scenarios import prepared_bed

BED = prepared_bed(count=1, title="one grain")
SPEEDS = [0.025, 0.05]


@pytest.fixture(scope="module")
def commands(tmp_path_factory):
    d = tmp_path_factory.mktemp("capacity")
    (d / "grain.toml").write_text(BED)
    runner = CliRunner()
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(d / "cache"))  # the user's own cache is not touched
        mp.chdir(d)
        by_fraction = runner.invoke(app, ["capacity", "grain.toml", "-o", str(d / "out"), "-q"])
        assert by_fraction.exit_code == 0, by_fraction.output
        assert len(list((d / "cache" / "granfrag" / "beds").iterdir())) == 1
        by_travel = runner.invoke(app, ["capacity", "grain.toml", "--until", "0.9", "-q"])
        assert by_travel.exit_code == 0, by_travel.output
        seated = runner.invoke(app, ["capacity", "grain.toml", "--seat-load", "20", "-o",
                                     str(d / "seated")])
        assert seated.exit_code == 0, seated.output
        bed, note = obtain_bed(parse_scenario(tomllib.loads(BED)))
    assert note.startswith("bed reused from")
    return {"fraction": (d / "out", by_fraction.output, 0.1, f"outputs in {d / 'out'}/"),
            "travel": (d / "grain_capacity", by_travel.output, 0.9, "outputs in grain_capacity/"),
            "seated": (d / "seated", seated.output, 0.1, f"outputs in {d / 'seated'}/")
            }, float(bed.piston_z[0])


def _curves(folder) -> dict:
    header, rows = read_csv(folder / "capacity.csv")
    assert header == ["speed_m_s", "travel_m", "reaction_N", "broken_fraction", "time_s",
                      "seating"]
    table = np.array(rows, dtype=float)
    assert np.all(table[:, 5] == 0.0)  # no seating asked for
    table = table[:, :5]
    speeds = list(dict.fromkeys(table[:, 0]))  # in the order of the command's speeds
    return {v: table[table[:, 0] == v, 1:] for v in speeds}


@pytest.mark.parametrize("stop", ["fraction", "travel"])
def test_files_agree_and_the_crush_stops_where_asked(commands, stop):
    runs, z0 = commands
    folder, output, until, where = runs[stop]
    assert sorted(p.name for p in folder.iterdir()) == ["capacity.csv", "capacity.json",
                                                        "capacity.png"]
    png = (folder / "capacity.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and png[-8:] == b"IEND\xaeB`\x82"
    curves = _curves(folder)
    summary = json.loads((folder / "capacity.json").read_text())
    assert summary["scenario"] == "grain.toml"
    assert list(curves) == SPEEDS == [c["speed_m_s"] for c in summary["curves"]]
    limit = 0.2 * z0  # the default travel limit: a fifth of the plate's starting height
    for (speed, c), s in zip(curves.items(), summary["curves"]):
        travel, reaction, broken, time = c.T
        assert s["bonds"] == 36
        assert np.allclose(broken * 36, np.round(broken * 36), atol=1e-6)  # whole bonds
        assert travel[0] == time[0] == broken[0] == 0.0
        assert np.all(np.diff(time) > 0) and np.allclose(travel, speed * time, rtol=1e-8,
                                                         atol=1e-15)  # the plate at v
        # where it stopped: the first sample past --until, or at the travel limit
        assert np.all(broken[:-1] <= until) and np.all(travel[:-1] < limit)
        if stop == "fraction":
            assert broken[-1] > until and travel[-1] < limit
        else:
            assert broken[-1] <= until and travel[-1] >= limit
            assert broken[-1] > 0.1  # the grain broke on the way
        # each level's load: the largest reaction up to the first sample past the level
        peak = np.maximum.accumulate(reaction)
        for name, fraction in LEVELS:
            past = np.flatnonzero(broken > fraction)
            load, at = (peak[past[0]], travel[past[0]]) if past.size else (math.nan, math.nan)
            assert s["load_N"][name] == pytest.approx(load, rel=1e-8, nan_ok=True), name
            assert s["travel_m"][name] == pytest.approx(at, rel=1e-8, nan_ok=True), name
        assert s["load_N"]["first break"] > 10.0  # N: the bonds, not the grain's weight (3 mN)
        # the levels in order (a grain whose bonds carry only its weight, as the rigid-cluster
        # preparation leaves them, may break from the first bond to 10 % in one burst, at one load)
        assert s["load_N"]["10 % broken"] >= s["load_N"]["first break"]
        assert s["travel_m"]["10 % broken"] >= s["travel_m"]["first break"]
        assert s["peak_reaction_N"] == pytest.approx(reaction.max(), rel=1e-8)
        assert s["steps"] > len(travel) - 1  # several steps a sample
        assert s["seat"] == {"load_N": 0.0, "speed_m_s": 0.0, "travel_m": 0.0, "steps": 0}
    for name, _ in LEVELS:
        loads = np.array([s["load_N"][name] for s in summary["curves"]])
        assert summary["speed_spread"][name] == pytest.approx(np.ptp(loads) / loads.mean())
        line = next(row for row in output.splitlines() if row.strip("│┃ ").startswith(name))
        for load in loads:  # the printed table: each speed's load at the level
            assert f"{load:.4g}" in line
    assert where in " ".join(output.split())


@pytest.mark.parametrize("args, named", [(["--seat-load", "-1"], "--seat-load = -1.0"),
                                         (["--seat-load", "nan"], "--seat-load = nan"),
                                         (["--seat-load", "5", "--seat-speed", "0"],
                                          "--seat-speed = 0.0"),
                                         # the default seating speed, 0.1 m/s, is not faster
                                         (["--seat-load", "5", "--speed", "0.1"],
                                          "faster than every --speed"),
                                         (["--time-step", "0"], "--time-step = 0.0"),
                                         (["--time-step", "1.5"], "--time-step = 1.5")])
def test_a_bad_seating_is_refused_before_any_work(tmp_path, args, named):
    """The seating options (docs/cli.md) are checked before the scenario is read or a bed built:
    exit status 2 and one line naming the option, its value and the rule; nothing written."""
    result = CliRunner().invoke(app, ["capacity", str(tmp_path / "absent.toml"), *args,
                                      "-o", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert named in result.output and "must be" in result.output
    assert not (tmp_path / "out").exists()


def test_one_seating_for_both_speeds(commands):
    """``--seat-load 20``: the plate is seated once, in a phase of its own before the crushes
    ("seating the plate at 0.1 m/s to 20 N"), and both speeds go on from it, so their curves
    start with the same seating rows (capacity.csv, to the bit) and capacity.json gives the same
    seating under each; after it each plate moves at its own speed."""
    runs, _ = commands
    folder, output, _, where = runs["seated"]
    lines = [" ".join(line.split()) for line in output.splitlines()]
    seating = "seating the plate at 0.1 m/s to 20 N"
    assert lines.count(f"{seating}: started") == 1  # once, not once a speed
    assert any(s.startswith(f"{seating}: done in ") for s in lines)
    order = [next(k for k, s in enumerate(lines) if s == f"{name}: started")
             for name in (seating, "crushing at 0.025 m/s", "crushing at 0.05 m/s")]
    assert order == sorted(order)
    assert where in " ".join(output.split())
    header, rows = read_csv(folder / "capacity.csv")
    table = np.array(rows, dtype=float)
    first, second = (table[table[:, 0] == v] for v in SPEEDS)
    marks = first[:, header.index("seating")]
    n = int(marks.sum())
    assert n > 1 and np.all(marks[:n] == 1.0) and not marks[n:].any()
    assert np.array_equal(first[:n, 1:], second[:n, 1:])  # travel, reaction, broken, time, mark
    assert not second[n:, header.index("seating")].any()
    summary = json.loads((folder / "capacity.json").read_text())["curves"]
    assert summary[0]["seat"] == summary[1]["seat"]
    assert summary[0]["seat"]["load_N"] == 20.0 and summary[0]["seat"]["steps"] > 0
    seat_end = first[n - 1, header.index("travel_m")]
    assert summary[0]["seat"]["travel_m"] == pytest.approx(seat_end, rel=1e-11)  # csv: 12 digits
    for curve, speed in ((first, SPEEDS[0]), (second, SPEEDS[1])):
        travel, time = curve[n - 1:, 1], curve[n - 1:, 4]
        np.testing.assert_allclose(np.diff(travel) / np.diff(time), speed, rtol=1e-6)


def test_a_smaller_time_step_is_used_and_recorded(commands):
    """``--time-step 0.5`` with the seating of ``--seat-load 20``: the seating and both crushes
    step at half the stable step: capacity.json's ``time_step``, and each curve's time from its
    first to its last sample over its steps (seating included) half the default run's."""
    runs, _ = commands
    folder = runs["seated"][0]
    half = folder.parent / "half"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("XDG_CACHE_HOME", str(folder.parent / "cache"))
        res = CliRunner().invoke(app, ["capacity", str(folder.parent / "grain.toml"),
                                       "--seat-load", "20", "--time-step", "0.5", "-o", str(half),
                                       "-q"])
    assert res.exit_code == 0, res.output
    full = json.loads((folder / "capacity.json").read_text())["curves"]
    curves = json.loads((half / "capacity.json").read_text())["curves"]
    assert [c["time_step"] for c in full] == [1.0, 1.0]
    assert [c["time_step"] for c in curves] == [0.5, 0.5]

    def step_sizes(out, summary):
        header, rows = read_csv(out / "capacity.csv")
        table = np.array(rows, dtype=float)
        time = [table[table[:, 0] == c["speed_m_s"], header.index("time_s")] for c in summary]
        return np.array([(t[-1] - t[0]) / c["steps"] for t, c in zip(time, summary)])

    np.testing.assert_allclose(step_sizes(half, curves), 0.5 * step_sizes(folder, full),
                               rtol=1e-6)
    assert all(b["seat"]["steps"] > a["seat"]["steps"] for a, b in zip(full, curves))


@pytest.mark.parametrize("stop_at", ["seating", "second crush"])
def test_ctrl_c_keeps_the_crushes_ended(commands, monkeypatch, stop_at):
    """Ctrl-C (KeyboardInterrupt) during the crush at the second speed: exit status 130, one line
    naming what was interrupted and what the folder holds, and capacity.csv holding the first
    speed's crush as the uninterrupted command wrote it (each crush is written as it ends);
    during the seating: nothing written, and it says so."""
    import granfrag.scenario.capacity as capacity

    runs, _ = commands
    full, _, _, _ = runs["fraction"]
    d = full.parent
    real_crush, real_seat = capacity.crush, capacity.seat
    calls = []

    def crush(*args, **kwargs):
        calls.append(args[2])
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real_crush(*args, **kwargs)

    def seat(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(capacity, "crush", crush)
    if stop_at == "seating":
        monkeypatch.setattr(capacity, "seat", seat)
    monkeypatch.setenv("XDG_CACHE_HOME", str(d / "cache"))
    monkeypatch.chdir(d)
    out = d / f"stopped_{stop_at.replace(' ', '_')}"
    args = ["capacity", "grain.toml", "-o", str(out), "-q"]
    result = CliRunner().invoke(app, args + (["--seat-load", "20"] if stop_at == "seating"
                                             else []))
    assert result.exit_code == 130, result.output
    line = " ".join(result.output.split())
    if stop_at == "seating":
        assert "interrupted during the seating: nothing was written" in line
        assert calls == [] and not (out / "capacity.csv").exists()
        return
    assert (f"interrupted during the crush at 0.05 m/s: {out}/ holds the crushes at 0.025 m/s"
            in line)
    assert calls == SPEEDS
    header, rows = read_csv(out / "capacity.csv")
    _, full_rows = read_csv(full / "capacity.csv")
    assert rows == [r for r in full_rows if float(r[0]) == SPEEDS[0]] and rows
    summary = json.loads((out / "capacity.json").read_text())
    assert [c["speed_m_s"] for c in summary["curves"]] == [SPEEDS[0]]
    assert (out / "capacity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

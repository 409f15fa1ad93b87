"""The bed cache: `granfrag run` with ``[bed] cache = true`` (the default) prepares a bed once and
reuses it for every run with the same keys (issue 32, 4.6; scenario/bed.py: bed_key, cache_path,
obtain_bed).

Every other test sets ``cache = false``; here XDG_CACHE_HOME points at a fresh folder, so the
user's own cache is never touched, and the cache is walked as a user meets it:

* the first run prepares the bed and writes ``granfrag/beds/bed-<hash>.h5`` (a miss);
* a second run with the same keys reads it and never prepares (a hit: preparing raises), and the
  bed it reads is the prepared bed, bit for bit;
* a change of a key the bed depends on (``packing.seed``, ``piston.mass``: the plate rests on the
  bed while it settles) misses and prepares a bed of its own, beside the first;
* a change of a key it does not depend on (the load table, ``run.duration``, the outputs) hits;
* the same keys prepared by other code (another fingerprint of the preparation's sources) miss;
* a damaged cache entry is prepared anew and replaced; ``cache = false`` writes nothing.

The bed: one grain of 13 elements settled on the floor under the plate (about a second to prepare).
"""
from __future__ import annotations

import os
import re
import time
import tomllib

import pytest
from typer.testing import CliRunner

import granfrag.scenario.bed as bed_module
from granfrag.cache_files import GRACE_DAYS, MAX_AGE_DAYS
from granfrag.cli import app
from granfrag.geometry.bed import read_bed
from granfrag.scenario import parse_scenario
from granfrag.scenario.bed import cache_path, obtain_bed
from scenarios import prepared_bed

BASE = prepared_bed(count=1, packing="seed = 3", duration="2e-5", title="cached bed") + """
[output]
outputs = ["csv"]
"""


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh user cache folder, and a record of every bed preparation."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    prepared = []
    original = bed_module.prepare_bed

    def counting(scn, progress=None):
        bed = original(scn, progress)
        prepared.append(bed)
        return bed

    monkeypatch.setattr(bed_module, "prepare_bed", counting)
    return tmp_path / "cache" / "granfrag" / "beds", prepared


def _run(tmp_path, text: str, name: str):
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    res = CliRunner().invoke(app, ["run", str(path), "-o", str(tmp_path / name), "-q"])
    assert res.exit_code == 0, res.output
    # the console wraps its lines at 200 characters (a pipe): join them back
    return " ".join(res.output.split()), parse_scenario(tomllib.loads(text))


def _no_preparation(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the bed was prepared again: the cache missed")

    monkeypatch.setattr(bed_module, "prepare_bed", refuse)


def test_a_bed_is_prepared_once_then_reused_bit_for_bit(tmp_path, cache, monkeypatch):
    beds, prepared = cache
    output, scn = _run(tmp_path, BASE, "first")
    assert len(prepared) == 1 and "bed prepared in" in output
    path = cache_path(scn)
    assert path.parent == beds and re.fullmatch(r"bed-[0-9a-f]{16}\.h5", path.name)
    assert sorted(p.name for p in beds.iterdir()) == [path.name]
    assert f"saved to {path};" in output
    assert read_bed(path).same_bits(prepared[0])
    written = path.read_bytes()

    _no_preparation(monkeypatch)
    output, _ = _run(tmp_path, BASE, "again")
    assert f"bed reused from {path};" in output
    bed, note = obtain_bed(scn)
    assert note == f"bed reused from {path}" and bed.same_bits(prepared[0])
    assert path.read_bytes() == written and sorted(p.name for p in beds.iterdir()) == [path.name]


@pytest.mark.parametrize("old, new", [('table = [[0.0, 0.0], [1e-3, 50.0]]',
                                       'table = [[0.0, 0.0], [2e-3, 80.0]]'),
                                      ("duration = 2e-5", "duration = 4e-5"),
                                      ('outputs = ["csv"]', 'outputs = ["csv", "hdf5"]')],
                         ids=["load table", "run.duration", "outputs"])
def test_a_key_the_bed_does_not_depend_on_hits(tmp_path, cache, monkeypatch, old, new):
    beds, prepared = cache
    _, scn = _run(tmp_path, BASE, "first")
    assert len(prepared) == 1
    _no_preparation(monkeypatch)
    changed = BASE.replace(old, new)
    assert changed != BASE
    output, other = _run(tmp_path, changed, "changed")
    assert cache_path(other) == cache_path(scn)
    assert f"bed reused from {cache_path(scn)};" in output
    assert obtain_bed(other)[0].same_bits(prepared[0])
    assert len(list(beds.iterdir())) == 1


@pytest.mark.parametrize("old, new", [("seed = 3", "seed = 4"), ("mass = 0.01", "mass = 0.02")],
                         ids=["packing.seed", "piston.mass"])
def test_a_key_the_bed_depends_on_misses(tmp_path, cache, old, new):
    beds, prepared = cache
    _, scn = _run(tmp_path, BASE, "first")
    changed = BASE.replace(old, new)
    assert changed.count(new) == 1 and changed != BASE
    output, other = _run(tmp_path, changed, "changed")
    assert len(prepared) == 2 and "bed prepared in" in output
    assert cache_path(other) != cache_path(scn)
    assert sorted(p.name for p in beds.iterdir()) == sorted([cache_path(scn).name,
                                                              cache_path(other).name])
    assert read_bed(cache_path(other)).same_bits(prepared[1])
    assert read_bed(cache_path(scn)).same_bits(prepared[0])  # the first bed is kept
    assert read_bed(cache_path(other)).key["piston" if "mass" in old else "packing"] != \
        read_bed(cache_path(scn)).key["piston" if "mass" in old else "packing"]


def test_a_bed_cached_by_other_preparation_code_is_prepared_again(tmp_path, cache,
                                                                   monkeypatch):
    """The cache keeps a bed under its keys and a fingerprint of the code that prepares it
    (``PREPARATION_PACKAGES``): with the same scenario and other code (the fingerprint changed),
    the cached bed is not reused but a bed of this code is prepared beside it."""
    from granfrag.kernel_cache import source_fingerprint

    beds, prepared = cache
    _, scn = _run(tmp_path, BASE, "first")
    first = cache_path(scn)
    calls = []

    def other_code(package=None, parts=()):
        calls.append(tuple(parts))
        return "0123456789abcdef"

    monkeypatch.setattr(bed_module, "source_fingerprint", other_code)
    output, _ = _run(tmp_path, BASE, "other code")
    assert len(prepared) == 2 and "bed prepared in" in output
    assert calls and set(calls) == {bed_module.PREPARATION_PACKAGES}
    assert cache_path(scn) != first
    assert sorted(p.name for p in beds.iterdir()) == sorted([first.name, cache_path(scn).name])
    # the fingerprint follows the sources: a file of a preparation package, not one elsewhere
    root = tmp_path / "package"
    for name in ("engine/step.py", "cli/run.py"):
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text("x = 1\n")
    before = source_fingerprint(root, ("engine", "geometry"))
    (root / "cli/run.py").write_text("x = 2\n")
    assert source_fingerprint(root, ("engine", "geometry")) == before
    (root / "engine/step.py").write_text("x = 2\n")
    assert source_fingerprint(root, ("engine", "geometry")) != before


def test_a_damaged_cache_entry_is_prepared_anew(tmp_path, cache):
    beds, prepared = cache
    scn = parse_scenario(tomllib.loads(BASE))
    path = cache_path(scn)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"half a bed\n")  # a run killed while writing it, a full disk, ...
    output, _ = _run(tmp_path, BASE, "first")
    assert len(prepared) == 1 and "bed prepared in" in output
    assert read_bed(path).same_bits(prepared[0])


def test_no_cache_writes_nothing(tmp_path, cache):
    beds, prepared = cache
    text = BASE.replace("settle_speed = 5e-4", "settle_speed = 5e-4\ncache = false")
    _run(tmp_path, text, "first")
    _run(tmp_path, text, "again")
    assert len(prepared) == 2  # prepared for each run
    assert not beds.exists()


def test_the_rigid_step_is_a_key_of_the_bed_only_where_it_is_set():
    """``[bed] rigid_step`` at its default 1 is left out of the bed's key (beds prepared before
    it existed stay valid); any other value is a key, and a value outside (0, 1] is refused
    naming the key."""
    from granfrag.scenario.bed import bed_key

    scn = parse_scenario(tomllib.loads(BASE))
    assert "rigid_step" not in bed_key(scn)["bed"]
    half = parse_scenario(tomllib.loads(BASE.replace("[bed]", "[bed]\nrigid_step = 0.5")))
    assert bed_key(half)["bed"]["rigid_step"] == 0.5 and cache_path(half) != cache_path(scn)
    with pytest.raises(Exception, match="rigid_step"):
        parse_scenario(tomllib.loads(BASE.replace("[bed]", "[bed]\nrigid_step = 0")))


def test_rigid_stages_stopped_by_an_overlap_name_the_rigid_step(tmp_path, cache, monkeypatch):
    """Rigid stages that stop on an overlap (as the full step does at R/r = 10) refuse the bed
    with one line naming ``bed.rigid_step``, its value and what to do, and write no bed."""
    import granfrag.scenario.rigid_bed as rigid_bed
    from granfrag.engine.simulation import SimulationError

    def overlapping(*args, **kwargs):
        raise SimulationError("overlap of 0.532 r between element 1 and element 2")

    monkeypatch.setattr(rigid_bed, "compact_softened", overlapping)
    path = tmp_path / "fine.toml"
    path.write_text(BASE)
    res = CliRunner().invoke(app, ["prepare", str(path), "-q"])
    text = " ".join(res.output.split())
    assert res.exit_code != 0 and "Traceback" not in text
    assert "bed.rigid_step = 1.0: the clusters' rigid stages stopped (overlap of 0.532 r" in text
    assert 'or set bed.method = "bonded"' in text
    beds, _ = cache
    assert not beds.exists() or not list(beds.iterdir())


def test_a_bonded_preparation_that_goes_unstable_is_one_line_and_exit_3(tmp_path, cache,
                                                                        monkeypatch):
    """A SimulationError in a bonded preparation (an overlap beyond max_overlap) ends
    ``granfrag prepare`` with one line and exit status 3 (EXIT_FAILED), not a traceback."""
    from granfrag.cli.common import EXIT_FAILED
    from granfrag.engine.simulation import SimulationError

    def overlapping(*args, **kwargs):
        raise SimulationError("overlap of 0.6 r between element 1 and element 2 at t = 0.01 s")

    monkeypatch.setattr(bed_module, "compact_softened", overlapping)
    path = tmp_path / "bonded.toml"
    path.write_text(BASE.replace("[bed]", '[bed]\nmethod = "bonded"'))
    res = CliRunner().invoke(app, ["prepare", str(path), "-q"])
    text = " ".join(res.output.split())
    assert res.exit_code == EXIT_FAILED == 3 and "Traceback" not in text
    assert "the bed's preparation went unstable: overlap of 0.6 r between element 1" in text


def _aged(path, days, content=b"bed"):
    path.write_bytes(content)
    then = time.time() - days * 86400.0
    os.utime(path, (then, then))
    return path


def test_cached_beds_unused_for_30_days_go_and_a_reused_one_is_marked_used(tmp_path, cache,
                                                                           monkeypatch):
    """(granfrag/cache_files.py) Every bed obtained through the cache, prepared or reused,
    removes the cache's beds last used more than MAX_AGE_DAYS ago and the temporary files of
    writes killed more than GRACE_DAYS ago; a bed reused from the cache counts as used now; other
    files in the folder are not the cache's and stay."""
    beds, prepared = cache
    beds.mkdir(parents=True)
    stale = _aged(beds / "bed-0000000000000000.h5", MAX_AGE_DAYS + 5)
    notes = _aged(beds / "notes.txt", MAX_AGE_DAYS + 5, b"mine")
    killed = _aged(beds / ".bed-2222222222222222.h5.123.abcd0123.tmp", GRACE_DAYS + 0.5)
    writing = _aged(beds / ".bed-3333333333333333.h5.456.abcd0123.tmp", 0.1)
    _, scn = _run(tmp_path, BASE, "first")  # a miss: prepared, and the cache pruned
    path = cache_path(scn)
    assert len(prepared) == 1 and not stale.exists() and not killed.exists()
    assert sorted(p.name for p in beds.iterdir()) == sorted([path.name, notes.name, writing.name])

    _aged(path, MAX_AGE_DAYS + 5, path.read_bytes())  # this bed last used 35 days ago ...
    stale = _aged(beds / "bed-0000000000000000.h5", MAX_AGE_DAYS + 5)  # ... another as long ago
    lately = _aged(beds / "bed-1111111111111111.h5", MAX_AGE_DAYS - 1)  # 29 days ago: kept
    _no_preparation(monkeypatch)
    output, _ = _run(tmp_path, BASE, "again")
    assert f"bed reused from {path};" in output  # the bed in use is never removed ...
    assert abs(path.stat().st_mtime - time.time()) < 60  # ... and is used now
    assert sorted(p.name for p in beds.iterdir()) == sorted([path.name, lately.name, notes.name,
                                                              writing.name])

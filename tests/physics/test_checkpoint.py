"""Checkpoints of the engine: a saved and loaded simulation continues bit for bit.

A tiny bed (4 grains of 13 elements) crushed by a piston at 10 m/s breaks its first bonds after
step 350 of 700: run 700 steps straight, or 350, save, load (``Simulation.load``, a new object
that shares nothing with the old one) and 350 more, with 1 and with 2 numba threads.  Positions,
velocities, spins, bond springs and failure records, the neighbour list and a time series sampled
every 70 steps must be identical (np.array_equal), not merely close.
"""
from __future__ import annotations

import dataclasses
import tomllib

import h5py
import numba
import numpy as np
import pytest

import granfrag as gf
from granfrag.engine.checkpoint import (CheckpointError, checkpoint_info, copy_simulation,
                                       load_checkpoint)
from granfrag.scenario import parse_scenario
from scenarios import crushed_tiny_bed

CRUSH = crushed_tiny_bed(10.0)
STEPS, EVERY = 700, 70


@pytest.fixture(scope="module")
def start(tmp_path_factory):
    """A checkpoint of the bed at t = 0."""
    path = tmp_path_factory.mktemp("ck") / "start.h5"
    sim = gf.build_simulation(parse_scenario(tomllib.loads(CRUSH))).simulation
    sim.serial_below = 0  # so small a bed would step on one thread whatever numba is given
    sim.save(path)
    return path


def _series(sim, steps):
    rows = []
    for _ in range(steps // EVERY):
        sim.step(EVERY)
        rows.append([sim.time, sim.walls.point[2, 2], sim.piston.reaction, sim.broken_bond_count,
                     sim.energies()["kinetic_translational"], sim.energies()["dissipated"]])
    return np.array(rows)


def _same(a, b, where=""):
    """Every field of two dataclass states, or two arrays, identical (NaN where NaN)."""
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            _same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
        return
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), where
    else:
        assert a == b or (a != a and b != b), where


@pytest.mark.parametrize("threads", [1, 2])
def test_resume_is_bit_for_bit(start, tmp_path, threads):
    if threads > numba.config.NUMBA_NUM_THREADS:
        pytest.skip(f"numba has {numba.config.NUMBA_NUM_THREADS} thread(s)")
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        straight = gf.Simulation.load(start)
        s_straight = _series(straight, STEPS)
        first = gf.Simulation.load(start)
        s_first = _series(first, STEPS // 2)
        first.save(tmp_path / "half.h5")
        resumed = gf.Simulation.load(tmp_path / "half.h5")
        del first
        s_resumed = np.vstack([s_first, _series(resumed, STEPS // 2)])
    finally:
        numba.set_num_threads(before)
    assert straight.broken_bond_count > 0 and s_first[-1, 3] == 0  # the bonds break after the save
    assert np.array_equal(s_straight, s_resumed)
    assert straight.step_count == resumed.step_count == STEPS and straight.time == resumed.time
    for name in ("elements", "bonds", "walls", "piston", "pairs", "clusters"):
        _same(getattr(straight, name), getattr(resumed, name), name)
    assert straight.pairs.builds == resumed.pairs.builds > 1
    for k, v in straight.broken_bonds().items():
        assert np.array_equal(v, resumed.broken_bonds()[k]), k


def test_a_copy_in_memory_steps_on_to_the_same_bits(start):
    """copy_simulation (the capacity's crushes from one seated plate) at step 350: the copy and
    the original, each 350 steps on, equal to the straight run's last 350 steps, every field
    identical; and no array shared: stepping the copy leaves the original where it was."""
    straight = gf.Simulation.load(start)
    s_straight = _series(straight, STEPS)
    first = gf.Simulation.load(start)
    _series(first, STEPS // 2)
    copied = copy_simulation(first)
    x_before = first.elements.x.copy()
    s_copy = _series(copied, STEPS // 2)
    assert np.array_equal(first.elements.x, x_before) and first.step_count == STEPS // 2
    s_first = _series(first, STEPS // 2)
    assert straight.broken_bond_count > 0
    assert np.array_equal(s_copy, s_straight[STEPS // EVERY // 2:])
    assert np.array_equal(s_first, s_copy)
    for name in ("elements", "bonds", "walls", "piston", "pairs", "clusters"):
        _same(getattr(straight, name), getattr(copied, name), name)
        _same(getattr(first, name), getattr(copied, name), name)


#: The checkpoint's schema (engine/checkpoint.py), pinned: a change here is a change of the file
#: format, which must raise FORMAT_VERSION.
SIMULATION_KEYS = {
    "simulation/_bond_lookup", "simulation/_bond_lookup/0", "simulation/_bond_lookup/1",
    "simulation/_bond_lookup/2", "simulation/_counters", "simulation/_piston_io",
    "simulation/gravity", "simulation/contact_tables", "simulation/contact_tables/0",
    "simulation/contact_tables/1", "simulation/bond_laws", "simulation/bond_laws/0",
    "simulation/materials", "simulation/materials/0", "simulation/limits",
    "simulation/contact_law",
    *(f"simulation/elements/{k}" for k in ("x", "v", "w", "radius", "mass", "inertia", "grain",
                                            "material", "f", "t", "dissipated", "v_pred",
                                            "w_pred")),
    *(f"simulation/bonds/{k}" for k in ("i", "j", "rest_length", "kind", "constants",
                                         "rate_table", "shear", "intact", "break_time",
                                         "break_mode", "break_fn", "break_fs", "force",
                                         "break_energy")),
    *(f"simulation/walls/{k}" for k in ("kind", "point", "normal", "radius", "velocity",
                                         "e_star", "g_star", "friction", "alpha", "history",
                                         "force", "touching", "work", "near", "near_geometry")),
    *(f"simulation/piston/{k}" for k in ("times", "values")),
    *(f"simulation/pairs/{k}" for k in ("i", "j", "row_start", "history", "force", "nxf",
                                         "power", "incidence_start", "incidence_pair",
                                         "incidence_sign", "reference_x")),
    *(f"simulation/clusters/{k}" for k in ("label", "element_start", "element_index",
                                            "bond_start", "phase_start", "item_start",
                                            "item_order")),
    "simulation/elements", "simulation/bonds", "simulation/walls", "simulation/piston",
    "simulation/pairs", "simulation/clusters", "simulation", "extra"}


def test_the_schema_is_pinned(start):
    """Every group and dataset of a checkpoint is one the schema names (no attribute walked by
    name), and every attribute of a Simulation is stored or declared transient."""
    from granfrag.engine.checkpoint import STORED, TRANSIENT, checkpoint_keys

    assert set(checkpoint_keys(start)) == SIMULATION_KEYS
    sim = gf.Simulation.load(start)
    assert set(vars(sim)) == STORED | set(TRANSIENT) and sim._governor is None


def test_every_attribute_round_trips(start, tmp_path):
    """All attributes come back with their types and values, and ``extra`` returns as saved."""
    sim = gf.Simulation.load(start)
    sim.serial_below = 1  # the thread governor steps it (with 2 threads): a transient attribute
    sim.step(30)
    extra = {"run": {"series": {"time": np.arange(3) * 0.5, "count": [1, 2, 3]}, "title": "x",
                     "none": None, "nan": float("nan"), "rows": [{"a": np.ones(2)}, {"a": 2.5}]}}
    sim.save(tmp_path / "c.h5", extra=extra)
    back, ex = load_checkpoint(tmp_path / "c.h5", gf.Simulation)
    assert sorted(vars(back)) == sorted(vars(sim)) and back._governor is None
    for k, v in vars(sim).items():
        if k == "_governor":
            continue
        assert type(vars(back)[k]) is type(v) or isinstance(v, (float, int)), k
        for q, (a, b) in enumerate(zip(v, vars(back)[k]) if isinstance(v, (list, tuple))
                                   else [(v, vars(back)[k])]):
            _same(a, b, f"{k}[{q}]")
    assert back.bond_laws == sim.bond_laws and back.materials == sim.materials
    assert back.contact_law == sim.contact_law and back.limits == sim.limits
    assert np.array_equal(ex["run"]["series"]["time"], [0.0, 0.5, 1.0])
    assert ex["run"]["series"]["count"] == [1, 2, 3] and ex["run"]["title"] == "x"
    assert ex["run"]["none"] is None and np.isnan(ex["run"]["nan"])
    assert np.array_equal(ex["run"]["rows"][0]["a"], [1.0, 1.0]) and ex["run"]["rows"][1]["a"] == 2.5
    assert checkpoint_info(tmp_path / "c.h5")["versions"]["granfrag"] == gf.__version__


def test_unknown_state_keeps_the_old_checkpoint(start, tmp_path):
    """An attribute the schema does not know stops the save by its name, and the old file stays."""
    sim = gf.Simulation.load(start)
    path = tmp_path / "c.h5"
    sim.save(path)
    before = path.read_bytes()
    sim.handle = object()
    with pytest.raises(CheckpointError, match=r"no place in the schema for \['handle'\]"):
        sim.save(path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["c.h5"]


def test_refuses_other_versions_and_files(start, tmp_path):
    other = tmp_path / "v99.h5"
    other.write_bytes(start.read_bytes())
    with h5py.File(other, "a") as f:
        f.attrs["format_version"] = 99
    with pytest.raises(CheckpointError, match="format version 99 .* reads version 2 only"):
        gf.Simulation.load(other)
    with h5py.File(other, "a") as f:
        f.attrs["format_version"] = 1
    with pytest.raises(CheckpointError, match="version 1 .*finish the run with the granfrag"):
        gf.Simulation.load(other)
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5 at all")
    with pytest.raises(CheckpointError, match="not a readable HDF5 checkpoint"):
        gf.Simulation.load(junk)
    with h5py.File(tmp_path / "plain.h5", "w") as f:
        f["x"] = 1
    with pytest.raises(CheckpointError, match="not a granfrag checkpoint"):
        gf.Simulation.load(tmp_path / "plain.h5")
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        gf.Simulation.load(tmp_path / "absent.h5")
    with h5py.File(other, "a") as f:
        f.attrs["format_version"] = 2
        del f["simulation/elements/x"]
        del f.attrs["content_sha256"]  # a schema that differs, not a damaged file
    with pytest.raises(CheckpointError, match="missing \\['x'\\]"):
        gf.Simulation.load(other)

"""A run under the thread governor gives the bits of a run on a fixed thread count (issue 32, 4.1).

The engine steps a system of 1,000 elements or more (``engine/simulation.py:SERIAL_BELOW``) in
slices, each on one thread or on all of them, whichever ``engine/governor.py:ThreadGovernor``
measures faster at the time: which slice runs on which count depends on the machine's load, so
the governor is only safe because every kernel gives the same bits for any thread count.  This
walks that path as a user runs it, with every output: 19 weak grains of 57 elements (1,083
elements, above SERIAL_BELOW) crushed by a piston at 20 m/s for 300 us (1,699 steps; bonds break
from the first samples on, some 80 by half way and 260 by the end) with

* the default governor (numba's two threads, ``serial_below`` left as it is),
* a fixed thread count of 1 (numba's threads set to 1) and of 2 (``serial_below = 0``),
* runs stopped half way (a stop flag, as SIGTERM sets it: a checkpoint) and resumed on another
  count: governed -> 1 thread, and 1 thread -> governed.

Each must end with the same positions, velocities, spins, bond states and break records as the
governed run, and the same timeseries.csv, grains.csv and layers.csv byte for byte and results.h5
datasets bit for bit.  The governed runs must really have run slices on both counts.

(Two threads on a machine busy with other jobs can be many times slower than one, which is why
the governor exists: the run on a fixed two threads is the slow part of this test there.)

Two numba threads are forced: where this process has fewer (NUMBA_NUM_THREADS=1, a one-CPU
machine), the runs are made in a subprocess started with NUMBA_NUM_THREADS=2 (numba allows more
threads than cores when it is set before import), so the test runs, and means the same, anywhere.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import numba
import numpy as np
import pytest
from outputs import h5_datasets
from scenarios import MATERIAL, WEAK_BONDS, lattice_of_fine_grains

CRUSH = """
title = "governed crush"
""" + MATERIAL + WEAK_BONDS + """[contact]
friction = 0.1
""" + lattice_of_fine_grains(19) + """[bed]
prepare = false    # the clusters as packed: this test is about threads, not beds
[piston]
mass = 0.01
drive = "velocity"
table = [[0.0, 20.0]]
[run]
duration = 3e-4
seed = 7
max_overlap = 1.0  # a bookkeeping test, not a test of contact validity
[output]
interval = 2.5e-5
frame_interval = 1e-4
outputs = ["hdf5", "csv"]
"""

#: name: (threads, governed) of a straight run.
STRAIGHT = {"governed": (2, True), "one": (1, False), "two": (2, False)}
#: name: ((threads, governed) until half way, (threads, governed) after the resume).
RESUMED = {"governed_then_one": ((2, True), (1, False)),
           "one_then_governed": ((1, False), (2, True))}
STATE = ("x", "v", "w")
BOND_STATE = ("intact", "break_time", "break_mode", "shear", "rest_length")
CSVS = ("timeseries.csv", "grains.csv", "layers.csv")


def _save_state(sim, path: Path) -> None:
    el, b = sim.elements, sim.bonds
    np.savez(path, **{k: getattr(el, k) for k in STATE},
             **{f"bond_{k}": getattr(b, k) for k in BOND_STATE},
             dissipated=el.dissipated, walls=sim.walls.point, time=sim.time,
             steps=sim.step_count, builds=sim.pairs.builds)


def _execute(root) -> None:
    """Make every run of the module docstring in ``root`` (which holds crush.toml): each run's
    outputs in root/<name>/, its final state in root/<name>.npz, and the steps the governor ran on
    each thread count in root/governor.json."""
    import granfrag as gf
    from granfrag.engine.governor import ThreadGovernor
    from granfrag.engine.simulation import SERIAL_BELOW
    from granfrag.io.run import run_with_outputs
    from granfrag.io.resume import load_setup, resume_with_outputs
    from granfrag.io.signals import StopFlag

    root = Path(root)
    scn = gf.load_scenario(root / "crush.toml")
    half = scn.run.duration / 2.0
    usage: dict[str, dict[int, int]] = {}
    current = {"name": None}
    original = ThreadGovernor.record

    def record(self, threads, steps, wall_s):
        counts = usage.setdefault(current["name"], {})
        counts[threads] = counts.get(threads, 0) + steps
        return original(self, threads, steps, wall_s)

    def configure(sim, threads, governed):
        numba.set_num_threads(threads)
        sim.serial_below = SERIAL_BELOW if governed else 0

    ThreadGovernor.record = record
    try:
        for name, how in STRAIGHT.items():
            current["name"] = name
            setup = gf.build_simulation(scn)
            configure(setup.simulation, *how)
            res = run_with_outputs(setup, root / name, handle_signals=False)
            assert res.status == "finished", res.message
            _save_state(setup.simulation, root / f"{name}.npz")
        for name, (before, after) in RESUMED.items():
            current["name"] = name + ":before"
            setup = gf.build_simulation(scn)
            configure(setup.simulation, *before)
            flag = StopFlag()

            def stop_half_way(rec):
                if rec.sim.time >= half - rec.sim.dt:  # the sample nearest to 150 us
                    flag.request("SIGTERM")

            res = run_with_outputs(setup, root / name, stop_half_way, stop=flag,
                                   handle_signals=False)
            assert res.status == "terminated" and res.checkpoint is not None, res.message
            current["name"] = name + ":after"
            loaded = load_setup(root / name / "checkpoint.h5")
            stopped_at = loaded[0].simulation.time
            configure(loaded[0].simulation, *after)
            res = resume_with_outputs(root / name, handle_signals=False, loaded=loaded)
            assert res.status == "finished", res.message
            _save_state(loaded[0].simulation, root / f"{name}.npz")
            usage[name + ":stopped_at"] = {0: stopped_at}
    finally:
        ThreadGovernor.record = original
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    (root / "governor.json").write_text(json.dumps(usage))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("governed")
    (root / "crush.toml").write_text(CRUSH)
    if numba.config.NUMBA_NUM_THREADS >= 2:
        _execute(root)
    else:  # one thread here: make the runs where numba has two (module docstring)
        env = dict(os.environ, NUMBA_NUM_THREADS="2")
        code = (f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
                f"import test_governed_runs as t; t._execute({str(root)!r})")
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, timeout=600)
        assert done.returncode == 0, done.stdout + done.stderr
    usage = {name: {int(k): v for k, v in counts.items()}
             for name, counts in json.loads((root / "governor.json").read_text()).items()}
    return root, usage



def _same_outputs(a: Path, b: Path) -> None:
    for name in CSVS:
        assert (a / name).read_bytes() == (b / name).read_bytes(), (b.name, name)
    ha, hb = h5_datasets(a / "results.h5"), h5_datasets(b / "results.h5")
    assert sorted(ha) == sorted(hb), b.name
    for k in ha:
        assert np.array_equal(ha[k], hb[k], equal_nan=np.asarray(ha[k]).dtype.kind == "f"), \
            (b.name, k)


def _same_state(a: Path, b: Path) -> None:
    sa, sb = np.load(a), np.load(b)
    assert sorted(sa.files) == sorted(sb.files)
    for k in sa.files:
        if k != "builds":  # a resumed run counts its neighbour builds anew from the checkpoint
            assert np.array_equal(sa[k], sb[k], equal_nan=sa[k].dtype.kind == "f"), (b.name, k)


def test_governed_runs_use_both_thread_counts(runs):
    """Every step of a governed run goes through the governor, and both counts run slices; the
    fixed counts never enter it."""
    root, usage = runs
    steps = json.loads((root / "governed" / "run.json").read_text())["steps"]
    assert steps == 1699 and json.loads((root / "governed" / "run.json").read_text())[
        "elements"] == 1083
    governed = usage["governed"]
    assert set(governed) == {1, 2} and sum(governed.values()) == steps
    assert min(governed.values()) >= 4  # at least a probe of min_steps on the count not chosen
    for name in ("one_then_governed:after", "governed_then_one:before"):
        assert set(usage[name]) == {1, 2}, name
    for name in ("one", "two", "governed_then_one:after", "one_then_governed:before"):
        assert name not in usage, name  # the fixed counts never ran a governed slice


def test_governed_run_equals_fixed_thread_counts(runs):
    root, _ = runs
    state = np.load(root / "governed.npz")
    assert np.count_nonzero(state["bond_intact"] == 0) > 200  # the bed really breaks
    assert state["builds"] > 1  # and its neighbour list was rebuilt
    for name in ("one", "two"):
        _same_state(root / "governed.npz", root / f"{name}.npz")
        _same_outputs(root / "governed", root / name)


@pytest.mark.parametrize("name", sorted(RESUMED))
def test_stopped_and_resumed_on_another_count_equals_the_governed_run(runs, name):
    root, usage = runs
    stopped_at = usage[name + ":stopped_at"][0]
    # half way: the flag is set at the sample of 150 us, the run stops at the next (175 us)
    assert stopped_at == pytest.approx(1.75e-4, abs=2e-7)
    with h5py.File(root / name / "results.h5") as f:
        breaks = f["breaks/time"][()]
    assert breaks.min() < stopped_at < breaks.max()  # bonds break on both sides of the stop
    assert json.loads((root / name / "run.json").read_text())["status"] == "finished"
    _same_state(root / "governed.npz", root / f"{name}.npz")
    _same_outputs(root / "governed", root / name)

"""granfrag chooses numba's threading layer itself (issue 13), and small systems step on one thread."""
import json
import os
import subprocess
import sys

import numba
import numpy as np
import pytest

import granfrag as gf
from granfrag import threads
from granfrag.engine.simulation import _threads_for


def _two_spheres():
    b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81))
    mat = b.add_material(gf.Material(1e9, 0.25, 2500.0))
    b.add_elements([[0.0, 0.0, 1.1e-3], [0.0, 0.0, 3.3e-3]], 1e-3, material=mat)
    b.add_plane((0, 0, 0), (0, 0, 1), gf.Material(200e9, 0.3, 7800.0))
    return b.build(dt="auto")


def test_the_chosen_layer_is_the_one_in_use():
    sim = _two_spheres()
    sim.serial_below = 0  # launch numba's threads through a parallel kernel
    sim.step(3)
    chosen = threads.describe()
    assert chosen["threading_layer"] in threads.LAYERS
    assert numba.threading_layer() == chosen["threading_layer"] == chosen["in_use"]
    if threads.ENV not in os.environ and "NUMBA_THREADING_LAYER" not in os.environ:
        expected = next(layer for layer in threads.PREFERENCE if threads.available(layer))
        assert chosen["threading_layer"] == expected
        assert chosen["chosen_by"] == "granfrag default"


_PROBE = ("import json, numba, granfrag as gf, numpy as np\n"
          "from granfrag.engine.integrator import kick_drift\n"
          "z = np.zeros((4, 3)); o = np.ones(4)\n"
          "kick_drift(z, z.copy(), z.copy(), z.copy(), z.copy(), o, o, 0.0, 0.0, z.copy(),\n"
          "           z.copy(), z.copy())\n"
          "print(json.dumps([numba.threading_layer(), gf.threads.describe()]))\n")


def _probe(**env):
    """Run _PROBE in a fresh interpreter with this environment, less the variables granfrag sets
    (this process imported granfrag, which set them), plus ``env``."""
    drop = (threads.ENV, "NUMBA_THREADING_LAYER", *threads.OMP_DEFAULTS)
    full = {k: v for k, v in os.environ.items() if k not in drop}
    full.update(env)
    return subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, env=full)


@pytest.mark.skipif(not threads.available("workqueue"), reason="no workqueue layer")
def test_override_by_environment():
    res = _probe(GRANFRAG_THREADING_LAYER="workqueue", NUMBA_THREADING_LAYER="omp")
    assert res.returncode == 0, res.stderr
    in_use, described = json.loads(res.stdout.strip().splitlines()[-1])
    assert in_use == "workqueue"
    assert described["chosen_by"] == threads.ENV


@pytest.mark.skipif(not threads.available("omp"), reason="no OpenMP layer")
@pytest.mark.parametrize("user, expected", [
    ({}, {"omp_wait_policy": "passive", "gomp_spincount": "300000", "wait_advice": None}),
    ({"OMP_WAIT_POLICY": "active"}, {"omp_wait_policy": "active", "gomp_spincount": None}),
    ({"GOMP_SPINCOUNT": "0"}, {"omp_wait_policy": None, "gomp_spincount": "0",
                               "wait_advice": None})])
def test_openmp_defaults_only_where_the_user_set_neither(user, expected):
    """Passive waiting after a 300,000-spin wait is granfrag's default; a user's own OpenMP wait
    setting (either variable) is kept as it is, without the other added to it.  What run.json
    records (threads.describe) carries the advice for an active wait without a spin count."""
    res = _probe(GRANFRAG_THREADING_LAYER="omp", **user)
    assert res.returncode == 0, res.stderr
    _, described = json.loads(res.stdout.strip().splitlines()[-1])
    assert {k: described[k] for k in expected} == expected
    if user == {"OMP_WAIT_POLICY": "active"}:
        assert "GOMP_SPINCOUNT=300000" in described["wait_advice"]


def test_unknown_layer_is_a_clear_error():
    res = _probe(GRANFRAG_THREADING_LAYER="pthreads")
    assert res.returncode != 0
    assert "GRANFRAG_THREADING_LAYER = 'pthreads': must be one of omp, tbb, workqueue" in res.stderr


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 numba threads")
def test_small_systems_run_on_one_thread_and_restore_the_count():
    before = numba.get_num_threads()
    with _threads_for(10, serial_below=2000):
        assert numba.get_num_threads() == 1
    assert numba.get_num_threads() == before
    with _threads_for(5000, serial_below=2000):
        assert numba.get_num_threads() == before
    sim = _two_spheres()
    sim.step(10)
    assert numba.get_num_threads() == before


def test_governor_follows_the_faster_count_and_probes_the_other():
    """Synthetic slice timings: 2 threads at 1,000 steps/s, 1 thread at 3,000 (a busy machine):
    the governor moves to 1 thread, spends 1 slice in 16 (a quarter long) probing 2, aims its
    slices at target_s, and comes back to 2 threads when they become the faster."""
    from granfrag.engine.governor import ThreadGovernor

    speed = {1: 3000.0, 2: 1000.0}
    g = ThreadGovernor(2, target_s=0.02, probe_every=16)
    used = []
    for _ in range(64):
        t, k = g.next_slice(10**9)
        g.record(t, k, k / speed[t])
        used.append((t, k))
    assert g.current == 1
    late = used[32:]
    assert sum(t == 2 for t, _ in late) == 2                     # slices 48 and 64 probe
    assert all(k == 60 for t, k in late if t == 1)                # 0.02 s x 3000 steps/s
    assert all(k == 15 for t, k in late if t == 2)                # a quarter slice
    speed = {1: 1000.0, 2: 4000.0}                                # the machine is idle again
    for _ in range(160):
        t, k = g.next_slice(10**9)
        g.record(t, k, k / speed[t])
    assert g.current == 2
    t, k = g.next_slice(5)
    assert k <= 5                                                 # never past the run's end


def test_governor_does_not_count_a_first_slice_with_one_off_costs():
    """The first call of a simulation's kernels costs about 50 ms of dispatch.  Counted, that
    first slice (a 1-thread probe) made 1 thread look 40 times slower than it is, and the governor
    stayed on the slower 2 threads for seconds; it moves to 1 thread at its first comparison."""
    from granfrag.engine.governor import ThreadGovernor

    speed = {1: 3000.0, 2: 1000.0}
    g = ThreadGovernor(2, target_s=0.02, probe_every=16)
    used = []
    for s in range(5):
        t, k = g.next_slice(10**9)
        g.record(t, k, k / speed[t] + (0.05 if s == 0 else 0.0))
        used.append(t)
    assert used[:4] == [1, 1, 2, 2]
    assert g.rate[1] == pytest.approx(3000.0) and g.rate[2] == pytest.approx(1000.0)
    assert g.current == 1 and used[4] == 1


def test_governor_keeps_four_steps_a_slice_when_a_step_outlasts_it():
    """A large body whose step (25 ms on 2 threads, 40 ms on 1) is longer than a 20 ms slice: a
    slice still has min_steps = 4 steps (each compiled call pays its first step's kick-drift pass
    and its dispatch), a probe has as many (both counts measured alike), and probes come once in
    64 slices instead of 16, so they stay 1/64 of the steps."""
    from granfrag.engine.governor import ThreadGovernor

    step_s = {1: 0.040, 2: 0.025}
    g = ThreadGovernor(2, target_s=0.02, probe_every=16)
    used = []
    for _ in range(1 + 256):
        t, k = g.next_slice(10**9)
        g.record(t, k, k * step_s[t])
        used.append((t, k))
    assert g.current == 2 and g.slice_steps == 4 and g.probe_period() == 64
    # first probe and first slice, each twice: a count's first slice is not counted
    assert used[:4] == [(1, 4), (1, 4), (2, 8), (2, 8)]
    assert all(k == 4 for _, k in used[4:])
    assert [s + 1 for s, (t, _) in enumerate(used) if t == 1][2:] == [64, 128, 192, 256]


def test_governed_run_gives_the_bits_of_a_fixed_thread_count():
    """A system above serial_below stepped under the governor equals the same system stepped on
    one thread throughout, bit for bit (the governor changes only the speed)."""
    def run(governed):
        sim = _two_spheres()
        sim.serial_below = 1 if governed else 0
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS if governed else 1)
        try:
            for _ in range(5):
                sim.step(200)
        finally:
            numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        return sim
    a, b = run(True), run(False)
    if numba.config.NUMBA_NUM_THREADS > 1:
        assert a._governor is not None and a._governor.slices > 5
    np.testing.assert_array_equal(a.elements.x, b.elements.x)
    np.testing.assert_array_equal(a.elements.v, b.elements.v)
    assert a.step_count == b.step_count == 1000


@pytest.mark.parametrize("environ, warned", [
    ({"OMP_WAIT_POLICY": "active"}, True),
    ({"OMP_WAIT_POLICY": "ACTIVE "}, True),
    ({"OMP_WAIT_POLICY": "active", "GOMP_SPINCOUNT": "300000"}, False),
    ({"OMP_WAIT_POLICY": "passive", "GOMP_SPINCOUNT": "300000"}, False),
    ({}, False),
])
def test_info_warns_of_an_active_wait_without_a_spin_count(environ, warned):
    advice = threads.wait_advice(environ)
    assert (advice is not None) == warned
    if warned:
        assert "GOMP_SPINCOUNT=300000" in advice and "0.64-0.70" in advice

"""engine/work_queue.py: items shared among threads at run time, each taken exactly once."""
import json
import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from numba import njit, prange

from granfrag.engine.work_queue import WORKERS, take


@njit(parallel=True)
def _share(n_items, cost):
    """Each worker takes items until none is left; returns how often each item was taken and
    which worker took it.  ``cost[item]`` iterations of busy work make the items unequal."""
    taken = np.zeros(1, dtype=np.int64)
    times = np.zeros(n_items, dtype=np.int64)
    worker_of = np.full(n_items, -1, dtype=np.int64)
    spin = np.zeros(WORKERS)
    for worker in prange(WORKERS):
        item = take(taken)
        while item < n_items:
            times[item] += 1
            worker_of[item] = worker
            for k in range(cost[item]):
                spin[worker] += np.sin(k * 1e-3)
            item = take(taken)
    # (read through take: a plain taken[0] after the loop reads the zero it was made with)
    return times, worker_of, take(taken), spin.sum()


@njit
def _counter_values(calls):
    counter = np.zeros(1, dtype=np.int64)
    out = np.empty(calls, dtype=np.int64)
    for c in range(calls):
        out[c] = take(counter)
    return out, counter[0]


def test_take_returns_the_count_before_it_adds_one():
    values, final = _counter_values(5)
    assert values.tolist() == [0, 1, 2, 3, 4]
    assert final == 5


@pytest.mark.parametrize("threads", [1, 2])
def test_every_item_is_taken_exactly_once_whatever_the_thread_count(threads):
    cost = np.where(np.arange(200) < 100, 2000, 20)  # the first half costs 100 times more
    before = numba.get_num_threads()
    numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
    try:
        times, worker_of, counter, _ = _share(200, cost)
    finally:
        numba.set_num_threads(before)
    assert times.tolist() == [1] * 200
    assert np.all((worker_of >= 0) & (worker_of < WORKERS))
    # every worker takes one item past the last to learn that none is left
    assert counter == 200 + WORKERS


def test_a_process_of_more_threads_than_64_gets_a_worker_a_thread(tmp_path):
    """More than 64 threads (numba launches them on any machine): the loop runs over one worker
    a thread, each of which takes one item past the last, every item once, and the kernels of
    that worker count go into a kernel folder of their own."""
    threads = max(72, numba.config.NUMBA_NUM_THREADS + 8)
    script = (
        "import json, numba, numpy as np\n"
        "from granfrag import kernel_cache\n"
        "from granfrag.engine.work_queue import WORKERS\n"
        "from test_work_queue import _share\n"
        "times, worker_of, counter, _ = _share(200, np.full(200, 20))\n"
        "print(json.dumps({'workers': WORKERS, 'counter': int(counter),\n"
        "                  'times': sorted(set(times.tolist())), 'top': int(worker_of.max()),\n"
        "                  'folder': kernel_cache.folder_name(),\n"
        "                  'cache_dir': numba.config.CACHE_DIR}))\n")
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads), OMP_WAIT_POLICY="passive",
               GOMP_SPINCOUNT="0", NUMBA_CACHE_DIR=str(tmp_path),
               PYTHONPATH=os.pathsep.join([os.path.dirname(__file__),
                                           os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["workers"] == threads
    assert got["counter"] == 200 + threads
    assert got["times"] == [1]
    assert 0 <= got["top"] < threads
    from granfrag import kernel_cache
    assert kernel_cache.FOLDER_NAME.fullmatch(got["folder"])
    assert got["folder"] != kernel_cache.folder_name()
    assert got["cache_dir"] == str(tmp_path / got["folder"])

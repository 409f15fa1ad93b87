"""engine/work_queue.py: items shared among threads at run time, each taken exactly once."""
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

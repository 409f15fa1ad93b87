"""Shared test set-up: makes ``tests/reference.py`` and ``tests/scenarios.py`` importable from every
folder, and gives numba at least two threads on a one-CPU machine.

The tests that compare one and two threads (bit-for-bit determinism, the governor, the serial
cut-off) need a second numba thread, not a second core: two threads time-share one core and must
give the same bits.  numba takes its thread count from ``NUMBA_NUM_THREADS`` once, when it is
imported, and defaults it to the CPUs of the affinity mask (``taskset -c 0`` gives 1); it accepts
a count above the core count only from the environment.  This file is read before any test module
imports granfrag or numba, so it sets ``NUMBA_NUM_THREADS = 2`` there when the default would be
below 2 (the processes the tests start inherit it).  A value the user set is kept as it is.
"""
import os
import sys
import warnings

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

#: numba threads the tests need at the least.
MIN_THREADS = 2


def _usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask, else the CPU count), as numba counts."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


if "NUMBA_NUM_THREADS" not in os.environ and _usable_cpus() < MIN_THREADS:
    if "numba" in sys.modules:  # too late for the environment: say so rather than skip silently
        warnings.warn(f"numba was imported before tests/conftest.py could give it {MIN_THREADS} "
                      f"threads: the two-thread tests skip; set NUMBA_NUM_THREADS={MIN_THREADS}")
    os.environ["NUMBA_NUM_THREADS"] = str(MIN_THREADS)

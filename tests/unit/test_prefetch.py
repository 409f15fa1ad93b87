"""engine.prefetch: hints that change no value, reach the machine code, and may point past an array."""
import doctest
import os
import platform

import numpy as np
import pytest
from numba import njit

from granfrag.engine import prefetch
from granfrag.engine.prefetch import prefetch_read, prefetch_write


@njit
def _scaled_copy(a, out, ahead):
    """out = 2 a, asking for the rows ``ahead`` on (past the end near the end)."""
    for k in range(a.shape[0]):
        prefetch_read(a, (k + ahead) * 3)
        prefetch_write(out, (k + ahead) * 3)
        for c in range(3):
            out[k, c] = 2.0 * a[k, c]


@njit
def _sum_of(a, flags):
    s = 0
    for k in range(a.shape[0]):
        prefetch_read(flags, np.uint64(k) + np.uint64(1 << 20))  # far past the end, unsigned
        s += a[k] * flags[k]
    return s


def test_a_prefetched_kernel_computes_what_it_would_without():
    """Every value written equals 2 a exactly, for hints inside, at and far past the array's end."""
    a = np.random.default_rng(1).random((1000, 3))
    for ahead in (0, 1, 16, 10 ** 6):
        out = np.zeros_like(a)
        _scaled_copy(a, out, ahead)
        assert np.array_equal(out, 2.0 * a)
    flags = np.ones(50, dtype=np.uint8)
    assert _sum_of(np.arange(50), flags) == 49 * 50 // 2


def _cpu_flags() -> set:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("flags"):
                    return set(line.split(":", 1)[1].split())
    except OSError:
        pass
    return set()


@pytest.mark.skipif(platform.machine() not in ("x86_64", "AMD64"), reason="x86-64 instructions")
def test_the_hints_reach_the_machine_code():
    """A read hint is emitted as prefetcht0 (all cache levels); a write hint as prefetchw where
    numba compiles for a processor that has it (Linux's cpu flag 3dnowprefetch, with no other
    NUMBA_CPU_NAME than the host's), else as a second prefetcht0."""
    a = np.ones((4, 3))
    _scaled_copy(a, np.zeros_like(a), 1)
    asm = _scaled_copy.inspect_asm(_scaled_copy.signatures[0])
    assert "prefetcht0" in asm
    if "3dnowprefetch" in _cpu_flags() and os.environ.get("NUMBA_CPU_NAME", "host") == "host":
        assert "prefetchw" in asm
    else:
        assert asm.count("prefetcht0") >= 2


def test_the_module_example_runs():
    """The module docstring's example (a hint past the end near the end) gives the sum."""
    failures, tried = doctest.testmod(prefetch, verbose=False)
    assert tried > 0 and failures == 0

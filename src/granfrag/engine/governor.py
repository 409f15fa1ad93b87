"""Run on one thread or on all of them, whichever is measured faster now.

Every stage of a time step is a parallel region, and a region ends only when every thread has
arrived.  On an idle machine that costs microseconds; on a machine shared with other jobs a thread
may wait a whole scheduler time slice for its partner, and two threads can then run slower than
one (benchmarks/bench_busy.py).  The machine's load changes while a run goes on, so no size or
setting chosen in advance is right: the :class:`ThreadGovernor` measures.  The run is cut into
slices of steps of about :attr:`~ThreadGovernor.target_s` seconds; most run on the count that is
faster so far, and one slice in :attr:`~ThreadGovernor.probe_every` (a quarter as long) runs on
the other, so the estimate follows the machine.  A slice has at least
:attr:`~ThreadGovernor.min_steps` steps, even where one step of a large body outlasts the target:
each slice is a compiled call whose first step pays its own kick-drift pass and the call's
dispatch (about 1.5 ms on a 113,491-element block; docs/speed.md, "The thread governor").  A
probe has at least as many steps (so both counts are measured with that cost spread alike), and
probes come more rarely where a quarter slice would be shorter, so they keep to one step in 64.
Each count's speed is an exponential moving average of its slices' steps per second.  A count's
first slice is not counted: it carries one-off costs (the first call of a simulation's kernels is
dispatched in about 50 ms, a dozen steps of the paper's bed), and counted it kept the governor on
the slower count for seconds (docs/speed.md, "The thread governor").

The kernels give the same bits for any thread count, so the governor changes the wall time only,
never a result.
"""
from __future__ import annotations

import math
import time


class ThreadGovernor:
    """Choose between 1 and ``threads`` threads by measured steps per second.

    Parameters
    ----------
    threads : int
        The larger count (numba's thread count), > 1.
    target_s : float
        Wall time of a slice [s].
    probe_every : int
        One slice in this many runs on the count not chosen.
    margin : float
        The other count must be this much faster (relative) to be chosen: no flapping on noise.
    min_steps : int
        Fewest steps in a slice, and in a probe.
    """

    def __init__(self, threads: int, target_s: float = 0.02, probe_every: int = 16,
                 margin: float = 0.05, smoothing: float = 0.3, min_steps: int = 4):
        self.threads = int(threads)
        self.target_s = float(target_s)
        self.probe_every = int(probe_every)
        self.margin = float(margin)
        self.smoothing = float(smoothing)
        self.min_steps = int(min_steps)
        self.rate: dict[int, float | None] = {1: None, self.threads: None}
        self.current = self.threads
        self.slice_steps = 8
        self.slices = 0
        self.unmeasured = {1, self.threads}  # counts whose first slice is still to come

    def _other(self) -> int:
        return 1 if self.current != 1 else self.threads

    def probe_steps(self) -> int:
        """Steps of a probe: a quarter slice, at least ``min_steps``."""
        return max(self.min_steps, self.slice_steps // 4)

    def probe_period(self) -> int:
        """Slices from one probe to the next: ``probe_every``, or more where a probe is longer
        than a quarter slice, so that probes stay about one step in ``4 probe_every``."""
        return max(self.probe_every,
                   math.ceil(4 * self.probe_every * self.probe_steps() / self.slice_steps))

    def run(self, steps: int, advance) -> None:
        """Make ``steps`` steps by ``advance(k)`` in slices, each on the thread count
        :meth:`next_slice` picks, timing each for :meth:`record`; numba's thread count is put back
        afterwards.  The one loop of the simulation's and the rigid clusters' steps."""
        import numba

        threads = numba.get_num_threads()
        remaining = int(steps)
        try:
            while remaining > 0:
                use, k = self.next_slice(remaining)
                numba.set_num_threads(use)
                t0 = time.perf_counter()
                advance(k)
                self.record(use, k, time.perf_counter() - t0)
                remaining -= k
        finally:
            numba.set_num_threads(threads)

    def next_slice(self, remaining: int) -> tuple[int, int]:
        """(threads, steps) of the next slice of a run with ``remaining`` steps left."""
        self.slices += 1
        if self.rate[self._other()] is None or self.slices % self.probe_period() == 0:
            return self._other(), max(1, min(remaining, self.probe_steps()))
        return self.current, max(1, min(remaining, self.slice_steps))

    def record(self, threads: int, steps: int, wall_s: float) -> None:
        """Account a slice of ``steps`` steps that took ``wall_s`` seconds on ``threads`` (a
        count's first slice only marks it as started, see the module docstring)."""
        if threads in self.unmeasured:
            self.unmeasured.discard(threads)
            return
        rate = steps / max(wall_s, 1e-9)
        old = self.rate[threads]
        self.rate[threads] = rate if old is None else old + self.smoothing * (rate - old)
        if threads == self.current and steps >= self.slice_steps:  # a full slice: re-aim its length
            self.slice_steps = max(self.min_steps, min(1 << 20, round(self.target_s * rate)))
        other = self._other()
        if self.rate[other] is not None and self.rate[self.current] is not None and \
                self.rate[other] > (1.0 + self.margin) * self.rate[self.current]:
            self.current = other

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
dispatch (about 1 ms a step on a 113,491-element block, benchmarks/README.md section 4), and a
probe, a quarter slice, stays one step in 64.  Each count's speed is an exponential moving
average of its slices' steps per second.

The kernels give the same bits for any thread count, so the governor changes the wall time only,
never a result.
"""
from __future__ import annotations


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
        Fewest steps in a slice (4: a probe, a quarter slice, is then at least one step).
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

    def _other(self) -> int:
        return 1 if self.current != 1 else self.threads

    def next_slice(self, remaining: int) -> tuple[int, int]:
        """(threads, steps) of the next slice of a run with ``remaining`` steps left."""
        self.slices += 1
        if self.rate[self._other()] is None or self.slices % self.probe_every == 0:
            return self._other(), max(1, min(remaining, self.slice_steps // 4))
        return self.current, max(1, min(remaining, self.slice_steps))

    def record(self, threads: int, steps: int, wall_s: float) -> None:
        """Account a slice of ``steps`` steps that took ``wall_s`` seconds on ``threads``."""
        rate = steps / max(wall_s, 1e-9)
        old = self.rate[threads]
        self.rate[threads] = rate if old is None else old + self.smoothing * (rate - old)
        if threads == self.current and steps >= self.slice_steps:  # a full slice: re-aim its length
            self.slice_steps = max(self.min_steps, min(1 << 20, round(self.target_s * rate)))
        other = self._other()
        if self.rate[other] is not None and self.rate[self.current] is not None and \
                self.rate[other] > (1.0 + self.margin) * self.rate[self.current]:
            self.current = other

"""Two simulations at once on one thread each, against one after the other on two threads.

A capacity measurement crushes one bed at two speeds, and a study runs many beds: on a 2-core
machine they can run one after the other on 2 threads each, or two at a time on 1 thread each
(a study's default plan, granfrag/studies/cluster.py).  Which gives more element-steps per
second depends on what the step is bound by: two compute-bound processes run side by side at
full speed, two that each need most of the shared last-level cache do not.

Each configuration runs in processes of its own (``--worker``), on the same bed, interleaved
over ``--rounds``: ``two_threads`` (one process on 2 threads), ``one_thread`` (one process on 1
thread) and ``side_by_side`` (two 1-thread processes started together).  Beds: ``paper`` (the
paper's 424 grains at rest under the plate, ``bench_step.build_bed``) or ``--state`` a
checkpoint (``Simulation.save``).  Reported per round: each process's time per step, and the
throughput of ``side_by_side`` (the sum of its two processes' steps per second) over that of
``two_threads``: above 1, two at a time on 1 thread each is the faster way through many runs.
Also a control that has no shared state: two numba loops of pure arithmetic, alone and side by
side (1.0: the two cores are truly two).

    .venv/bin/python benchmarks/bench_concurrent.py --rounds 3
    .venv/bin/python benchmarks/bench_concurrent.py --state /tmp/crush.h5

Prints JSON on stdout.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def worker(bed: str, threads: int, steps: int, warmup: int) -> dict:
    """Step ``bed`` (``paper``, ``arithmetic`` or a checkpoint's path) on ``threads`` threads,
    timed from a line on stdin (:func:`_ready`) so that two workers side by side time the same
    window."""
    import numba

    import granfrag  # noqa: F401  (first: it chooses numba's threading layer and wait policy)

    numba.set_num_threads(threads)
    if bed == "arithmetic":
        return _arithmetic()
    if bed == "paper":
        sys.path.insert(0, str(HERE))
        from bench_step import build_bed

        sim = build_bed(424, load=False)
    else:
        from granfrag.engine.simulation import Simulation

        sim = Simulation.load(bed)
    sim.serial_below = 0
    sim.step(warmup)
    _ready()
    start = time.perf_counter()
    sim.step(steps)
    wall = time.perf_counter() - start
    return {"threads": threads, "elements": int(sim.elements.count), "steps": steps,
            "ms_per_step": wall / steps * 1e3,
            "element_steps_per_second": sim.elements.count * steps / wall,
            "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}


def _arithmetic() -> dict:
    """A loop of 100 million sines and products: compute-bound, no memory to share."""
    import numpy as np
    from numba import njit

    @njit
    def spin(n):
        s = 0.0
        for i in range(n):
            s += np.sin(i * 1e-3) * 1.0000001
        return s

    spin(10)
    _ready()
    start = time.perf_counter()
    spin(100_000_000)
    return {"threads": 1, "seconds": time.perf_counter() - start}


def _ready() -> None:
    """Say that the timed part can start, and wait for the word to start it."""
    print("ready", flush=True)
    sys.stdin.readline()


def _together(bed: str, threads: int, steps: int, warmup: int, count: int) -> list[dict]:
    """``count`` workers started at once, each timed from the moment all are ready."""
    procs = [subprocess.Popen([sys.executable, __file__, "--worker", bed, str(threads),
                               str(steps), str(warmup)], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True) for _ in range(count)]
    try:
        for proc in procs:
            if proc.stdout.readline().strip() != "ready":
                raise RuntimeError(f"a worker of {bed!r} stopped before its timed part")
        for proc in procs:
            proc.stdin.write("go\n")
            proc.stdin.flush()
        results = []
        for proc in procs:
            out, _ = proc.communicate()
            if proc.returncode != 0:
                raise RuntimeError(f"worker failed with exit code {proc.returncode}")
            results.append(json.loads(out.strip().splitlines()[-1]))
        return results
    finally:
        for proc in procs:
            if proc.poll() is None:
                proc.kill()


def run_round(bed: str, steps: int, warmup: int, order: list[str]) -> dict:
    """One round: each configuration of ``order`` in turn."""
    out = {}
    for name in order:
        if name == "side_by_side":
            out[name] = _together(bed, 1, steps, warmup, 2)
        else:
            threads = 2 if name == "two_threads" else 1
            out[name] = _together(bed, threads, steps, warmup, 1)[0]
    if bed == "arithmetic":
        alone = out["one_thread"]["seconds"]
        out["side_by_side_over_alone"] = alone / max(r["seconds"] for r in out["side_by_side"])
        return out
    both = sum(1e3 / r["ms_per_step"] for r in out["side_by_side"])
    out["side_by_side_over_two_threads"] = both / (1e3 / out["two_threads"]["ms_per_step"])
    out["two_threads_over_one_thread"] = (out["one_thread"]["ms_per_step"]
                                          / out["two_threads"]["ms_per_step"])
    return out


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--state", default=None, help="a checkpoint (Simulation.save) to step")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--warmup", type=int, default=200)
    p.add_argument("--worker", nargs=4, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.worker:
        bed, threads, steps, warmup = a.worker
        print(json.dumps(worker(bed, int(threads), int(steps), int(warmup))))
        return
    bed = a.state or "paper"
    configurations = ["two_threads", "one_thread", "side_by_side"]
    rounds, control = [], []
    for r in range(a.rounds):
        order = configurations[r % 3:] + configurations[:r % 3]
        rounds.append(run_round(bed, a.steps, a.warmup, order))
        control.append(run_round("arithmetic", 0, 0, ["one_thread", "side_by_side"]))
    ratios = [r["side_by_side_over_two_threads"] for r in rounds]
    print(json.dumps({
        "benchmark": "bench_concurrent.py", "bed": bed, "cpu_count": os.cpu_count(),
        "loadavg_end": os.getloadavg(), "steps": a.steps,
        "side_by_side_over_two_threads_median": statistics.median(ratios),
        "arithmetic_side_by_side_over_alone_median": statistics.median(
            c["side_by_side_over_alone"] for c in control),
        "rounds": rounds, "arithmetic_control": control}, indent=1))


if __name__ == "__main__":
    main()

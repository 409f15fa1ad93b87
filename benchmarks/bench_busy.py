"""Idle against busy, and 1 against 2 threads, in one process, side by side, printed as JSON.

A machine shared with other jobs changes its load by the second, so separate runs cannot be
compared.  Here every configuration advances its own bed by a short slice of steps, in turn, for
``--repeats`` rounds: (threads 1 or 2) x (machine ``idle`` as found, or ``busy``: one extra
CPU-bound process started just before the slice and killed after it).  The figures are the medians
of the rounds, with the load average (os.getloadavg) at each slice.  The beds run on all threads
(``serial_below = 0``); ``--auto`` adds granfrag's own choice as a third count: one thread below
engine.simulation.SERIAL_BELOW, else the thread governor (engine/governor.py).

* ``--beds``: ``paper`` (benchmarks/bench_step.py, 24,168 elements), ``quick`` (the quick
  example's 30 grains, 1,710 elements), ``settle`` (its 30 poured spheres), or ``grains:N``
  (N of the paper's 57-element grains: the size at which 2 threads start to pay).

The threading layer and OMP_WAIT_POLICY are those of the process (granfrag's choice unless
GRANFRAG_THREADING_LAYER / OMP_WAIT_POLICY are set): run this script once per setting.

    python benchmarks/bench_busy.py --beds paper quick settle --repeats 9
    python benchmarks/bench_busy.py --beds grains:1 grains:4 grains:16 grains:53 --no-busy
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def make_bed(name: str):
    """A Simulation for ``name`` (see the module docstring)."""
    if name == "paper":
        from bench_step import build_bed

        return build_bed(424)
    if name.startswith("grains:"):
        from bench_step import build_bed

        return build_bed(int(name.split(":")[1]))
    from bench_threading import quick_bed, settle_bed

    return quick_bed() if name == "quick" else settle_bed()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--beds", nargs="+", default=["paper", "quick", "settle"])
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--slice-s", type=float, default=0.4, help="target wall time of one slice")
    p.add_argument("--no-busy", action="store_true", help="idle only")
    p.add_argument("--auto", action="store_true",
                   help="also run granfrag's own choice (serial below SERIAL_BELOW, else the "
                        "thread governor) as a third count")
    a = p.parse_args()
    import numba

    import granfrag
    from granfrag.engine.simulation import SERIAL_BELOW

    report = {"benchmark": "busy_machine_side_by_side", "cpu_count": os.cpu_count(),
              "threading": None, "repeats": a.repeats, "beds": []}
    machines = ["idle"] if a.no_busy else ["idle", "busy"]
    for name in a.beds:
        sim = make_bed(name)
        sim.serial_below = 0
        n = sim.elements.count
        sim.step(20)
        t0 = time.perf_counter()
        sim.step(20)
        steps = max(10, int(a.slice_s * 20 / (time.perf_counter() - t0)))
        counts = (1, 2, "auto") if a.auto else (1, 2)
        configs = [(m, t) for m in machines for t in counts]
        rates = {c: [] for c in configs}
        loads = {c: [] for c in configs}
        for _ in range(a.repeats):
            for machine, t in configs:
                hog = (subprocess.Popen([sys.executable, "-c", "while True: pass"])
                       if machine == "busy" else None)
                try:
                    if hog:
                        time.sleep(0.05)  # let it start spinning
                    numba.set_num_threads(2 if t == "auto" else t)
                    sim.serial_below = SERIAL_BELOW if t == "auto" else 0
                    loads[(machine, t)].append(os.getloadavg()[0])
                    t0 = time.perf_counter()
                    sim.step(steps)
                    rates[(machine, t)].append(n * steps / (time.perf_counter() - t0))
                finally:
                    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
                    if hog:
                        hog.kill()
                        hog.wait()
        med = {c: statistics.median(v) for c, v in rates.items()}
        bed = {"bed": name, "elements": n, "steps_per_slice": steps,
               "rows": [{"machine": m, "threads": t, "element_steps_per_s": med[(m, t)],
                         "all": rates[(m, t)], "load": loads[(m, t)]} for m, t in configs],
               "two_over_one_idle": med[("idle", 2)] / med[("idle", 1)]}
        if not a.no_busy:
            bed["busy_over_idle_2_threads"] = med[("busy", 2)] / med[("idle", 2)]
            bed["busy_over_idle_1_thread"] = med[("busy", 1)] / med[("idle", 1)]
            bed["two_over_one_busy"] = med[("busy", 2)] / med[("busy", 1)]
        if a.auto:
            bed["auto_over_best_idle"] = med[("idle", "auto")] / max(med[("idle", 1)],
                                                                     med[("idle", 2)])
            if not a.no_busy:
                bed["auto_busy_over_auto_idle"] = med[("busy", "auto")] / med[("idle", "auto")]
                bed["auto_busy_over_2_idle"] = med[("busy", "auto")] / med[("idle", 2)]
        report["beds"].append(bed)
        print(json.dumps({k: v for k, v in bed.items() if k != "rows"}), file=sys.stderr)
    report["threading"] = granfrag.threads.describe()
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()

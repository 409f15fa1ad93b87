"""One large bonded body on 1 and 2 threads, cut into slabs or whole, printed as JSON.

A single fcc block of bonded elements (``--cubes 30``: 113,491 elements, 12 bonds for an interior
element, about 650,000 bonds) rests on a floor under gravity: one bonded cluster, which the bond
pass used to give to one thread.  The same block is built twice in one process, once cut into
slabs (engine/clusters.py, the default ``BLOCK_ELEMENTS``) and once whole, and the four
configurations (layout x threads) run in turn for ``--repeats`` rounds of ``--steps`` steps, so
each sees the same drift of the machine's load; the figures are medians, with the load average
(os.getloadavg) at each measurement.  The final states of every configuration are compared bit by
bit for the cut layout (1 against 2 threads).  Then each stage of the step is timed alone, best of
``--stage-repeats`` calls, twice per configuration (bench_step.stage_times): the minimum shows what
the code does when the machine gives it both cores for a moment.

    python benchmarks/bench_large_body.py --cubes 30 --steps 40 --repeats 5
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import time

import numpy as np


def build_block(cubes: int, block: int):
    import granfrag as gf
    from granfrag.engine import clusters
    from granfrag.geometry.lattice import touching_pairs

    r = 1e-3
    idx = np.arange(2 * cubes + 1)
    i, j, k = (g.ravel() for g in np.meshgrid(idx, idx, idx, indexing="ij"))
    keep = (i + j + k) % 2 == 0
    x = np.column_stack([i[keep], j[keep], k[keep]]) * 2 * r / math.sqrt(2) + [0.0, 0.0, r]
    old = clusters.BLOCK_ELEMENTS
    clusters.BLOCK_ELEMENTS = block
    try:
        b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81),
                             contact=gf.ContactLaw(restitution=0.5, friction=0.1))
        mat = b.add_material(gf.Material(1e9, 0.26, 3600.0))
        law = gf.BondLaw(stiffness="ratio", young_modulus=1.0e9, shear_ratio=0.1,
                         tensile_strength=1.2e3, compressive_strength=3.6e3, cohesion=1.8e3)
        b.add_elements(x, r, material=mat)
        b.add_bonds(touching_pairs(x, r), law)
        b.add_plane((0, 0, 0), (0, 0, 1), gf.Material(200e9, 0.3, 7800.0))
        return b.build(dt=1e-7)
    finally:
        clusters.BLOCK_ELEMENTS = old


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cubes", type=int, default=30)
    p.add_argument("--steps", type=int, default=40)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--block", type=int, default=0, help="slab size (0: BLOCK_ELEMENTS)")
    p.add_argument("--stage-repeats", type=int, default=15, help="best-of for the stage times")
    p.add_argument("--no-governor", action="store_true",
                   help="step on exactly the thread count asked (serial_below = 0), without the "
                        "ThreadGovernor's one-thread probe slices")
    a = p.parse_args()
    import numba

    import granfrag
    from granfrag.engine import clusters

    if a.block:
        clusters.BLOCK_ELEMENTS = a.block
    t0 = time.perf_counter()
    sims = {"slabs": build_block(a.cubes, clusters.BLOCK_ELEMENTS),
            "whole": build_block(a.cubes, 10**12)}
    build_s = time.perf_counter() - t0
    for sim in sims.values():
        if a.no_governor:
            sim.serial_below = 0
        sim.step(2)  # load the kernels, settle caches
    configs = [(layout, t) for layout in sims for t in (1, 2)]
    times = {c: [] for c in configs}
    loads = {c: [] for c in configs}
    for _ in range(a.repeats):
        for layout, t in configs:
            sim = sims[layout]
            numba.set_num_threads(t)
            loads[(layout, t)].append(os.getloadavg()[0])
            t0 = time.perf_counter()
            sim.step(a.steps)
            times[(layout, t)].append(time.perf_counter() - t0)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    # best-of-N time of each stage (bench_step.stage_times): what the code does when the machine
    # gives it both cores for a moment, much less noisy than the median on a shared machine
    import sys

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_step import stage_times

    stages = {}
    for _ in range(2):
        for layout, t in configs:
            numba.set_num_threads(t)
            st = stage_times(sims[layout], repeats=a.stage_repeats)
            key = f"{layout}_{t}"
            stages[key] = ({k: min(v, stages[key][k]) for k, v in st.items()} if key in stages
                           else st)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    same = {}
    for t in (1, 2):  # rerun the cut block from its saved start on t threads, compare
        sim = build_block(a.cubes, clusters.BLOCK_ELEMENTS)
        numba.set_num_threads(t)
        sim.step(a.steps)
        same[t] = (sim.elements.x.copy(), sim.elements.w.copy(), sim.bonds.shear.copy())
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    bits = all(np.array_equal(u, v) for u, v in zip(same[1], same[2]))
    s = sims["slabs"]
    n = s.elements.count
    rows = []
    for layout, t in configs:
        med = statistics.median(times[(layout, t)])
        rows.append({"layout": layout, "threads": t,
                     "element_steps_per_s": n * a.steps / med, "ms_per_step": 1e3 * med / a.steps,
                     "all_ms_per_step": [1e3 * v / a.steps for v in times[(layout, t)]],
                     "load": loads[(layout, t)]})
    rate = {(r["layout"], r["threads"]): r["element_steps_per_s"] for r in rows}
    print(json.dumps({
        "benchmark": "one_large_bonded_body", "elements": n, "bonds": s.bonds.count,
        "clusters": s.clusters.count, "work_units": len(s.clusters.element_start) - 1,
        "phases": len(s.clusters.phase_start) - 1, "block_elements": clusters.BLOCK_ELEMENTS,
        "steps": a.steps, "repeats": a.repeats, "build_s_both": build_s,
        "threading": granfrag.threads.describe(), "cpu_count": os.cpu_count(),
        "speedup_2_over_1": {k: rate[(k, 2)] / rate[(k, 1)] for k in sims},
        "same_bits_1_and_2_threads": bits, "rows": rows, "stage_ms_best": stages,
        "bond_stage_speedup_2_over_1_best": {
            k: stages[f"{k}_1"]["bonds"] / stages[f"{k}_2"]["bonds"] for k in sims},
        "governor": not a.no_governor,
        "note": "medians of alternating rounds; load = 1-min load average before each"},
        indent=2))


if __name__ == "__main__":
    main()

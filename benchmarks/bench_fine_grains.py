"""Element-steps per second of beds of fine grains (R/r = 8 to 10, several hundred elements a
grain) against today's 57-element grains (R/r = 5), at the same number of elements, printed as
JSON (issue 33, point 4).

Every bed is the paper's grain (R = 5.4 mm, E 1 GPa, density 3.6 t/m^3, rate-dependent bonds
with per-area strengths, so the material is the same at every r) in ordered layers in a 64 mm
cylinder, the piston's load rising to 20 kN in 1 ms; the element radius is R / (R/r) and the
number of grains is chosen so that every bed has about ``--elements`` elements, so that the rates
compare the cost of an element, not of a bed size.  dt = "auto" (it scales with r).  Each
configuration runs in its own process; compile (or cache load) is timed apart, as the first
step, and the rate is over the steps after a warm-up, in ``SEGMENTS`` equal parts (the fastest
part is the code's own speed on a shared machine, the whole what a user saw), and per second of
the process's CPU time (with 1 thread, the time it held a core: on a busy machine the rate that
the other processes change least).

    python benchmarks/bench_fine_grains.py                       # R/r = 5, 8, 10, 1 thread
    python benchmarks/bench_fine_grains.py --ratios 5 10 --elements 24000 --threads 2
    python benchmarks/bench_fine_grains.py --crush               # a breaking bed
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

SEGMENTS = 10
GRAIN_RADIUS = 5.4e-3
CYLINDER_RADIUS = 32e-3


def build_bed(ratio: float, elements: int, crush: bool = False):
    """The bed of grains of R/r = ``ratio`` with about ``elements`` elements (module doc)."""
    import granfrag as gf
    from granfrag.geometry.grains import add_grains
    from granfrag.geometry.lattice import sphere_lattice
    from granfrag.geometry.packing import lattice_packing

    r = GRAIN_RADIUS / ratio
    per_grain = len(sphere_lattice(GRAIN_RADIUS, r, "hcp"))
    grains = max(1, round(elements / per_grain))
    packing = lattice_packing(grains, GRAIN_RADIUS, CYLINDER_RADIUS, gap=0.0)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81),
                         contact=gf.ContactLaw(restitution=0.5, friction=0.1))
    material = b.add_material(gf.Material(1.0e9, 0.26, 3600.0))
    weaken = 0.01 if crush else 1.0
    # per-area strengths: F0 = f r^2, f = the paper's per-radius values over its r = 1.08 mm
    f_t, f_c, f_coh = (1.2e3 * 1.08e-3 * weaken / 1.08e-3 ** 2 * r ** 2,
                       3.6e3 * 1.08e-3 * weaken / 1.08e-3 ** 2 * r ** 2,
                       1.8e3 * 1.08e-3 * weaken / 1.08e-3 ** 2 * r ** 2)
    law = gf.BondLaw(stiffness="ratio", young_modulus=1.0e9, shear_ratio=0.1,
                     tensile_strength=f_t, compressive_strength=f_c, cohesion=f_coh)
    add_grains(b, packing.centres, GRAIN_RADIUS, r, material, law, seed=0)
    steel = gf.Material(200e9, 0.3, 7800.0)
    b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), steel, friction=0.0)
    b.add_cylinder(CYLINDER_RADIUS, steel, friction=0.0)
    top = float(packing.centres[:, 2].max()) + GRAIN_RADIUS
    piston = b.add_plane((0.0, 0.0, top), (0.0, 0.0, -1.0), steel, friction=0.0)
    if crush:
        b.set_piston(piston, mass=0.5, times=[0.0], values=[20.0], mode="velocity")
    else:
        b.set_piston(piston, mass=0.5, times=[0.0, 1e-3], values=[0.0, 2.0e4])
    return b.build(dt="auto", max_overlap=2.0), grains, per_grain


def worker(ratio: float, elements: int, threads: int, steps: int, warmup: int,
           crush: bool, lane_elements: int = 0) -> dict:
    import numba

    import granfrag  # noqa: F401
    from granfrag.engine import clusters as cl

    if lane_elements:  # the largest lane template (engine/clusters.py), e.g. the old 256
        cl.LANE_ELEMENTS = lane_elements

    numba.set_num_threads(threads)
    t0 = time.perf_counter()
    sim, grains, per_grain = build_bed(ratio, elements, crush)
    sim.serial_below = 0
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim.step(1)
    t_first = time.perf_counter() - t0  # the kernels' compile or cache load
    sim.step(warmup)
    n = sim.elements.count
    builds0 = sim.pairs.builds
    parts = [steps // SEGMENTS + (s < steps % SEGMENTS) for s in range(SEGMENTS)]
    segment_s, segment_cpu_s = [], []
    for k in parts:
        t0, c0 = time.perf_counter(), time.process_time()
        sim.step(k)
        segment_s.append(time.perf_counter() - t0)
        segment_cpu_s.append(time.process_time() - c0)
    wall = sum(segment_s)
    rates = [n * k / t for k, t in zip(parts, segment_s) if k]
    cpu_rates = [n * k / t for k, t in zip(parts, segment_cpu_s) if k and t > 0]
    clusters = sim.clusters
    return {"R_over_r": ratio, "elements_per_grain": per_grain, "grains": grains,
            "elements": n, "bonds": int(sim.bonds.count),
            "bonds_per_element": sim.bonds.count / n,
            "contact_pairs_listed": int(sim.pairs.count),
            "pairs_per_element": sim.pairs.count / n,
            "clusters": int(clusters.count), "lane_items": int(clusters.lane_items),
            "dt_s": sim.dt, "threads": threads, "steps": steps, "state":
            "crushing" if crush else "loaded", "bonds_broken": int(sim.broken_bond_count),
            "element_steps_per_second": n * steps / wall,
            "best_segment_element_steps_per_second": max(rates),
            "median_segment_element_steps_per_second": statistics.median(rates),
            # per second of this process's CPU time (1 thread: the time it had a core), the
            # rate that a busy machine's other processes change least
            "cpu_element_steps_per_second": n * steps / sum(segment_cpu_s),
            "best_segment_cpu_element_steps_per_second": max(cpu_rates),
            "bond_steps_per_second": sim.bonds.count * steps / wall,
            "wall_time_s": wall, "build_time_s": t_build, "first_step_s": t_first,
            "neighbour_builds_during_run": sim.pairs.builds - builds0,
            "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
            "lane_elements": cl.LANE_ELEMENTS, "loadavg": os.getloadavg()}


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--ratios", type=float, nargs="+", default=[5.0, 8.0, 10.0])
    p.add_argument("--elements", type=int, default=12000)
    p.add_argument("--threads", type=int, nargs="+", default=[1])
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--warmup", type=int, default=50)
    p.add_argument("--crush", action="store_true")
    p.add_argument("--rounds", type=int, default=1, help="repeat every configuration")
    p.add_argument("--lane-elements", type=int, nargs="+", default=[0],
                   help="largest lane template(s) to compare (0: the code's own)")
    p.add_argument("--worker", nargs=7, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.worker:
        ratio, elements, threads, steps, warmup, crush, lanes = a.worker
        print(json.dumps(worker(float(ratio), int(elements), int(threads), int(steps),
                                int(warmup), bool(int(crush)), int(lanes))))
        return
    runs = []
    for k in range(a.rounds):  # configurations interleaved round by round (a shared machine)
        for t in a.threads:
            for lanes in a.lane_elements:
                for ratio in a.ratios:
                    cmd = [sys.executable, __file__, "--worker", str(ratio), str(a.elements),
                           str(t), str(a.steps), str(a.warmup), str(int(a.crush)), str(lanes)]
                    out = subprocess.run(cmd, check=True, capture_output=True, text=True)
                    runs.append(dict(json.loads(out.stdout.strip().splitlines()[-1]), round=k))
    summary = []
    for t in a.threads:
        for lanes in {r["lane_elements"] for r in runs}:
            mine = [r for r in runs if r["threads"] == t and r["lane_elements"] == lanes]
            best = {x: max(r["best_segment_element_steps_per_second"] for r in mine
                           if r["R_over_r"] == x) for x in a.ratios}
            cpu = {x: max(r["cpu_element_steps_per_second"] for r in mine
                          if r["R_over_r"] == x) for x in a.ratios}
            for x in a.ratios:
                one = next(r for r in mine if r["R_over_r"] == x)
                summary.append({"threads": t, "lane_elements": lanes, "R_over_r": x,
                                "elements_per_grain": one["elements_per_grain"],
                                "bonds_per_element": one["bonds_per_element"],
                                "lane_items": one["lane_items"], "grains": one["grains"],
                                "best_element_steps_per_second": best[x],
                                "best_bond_steps_per_second": best[x] * one["bonds_per_element"],
                                "over_R_over_r_5": best[x] / best[5.0] if 5.0 in best else None,
                                "best_cpu_element_steps_per_second": cpu[x],
                                "cpu_over_R_over_r_5": cpu[x] / cpu[5.0] if 5.0 in cpu else None})
    print(json.dumps({"benchmark": "fine_grains", "loadavg": os.getloadavg(),
                      "cpus": os.cpu_count(), "summary": summary, "runs": runs}, indent=1))


if __name__ == "__main__":
    main()

"""Throughput of the granfrag step on the paper's bed (Jiang et al. 2014), printed as JSON.

The bed: 424 grains of radius 5.4 mm, each 57 hcp elements of radius 1.08 mm (24,168 elements), in
ordered layers in a 64 mm cylinder, with the paper's material (E 1 GPa, density 3.6 t/m^3, bond
strengths 1.2 / 3.6 / 1.8 kN, rate-dependent; element friction 0.1, wall friction 0) and
dt = 1e-7 s, a piston on top pushed by a ramping load.  Every configuration runs in its own
process, so its peak memory and its start-up are its own.

    python benchmarks/bench_step.py                       # full bed, 1 and 2 threads
    python benchmarks/bench_step.py --sizes 0.125 0.25 0.5 1 --steps 400
    python benchmarks/bench_step.py --compile             # cold compile vs cached start
    python benchmarks/bench_step.py --crush --warmup 3000 # a bed that is breaking
    python benchmarks/bench_step.py --against 03f84d5 --rounds 5   # side by side with older code

Reported per configuration: element-steps per second in steady state (build, compile and the first
steps excluded) over the whole run and in its fastest and median tenth, the wall time of those
steps, build time, the first step's time (kernel load from
the numba cache, or compilation), import time, peak resident memory, threads, bonds, contacts,
neighbour-list builds, and the cost of one fragment analysis and one VTK frame.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

PAPER_GRAINS = 424
#: The timed steps are timed in this many equal parts (see worker).
SEGMENTS = 10


def build_bed(grains: int, seed: int = 0, crush: bool = False, lanes: bool = True,
              load: bool = True, package: str = "granfrag"):
    """The paper's bed with ``grains`` grains (424 for full size); returns a Simulation
    (``lanes``: see ``SystemBuilder.build``).

    The piston's load rises from 0 to 20 kN in 1 ms (``load``), or stays 0, the plate resting on
    the bed under its weight, so that a bed stepped for long stays as it started (about 17
    neighbour rebuilds every 1000 steps at 1 ms under the load, none at rest).
    ``crush``: bonds 100 times weaker (12 / 36 / 18 N) and the piston driven down at 20 m/s, so
    that after a warm-up the bed is breaking, with many element contacts and neighbour rebuilds.
    ``package``: the package that builds it (``bench_inprocess.py`` builds it with a copy of an
    older commit's as well)."""
    import importlib

    gf = importlib.import_module(package)
    add_grains = importlib.import_module(package + ".geometry.grains").add_grains
    lattice_packing = importlib.import_module(package + ".geometry.packing").lattice_packing

    grain_radius, element_radius, cylinder_radius = 5.4e-3, 1.08e-3, 32e-3
    packing = lattice_packing(grains, grain_radius, cylinder_radius, gap=0.0)
    b = gf.SystemBuilder(gravity=(0.0, 0.0, -9.81),
                         contact=gf.ContactLaw(restitution=0.5, friction=0.1))
    material = b.add_material(gf.Material(1.0e9, 0.26, 3600.0))
    weaken = 0.01 if crush else 1.0
    law = gf.BondLaw(stiffness="ratio", young_modulus=1.0e9, shear_ratio=0.1,
                     tensile_strength=1.2e3 * weaken, compressive_strength=3.6e3 * weaken,
                     cohesion=1.8e3 * weaken)
    add_grains(b, packing.centres, grain_radius, element_radius, material, law, seed=seed)
    steel = gf.Material(200e9, 0.3, 7800.0)
    b.add_plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0), steel, friction=0.0)
    b.add_cylinder(cylinder_radius, steel, friction=0.0)
    top = float(packing.centres[:, 2].max()) + grain_radius
    piston = b.add_plane((0.0, 0.0, top), (0.0, 0.0, -1.0), steel, friction=0.0)
    if crush:
        b.set_piston(piston, mass=0.5, times=[0.0], values=[20.0], mode="velocity")
    elif load:
        b.set_piston(piston, mass=0.5, times=[0.0, 1e-3], values=[0.0, 2.0e4])
    else:
        b.set_piston(piston, mass=0.5, times=[0.0], values=[0.0])
    # (lanes passed only when off: --against runs this with older code, which lacks it)
    return b.build(dt=1e-7, max_overlap=2.0, **({} if lanes else {"lanes": False}))


def _best_of(fn, repeats: int) -> float:
    fn()
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def stage_times(sim, repeats: int = 20) -> dict:
    """Best-of-``repeats`` time [ms] of each stage of one step, called one by one on ``sim``'s state.

    The kernels are called with a zero time step, so the state does not move while it is timed.
    ``walls`` is the gather with the walls minus the gather without them.
    """
    import numpy as np

    from granfrag.engine import bond_pass, contact_pass, gather as gather_pass, integrator, wall_reach
    from granfrag.engine.neighbours import build_pair_list

    el = sim.elements.kernel_args()
    x, v, w, f, t, radius, mass, inertia, material, dissipated, vp, wp = el
    p = sim.pairs
    contact = sim._contact_args()
    b = sim.bonds
    c = sim.clusters
    wa = sim.walls
    n = len(x)
    moved = wall_reach.moved_walls(wa.kind, wa.point, wa.normal, wa.radius, wa.near_geometry,
                                   sim.skin)
    walls = wa.kernel_args()
    no_walls = (tuple(a[:0] for a in walls[:9]) + (np.zeros((n, 0, 3)), np.zeros((n, 0, 3)),
                                                   np.zeros(n, dtype=np.int64), walls[12][:0],
                                                   np.zeros(n, dtype=np.int64), walls[14][:0]))
    pairs = sim._pair_args()
    no_pairs = tuple(a[:0] for a in pairs[:6]) + pairs[6:]

    def gather(walls):
        return gather_pass.gather(el, pairs, walls, moved, sim.gravity, 0.0, contact, 0.0, 0.0,
                                  False, x)

    out = {
        "integration": _best_of(lambda: integrator.kick_drift(
            x, v, w, f, t, mass, inertia, 0.0, 0.0, p.reference_x, vp, wp), repeats),
        "bonds": _best_of(lambda: bond_pass.bond_forces(
            el, b.kernel_args(), c.kernel_args(), contact, no_pairs, sim.time, 0.0), repeats),
        "contacts": _best_of(lambda: contact_pass.contact_forces(el, pairs, contact, 0.0),
                             repeats),
    }
    gather_all = _best_of(lambda: gather(walls), repeats)
    gather_bare = _best_of(lambda: gather(no_walls), repeats)
    out["gather"] = gather_bare
    out["walls"] = max(gather_all - gather_bare, 0.0)
    out["neighbour_build"] = _best_of(lambda: build_pair_list(
        sim.elements.x, sim.elements.radius, sim.skin, sim._bond_lookup, previous=sim.pairs), 3)
    return {k: 1e3 * v for k, v in out.items()}


def worker(fraction: float, threads: int, steps: int, warmup: int, stages: bool = False,
           crush: bool = False) -> dict:
    t0 = time.perf_counter()
    import numba

    import granfrag  # noqa: F401  (kernels load lazily on first call)

    numba.set_num_threads(threads)
    t_import = time.perf_counter() - t0
    grains = max(1, round(PAPER_GRAINS * fraction))
    t0 = time.perf_counter()
    sim = build_bed(grains, crush=crush)
    sim.serial_below = 0  # the thread count asked for, throughout (no serial rule, no governor)
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    sim.step(1)
    t_first = time.perf_counter() - t0
    sim.step(warmup)
    n = sim.elements.count
    builds0 = sim.pairs.builds
    # timed in SEGMENTS equal parts: on a shared machine other tenants only slow a part down, so
    # the fastest part is the code's own speed (as timeit's minimum), the whole run what a user
    # saw at that moment
    parts = [steps // SEGMENTS + (s < steps % SEGMENTS) for s in range(SEGMENTS)]
    segment_s = []
    cpu0 = time.process_time()
    for k in parts:
        t0 = time.perf_counter()
        sim.step(k)
        segment_s.append(time.perf_counter() - t0)
    cpu = time.process_time() - cpu0  # all threads' CPU time: 1 thread, the time it had a core
    wall = sum(segment_s)
    segment_rates = [n * k / t for k, t in zip(parts, segment_s) if k]

    from granfrag.analysis.fragments import analyse_fragments
    from granfrag.io.vtk import write_vtp

    analyse_fragments(sim)
    t0 = time.perf_counter()
    analyse_fragments(sim)
    t_analysis = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        write_vtp(os.path.join(tmp, "frame.vtp"), sim.elements.x,
                  {"radius": sim.elements.radius, "grain": sim.elements.grain,
                   "velocity": sim.elements.v})
        t_frame = time.perf_counter() - t0
    result = {
        "state": "crushing" if crush else "loaded at rest",
        "grains": grains, "elements": n, "bonds": sim.bonds.count,
        "bonds_broken": int(sim.broken_bond_count),
        "contact_pairs_listed": sim.pairs.count, "threads": threads, "steps": steps,
        "element_steps_per_second": n * steps / wall, "wall_time_s": wall,
        "best_segment_element_steps_per_second": max(segment_rates),
        "cpu_element_steps_per_second": n * steps / cpu,
        "median_segment_element_steps_per_second": statistics.median(segment_rates),
        "time_per_step_ms": 1e3 * wall / steps,
        "paper_run_estimate_s": 24168 * 30000 / (n * steps / wall),
        "build_time_s": t_build, "first_step_s": t_first, "import_s": t_import,
        "neighbour_builds_during_run": sim.pairs.builds - builds0,
        "fragment_analysis_s": t_analysis, "vtk_frame_s": t_frame,
        "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    if stages:
        result["stage_ms"] = stage_times(sim)
        result["neighbour_build_every_steps"] = (
            steps / result["neighbour_builds_during_run"]
            if result["neighbour_builds_during_run"] else None)
    return result


def run_worker(fraction, threads, steps, warmup, env=None, stages=False, crush=False) -> dict:
    cmd = [sys.executable, __file__, "--worker", str(fraction), str(threads), str(steps), str(warmup),
           str(int(stages)), str(int(crush))]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def against(ref: str, sizes, threads, steps: int, warmup: int, rounds: int, crush: bool) -> dict:
    """This checkout's step against the code at git ``ref``, side by side: a temporary worktree
    of ``ref`` is put first on PYTHONPATH of every other worker, and the two codes alternate,
    round by round, each first in every other round (each configuration in a fresh process).
    Returns every run and, per configuration, the speed-ups of this code over ``ref``: the ratio
    of the median rates, the median of the round ratios, the ratio of the best runs, and the
    median over the rounds of the ratio of the two runs' fastest tenths (``SEGMENTS``)."""
    root = subprocess.run(["git", "rev-parse", "--show-toplevel"], check=True, text=True,
                          capture_output=True, cwd=os.path.dirname(os.path.abspath(__file__))
                          ).stdout.strip()
    commit = subprocess.run(["git", "rev-parse", ref], check=True, text=True, capture_output=True,
                            cwd=root).stdout.strip()
    with tempfile.TemporaryDirectory() as tmp:
        tree = os.path.join(tmp, "ref")
        subprocess.run(["git", "worktree", "add", "--detach", tree, commit], check=True,
                       capture_output=True, cwd=root)
        try:
            env = dict(os.environ, PYTHONPATH=os.path.join(tree, "src"))
            codes = {"this": None, ref: env}
            for e in codes.values():  # compile (or load) each code's kernels once, untimed
                run_worker(0.125, 1, 2, 0, e)
            runs = []
            for r in range(rounds):
                for f in sizes:
                    for t in threads:
                        order = list(codes.items())
                        if r % 2:  # each code first in every other round
                            order.reverse()
                        for name, e in order:
                            row = run_worker(f, t, steps, warmup, e, crush=crush)
                            runs.append(dict(row, code=name, round=r, load=os.getloadavg()[0]))
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", tree], capture_output=True,
                           cwd=root)
    summary = []
    for f in sizes:
        for t in threads:
            def by_round(key):  # {code: {round: row[key]}} of this configuration
                return {name: {row["round"]: row[key] for row in runs
                               if row["code"] == name and row["threads"] == t
                               and row["grains"] == max(1, round(PAPER_GRAINS * f))}
                        for name in codes}

            whole = by_round("element_steps_per_second")
            cpu = by_round("cpu_element_steps_per_second")
            best_parts = by_round("best_segment_element_steps_per_second")
            rates = {name: list(r.values()) for name, r in whole.items()}
            rate = {name: statistics.median(r) for name, r in rates.items()}
            # on a shared machine other work only slows a run down: the round ratios and the
            # best of each code are the steadier figures
            ratios = [whole["this"][r] / whole[ref][r] for r in sorted(whole["this"])]
            part_ratios = [best_parts["this"][r] / best_parts[ref][r]
                           for r in sorted(best_parts["this"])]
            summary.append({"fraction": f, "threads": t, "this": rate["this"], ref: rate[ref],
                            "speedup": rate["this"] / rate[ref],
                            "median_round_speedup": statistics.median(ratios),
                            "round_speedups": ratios,
                            "best_speedup": max(rates["this"]) / max(rates[ref]),
                            "best_segment_speedup": statistics.median(part_ratios),
                            "best_segment_round_speedups": part_ratios,
                            # per second of CPU time (1 thread: least changed by other work)
                            "cpu_round_speedups": [cpu["this"][r] / cpu[ref][r]
                                                   for r in sorted(cpu["this"])]})
    return {"against": ref, "against_commit": commit, "rounds": rounds, "summary": summary,
            "runs": runs}


def compile_times() -> dict:
    """Start-up with an empty numba cache (compiles every kernel) and then with it filled."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        cold = run_worker(0.125, 1, 5, 0, env)
        warm = run_worker(0.125, 1, 5, 0, env)
    start = lambda r: r["import_s"] + r["build_time_s"] + r["first_step_s"]  # noqa: E731
    return {"cold_start_s": start(cold), "cached_start_s": start(warm),
            "compile_s": start(cold) - start(warm),
            "note": "start = import + build of the 1/8 bed + first step; the build runs the first "
                    "force evaluation, so it is where the kernels are compiled or loaded"}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=float, nargs="+", default=[1.0],
                   help="bed sizes as fractions of the paper's 424 grains")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--steps", type=int, default=300, help="timed steps per configuration")
    p.add_argument("--warmup", type=int, default=20, help="untimed steps after the first")
    p.add_argument("--compile", action="store_true", help="also time a cold and a cached start")
    p.add_argument("--stages", action="store_true", help="also time each stage of the step")
    p.add_argument("--crush", action="store_true",
                   help="time a breaking bed (weak bonds, piston at 20 m/s) after --warmup steps")
    p.add_argument("--against", metavar="REF",
                   help="also run the code at this git ref, alternating with this checkout")
    p.add_argument("--rounds", type=int, default=3, help="alternating rounds with --against")
    p.add_argument("--worker", nargs=6, help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.worker:
        f, t, s, w, st, cr = a.worker
        print(json.dumps(worker(float(f), int(t), int(s), int(w), bool(int(st)), bool(int(cr)))))
        return
    report = {"benchmark": "paper_2014_bed_step", "dt_s": 1e-7, "cpu_count": os.cpu_count()}
    if a.against:
        report["comparison"] = against(a.against, a.sizes, a.threads, a.steps, a.warmup,
                                       a.rounds, a.crush)
    report["runs"] = [run_worker(f, t, a.steps, a.warmup, stages=a.stages, crush=a.crush)
                      for f in a.sizes for t in a.threads]
    if a.compile:
        report["startup"] = compile_times()
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()

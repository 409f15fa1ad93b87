"""Where a bed's step spends its time, thread by thread (Linux ``perf``), and how it scales from
1 to 2 threads in one process.

``--perf`` runs the stepping under ``perf record`` (the ``perf`` of linux-perf, where the kernel
lets a user sample: ``/proc/sys/kernel/perf_event_paranoid`` at 2 or below).  numba's kernels are
JIT code without symbols, so after stepping the worker writes a perf map
(``/tmp/perf-<pid>.map``, the format perf reads for JIT code) from the functions of every
compiled granfrag kernel; the samples of each thread are then counted by function (granfrag's
kernels by name, the rest by library: ``libgomp`` is OpenMP's waiting, ``libpython`` the bed's
build), as shares of that thread's samples.  Without ``--perf``: the steps per second of 1 and
2 threads, interleaved in one process on the same bed (``--pairs`` pairs of ``--steps`` steps,
the order swapped every other pair), and the ratio of each pair.

Beds: ``paper`` (the paper's 424 grains at rest, ``bench_step.build_bed``), ``fine:R`` (R/r = R,
about 24,000 elements, ``bench_fine_grains.build_bed``), or ``--state`` a checkpoint.

    .venv/bin/python benchmarks/bench_profile.py --bed fine:10               # 1 against 2 threads
    .venv/bin/python benchmarks/bench_profile.py --bed fine:10 --perf --threads 2

Prints JSON on stdout.
"""
from __future__ import annotations

import argparse
import bisect
import collections
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def build(bed: str, state: str | None):
    """The simulation to step (module docstring), serial_below off."""
    sys.path.insert(0, str(HERE))
    if state:
        from granfrag.engine.simulation import Simulation

        sim = Simulation.load(state)
    elif bed == "paper":
        from bench_step import build_bed

        sim = build_bed(424, load=False)
    elif bed.startswith("fine:"):
        from bench_fine_grains import build_bed

        sim = build_bed(float(bed.split(":", 1)[1]), 24000)[0]
    else:
        raise SystemExit(f"--bed = {bed!r}: must be paper or fine:R")
    sim.serial_below = 0
    return sim


def scaling(sim, steps: int, pairs: int) -> dict:
    """1 and 2 threads interleaved on ``sim`` (the step's compiled loop, no governor)."""
    import numba

    times = {1: [], 2: []}
    sim._step(steps)
    for k in range(pairs):
        for threads in ((1, 2) if k % 2 == 0 else (2, 1)):
            numba.set_num_threads(threads)
            start = time.perf_counter()
            sim._step(steps)
            times[threads].append((time.perf_counter() - start) / steps * 1e3)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    ratios = [a / b for a, b in zip(times[1], times[2])]
    return {"elements": int(sim.elements.count), "steps_a_call": steps, "pairs": pairs,
            "median_ms_1_thread": statistics.median(times[1]),
            "median_ms_2_threads": statistics.median(times[2]),
            "best_ms_1_thread": min(times[1]), "best_ms_2_threads": min(times[2]),
            "two_over_one_median_of_pairs": statistics.median(ratios)}


def write_perf_map() -> Path:
    """``/tmp/perf-<pid>.map``: start, size and name of every function of the compiled granfrag
    kernels of this process (numba's code libraries), for perf to name JIT samples."""
    import importlib
    import pkgutil

    import granfrag
    from numba.core.registry import CPUDispatcher

    symbols = {}
    for info in pkgutil.walk_packages(granfrag.__path__, "granfrag."):
        if info.name.endswith("__main__") or ".cli" in info.name:
            continue
        try:
            module = importlib.import_module(info.name)
        except Exception:  # a module that needs what this process lacks: no kernels of it
            continue
        for obj in vars(module).values():
            if not isinstance(obj, CPUDispatcher):
                continue
            for compiled in obj.overloads.values():
                library = compiled.library
                llvm_module = (getattr(library, "_shared_module", None)
                               or getattr(library, "_final_module", None))
                if llvm_module is None:
                    continue
                for fn in llvm_module.functions:
                    if fn.is_declaration:
                        continue
                    try:
                        address = library.get_pointer_to_function(fn.name)
                    except Exception:
                        address = 0
                    if address:
                        symbols[address] = fn.name
    path = Path(f"/tmp/perf-{os.getpid()}.map")
    if not symbols:
        raise RuntimeError("no compiled granfrag kernel found to name in the perf map")
    starts = sorted(symbols)
    with path.open("w") as out:
        for a, b in zip(starts, starts[1:] + [starts[-1] + 0x10000]):
            out.write(f"{a:x} {min(b - a, 0x100000):x} {symbols[a]}\n")
    return path


#: Kernels named in the profile (the first of these a JIT symbol contains names its samples).
KERNELS = ("lane_item", "scalar_units", "pair_share", "gather_range", "hertz_mindlin",
           "bond_forces", "gather", "_evaluate_forces", "advance", "kick_drift", "_wall_work",
           "_forward_chunk", "_forward_rows", "_carry_history", "largest_overlap", "rigid")


def _kernel_of(symbol: str) -> str:
    for name in KERNELS:
        if name in symbol:
            return name
    return symbol[:40]


def shares(perf_map: Path, samples: Path, floor: float = 0.004) -> dict:
    """Each thread's samples (``perf script -F tid,ip,dso`` lines) counted by kernel or library,
    as fractions of that thread's samples (threads of under 1,000 samples left out)."""
    table = []
    for line in perf_map.read_text().splitlines():
        start, size, name = line.split(" ", 2)
        table.append((int(start, 16), int(size, 16), name))
    table.sort()
    starts = [row[0] for row in table]
    counts, totals = collections.Counter(), collections.Counter()
    for line in samples.read_text().splitlines():
        parts = line.split()
        if len(parts) < 3:
            continue
        tid, ip, dso = parts[0], int(parts[1], 16), parts[2]
        totals[tid] += 1
        if "perf-" in dso or "unknown" in dso or "JIT" in dso:
            i = bisect.bisect_right(starts, ip) - 1
            inside = i >= 0 and ip < table[i][0] + table[i][1]
            name = _kernel_of(table[i][2]) if inside else "JIT (unnamed)"
        else:
            name = dso.strip("()").split("/")[-1].split(".so")[0]
        counts[(tid, name)] += 1
    out = {}
    for n, (tid, total) in enumerate(sorted(totals.items(), key=lambda kv: -kv[1])):
        if total < 1000:
            continue
        label = "main" if n == 0 else f"worker {n}"
        out[label] = {"samples": total, "shares": {
            name: round(c / total, 4) for (t, name), c in
            sorted(counts.items(), key=lambda kv: -kv[1]) if t == tid and c >= floor * total}}
    return out


def profile(args) -> dict:
    """Run a worker under ``perf record`` and count its samples (module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "perf.data"
        command = ["perf", "record", "-F", str(args.frequency), "-o", str(data), "--",
                   sys.executable, __file__, "--worker", "--bed", args.bed,
                   "--threads", str(args.threads), "--steps", str(args.steps)]
        if args.state:
            command += ["--state", args.state]
        run = subprocess.run(command, capture_output=True, text=True)
        if run.returncode != 0:
            raise SystemExit(f"perf record failed ({run.returncode}): {run.stderr[-2000:]}")
        worker = json.loads(run.stdout.strip().splitlines()[-1])
        script = subprocess.run(["perf", "script", "-i", str(data), "-F", "tid,ip,dso"],
                                capture_output=True, text=True)
        samples = Path(tmp) / "samples.txt"
        samples.write_text(script.stdout)
        perf_map = Path(worker["perf_map"])
        try:
            worker["threads_samples"] = shares(perf_map, samples)
        finally:
            perf_map.unlink(missing_ok=True)
    return worker


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bed", default="paper", help="paper or fine:R (default paper)")
    p.add_argument("--state", default=None, help="a checkpoint (Simulation.save) instead")
    p.add_argument("--perf", action="store_true", help="profile under perf record")
    p.add_argument("--threads", type=int, default=2, help="with --perf (default 2)")
    p.add_argument("--steps", type=int, default=None,
                   help="steps profiled (default 3000), or a call's steps (default 50)")
    p.add_argument("--pairs", type=int, default=16)
    p.add_argument("--frequency", type=int, default=1999, help="perf's samples a second")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    import numba

    import granfrag  # noqa: F401  (first: it chooses numba's threading layer and wait policy)

    if a.worker:  # under perf: build, step, write the map
        numba.set_num_threads(a.threads)
        sim = build(a.bed, a.state)
        sim._step(60)
        start = time.perf_counter()
        sim._step(a.steps)
        wall = time.perf_counter() - start
        print(json.dumps({"bed": a.state or a.bed, "threads": a.threads, "steps": a.steps,
                          "elements": int(sim.elements.count),
                          "lane_items": int(sim.clusters.lane_items),
                          "ms_per_step": wall / a.steps * 1e3,
                          "perf_map": str(write_perf_map())}))
        return
    report = {"benchmark": "bench_profile.py", "bed": a.state or a.bed,
              "loadavg_start": os.getloadavg()}
    if a.perf:
        a.steps = a.steps or 3000
        report["profile"] = profile(a)
    else:
        sim = build(a.bed, a.state)
        report["lane_items"] = int(sim.clusters.lane_items)
        report["scaling"] = scaling(sim, a.steps or 50, a.pairs)
    report["loadavg_end"] = os.getloadavg()
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()

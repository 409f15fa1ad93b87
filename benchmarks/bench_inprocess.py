"""This checkout's step against an older commit's, both in one process, interleaved.

Separate processes on a shared VM differ by more than two codes do: on 2026-12-24 `bench_step.py
--against` gave round ratios from 0.63 to 1.50 for one pair of codes on an idle machine (where
each process's memory lands, and what the host does meanwhile).  Here the commit's package is
copied under the name ``granfrag_ref`` (its modules import each other relatively, so the copy is
a package of its own, with its own kernel cache), the same bed is built once with each code, and
the two are stepped in turn, ``--chunk`` steps at a time, ``--reps`` times each, the order
swapped every other time; reported per thread count are the best and median time of a step and
the median over the interleaved pairs of the speed of this code over the commit's (above 1:
this code is faster).  Whichever bed is built first may sit better in memory: ``--first``
chooses it, and the two orders are worth running (a few per cent, measured).

Beds (from ``bench_step.py``): ``paper`` (the paper's 424 grains under the load ramp, at rest
and few contacts) and ``crush`` (``--grains`` grains, bonds 100 times weaker, the piston at 20
m/s, stepped ``--warmup`` steps first so that the bed is breaking, with contact pairs); or
``--state`` a checkpoint of ``Simulation.save`` (the paper's run saved at 2 ms: a fragmented
bed), loaded by each code.  The two states are hashed at the end: the same bits, or the codes
differ in more than speed.

Each package compiles into its own kernel folder (granfrag/kernel_cache.py: a folder named after
its sources).  The two share one process and so one ``NUMBA_CACHE_DIR``, which numba reads when a
kernel is decorated, and granfrag's ``configure`` (before 2026-12-25; since, it takes the
folder of its own version beside an inherited one) respected one already set: imported one after
the other as they were until 2026-12-24, the second package used the first one's folder, where
numba, which checks only a kernel's own source file, loaded this checkout's stale callers
(``advance``, with whatever bond pass this checkout had when it was cached) whenever only a
callee's file had changed, and the two "codes" were one.  So each package is imported whole (:func:`import_whole`) with the
variable cleared first, and every kernel of it is decorated with its own folder (checked for every cached kernel).  The
states are hashed whole (:func:`state_digest`).

    .venv/bin/python benchmarks/bench_inprocess.py --against 9ed1d80
    .venv/bin/python benchmarks/bench_inprocess.py --against 9ed1d80 --bed crush --grains 106

Prints JSON on stdout.
"""
from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_step import build_bed

ROOT = Path(__file__).resolve().parents[1]


def reference_package(ref: str, into: Path) -> str:
    """Copy the sources of git ``ref`` to ``into/granfrag_ref``; returns the full commit."""
    commit = subprocess.run(["git", "rev-parse", ref], cwd=ROOT, check=True, text=True,
                            capture_output=True).stdout.strip()
    tree = into / "tree"
    subprocess.run(["git", "worktree", "add", "--detach", str(tree), commit], cwd=ROOT,
                   check=True, capture_output=True)
    try:
        shutil.copytree(tree / "src" / "granfrag", into / "granfrag_ref")
    finally:
        subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT,
                       capture_output=True)
    return commit


def import_whole(package: str) -> str:
    """Import ``package`` and every module of it, with ``NUMBA_CACHE_DIR`` cleared first, so that
    its ``kernel_cache.configure`` picks the folder of its own sources and all its kernels are
    decorated with it (module docstring); returns that folder."""
    import pkgutil

    from numba.core import config

    if package in sys.modules:
        raise SystemExit(f"{package} was imported before its kernel folder could be chosen")
    os.environ.pop("NUMBA_CACHE_DIR", None)
    config.CACHE_DIR = ""  # (numba's own copy of the variable, read at each decoration)
    root = importlib.import_module(package)
    for info in pkgutil.walk_packages(root.__path__, package + "."):
        if not info.name.endswith("__main__"):  # (which would run the command line)
            importlib.import_module(info.name)
    folder = os.environ.get("NUMBA_CACHE_DIR", "")
    if not folder:
        raise SystemExit(f"{package}: no kernel folder of its own (an unwritable home?)")
    return folder


def cached_kernels(package: str) -> list:
    """(name, cache folder) of every cached numba kernel in the modules of ``package``."""
    out = []
    for name, module in list(sys.modules.items()):
        if name != package and not name.startswith(package + "."):
            continue
        for attr, value in vars(module).items():
            cache = getattr(value, "_cache", None)
            if getattr(value, "py_func", None) is not None and hasattr(cache, "_cache_path"):
                if getattr(value.py_func, "__module__", None) == name:
                    out.append((f"{name}.{attr}", str(cache._cache_path)))
    return out


def state_digest(sim) -> str:
    """SHA-256 (16 hex digits) of the state that a step changes: the elements' positions,
    velocities, spins, forces, torques and dissipated energies, every bond's springs, force and
    failure records, in C order whatever the arrays' layout."""
    el, b = sim.elements, sim.bonds
    arrays = (el.x, el.v, el.w, el.f, el.t, el.dissipated, b.shear, b.force, b.intact,
              b.break_time, b.break_mode, b.break_fn, b.break_fs, b.break_energy)
    digest = hashlib.sha256()
    for a in arrays:
        digest.update(a.tobytes(order="C"))
    return digest.hexdigest()[:16]


def interleave(sims: dict, chunk: int, reps: int) -> dict:
    """Seconds a step, ``reps`` measurements of ``chunk`` steps per code, taken in turn."""
    names = list(sims)
    samples = {name: [] for name in names}
    for rep in range(reps):
        for name in (names if rep % 2 == 0 else names[::-1]):
            t = time.perf_counter()
            sims[name].step(chunk)
            samples[name].append((time.perf_counter() - t) / chunk)
    return samples


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", required=True, metavar="REF")
    ap.add_argument("--bed", choices=("paper", "crush"), default="paper")
    ap.add_argument("--grains", type=int, default=None, help="default 424 (paper), 106 (crush)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--chunk", type=int, default=20, help="steps a measurement")
    ap.add_argument("--reps", type=int, default=24, help="measurements a code and thread count")
    ap.add_argument("--warmup", type=int, default=None,
                    help="default 30 (paper, --state), 3000 (crush)")
    ap.add_argument("--state", type=Path, default=None, metavar="FILE",
                    help="step this checkpoint (Simulation.save) instead of building --bed, "
                         "e.g. the paper's bed fragmented by its run")
    ap.add_argument("--first", choices=("this", "ref"), default="ref",
                    help="which code's bed is built (allocated) first")
    args = ap.parse_args(argv)
    grains = args.grains or (424 if args.bed == "paper" else 106)
    warmup = args.warmup if args.warmup is not None else (30 if args.bed == "paper" else 3000)
    with tempfile.TemporaryDirectory() as tmp:
        commit = reference_package(args.against, Path(tmp))
        sys.path.insert(0, tmp)
        sys.path.insert(0, str(ROOT / "src"))
        import numba

        order = ("granfrag_ref", "granfrag") if args.first == "ref" else ("granfrag",
                                                                           "granfrag_ref")
        user_cache = os.environ.get("NUMBA_CACHE_DIR")
        folders = {name: import_whole(name) for name in order}
        if user_cache is not None:
            os.environ["NUMBA_CACHE_DIR"] = user_cache
        for name, folder in folders.items():  # (the same folder only for the same sources)
            kernels = cached_kernels(name)
            stray = [k for k, path in kernels if not path.startswith(folder + os.sep)]
            if not kernels or stray:
                raise SystemExit(f"{name}'s kernels are not all cached in its own folder "
                                 f"{folder}: {stray[:5] or 'none found'}")
        if args.state is not None:
            sims = {name: importlib.import_module(f"{name}.engine.simulation").Simulation.load(
                args.state) for name in order}
            warmup = args.warmup if args.warmup is not None else 30  # (compiles, as above)
        else:
            sims = {name: build_bed(grains, crush=args.bed == "crush", package=name)
                    for name in order}
        for sim in sims.values():
            sim.step(warmup)  # compiles (or loads) each code's kernels, and, crushing, breaks
        rows = []
        for threads in args.threads:
            numba.set_num_threads(threads)
            samples = interleave(sims, args.chunk, args.reps)
            this, ref = samples["granfrag"], samples["granfrag_ref"]
            rows.append({"threads": threads,
                         "this_best_ms": min(this) * 1e3, "ref_best_ms": min(ref) * 1e3,
                         "this_median_ms": statistics.median(this) * 1e3,
                         "ref_median_ms": statistics.median(ref) * 1e3,
                         "speedup_median_of_pairs": statistics.median(
                             r / t for r, t in zip(ref, this)),
                         "speedup_best": min(ref) / min(this)})
            print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
        digests = {name: state_digest(sim) for name, sim in sims.items()}
    print(json.dumps({"benchmark": "step of this checkout against a commit, in one process",
                      "against": args.against, "against_commit": commit,
                      "bed": str(args.state) if args.state is not None else args.bed,
                      "grains": grains, "elements": int(sims["granfrag"].elements.count),
                      "warmup_steps": warmup, "chunk": args.chunk, "reps": args.reps,
                      "built_first": order[0], "kernel_folders": folders,
                      "cpu_count": os.cpu_count(),
                      "load": os.getloadavg(), "same_bits": len(set(digests.values())) == 1,
                      "digests": digests, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()

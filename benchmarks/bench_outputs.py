"""Cost of the outputs at the paper's output intervals, printed as JSON.

Runs the paper's bed (examples/paper_2014.toml with an ordered "lattice" packing, which needs no
settling) for ``--steps`` steps twice from the same state: once bare, once through
``run_with_outputs`` (fragment analysis, time series in HDF5 and CSV, grains.csv, VTK and HDF5
frames at the scenario's intervals; the end-of-run figures are timed apart).  The overhead of the
outputs is (with - bare) / bare.

    python benchmarks/bench_outputs.py --steps 3000 --threads 2

``--results-h5 N`` measures results.h5 alone instead, on a synthesised state of N elements (issue
29: the writer needs only arrays, so no bed is prepared; the JSON says so): ``--frames`` frames and
``--samples-per-frame`` samples between them written through the writer of this tree (appended in
place) and through the one of commit ``--before`` (d5b270f: the file copied whole at every write),
each timed, with the bytes each writes (for the copying writer, the copies: the file's size at
each write) and the disk space each needs at its peak (the file and, while it copies, the copy).

    python benchmarks/bench_outputs.py --results-h5 1000000 --frames 13
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def paper_scenario(steps: int):
    from granfrag.scenario import parse_scenario

    data = tomllib.loads((ROOT / "examples" / "paper_2014.toml").read_text())
    data["packing"] = {"kind": "lattice"}
    duration = steps * 1e-7
    data["run"]["duration"] = duration
    # keep the scenario's output intervals; snapshots (3-D figures) only at the start and end
    data["output"]["snapshot_times"] = [0.0, duration]
    return parse_scenario(data, ROOT / "examples" / "paper_2014.toml"), data["output"]


def synthetic_setup(n: int, grains: int):
    """A Setup-like state of ``n`` elements in ``grains`` grains: what HDF5Writer reads."""
    from types import SimpleNamespace as NS

    import numpy as np

    rng = np.random.default_rng(1)
    el = NS(count=n, grain=np.repeat(np.arange(grains), n // grains + 1)[:n],
            radius=np.full(n, 1e-3), mass=np.full(n, 1e-5), x=rng.random((n, 3)),
            v=rng.random((n, 3)))
    b = 4 * n
    bonds = NS(count=b, i=rng.integers(0, n, b), j=rng.integers(0, n, b), break_time=np.zeros(b),
               break_fn=np.zeros(b), break_fs=np.zeros(b), break_mode=np.zeros(b, np.int8))
    sim = NS(elements=el, bonds=bonds, time=0.0,
             broken_bonds=lambda: {k: np.zeros(0, dtype=np.int64 if k in ("bond", "i", "j", "grain")
                                                else np.float64)
                                   for k in ("bond", "i", "j", "grain", "time", "fn", "fs")})
    setup = NS(simulation=sim, grains=NS(count=grains, grain_ids=np.arange(grains),
                                         grain_radius=4e-3),
               packing=NS(centres=rng.random((grains, 3)), fraction=0.6),
               scenario=NS(raw={"title": "synthetic"}, container=NS(diameter=0.2)),
               piston_start=0.1)
    report = NS(intact_fraction=np.ones(grains), fragment_count=np.ones(grains, np.int64),
                largest_fraction=np.ones(grains), detached=np.zeros(grains, np.int64),
                element_fragment=np.zeros(n, np.int64))
    return setup, report


def writer_of(commit: str):
    """The HDF5Writer class of ``commit``'s src/granfrag/io/hdf5.py (read with git show)."""
    import subprocess

    src = subprocess.run(["git", "show", f"{commit}:src/granfrag/io/hdf5.py"], cwd=ROOT,
                         check=True, capture_output=True, text=True).stdout
    src = src.replace("from ..atomic import", "from granfrag.atomic import")
    space: dict = {"__name__": f"hdf5_{commit}"}
    exec(compile(src, f"{commit}:hdf5.py", "exec"), space)  # noqa: S102 - a benchmark's own input
    return space["HDF5Writer"]


def bench_results_h5(n: int, frames: int, per_frame: int, before: str, folder: Path) -> dict:
    import os

    import numpy as np

    from granfrag.io.hdf5 import HDF5Writer
    from granfrag.io.reporters.series import SERIES

    grains = max(1, n // 57)
    setup, report = synthetic_setup(n, grains)
    sim = setup.simulation
    intact = np.zeros(n, np.int64)
    out = {}
    for label, cls, kw in (("before", writer_of(before), {}),
                           ("after", HDF5Writer, {"columns": dict(SERIES)})):
        path = folder / f"{label}.h5"
        sizes, flush_s = [], []
        t0 = time.perf_counter()
        w = cls(path, setup, "bench", **kw)
        sizes.append(path.stat().st_size)
        for k in range(frames):
            for q in range(per_frame if k else 1):
                sim.time = (k - 1 + (q + 1) / per_frame) * 1e-4 if k else 0.0
                row = {c: float(q) for c, _ in SERIES}
                row["time"] = sim.time
                before_rows = w.buffered
                w.sample(row, dict(SERIES), report)
                if w.buffered < before_rows + 1:  # the writer flushed
                    sizes.append(path.stat().st_size)
            sim.elements.x += 1e-6
            t = time.perf_counter()
            w.frame(k, sim, report, intact)
            flush_s.append(time.perf_counter() - t)
            sizes.append(path.stat().st_size)
        w.finish(sim, "finished", breaks=True)
        sizes.append(path.stat().st_size)
        total = time.perf_counter() - t0
        final = path.stat().st_size
        copying = label == "before"
        written = (sum(sizes[:-1]) + final) if copying else final  # each write copies the file
        out[label] = {"writer": f"{before}: copies the file whole at each write" if copying
                      else "this tree: appends in place (SWMR)", "total_s": total,
                      "frame_write_s": flush_s, "last_frame_write_s": flush_s[-1],
                      "file_bytes": final, "bytes_written": written,
                      "peak_disk_bytes": 2 * final if copying else final}
        os.unlink(path)
    out["speedup_total"] = out["before"]["total_s"] / out["after"]["total_s"]
    out["bytes_written_ratio"] = out["before"]["bytes_written"] / out["after"]["bytes_written"]
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--results-h5", type=int, default=0, metavar="N",
                   help="measure results.h5 alone on a synthesised state of N elements")
    p.add_argument("--frames", type=int, default=13)
    p.add_argument("--samples-per-frame", type=int, default=10)
    p.add_argument("--before", default="d5b270f")
    p.add_argument("--dir", default=None, help="folder for the files (default: a temporary one)")
    a = p.parse_args()
    if a.results_h5:
        import os

        with tempfile.TemporaryDirectory(dir=a.dir) as d:
            res = bench_results_h5(a.results_h5, a.frames, a.samples_per_frame, a.before, Path(d))
        print(json.dumps({
            "benchmark": "results_h5_writer", "elements": a.results_h5,
            "grains": max(1, a.results_h5 // 57), "frames": a.frames,
            "samples_per_frame": a.samples_per_frame,
            "state": "synthesised (random positions and velocities; the writer needs only "
                     "arrays, so no bed was prepared)",
            "loadavg": os.getloadavg(), **res}, indent=2))
        return
    import numba

    numba.set_num_threads(a.threads)
    from granfrag.io.reporters.figures import Figures
    from granfrag.io.run import run_with_outputs
    from granfrag.scenario import build_simulation

    scn, output = paper_scenario(a.steps)
    bare = build_simulation(scn).simulation
    bare.step(1)
    t0 = time.perf_counter()
    bare.run(steps=a.steps)
    t_bare = time.perf_counter() - t0

    setup = build_simulation(scn)
    setup.simulation.step(1)
    timings = {}
    draw = Figures.draw

    def timed_draw(self, moment, stop):
        t = time.perf_counter()
        failed = draw(self, moment, stop)
        timings["figures_s"] = time.perf_counter() - t
        return failed

    Figures.draw = timed_draw
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        result = run_with_outputs(setup, out)
        t_out = time.perf_counter() - t0
    n = bare.elements.count
    print(json.dumps({
        "benchmark": "paper_2014_outputs", "threads": a.threads, "steps": a.steps, "elements": n,
        "output": {k: output[k] for k in ("interval", "frame_interval")},
        "status": result.status, "bare_s": t_bare, "with_outputs_s": t_out,
        "figures_s": timings.get("figures_s"),
        "overhead_fraction": (t_out - t_bare) / t_bare,
        "overhead_fraction_without_figures": (t_out - timings.get("figures_s", 0.0) - t_bare) / t_bare,
        "element_steps_per_second_bare": n * a.steps / t_bare,
    }, indent=2))


if __name__ == "__main__":
    main()

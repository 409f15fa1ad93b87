"""The first compile of `make demo` (`granfrag run examples/quick.toml`) with an empty kernel cache.

For each mode, a fresh ``XDG_CACHE_HOME`` (so an empty kernel cache and bed cache): the cold run's
wall time, then, with the kernels now cached and the bed cache emptied again, a warm run's; the
compile is the difference (the bed is prepared and the load run in both).  Modes:

* ``serial``: ``GRANFRAG_WARMUP=0``, the kernels compile one after the other as they first run
  (before issue 31);
* ``parallel``: the default, the phase "compiling the kernels" (granfrag/warmup.py), its parts
  compiled in two processes, each as soon as the parts it loads are done; its own duration is
  read from its end line, with each part's CPU seconds.

On a busy machine wall times say little: ``compile_cpu_s`` is the CPU time of the cold run less
the warm one's (all processes), and ``idle_two_core_estimate_s`` what the phase would last on two
idle cores: the parts' CPU times scheduled as the warm-up schedules them (two workers, each part
once the parts it depends on are done, in the order of ``warmup._PARTS``).

    .venv/bin/python benchmarks/bench_compile.py
    .venv/bin/python benchmarks/bench_compile.py --modes parallel

Prints JSON (with ``os.getloadavg()`` before and after each run) on stdout.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PHASE_END = re.compile(r"compiling the kernels .*: done in (\d+):(\d\d):(\d\d)")
PART = re.compile(r"([a-z][a-z ]*?) ([0-9.]+) s")


def idle_estimate(cpu: dict, workers: int = 2) -> float:
    """Seconds the warm-up's parts take on ``workers`` idle cores, each part lasting its CPU
    seconds ``cpu[name]`` and scheduled as granfrag.warmup._schedule does."""
    sys.path.insert(0, str(ROOT / "src"))
    from granfrag.warmup import _PARTS

    waiting, running, done, now = list(_PARTS), {}, {}, 0.0
    while waiting or running:
        for name in list(waiting):
            if len(running) < workers and all(d in done for d in _PARTS[name][1]):
                waiting.remove(name)
                running[name] = now + cpu.get(name, 0.0)
        name = min(running, key=running.get)
        now = running.pop(name)
        done[name] = now
    return now


def _run(cache: Path, out: Path, warmup: str, scenario: Path) -> dict:
    env = dict(os.environ, XDG_CACHE_HOME=str(cache), GRANFRAG_WARMUP=warmup,
               PYTHONPATH=str(ROOT / "src"))
    env.pop("NUMBA_CACHE_DIR", None)
    before = os.getloadavg()
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu0 = usage.ru_utime + usage.ru_stime
    t = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "granfrag", "run", str(scenario), "-o", str(out),
                          "--overwrite"], capture_output=True, text=True, env=env)
    wall = time.perf_counter() - t
    phase, parts = None, {}
    for line in res.stdout.splitlines():
        m = PHASE_END.search(line)
        if m:
            h, mi, s = (int(g) for g in m.groups())
            phase = 3600 * h + 60 * mi + s
            parts = {name: float(sec) for name, sec in PART.findall(line.split("CPU time)")[-1])}
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = usage.ru_utime + usage.ru_stime - cpu0
    return {"wall_s": wall, "cpu_s": cpu, "exit_code": res.returncode, "compile_phase_s": phase,
            "part_cpu_s": parts,
            "load_before": before, "load_after": os.getloadavg(),
            **({"stderr": res.stderr[-1500:]} if res.returncode else {})}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--modes", nargs="+", choices=("serial", "parallel"),
                    default=["serial", "parallel"])
    ap.add_argument("--scenario", type=Path, default=ROOT / "examples" / "quick.toml")
    args = ap.parse_args(argv)
    runs = []
    for mode in args.modes:
        with tempfile.TemporaryDirectory() as tmp:
            cache, out = Path(tmp) / "cache", Path(tmp) / "out"
            warmup = "0" if mode == "serial" else "1"
            print(f"{mode}: cold run", file=sys.stderr, flush=True)
            cold = _run(cache, out, warmup, args.scenario)
            shutil.rmtree(cache / "granfrag" / "beds", ignore_errors=True)
            print(f"{mode}: warm run", file=sys.stderr, flush=True)
            warm = _run(cache, out, warmup, args.scenario)
            row = {"mode": mode, "cold": cold, "warm": warm,
                   "compile_s": cold["wall_s"] - warm["wall_s"],
                   "compile_cpu_s": cold["cpu_s"] - warm["cpu_s"]}
            parts = cold["part_cpu_s"]
            if parts:
                row["idle_two_core_estimate_s"] = idle_estimate(parts)
            runs.append(row)
            print(json.dumps(runs[-1]), file=sys.stderr, flush=True)
    print(json.dumps({"benchmark": "first compile of make demo", "scenario": str(args.scenario),
                      "cpu_count": os.cpu_count(), "runs": runs}, indent=1))


if __name__ == "__main__":
    main()

"""Bed preparation time against bed size: the paper's grains in a cylinder scaled with the bed.

Each size is ``examples/paper_2014.toml`` with ``[grains] count`` N and a cylinder of diameter
90 mm (N / 424)^(1/3) (the paper's bed, 424 grains in 90 mm, scaled at the same aspect), prepared
in its own process with an empty bed cache (the kernels cached): the wall time of each stage
(pour, separate, drop, compact, settle rigid, settle), the whole, the process's CPU time, also
per stage (on a busy machine the closer measure of the work), the peak resident memory and the bed's statistics.  17,554 grains is a million elements (1,000,578).  ``--method bonded`` times the
preparation that settles bonded throughout, for comparison.

    .venv/bin/python benchmarks/bench_prepare.py --grains 53 106 212 424
    .venv/bin/python benchmarks/bench_prepare.py --grains 17554 --timeout 3600 --max-bond-load 1.0

Prints JSON (with ``os.getloadavg()`` before and after each size) on stdout.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "examples" / "paper_2014.toml"

CHILD = r"""
import json, resource, sys, time
from contextlib import contextmanager
from granfrag.scenario import load_scenario
from granfrag.scenario.bed import prepare_bed
count, diameter, method = int(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
scn = load_scenario(sys.argv[4])
bed_keys = {"method": method, "cache": False}
if sys.argv[5] != "None":
    bed_keys["max_bond_load"] = float(sys.argv[5])
scn = scn.model_copy(update={
    "grains": scn.grains.model_copy(update={"count": count}),
    "container": scn.container.model_copy(update={"diameter": diameter}),
    "bed": scn.bed.model_copy(update=bed_keys)})
stages, stage_cpu = {}, {}


def cpu():
    return sum(resource.getrusage(resource.RUSAGE_SELF)[:2])

class Report:
    def __init__(self, name, fields):
        self.name, self.fields, self.shown = name, fields, time.perf_counter()

    def loop(self, sim, done, total):  # a line a minute: how far the stage's stop test is
        if time.perf_counter() - self.shown > 60.0:
            self.shown = time.perf_counter()
            more = self.fields(sim) if self.fields is not None else {}
            print(f"    {self.name}: {done:.4g} s of at most {total:.4g} s simulated, "
                  f"{sim.step_count} steps, {more}", file=sys.stderr, flush=True)

    def update(self, fraction=None, fields=None):
        pass

@contextmanager
def stage(name, total, fields):
    t, c = time.perf_counter(), cpu()
    print(f"  {name} ...", file=sys.stderr, flush=True)
    yield Report(name, fields)
    stages[name], stage_cpu[name] = time.perf_counter() - t, cpu() - c
    print(f"  {name}: {stages[name]:.1f} s, {stage_cpu[name]:.1f} CPU s, peak "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB", file=sys.stderr,
          flush=True)

t = time.perf_counter()
bed = prepare_bed(scn, stage)
wall = time.perf_counter() - t
s = bed.statistics
keys = ("coordination", "packing_fraction", "floor_force_ratio", "max_overlap", "bond_load_ratio",
        "piston_force_ratio", "broken_bonds", "kinetic_energy", "rigid_dt", "settle_dt",
        "compaction_time", "settle_time", "settle_steps", "packed_fraction", "packing_note")
print(json.dumps({"grains": count, "elements": int(bed.element_count), "diameter_m": diameter,
                  "method": method, "wall_time_s": wall, "stage_s": stages,
                  "stage_cpu_s": stage_cpu, "cpu_s": cpu(),
                  "peak_memory_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "statistics": {k: s.get(k) for k in keys}}))
"""


def diameter_for(grains: int) -> float:
    """Cylinder diameter [m] holding ``grains`` of the paper's grains at its bed's aspect."""
    return 90.0e-3 * (grains / 424.0) ** (1.0 / 3.0)


def run_size(grains: int, method: str, timeout: float, max_bond_load=None) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    before = os.getloadavg()
    try:
        out = subprocess.run([sys.executable, "-c", CHILD, str(grains), repr(diameter_for(grains)),
                              method, str(PAPER), repr(max_bond_load)],
                             stdout=subprocess.PIPE, text=True, env=env, timeout=timeout)
        # (the stages' lines pass through on stderr)
    except subprocess.TimeoutExpired:
        return {"grains": grains, "method": method, "timed_out_after_s": timeout,
                "load_before": before, "load_after": os.getloadavg()}
    if out.returncode != 0:
        return {"grains": grains, "method": method,
                "error": f"exit status {out.returncode} (its stderr above)"}
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row.update(load_before=before, load_after=os.getloadavg())
    return row


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grains", type=int, nargs="+", default=[53, 106, 212, 424])
    ap.add_argument("--method", choices=("rigid", "bonded"), default="rigid")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds per size")
    ap.add_argument("--max-bond-load", type=float, default=None,
                    help="[bed] max_bond_load (default the scenario's, 0.5): a deep bed's weight "
                         "alone may load the paper's bonds beyond it")
    args = ap.parse_args(argv)
    runs = []
    for grains in args.grains:
        print(f"{grains} grains ({args.method})", file=sys.stderr, flush=True)
        runs.append(run_size(grains, args.method, args.timeout, args.max_bond_load))
        print(json.dumps(runs[-1]), file=sys.stderr, flush=True)
    print(json.dumps({"benchmark": "bed preparation against size", "cpu_count": os.cpu_count(),
                      "runs": runs}, indent=1))


if __name__ == "__main__":
    main()

"""The paper's workflow from a fresh clone, each phase timed: what a new user waits for.

In a temporary folder: ``git clone`` of this checkout's HEAD, then in the clone, with an empty
cache (``XDG_CACHE_HOME`` in the folder: no kernels, no beds)

1. ``make demo``: the virtual environment (``install``, pip from PyPI or its cache), then
   ``granfrag run examples/quick.toml``, whose first phase compiles the kernels (``compile``);
2. ``granfrag prepare examples/paper_2014.toml`` (``prepare``);
3. ``granfrag capacity examples/paper_2014.toml --speed 0.025 --speed 0.05 --until 0.01
   --seat-load 10``, the README's (``capacity``: the bed reused from the cache; the plate seated
   at 0.1 m/s to 10 N first, docs/physics.md section 5);
4. ``granfrag run examples/paper_2014.toml`` (``run``: ``step`` its phase "run", the steps with
   their sampled outputs, and ``outputs`` its phase "figures"; the bed reused).

``paper_total_s`` is the sum from the clone to the paper's figures, the install left out (it is
pip's and the network's).  Busy machines give busy numbers: the JSON has ``os.getloadavg()``
before and after each phase.

    .venv/bin/python benchmarks/bench_workflow.py
    .venv/bin/python benchmarks/bench_workflow.py --keep /tmp/clone   # keep the clone
    .venv/bin/python benchmarks/bench_workflow.py --reuse-env .venv/bin/python  # no install

``--reuse-env PYTHON`` skips the install: each command runs as ``PYTHON -m granfrag`` on the
clone's sources (``PYTHONPATH``), ``make demo`` as the command it runs.

Prints JSON on stdout.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PHASE_END = re.compile(r"^(.+?): done in (\d+):(\d\d):(\d\d)")
STEPS = re.compile(r"(\d+) steps in ([0-9.]+) s")


def _seconds(h, m, s) -> int:
    return 3600 * int(h) + 60 * int(m) + int(s)


def _timed(command: list[str], cwd: Path, env: dict) -> dict:
    before = os.getloadavg()
    t = time.perf_counter()
    res = subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True)
    row = {"command": " ".join(command), "wall_s": time.perf_counter() - t,
           "exit_code": res.returncode, "load_before": before, "load_after": os.getloadavg()}
    phases = {}
    for line in res.stdout.splitlines():
        m = PHASE_END.match(line.strip())
        if m:
            phases[m.group(1)] = _seconds(*m.groups()[1:])
        s = STEPS.search(line)
        if s and line.startswith(("finished", "stopped")):
            row["step_s"] = float(s.group(2))
            row["steps"] = int(s.group(1))
    row["phases_s"] = phases
    if res.returncode:
        row["output_tail"] = (res.stdout + res.stderr)[-2000:]
    return row


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", type=Path, help="clone here and keep it (default: a temporary folder)")
    ap.add_argument("--reuse-env", type=Path, metavar="PYTHON",
                    help="an interpreter with granfrag's dependencies: no install")
    args = ap.parse_args(argv)
    # absolute: granfrag ignores a relative XDG_CACHE_HOME (cache_files.cache_root)
    base = (args.keep or Path(tempfile.mkdtemp(prefix="granfrag-workflow-"))).resolve()
    clone = base / "granfrag"
    if clone.exists():
        shutil.rmtree(clone)
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
    env = dict(os.environ, XDG_CACHE_HOME=str(base / "cache"))
    for key in ("NUMBA_CACHE_DIR", "PYTHONPATH", "VIRTUAL_ENV"):
        env.pop(key, None)
    out = {"benchmark": "paper workflow from a fresh clone", "cpu_count": os.cpu_count(),
           "commit": subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=clone,
                                    capture_output=True, text=True).stdout.strip()}
    if args.reuse_env is None:
        granfrag = [str(clone / ".venv" / "bin" / "granfrag")]
        demo = ["make", "demo"]
        t = time.perf_counter()
        install = subprocess.run(["make", ".venv/.installed"], cwd=clone, env=env,
                                 capture_output=True, text=True)
        out["install_s"] = time.perf_counter() - t
        if install.returncode:
            out["install_error"] = install.stderr[-2000:]
            print(json.dumps(out, indent=1))
            return
    else:
        env["PYTHONPATH"] = str(clone / "src")
        # absolute, not resolved: the commands run in the clone, and a resolved venv python
        # would be the base interpreter without the venv's packages
        granfrag = [str(args.reuse_env.absolute()), "-m", "granfrag"]
        demo = granfrag + ["run", "examples/quick.toml", "-o", "demo_output", "--overwrite"]
        out["install_s"] = None
    steps = {
        "demo": demo,
        "prepare": granfrag + ["prepare", "examples/paper_2014.toml"],
        "capacity": granfrag + ["capacity", "examples/paper_2014.toml", "--speed", "0.025",
                                "--speed", "0.05", "--until", "0.01", "--seat-load", "10",
                                "-o", "capacity_output"],
        "run": granfrag + ["run", "examples/paper_2014.toml", "-o", "paper_output", "--overwrite"],
    }
    for name, command in steps.items():
        print(f"{name}: {' '.join(command)}", file=sys.stderr, flush=True)
        out[name] = _timed(command, clone, env)
        print(json.dumps(out[name]), file=sys.stderr, flush=True)
    demo_phases = out["demo"]["phases_s"]
    compile_s = next((v for k, v in demo_phases.items() if k.startswith("compiling")), None)
    run = out["run"]
    out["summary_s"] = {
        "compile": compile_s, "demo": out["demo"]["wall_s"], "prepare": out["prepare"]["wall_s"],
        "capacity": out["capacity"]["wall_s"], "step": run["phases_s"].get("run"),
        "outputs": run["phases_s"].get("figures"),
        "paper_total_s": sum(out[k]["wall_s"] for k in steps)}
    print(json.dumps(out, indent=1))
    if args.keep is None:
        shutil.rmtree(base, ignore_errors=True)


if __name__ == "__main__":
    main()

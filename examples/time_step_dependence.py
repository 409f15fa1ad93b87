"""How the paper's results move with the time step, with the strain-rate law of eq. 8 on and off.

The DECISION of docs/physics.md section 3 evaluates eq. 8 at each bond's instantaneous normal
strain rate |d(d)/dt| / d0.  This script measures what that does to a result as the time step is
cut, on the paper's material (examples/paper_2014.toml):

* the grain laboratory: 30 grains crushed at 0.05 m/s and one compression cylinder (12 elements
  across), loaded at 1, 1/4 and 1/16 of the largest stable step (``granfrag lab --time-step``);
  the crush's strengths are compared sample by sample (the same grains), as the mean log ratio to
  the finest step with its standard error;
* the paper's impact: the prepared bed run to 3 ms at dt = 2e-7, 1e-7 (the paper's), 0.97e-7 (a
  control: a 3 % change that only perturbs the trajectory) and 5e-8 s; and at 1e-7 and 5e-8 s with
  the rate law off.  The broken bonds at 1.5, 2 and 3 ms.

Each impact run writes its outputs under ``time_step/<name>``; the summary goes to
``time_step/summary.json`` and is printed, and ``time_step/broken_bonds.png`` draws the broken
bonds of every impact run against time (``--plot-only`` draws it from runs already made).  About
15 minutes on 2 cores.

    python examples/time_step_dependence.py [--skip-impact | --plot-only] [-o time_step]
"""
from __future__ import annotations

import argparse
import copy
import csv
import dataclasses
import json
from pathlib import Path

import numpy as np

import granfrag as gf
from granfrag.io.run import run_with_outputs
from granfrag.lab.run import LabSettings, run_lab
from granfrag.scenario import parse_scenario
from granfrag.scenario.bed import bed_key, obtain_bed

HERE = Path(__file__).resolve().parent
LAB_STEPS = (1.0, 0.25, 0.0625)
IMPACT = (("rate_dt2e-7", True, 2e-7), ("rate_dt1e-7", True, 1e-7),
          ("rate_dt0.97e-7", True, 0.97e-7), ("rate_dt5e-8", True, 5e-8),
          ("norate_dt1e-7", False, 1e-7), ("norate_dt5e-8", False, 5e-8))
TIMES = (1.5e-3, 2.0e-3, 3.0e-3)


def tables(raw: dict, rate: bool, dt: float | None = None) -> dict:
    out = copy.deepcopy(raw)
    out["bond"]["rate_dependent"] = rate
    if dt is not None:
        out["run"]["dt"] = dt
    return out


def lab(raw: dict) -> dict:
    out = {}
    for rate in (True, False):
        scn = parse_scenario(tables(raw, rate), HERE / "paper_2014.toml", check_geometry=False)
        crush = {f: run_lab(scn, LabSettings("crush", samples=30, speeds=(0.05,),
                                             time_step=f))["rows"] for f in LAB_STEPS}
        finest = np.array([r["strength_Pa"] for r in crush[LAB_STEPS[-1]]])
        rows = {}
        for f, mine in crush.items():
            v = np.array([r["strength_Pa"] for r in mine])
            log_ratio = np.log(v / finest)
            rows[f"{f:g}"] = {"mean_strength_Pa": float(v.mean()),
                              "log_ratio_to_finest": float(log_ratio.mean()),
                              "log_ratio_se": float(log_ratio.std(ddof=1) / np.sqrt(v.size)),
                              "mean_steps": float(np.mean([r["steps"] for r in mine]))}
        ucs = {f"{f:g}": run_lab(scn, LabSettings("compression", samples=1, speeds=(0.05,),
                                                  workers=0, time_step=f))
               ["by_speed"]["0.05"]["ucs_Pa"]["mean"] for f in (1.0, 0.97) + LAB_STEPS[1:]}
        out["rate_on" if rate else "rate_off"] = {"crush": rows, "compression_ucs_Pa": ucs}
        print(json.dumps(out["rate_on" if rate else "rate_off"]), flush=True)
    return out


def broken_at(folder: Path) -> dict:
    with open(folder / "timeseries.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    out = {}
    for t in TIMES:
        row = min(rows, key=lambda r: abs(float(r["time_s"]) - t))
        out[f"{t * 1e3:g} ms"] = int(row["broken_bonds"])
    return out


def impact(raw: dict, output: Path) -> dict:
    scn = parse_scenario(raw, HERE / "paper_2014.toml")
    bed, _ = obtain_bed(scn)  # its bonds were held while it was compacted: the same for every run
    out = {}
    for name, rate, dt in IMPACT:
        run = parse_scenario(tables(raw, rate, dt), HERE / "paper_2014.toml")
        setup = gf.build_simulation(run, bed=dataclasses.replace(bed, key=bed_key(run)))
        result = run_with_outputs(setup, output / name, overwrite=True, handle_signals=False)
        out[name] = {"rate_dependent": rate, "dt_s": dt, "status": result.status,
                     "broken_bonds": broken_at(output / name), "wall_time_s": result.wall_time}
        print(json.dumps({name: out[name]}), flush=True)
    return out


def plot(output: Path) -> Path:
    """Broken bonds against time of every impact run under ``output``, to broken_bonds.png."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")
    for name, rate, dt in IMPACT:
        if not (output / name / "timeseries.csv").exists():
            continue
        with open(output / name / "timeseries.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        t = np.array([float(r["time_s"]) for r in rows]) * 1e3
        n = np.array([float(r["broken_bonds"]) for r in rows])
        style = "-" if rate else "--"
        ax.plot(t, n, style, label=f"dt = {dt:.3g} s, rate law {'on' if rate else 'off'}")
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("broken bonds")
    ax.set_title("The paper's impact against the time step (eq. 8 at the instantaneous rate)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    path = output / "broken_bonds.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--skip-impact", action="store_true", help="the laboratory only (5 minutes)")
    p.add_argument("--plot-only", action="store_true", help="draw the impact runs already made")
    p.add_argument("-o", "--output", type=Path, default=Path("time_step"))
    a = p.parse_args()
    if a.plot_only:
        print(plot(a.output))
        return
    raw = copy.deepcopy(gf.load_scenario(HERE / "paper_2014.toml").raw)
    summary = {"lab": lab(raw)}
    if not a.skip_impact:
        summary["impact"] = impact(raw, a.output)
        plot(a.output)
    a.output.mkdir(parents=True, exist_ok=True)
    (a.output / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()

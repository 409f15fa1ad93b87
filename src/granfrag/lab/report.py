"""The files of a laboratory test, in its folder: lab.json (settings, statistics per speed, the
Weibull fit, the quasi-static check), lab.csv (a row per sample and speed), curves.csv (each
sample's force-travel or stress-strain curve), figures/ (force-travel, the Weibull plot of a crush,
the stress-strain curves of a compression) and lab.md (the result in words and a table)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..atomic import write_json, write_text
from ..io.csv import write_table

#: What each key of a sample means, with its unit, for lab.md.
LABELS = {"strength_Pa": ("crushing strength sigma_c = 0.9 F_c / d^2", "MPa", 1e-6),
          "crushing_force_N": ("crushing force F_c", "N", 1.0),
          "first_break_N": ("force at the first broken bond", "N", 1.0),
          "travel_at_failure_m": ("platen travel at F_c", "mm", 1e3),
          "effective_modulus_Pa": ("grain modulus E / (1 - nu^2) (Hertz fit, platens out)", "MPa",
                                   1e-6),
          "fragments": ("fragments after the test", "", 1.0),
          "surface_ratio": ("surface S / S0 after the test (new surface of broken bonds)", "",
                            1.0),
          "ucs_Pa": ("uniaxial compressive strength", "MPa", 1e-6),
          "young_modulus_Pa": ("Young's modulus (secant at half the peak)", "GPa", 1e-9),
          "poisson_ratio": ("Poisson ratio (at half the peak)", "", 1.0),
          "linear_young_modulus_Pa": ("Young's modulus (linear part, 10-40 % of the peak)", "GPa",
                                      1e-9),
          "linear_poisson_ratio": ("Poisson ratio (linear part)", "", 1.0),
          "tensile_strength_Pa": ("tensile strength 2 F_c / (pi D t)", "MPa", 1e-6),
          "failure_force_N": ("failure force", "N", 1.0)}


def _scalars(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "curve" and not isinstance(v, (list, dict))}


def _fit_line(v: str, fit) -> str:
    from ..viz.size_fit import fit_label

    return f"- Fragment sizes at {v} m/s (pieces of all samples pooled): {fit_label(fit)}."


def write_lab(result: dict, out_dir, title: str = "") -> list[str]:
    """Write the files of ``result`` (:func:`granfrag.lab.run.run_lab`) into ``out_dir``; returns
    their names."""
    out = Path(out_dir)
    (out / "figures").mkdir(parents=True, exist_ok=True)
    rows = [_scalars(r) for r in result["rows"]]
    columns = list(rows[0])
    write_table(out / "lab.csv", columns, [[r[c] for c in columns] for r in rows])
    curve_rows = []
    for r in result["rows"]:
        keys = list(r["curve"])
        for a, b in zip(*(r["curve"][k] for k in keys)):
            curve_rows.append([r["sample"], r["speed_m_s"], a, b])
    write_table(out / "curves.csv", ["sample", "speed_m_s", *keys], curve_rows)
    info = {k: v for k, v in result.items() if k != "rows"}
    write_json(out / "lab.json", info)
    files = ["lab.csv", "curves.csv", "lab.json"] + _figures(result, out, title)
    if result["test"] == "crush":
        from .fragments import write_fragments

        files += write_fragments(result, out, title)
    write_text(out / "lab.md", markdown(result, title))
    return files + ["lab.md"]


def _figures(result: dict, out: Path, title: str) -> list[str]:
    from ..viz.lab import plot_force_travel, plot_stress_strain, plot_weibull
    from .statistics import fit_weibull

    test, rows = result["test"], result["rows"]
    slow = min(result["settings"]["speeds_m_s"])
    mine = [r for r in rows if r["speed_m_s"] == slow]
    files = []
    if test == "compression":
        plot_stress_strain([(r["curve"]["strain"], r["curve"]["stress_Pa"]) for r in mine],
                           out / "figures" / "stress_strain.png", title=title)
        files.append("figures/stress_strain.png")
    else:
        peak_key = "travel_at_failure_m" if test == "crush" else None
        force_key = "crushing_force_N" if test == "crush" else "failure_force_N"
        peaks = [(r[peak_key] if peak_key else math.nan, r[force_key]) for r in mine]
        plot_force_travel({f"sample {r['sample']}": (np.array(r["curve"]["travel_m"]),
                                                     np.array(r["curve"]["force_N"]))
                           for r in mine[:12]}, out / "figures" / "force_travel.png",
                          title=f"{title} at {slow:g} m/s", peaks=peaks[:12])
        files.append("figures/force_travel.png")
    values = np.array([r[result["main"]] for r in mine], dtype=float)
    values = values[np.isfinite(values) & (values > 0)]
    if len(values) >= 3 and np.ptp(values) > 0:
        plot_weibull(values, fit_weibull(values), out / "figures" / "weibull.png",
                     title=f"{title} at {slow:g} m/s")
        files.append("figures/weibull.png")
    return files


def _cell(stat: dict, scale: float) -> str:
    lo, hi = stat["interval"]
    if not np.isfinite(lo):
        return f"{stat['mean'] * scale:.4g}"
    return (f"{stat['mean'] * scale:.4g} ± {stat['sd'] * scale:.2g} "
            f"({lo * scale:.4g} to {hi * scale:.4g})")


def _step_text(time_step: float) -> str:
    if time_step == 1.0:
        return ", at the largest stable time step"
    return f", at {time_step:g} of the largest stable time step"


def markdown(result: dict, title: str = "") -> str:
    """lab.md: the settings, a table of every measure per speed (mean ± sd, 95 % interval of the
    mean), the Weibull fit and the quasi-static verdict."""
    s, test = result["settings"], result["test"]
    speeds = [f"{v:g}" for v in s["speeds_m_s"]]
    lines = [f"# granfrag lab {test}" + (f": {title}" if title else ""), "",
             f"{s['samples']} samples at each of {', '.join(speeds)} m/s, platen friction "
             f"{s['platen_friction']:g}" + ("" if test == "crush" else
                                           f", specimens {s['across']} elements across")
             + _step_text(s.get("time_step", 1.0)) + ".", "",
             "| measure | unit | " + " | ".join(f"{v} m/s: mean ± sd (95 % CI)" for v in speeds)
             + " |", "|---|---|" + "---|" * len(speeds)]
    for key, (label, unit, scale) in LABELS.items():
        if all(key in result["by_speed"][v] for v in speeds):
            lines.append(f"| {label} | {unit} | " + " | ".join(
                _cell(result["by_speed"][v][key], scale) for v in speeds) + " |")
    lines.append("")
    for v in speeds:
        w = result["by_speed"][v].get("weibull")
        if w:
            lo, hi = w["modulus_interval"]
            lines.append(f"- Weibull at {v} m/s: modulus m = {w['modulus']:.3g} (95 % interval "
                         f"{lo:.3g} to {hi:.3g}; unbiased {w['unbiased_modulus']:.3g}), "
                         f"characteristic strength {w['characteristic_Pa'] * 1e-6:.4g} MPa.")
        if v in result.get("fragment_fits", {}):
            lines.append(_fit_line(v, result["fragment_fits"][v]))
        failed = result["by_speed"][v]["failed"]
        if failed < result["by_speed"][v]["samples"]:
            lines.append(f"- At {v} m/s {result['by_speed'][v]['samples'] - failed} samples did "
                         "not fail within the travel limit: their peak force is reported.")
    q = result["quasi_static"]
    if q.get("agree") is None:
        lines.append("- Quasi-static: not checked (one speed; give two with --speed).")
    elif q["agree"]:
        lines.append(f"- Quasi-static: the mean results at the speeds differ by {q['spread']:.1%}, "
                     f"within {q['tolerance']:.0%}.")
    else:
        lines.append(f"- **Too fast**: the mean results at the speeds differ by {q['spread']:.1%}, "
                     f"more than {q['tolerance']:.0%}; the test is not quasi-static at these "
                     "speeds: lower them.")
    lines.append(f"- Wall time {result['wall_time_s']:.1f} s.")
    return "\n".join(lines) + "\n"


def calibration_markdown(cal, scenario_file, targets_file) -> str:
    """calibration.md: what was asked, what was reached, the parameters, how."""
    lines = [f"# granfrag calibrate: {scenario_file} to {targets_file}", "",
             "all targets met" if cal.met else "**not every target was met** (see the table)", "",
             "| target | asked | achieved | 95 % interval | met |", "|---|---|---|---|---|"]
    for name, a in cal.achieved.items():
        ci = a["interval"]
        lo_hi = "" if ci is None or not np.all(np.isfinite(ci)) else f"{ci[0]:.4g} to {ci[1]:.4g}"
        lines.append(f"| {name} | {a['target']:.4g} | {a['achieved']:.4g} | {lo_hi} | "
                     f"{'yes' if a['met'] else 'no'} |")
    lines += ["", "| parameter | value |", "|---|---|"]
    lines += [f"| {k} | {v if not isinstance(v, float) else f'{v:.6g}'} |"
              for k, v in cal.parameters.items()]
    lines += ["", f"{cal.evaluations} evaluations (each the mean of its samples):", ""]
    lines += [f"- {step}" for step in cal.log]
    return "\n".join(lines) + "\n"


def calibrated_toml(cal, scenario_file, targets_file) -> str:
    """The calibrated scenario, with its targets and what they reached in a comment block."""
    from ..io.toml import dumps

    head = [f"# calibrated by granfrag calibrate from {scenario_file} to {targets_file}",
            f"# {'all targets met' if cal.met else 'NOT every target met'}; "
            f"{cal.evaluations} evaluations"]
    for name, a in cal.achieved.items():
        notes = []
        if a["interval"] is not None and np.all(np.isfinite(a["interval"])):
            notes.append(f"95 % {a['interval'][0]:.4g} to {a['interval'][1]:.4g}")
        if a.get("samples"):
            notes.append(f"{a['samples']} samples")
        if a.get("time_step", 1.0) != 1.0:
            notes.append(f"at {a['time_step']:g} of the largest stable time step")
        extra = f" ({', '.join(notes)})" if notes else ""
        head.append(f"#   {name}: asked {a['target']:.6g}, achieved {a['achieved']:.6g}{extra}"
                    + ("" if a["met"] else "  NOT MET"))
    head += [f"#   {step}" for step in cal.log]
    return "\n".join(head) + "\n\n" + dumps(cal.raw)

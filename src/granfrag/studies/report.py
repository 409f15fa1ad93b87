"""The study's summary: ``points.csv`` (statistics per point), ``tests.csv`` (the comparisons),
the figures and ``study.md`` (a short table of the same, the tests and the runs that did not
finish), all made from study.csv alone, so they can be redrawn at any time."""
from __future__ import annotations

import math
from pathlib import Path

from ..atomic import write_text
from ..io.csv import write_table
from .breakage_energy import breakage_energy, size_resolution
from .figures import study_figures
from .metrics import SUMMARISED
from .schema import Study
from .stats import ALPHA, point_table
from .table import read_table

#: Columns of study.md's table: (metric, heading, scale, digits).
MD_COLUMNS = [("broken_fraction", "bonds broken %", 100.0, 3),
              ("fragmented_grains", "grains fragmented", 1.0, 3),
              ("fragments", "fragments", 1.0, 4),
              ("t2", "t2", 1.0, 3), ("t3", "t3", 1.0, 3), ("t10", "t10", 1.0, 3),
              ("largest_fraction", "largest fragment", 1.0, 3),
              ("specific_energy_kWh_t", "E kWh/t", 1.0, 3), ("surface_ratio", "S/S0", 1.0, 4),
              ("size_exponent", "size exponent", 1.0, 3),
              ("element_steps", "element-steps", 1.0, 3), ("wall_s", "wall s", 1.0, 3),
              ("element_steps_per_s", "element-steps/s", 1.0, 3)]


def _fmt(x: float, digits: int) -> str:
    return "" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _cell(entry: dict, metric: str, scale: float, digits: int) -> str:
    m, sd = entry[f"{metric}_mean"], entry[f"{metric}_sd"]
    lo, hi = entry[f"{metric}_ci_low"], entry[f"{metric}_ci_high"]
    if not math.isfinite(m):
        return "-"
    text = _fmt(m * scale, digits)
    if math.isfinite(sd):
        text += f" ± {_fmt(sd * scale, 2)} [{_fmt(lo * scale, digits)}, {_fmt(hi * scale, digits)}]"
    return text


def write_summary(study: Study, out_dir) -> Path:
    """Write points.csv, tests.csv, figures/ and study.md in ``out_dir``; returns study.md's path."""
    out_dir = Path(out_dir)
    header, rows = read_table(out_dir / "study.csv")
    axis_keys = list(study.axes)
    table = point_table(rows, axis_keys)
    stat_cols = [f"{m}_{s}" for m in SUMMARISED for s in ("mean", "sd", "ci_low", "ci_high")]
    write_table(out_dir / "points.csv", axis_keys + ["runs"] + stat_cols,
                [[str(e[k]) for k in axis_keys] + [e["runs"]] + [e[c] for c in stat_cols]
                 for e in table])
    figs = study_figures(rows, axis_keys, study.compare, out_dir)
    test_rows = []
    for axis, comps in figs["comparisons"].items():
        for c in comps:
            where = "; ".join(f"{k}={v}" for k, v in c.others.items())
            for a, b, diff, t, p, p_holm in c.pairs:
                test_rows.append([axis, where, c.metric, str(a), str(b), diff, t, p, p_holm,
                                  c.kruskal_h, c.kruskal_p])
    write_table(out_dir / "tests.csv", ["axis", "others", "metric", "level_a", "level_b",
                                        "mean_a_minus_b", "welch_t", "p", "p_holm", "kruskal_h",
                                        "kruskal_p"], test_rows)

    counts: dict[str, int] = {}
    for r in rows:
        counts[r["status"]] = counts.get(r["status"], 0) + 1
    lines = [f"# {study.title or study.source.stem}", "",
             f"Study `{study.source.name}` on `{study.scenario_path.name}`: {study.point_count} "
             f"point(s) x {len(study.seeds)} seed(s) = {study.run_count} runs; in the table "
             + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())) + ".",
             "Per point over its finished seeds: mean ± standard deviation [95 % confidence "
             "interval of the mean, Student's t]. Fractions of all bonds; t_n blank where one "
             "element is coarser than D/n.", ""]
    heads = [k.split(".")[-1] for k in axis_keys] + ["runs"] + [h for _, h, _, _ in MD_COLUMNS]
    lines.append("| " + " | ".join(heads) + " |")
    lines.append("|" + "---|" * len(heads))
    for e in table:
        cells = [str(e[k]) for k in axis_keys] + [str(e["runs"])]
        cells += [_cell(e, m, sc, d) for m, _, sc, d in MD_COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    for axis, comps in figs["comparisons"].items():
        lines += ["", f"## Do the levels of `{axis}` differ? (bonds broken)", "",
                  "Kruskal-Wallis H test over all levels; pairs: Welch's t-test (unequal "
                  f"variances), p-values Holm-corrected over the pairs; significant: p < {ALPHA}.", ""]
        for c in comps:
            where = ", ".join(f"{k} = {v}" for k, v in c.others.items())
            kw = (f"Kruskal-Wallis H = {c.kruskal_h:.3g}, p = {c.kruskal_p:.3g}"
                  if math.isfinite(c.kruskal_p) else "Kruskal-Wallis: too few seeds or no spread")
            lines.append(f"- {where + ': ' if where else ''}{kw}")
            for a, b, diff, t, p, p_holm in c.pairs:
                verdict = ("**differ**" if p_holm < ALPHA else "no significant difference") \
                    if math.isfinite(p_holm) else "not testable"
                lines.append(f"  - {a} vs {b}: difference {diff * 100:+.3g} % of bonds, Welch t = "
                             f"{_fmt(t, 3)}, p = {_fmt(p, 3)}, Holm p = {_fmt(p_holm, 3)}: {verdict}")
    energy = breakage_energy(rows, out_dir, out_dir / "figures")
    sizes = size_resolution(rows, axis_keys, out_dir / "figures")
    lines += energy["lines"] + sizes["lines"]
    for name, extra in (("breakage energy", energy), ("size resolution", sizes)):
        if extra["file"] is not None:
            figs["files"][name] = extra["file"]
    if figs["files"]:
        lines += ["", "## Figures", ""]
        for name, path in figs["files"].items():
            lines.append(f"![{name}]({path.relative_to(out_dir)})")
    bad = [r for r in rows if r["status"] != "finished"]
    if bad:
        lines += ["", "## Runs that did not finish", ""]
        for r in bad:
            msg = str(r.get("message") or "").replace("\n", " ")
            lines.append(f"- `{r['run']}`: {r['status']}: {msg}")
    path = out_dir / "study.md"
    return write_text(path, "\n".join(lines) + "\n")

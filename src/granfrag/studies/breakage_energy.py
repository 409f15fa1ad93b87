"""A study's breakage against energy and resolution (issue 33), from study.csv and the runs'
fragments.csv alone:

* ``breakage_energy.png`` and its study.md section: the breakage index t_n of every finished run
  against its specific energy E [kWh/t], with the JKMRC fit t = A (1 - exp(-b E))
  (analysis.breakage).  n is the largest n <= 10 that every run resolves (t10 where all grains
  are fine enough, else t_n at the coarsest run's limit), read from each run's fragments.csv so
  that every point is the same index;
* ``size_resolution.png`` (an element-size axis ``grains.R_over_r``): the fitted power-law
  exponent of the pieces' sizes and the surface S / S0 against R/r, and in study.md the preferred
  form per point (how many seeds call it a power law or a log-normal).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.breakage import fit_jkmrc
from .schema import SIZE_RATIO
from .stats import finished, point_table


def run_index(out_dir: Path, run: str, n: int) -> float:
    """t_n of a run from its fragments.csv (grain row, elements, m / M): the mass fraction in
    fragments of size (m / M)^(1/3) <= 1/n (equal grains, as one scenario builds them)."""
    path = out_dir / "runs" / run / "fragments.csv"
    if not path.is_file():
        return math.nan
    a = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if not a.size:
        return math.nan
    m = a[:, 2]
    return float(m[np.cbrt(m) <= (1.0 / n) * (1 + 1e-12)].sum() / m.sum())


def breakage_energy(rows: list[dict], out_dir: Path, fig_dir: Path) -> dict:
    """{"n", "energy", "index", "fit", "file", "lines"} of the finished runs (module doc)."""
    done = [r for r in finished(rows) if r.get("breakage_n") not in (None, "")
            and r.get("specific_energy_kWh_t") not in (None, "")]
    out = {"n": None, "fit": None, "file": None, "lines": []}
    if not done:
        return out
    n = int(min(r["breakage_n"] for r in done))
    energy = np.array([float(r["specific_energy_kWh_t"]) for r in done])
    index = np.array([run_index(out_dir, r["run"], n) for r in done])
    fit = fit_jkmrc(energy, index)
    out.update(n=n, energy=energy, index=index, fit=fit)
    lines = ["", f"## Breakage index t{n} against specific energy", "",
             f"t{n} (mass fraction in fragments finer than D/{n}; {n} is the largest n <= 10 "
             "every run resolves) of each finished run against the work on the bed per bed mass. "
             "JKMRC form t = A (1 - exp(-b E)), E in kWh/t (1 kWh/t = 3600 J/kg), least squares:"]
    if fit is None:
        lines.append("not fitted (fewer than three runs with work done, or no spread in E).")
    else:
        lines.append(f"A = {fit.A:.4g} ± {fit.A_se:.2g}, b = {fit.b:.4g} ± {fit.b_se:.2g} t/kWh, "
                     f"A b = {fit.slope:.4g} t/kWh, over {fit.n} runs (rms residual "
                     f"{fit.rms:.2g}).")
    out["lines"] = lines
    out["file"] = _energy_figure(energy, index, fit, n, fig_dir / "breakage_energy.png")
    return out


def _energy_figure(energy, index, fit, n: int, path: Path) -> Path:
    from .figures import _plt, save_figure

    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    ax.plot(energy, index, "o", label="runs")
    if fit is not None:
        e = np.linspace(0.0, float(np.nanmax(energy)) * 1.1, 200)
        ax.plot(e, fit(e), "-", label=f"t = {fit.A:.3g} (1 - exp(-{fit.b:.3g} E))")
    ax.set(xlabel="specific energy E [kWh/t]", ylabel=f"t{n} (mass fraction finer than D/{n})",
           title="breakage index against specific energy (JKMRC form)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    return path


def size_resolution(rows: list[dict], axis_keys: list[str], fig_dir: Path) -> dict:
    """{"file", "lines"}: the exponent, S / S0 and the preferred form against R/r."""
    if SIZE_RATIO not in axis_keys or not finished(rows):
        return {"file": None, "lines": []}
    table = point_table(rows, axis_keys, metrics=["size_exponent", "surface_ratio"])
    lines = ["", "## Fragment sizes and new surface against resolution", "",
             "Per point: the power-law exponent of the pieces' sizes (mean over seeds [95 % CI]), "
             "S / S0, and how many seeds' likelihood-ratio test prefers each form "
             "(p < 0.1: decided; undecided: no log-normal could be fitted, fragment_fits.csv's "
             "lognormal_note says why).", "",
             "| point | exponent | S / S0 | power law | log-normal | undecided | decided |",
             "|---|---|---|---|---|---|---|"]
    points = {}
    for r in finished(rows):
        points.setdefault(tuple(r[k] for k in axis_keys), []).append(r)
    for e in table:
        key = tuple(e[k] for k in axis_keys)
        mine = points.get(key, [])
        forms = [r.get("size_preferred") for r in mine]
        decided = sum(1 for r in mine if r.get("size_form_p") not in (None, "")
                      and float(r["size_form_p"]) < 0.1)  # NaN (undecided) < 0.1 is False
        where = ", ".join(f"{k.split('.')[-1]} = {e[k]}" for k in axis_keys)
        lines.append(f"| {where} | {_ci(e, 'size_exponent')} | {_ci(e, 'surface_ratio')} | "
                     f"{forms.count('power_law')} | {forms.count('lognormal')} | "
                     f"{forms.count('undecided')} | {decided} |")
    return {"file": _resolution_figure(table, axis_keys, fig_dir / "size_resolution.png"),
            "lines": lines}


def _ci(e: dict, m: str) -> str:
    mean, lo, hi = e[f"{m}_mean"], e[f"{m}_ci_low"], e[f"{m}_ci_high"]
    if not math.isfinite(mean):
        return "-"
    return f"{mean:.4g}" + (f" [{lo:.4g}, {hi:.4g}]" if math.isfinite(lo) else "")


def _resolution_figure(table, axis_keys, path: Path) -> Path:
    from .figures import _errorbar, _label, _plt, _series, save_figure

    plt = _plt()
    fig, (ax_a, ax_s) = plt.subplots(1, 2, figsize=(10, 4.2))
    others = [k for k in axis_keys if k != SIZE_RATIO]
    for okey, entries in _series(table, SIZE_RATIO, axis_keys).items():
        lab = _label(dict(zip(others, okey)))
        x = [e[SIZE_RATIO] for e in entries]
        _errorbar(ax_a, x, entries, "size_exponent", label=lab)
        _errorbar(ax_s, x, entries, "surface_ratio", label=lab)
    ax_a.set(xlabel="R/r", ylabel="power-law exponent of the pieces' sizes",
             title="fitted exponent (mean, 95 % CI)")
    ax_s.set(xlabel="R/r", ylabel="S / S0", title="surface of the grains (mean, 95 % CI)")
    for ax in (ax_a, ax_s):
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    return path

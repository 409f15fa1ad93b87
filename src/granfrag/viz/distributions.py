"""The fragment size distribution at the end of a run: fragment masses and the sieve curve.

t_n is the per cent of the grains' mass in fragments of equivalent size d <= D / n, where
d = D (m / M)^(1/3) for a fragment of mass m from a grain of mass M and diameter D (so t10 is the
per cent of mass passing one tenth of the grain size).  A grain of K elements cannot give a
fragment finer than one element, d/D = K^(-1/3); t_n is given only where D/n is above that.
"""
from __future__ import annotations

import numpy as np

from .save import save_figure

import matplotlib.pyplot as plt  # noqa: E402  (the Agg backend is chosen in .save)

T_N = (2, 3, 4, 10)


def plot_fragment_sizes(report, path, time: float | None = None, stopped: bool = False) -> None:
    """Mass in fragments by relative mass m/M, and the sieve curve (per cent passing vs d/D)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.8))
    total = report.fragment_mass.sum()
    k = int(report.element_count.max()) if report.grain_count else 1
    bins = np.arange(0.5, k + 1.5) / k
    a.hist(report.fragment_masses(relative=True), bins=bins,
           weights=100.0 * report.fragment_masses() / total, color="tab:gray")
    a.set_xlabel("fragment mass / grain mass m/M")
    a.set_ylabel("per cent of the mass in fragments of that size")
    a.set_yscale("log")
    a.set_xlim(0, 1.02)
    a.grid(alpha=0.3)
    a.set_title(f"{len(report.fragment_mass)} fragments from {report.grain_count} grains "
                f"({report.broken_grains} broken)", fontsize=10)
    s, p = report.sieve_curve()
    b.step(np.r_[0.0, s], 100.0 * np.r_[0.0, p], where="post", color="k", label="mass passing")
    smin = report.smallest_resolvable_size()
    b.axvline(smin, ls="--", color="tab:red", lw=1,
              label=f"one element: d/D = {smin:.2f} (finest possible)")
    shown, unresolved = [], []
    for n in T_N:
        v = report.t_n(n)
        if v is None:
            unresolved.append(f"t{n}")
            continue
        b.plot([1.0 / n], [100.0 * v], "o", color="tab:blue", ms=5)
        b.annotate(f"t{n} = {100 * v:.1f} %", (1.0 / n, 100.0 * v), textcoords="offset points",
                   xytext=(6, 6), fontsize=8, color="tab:blue")
        shown.append(f"t{n} = {100 * v:.1f} %")
    b.set_xlabel("equivalent size d/D = (m/M)^(1/3)")
    b.set_ylabel("per cent of the mass passing")
    b.set_xlim(0, 1.05)
    b.set_ylim(0, 102)
    b.legend(fontsize=8, loc="upper left")
    b.grid(alpha=0.3)
    when = "" if time is None else f" at t = {time * 1e3:.3g} ms" + (" (run stopped)" if stopped
                                                                        else "")
    b.set_title("sieve curve" + when + (": " + ", ".join(shown) if shown else ""), fontsize=10)
    caption = ("t_n: per cent of the grains' mass passing 1/n of the grain size, i.e. in fragments "
               "of size d ≤ D/n (t10: one tenth), with d = D (m/M)^(1/3) the diameter of a sphere "
               "of the fragment's mass.")
    if unresolved:
        caption += (f"  {', '.join(unresolved)} not resolvable: with {k} elements per grain no "
                    f"fragment is finer than d/D = {smin:.2f}.")
    fig.text(0.5, 0.01, caption, ha="center", va="bottom", fontsize=8.5, color="0.2", wrap=True)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    save_figure(fig, path)

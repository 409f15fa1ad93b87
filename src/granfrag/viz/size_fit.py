"""The fragment size distribution on log-log axes with its two fits (analysis.size_fit): the
share of fragments of size k or more, P(K >= k) (the complementary cumulative distribution,
Clauset et al. 2009's plot, readable with few fragments), the bounded power law's on
[k_min, k_max] (scaled to the tail's share of the sample) and the discretised log-normal's on
[1, k_max].  Drawn for a run
(``fragment_distribution.png``), a lab crush (``fragment_distribution.png`` of the lab folder)
and redrawn from the counts and the fit's numbers alone."""
from __future__ import annotations

import textwrap

import numpy as np

from ..analysis.size_fit import lognormal_pmf, power_law_pmf
from .save import save_figure


def fit_label(fit: dict) -> str:
    """One line: the exponent with its interval, the preferred form and its p-value."""
    if not fit:
        return "too few fragments to fit"
    head = (f"alpha = {fit['alpha']:.3g} [{fit['alpha_low']:.3g}, {fit['alpha_high']:.3g}] "
            f"on k >= {fit['k_min']}; ")
    if fit.get("lognormal_note"):
        return head + f"{fit['lognormal_note']}: form undecided"
    verdict = "decided" if fit["decided"] else "undecided"
    better = fit["preferred"].replace("_", " ")
    if fit["preferred"] == "lognormal" and fit.get("lognormal_mode", 1.0) < 1.0:
        better += " (peak below one element: a power law steepening with size)"
    return head + f"better: {better} (p = {fit['p_value']:.2g}, {verdict})"


def plot_size_distribution(counts: dict, fits: dict, k_max: int, path, title: str = "") -> None:
    """Draw ``counts`` ({label: (K,) fragments of k = 1..K elements}) and ``fits`` ({label: a
    :class:`~granfrag.analysis.size_fit.SizeFit` as a dict, or None}); sizes above ``k_max``
    (whole grains) are left out of the shares, as of the fits."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    k_all = np.arange(1, k_max + 1)
    lines = []
    colours = ["k", "tab:blue", "tab:orange", "tab:green", "tab:gray"]
    for (label, c), colour in zip(counts.items(), colours):
        c = np.asarray(c, dtype=float)[:k_max]
        n = c.sum()
        if n <= 0:
            continue
        ccdf = np.cumsum(c[::-1])[::-1] / n
        seen = c > 0
        main = label in ("bed", "debris")
        ax.loglog(k_all[seen], ccdf[seen], "o" if label != "debris" else "s",
                  ms=4 if main else 2.5, color=colour, alpha=1.0 if main else 0.5,
                  label=f"{label} ({int(n)} fragments)")
        fit = fits.get(label)
        if not fit or not main:
            continue
        style = {} if label == "bed" else {"alpha": 0.6, "lw": 1.0}
        ks = np.arange(fit["k_min"], k_max + 1)
        pl = power_law_pmf(ks, fit["alpha"], fit["k_min"], k_max)
        pl = np.cumsum(pl[::-1])[::-1] * fit["n_tail"] / fit["n"]
        ax.loglog(ks, pl, "-", color="tab:red", **style,
                  label=f"{label}: power law, alpha = {fit['alpha']:.3g}")
        if np.isfinite(fit["lognormal_mu"]):  # NaN: refused (the fit's lognormal_note)
            ln = lognormal_pmf(k_all, fit["lognormal_mu"], fit["lognormal_sigma"], k_max)
            ln = np.cumsum(ln[::-1])[::-1]
            ax.loglog(k_all, ln, "--", color="tab:purple", **style,
                      label=f"{label}: log-normal, mu = {fit['lognormal_mu']:.3g}, "
                            f"sigma = {fit['lognormal_sigma']:.3g}")
        lines.append(f"{label}: {fit_label(fit)}")
    ax.set_xlabel("fragment size k [elements] (mass / element mass)")
    ax.set_ylabel("share of the fragments of size >= k")
    # each line wrapped to the axes' width (about 100 characters at 8 pt on 6.4 inches)
    wrapped = [textwrap.fill(t, 100) for t in [title] + lines if t]
    ax.set_title("\n".join(wrapped), fontsize=8)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    fig.tight_layout()
    save_figure(fig, path)

"""Shared looks of the figures: the damage colour map, ms time labels and the mark of a stop."""
from __future__ import annotations

import numpy as np
from matplotlib.colors import LinearSegmentedColormap

#: Element damage (broken-bond fraction) 0 -> 1: grey-blue (intact) through amber and red to dark
#: red (all bonds broken).  Every colour keeps contrast on white paper (no pale end).
DAMAGE_CMAP = LinearSegmentedColormap.from_list(
    "granfrag_damage", [(0.00, (0.42, 0.52, 0.66)), (0.12, (0.55, 0.60, 0.62)),
                        (0.35, (0.90, 0.62, 0.18)), (0.65, (0.84, 0.22, 0.10)),
                        (1.00, (0.38, 0.00, 0.02))])

MODE_COLOURS = {"tension": "tab:red", "compression": "tab:blue", "shear": "tab:green"}
THIRD_COLOURS = {"bottom": "tab:brown", "middle": "tab:orange", "top": "tab:purple"}


def ms_label(t: float) -> str:
    """A time [s] as a short millisecond string with at least one decimal: 1e-3 -> '1.0'.

    >>> ms_label(0.0), ms_label(1.5e-3), ms_label(2.5e-3 / 3)
    ('0.0', '1.5', '0.8333')
    """
    s = f"{t * 1e3:.4g}"
    if "e" in s:
        s = f"{t * 1e3:.4f}".rstrip("0")
    return s if "." in s else s + ".0"


def mark_stop(ax, stop: float | None, duration: float, label: bool = True) -> None:
    """Time axis [ms] from 0 to ``duration`` [s]; a run that stopped at ``stop`` [s] before the end
    gets a dashed line there and the unsimulated rest hatched grey."""
    ax.set_xlim(0.0, duration * 1e3)
    if stop is None or not np.isfinite(stop):
        return
    ax.axvline(stop * 1e3, color="k", ls="--", lw=1.2,
               label=f"run stopped at {stop * 1e3:.3g} ms" if label else None)
    ax.axvspan(stop * 1e3, duration * 1e3, facecolor="0.92", edgecolor="0.7", hatch="//", lw=0,
               zorder=0)

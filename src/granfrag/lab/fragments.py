"""The fragments of crushed grains (``granfrag lab crush``): each sample's fragment sizes k
[elements] and new surface S / S0 (analysis.surface), and per speed the fits of the pooled sizes
of the pieces broken off (k <= K - 1: analysis.size_fit; one grain gives too few fragments to fit
alone).  Files: fragment_sizes.csv (sample, speed_m_s, elements, fragments) and
figures/fragment_distribution.png (the slowest speed's pooled sizes and fits)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.size_fit import fit_sizes
from ..io.csv import write_table


def crush_fragments(report, radius, lattice: str) -> dict:
    """What a crush sample keeps of its fragments: ``fragment_elements`` (a list: k of every
    fragment) and ``surface_ratio`` S / S0 of the grain."""
    from ..analysis.surface import grain_surfaces

    s = grain_surfaces(report, radius, lattice)
    return {"fragment_elements": [int(k) for k in report.fragment_elements],
            "surface_ratio": float(s.total_ratio())}


def _pooled(rows: list[dict]) -> tuple[np.ndarray, int]:
    """(the pooled (K,) counts by size k = 1..K, K) of ``rows``."""
    K = int(max(r["elements"] for r in rows))
    k = np.concatenate([np.asarray(r["fragment_elements"], dtype=np.int64) for r in rows])
    return np.bincount(k - 1, minlength=K)[:K], K


def fragment_fits(rows: list[dict], speeds) -> dict:
    """{speed label: the fit of the pooled pieces of that speed's samples, or None}."""
    out = {}
    for v in speeds:
        mine = [r for r in rows if r["speed_m_s"] == float(v) and "fragment_elements" in r]
        if not mine:
            continue
        counts, K = _pooled(mine)
        fit = fit_sizes(np.repeat(np.arange(1, K + 1), counts), K - 1)
        out[f"{float(v):g}"] = None if fit is None else fit.as_dict()
    return out


def write_fragments(result: dict, out: Path, title: str) -> list[str]:
    """fragment_sizes.csv and the figure of a crush (module doc); returns the files written."""
    rows = [r for r in result["rows"] if "fragment_elements" in r]
    if not rows:
        return []
    table = []
    for r in rows:
        k, n = np.unique(np.asarray(r["fragment_elements"], dtype=np.int64), return_counts=True)
        table += [[r["sample"], r["speed_m_s"], int(a), int(b)] for a, b in zip(k, n)]
    write_table(out / "fragment_sizes.csv", ["sample", "speed_m_s", "elements", "fragments"],
                table)
    from ..viz.size_fit import plot_size_distribution

    slow = min(result["settings"]["speeds_m_s"])
    counts, K = _pooled([r for r in rows if r["speed_m_s"] == slow])
    fit = result.get("fragment_fits", {}).get(f"{slow:g}")
    plot_size_distribution({"bed": counts}, {"bed": fit}, K - 1,
                           out / "figures" / "fragment_distribution.png",
                           title=f"{title} crushed at {slow:g} m/s: pieces of {len(rows)} grains")
    return ["fragment_sizes.csv", "figures/fragment_distribution.png"]

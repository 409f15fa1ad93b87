"""Statistics over seeds: per point the mean, standard deviation and 95 % confidence interval, and
tests of whether the levels of an axis (the packings) give different damage.

Per point (one value of every axis), over its finished runs (n seeds) of each metric x_1..x_n:
mean, sample standard deviation s (n - 1 in the denominator) and the 95 % confidence interval of
the mean, mean +- t_{0.975, n-1} s / sqrt(n) (Student's t; none for n < 2).

Levels of a compared axis (``compare``, default ``packing.kind``), at each combination of the
other axes: the Kruskal-Wallis H test over all levels (rank based: no normality assumed, which
five seeds cannot check), and for each pair of levels Welch's two-sample t-test (unequal variances)
with Holm's step-down correction over the pairs; a difference is called significant at
p < 0.05 after correction.  scipy.stats does the tests (Welch 1947; Kruskal & Wallis 1952;
Holm 1979).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .metrics import SUMMARISED

ALPHA = 0.05


@dataclass(frozen=True)
class Summary:
    """One metric over the seeds of one point."""

    n: int
    mean: float
    sd: float
    ci_low: float
    ci_high: float


def summarise(values) -> Summary:
    """Mean, sd and 95 % CI (Student's t) of the finite ``values``; NaN where undefined."""
    from scipy import stats

    x = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    n = len(x)
    if n == 0:
        return Summary(0, math.nan, math.nan, math.nan, math.nan)
    mean = float(x.mean())
    if n < 2:
        return Summary(1, mean, math.nan, math.nan, math.nan)
    sd = float(x.std(ddof=1))
    half = float(stats.t.ppf(0.975, n - 1)) * sd / math.sqrt(n)
    return Summary(n, mean, sd, mean - half, mean + half)


def finished(rows: list[dict]) -> list[dict]:
    return [r for r in rows if r.get("status") == "finished"]


def points(rows: list[dict], axis_keys: list[str]) -> dict[tuple, list[dict]]:
    """Finished rows grouped by point (tuple of axis values, in axis order)."""
    out: dict[tuple, list[dict]] = {}
    for r in finished(rows):
        out.setdefault(tuple(r[k] for k in axis_keys), []).append(r)
    return out


def point_table(rows: list[dict], axis_keys: list[str], metrics=SUMMARISED) -> list[dict]:
    """One dict per point: the axis values, ``runs``, and ``<metric>_{mean,sd,ci_low,ci_high}``."""
    out = []
    for key, group in points(rows, axis_keys).items():
        entry = dict(zip(axis_keys, key))
        entry["runs"] = len(group)
        for m in metrics:
            s = summarise([g.get(m) for g in group])
            entry.update({f"{m}_mean": s.mean, f"{m}_sd": s.sd, f"{m}_ci_low": s.ci_low,
                          f"{m}_ci_high": s.ci_high})
        out.append(entry)
    return out


def holm(p_values: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (step-down, kept monotone, capped at 1)."""
    m = len(p_values)
    order = sorted(range(m), key=lambda k: (math.isnan(p_values[k]), p_values[k]))
    adjusted = [math.nan] * m
    running = 0.0
    for rank, k in enumerate(order):
        p = p_values[k]
        if math.isnan(p):
            continue
        running = max(running, min(1.0, (m - rank) * p))
        adjusted[k] = running
    return adjusted


@dataclass(frozen=True)
class Comparison:
    """Tests of one metric across the levels of ``axis`` at fixed values of the other axes."""

    axis: str
    metric: str
    others: dict
    levels: list
    samples: list          # one list of values per level
    kruskal_h: float
    kruskal_p: float
    pairs: list            # (level a, level b, mean a - mean b, Welch t, p, Holm-adjusted p)

    def significant_pairs(self) -> list:
        return [p for p in self.pairs if p[5] < ALPHA]


def compare_levels(rows: list[dict], axis_keys: list[str], axis: str,
                   metric: str = "broken_fraction") -> list[Comparison]:
    """Kruskal-Wallis and pairwise Welch t-tests (Holm) of ``metric`` between the levels of
    ``axis``, one :class:`Comparison` per combination of the other axes' values."""
    from scipy import stats

    others = [k for k in axis_keys if k != axis]
    groups: dict[tuple, dict] = {}
    for r in finished(rows):
        v = r.get(metric)
        if v is None or not math.isfinite(v):
            continue
        groups.setdefault(tuple(r[k] for k in others), {}).setdefault(r[axis], []).append(v)
    out = []
    for okey, by_level in groups.items():
        levels = list(by_level)
        samples = [by_level[lv] for lv in levels]
        h = p = math.nan
        usable = [s for s in samples if len(s) >= 2]
        if len(usable) >= 2 and len({x for s in usable for x in s}) > 1:
            h, p = (float(x) for x in stats.kruskal(*usable))
        raw = []
        pairs = []
        for a, b in itertools.combinations(range(len(levels)), 2):
            xa, xb = samples[a], samples[b]
            t = pv = math.nan
            if len(xa) >= 2 and len(xb) >= 2 and (np.std(xa) > 0 or np.std(xb) > 0):
                res = stats.ttest_ind(xa, xb, equal_var=False)
                t, pv = float(res.statistic), float(res.pvalue)
            raw.append(pv)
            pairs.append([levels[a], levels[b], float(np.mean(xa) - np.mean(xb)), t, pv])
        for pair, adj in zip(pairs, holm(raw)):
            pair.append(adj)
        out.append(Comparison(axis, metric, dict(zip(others, okey)), levels, samples, h, p,
                              [tuple(pr) for pr in pairs]))
    return out

"""Fits to the fragment size distribution: a bounded discrete power law and a discrete log-normal
by maximum likelihood, compared by a likelihood-ratio test (docs/physics.md section 6).

The sample is the fragments' sizes k in elements (an integer, 1 <= k <= k_max; with equal elements
k is the mass in element masses).  k_max is the largest fragment a grain can shed, K - 1 for
grains of K elements: a fragment of K elements is a grain that has not broken, not a product of
breakage, and is left out of the fits (it is counted apart).

* Power law p(k) = k^-alpha / sum_{j = k_min}^{k_max} j^-alpha on k_min <= k <= k_max (Clauset,
  Shalizi & Newman 2009, with the upper bound): alpha by maximum likelihood, k_min the one whose fit
  has the smallest Kolmogorov-Smirnov distance to the data at and above it, among the tails of at
  least :data:`MIN_FRAGMENTS` fragments spanning a decade (k_min <= k_max / 10).
* Log-normal, discretised, p(k) = [Phi((ln(k + 1/2) - mu)/sigma) - Phi((ln(k - 1/2) - mu)/sigma)]
  / [Phi((ln(k_max + 1/2) - mu)/sigma) - Phi((ln(1/2) - mu)/sigma)] on 1 <= k <= k_max.
* The comparison: Vuong's normalised log-likelihood ratio R / (sqrt(n) s) of the two forms fitted
  to the whole sample 1 <= k <= k_max, R > 0 favouring the power law; its two-sided p-value says
  whether the sign can be trusted (p < 0.1: Clauset et al. 2009, section 5).  The same test on
  the tail k >= k_min alone is reported beside it: a tail of few sizes seldom tells a log-normal's
  from a power law's.

The fits are the ``powerlaw`` package's (Alstott, Bullmore & Plenz 2014): ``Fit(discrete=True,
xmax=k_max)`` normalises the power law exactly with Hurwitz zeta functions,
zeta(alpha, k_min) - zeta(alpha, k_max + 1), fits alpha numerically (its closed-form estimate
holds only without k_max); its own search for k_min also tries tails of one or two fragments
and fails on some, so the candidates are fitted here one by one with ``xmin`` fixed.  Added here, where the package
falls short: (1) the log-normal.  With ``xmax`` its discrete log-normal is not normalised (version
2.0.0: the probabilities of 1..k_max sum to more than 1, 1.32 on a run's fragments), and the
maximum likelihood runs off to mu = -100, sigma = 12 where the excess is largest; the exact
discretised law above is fitted here (:func:`fit_lognormal`: none where the data show no
curvature on log-log axes, the preferred form then ``undecided``) and the ratio test is the
package's ``loglikelihood_ratio`` on the two exact log-likelihoods.  (2) The interval of alpha.
The package's standard error (alpha - 1) / sqrt(n)
is the continuous, unbounded law's; the bounded discrete law is an exponential family in ln k, so
its Fisher information is exactly n Var_alpha(ln k) and the 95 % interval is
alpha +- 1.96 / sqrt(n Var_alpha(ln k)).
"""
from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass

import numpy as np
from scipy.special import log_ndtr, logsumexp

#: Fewest fragments (and distinct sizes) a fit is tried on.
MIN_FRAGMENTS = 10
MIN_SIZES = 3
#: The least span k_max / k_min of the power law's range: a decade, less does not test a power law
#: (at the top of the range a few large pieces, grains that lost a few elements, would otherwise
#: give the smallest KS distance to a steep law of no meaning).
MIN_SPAN = 10.0
#: Two-sided p below which the likelihood-ratio test's sign is taken as decided.
DECIDED_P = 0.1
#: The exponents searched [(low, high)], wider than the package's default (0, 3).
ALPHA_RANGE = (0.01, 8.0)
#: The least gain in ln L of the log-normal over its sigma -> infinity limit (the binned power
#: law) for the log-normal to count as fitted: half the 5 % point, 2.71, of the boundary test's
#: chi-square mixture (Self & Liang 1987).
CURVATURE_GAIN = 1.355


@dataclass(frozen=True)
class SizeFit:
    """The fits of one sample of fragment sizes (module doc); sizes in elements."""

    n: int                       # fragments fitted (1 <= k <= k_max)
    k_max: int
    k_min: int                   # the power law's lower cut-off (KS)
    n_tail: int                  # fragments at or above k_min
    alpha: float                 # power-law exponent on [k_min, k_max]
    alpha_low: float             # its 95 % interval
    alpha_high: float
    ks_distance: float           # KS distance of that fit
    alpha_whole: float           # the exponent fitted on [1, k_max]
    lognormal_mu: float          # the log-normal's mu and sigma on [1, k_max] (of ln k)
    lognormal_sigma: float
    ratio: float                 # normalised log-likelihood ratio, power law vs log-normal
    p_value: float
    preferred: str               # "power_law" or "lognormal": the sign of ratio; "undecided"
    #                              when no log-normal was fitted (lognormal_note)
    decided: bool                # p_value < DECIDED_P
    tail_ratio: float            # the same test on k >= k_min
    tail_p_value: float
    lognormal_mode: float        # exp(mu - sigma^2), the log-normal density's peak [elements]:
    #                              below 1 the fitted log-normal falls over the whole range, a
    #                              power law whose local exponent 1 + (ln k - mu)/sigma^2 grows
    lognormal_note: str = ""     # why no log-normal was fitted on [1, k_max] (then mu, sigma,
    #                              ratio, p_value, lognormal_mode are NaN); "" when fitted
    tail_note: str = ""          # the same for the log-normal on the tail k >= k_min

    def as_dict(self) -> dict:
        return asdict(self)


def debris(report) -> np.ndarray:
    """(f,) True for every fragment of a :class:`~granfrag.analysis.fragments.FragmentReport`
    but the largest of each grain (the first of equals): the debris, without the residue of a
    chipped grain (or the grain itself, unbroken)."""
    out = np.ones(len(report.fragment_mass), dtype=bool)
    if len(out):
        order = np.lexsort((-report.fragment_mass, report.fragment_grain))
        first = np.r_[True, np.diff(report.fragment_grain[order]) != 0]
        out[order[first]] = False
    return out


def power_law_pmf(k, alpha: float, k_min: int, k_max: int) -> np.ndarray:
    """k^-alpha / sum_{j=k_min}^{k_max} j^-alpha (0 outside [k_min, k_max])."""
    j = np.arange(k_min, k_max + 1, dtype=float)
    norm = np.sum(j ** -alpha)
    k = np.asarray(k, dtype=float)
    inside = (k >= k_min) & (k <= k_max)
    return np.where(inside, np.maximum(k, 1) ** -alpha / norm, 0.0)


def _log_between(lo, hi):
    """ln P(lo < Z < hi) of a standard normal Z, in logarithms from the side where it does not
    cancel or underflow (ln Phi by ``log_ndtr``: exact far into both tails)."""
    lo, hi = np.broadcast_arrays(np.asarray(lo, dtype=float), np.asarray(hi, dtype=float))
    upper = lo > 0  # both in the upper tail: P = Phi(-lo) - Phi(-hi)
    a = np.where(upper, log_ndtr(-lo), log_ndtr(hi))
    b = np.where(upper, log_ndtr(-hi), log_ndtr(lo))
    with np.errstate(divide="ignore", invalid="ignore"):
        return a + np.log1p(-np.exp(b - a))


def lognormal_logpmf(k, mu: float, sigma: float, k_max: int, k_min: int = 1) -> np.ndarray:
    """ln of :func:`lognormal_pmf` (-inf outside [k_min, k_max])."""
    k = np.asarray(k, dtype=float)
    inside = (k >= k_min) & (k <= k_max)
    kk = np.clip(k, k_min, k_max)
    z = lambda x: (np.log(x) - mu) / sigma  # noqa: E731
    out = _log_between(z(kk - 0.5), z(kk + 0.5)) - _log_between(z(k_min - 0.5), z(k_max + 0.5))
    return np.where(inside, out, -np.inf)


def lognormal_pmf(k, mu: float, sigma: float, k_max: int, k_min: int = 1) -> np.ndarray:
    """The discretised log-normal on [k_min, k_max] (module doc): the mass of the log-normal in
    [k - 1/2, k + 1/2] over its mass in [k_min - 1/2, k_max + 1/2]."""
    return np.exp(lognormal_logpmf(k, mu, sigma, k_max, k_min))


#: Gauss-Legendre nodes and weights on [-1, 1] for the bins' masses in u = ln x.
_GL_NODES, _GL_WEIGHTS = np.polynomial.legendre.leggauss(24)


def curved_logpmf(sizes, a: float, b: float, k_min: int, k_max: int) -> np.ndarray:
    """ln p(k) of the discretised law of density ~ x^-a exp(-b ln^2 x) on [k_min, k_max]: the
    log-normal in the coordinates a = 1 - mu / sigma^2, b = 1 / (2 sigma^2) >= 0, where b = 0 is
    its sigma -> infinity limit, the continuous power law x^-a binned on [k - 1/2, k + 1/2].
    Each bin's mass int exp((1 - a) u - b u^2) du over u = ln x is taken by 24-point
    Gauss-Legendre quadrature, in logarithms (finite for every a and b >= 0)."""
    ks = np.arange(k_min, k_max + 1, dtype=float)
    lo, hi = np.log(ks - 0.5), np.log(ks + 0.5)
    half, mid = 0.5 * (hi - lo), 0.5 * (hi + lo)
    u = half[:, None] * _GL_NODES[None, :] + mid[:, None]
    e = (1.0 - a) * u - b * u * u
    log_mass = np.log(half) + logsumexp(e, axis=1, b=_GL_WEIGHTS[None, :])
    norm = logsumexp(log_mass)
    return (log_mass - norm)[np.asarray(sizes, dtype=np.int64) - k_min]


@dataclass(frozen=True)
class LognormalFit:
    """A log-normal fit (:func:`fit_lognormal`): mu, sigma of ln k, or NaN with ``note`` saying
    why the sample does not support one."""

    mu: float
    sigma: float
    note: str = ""  # ASCII without commas (a CSV cell, an HDF5 byte string)

    @property
    def fitted(self) -> bool:
        return not self.note


def fit_lognormal(k, k_max: int, k_min: int = 1) -> LognormalFit:
    """The discretised log-normal on [k_min, k_max] by maximum likelihood, or a refusal.

    The likelihood is maximised first over (a, b) of :func:`curved_logpmf`, b >= 0 (the
    log-normal with its sigma -> infinity limit, the binned power law, included), then polished
    over (mu, ln sigma) on the exact law.  Refused (NaN, ``note``) when the sample has fewer than
    :data:`MIN_SIZES` distinct sizes (two parameters on two sizes fit any pair of counts), or when
    the curvature b is not resolved: the gain in log-likelihood over b = 0 is below
    :data:`CURVATURE_GAIN` (2 ln L ratio < 2.71, the 5 % level of the boundary test, Self & Liang
    1987).  There the maximum sits at, or runs off towards, sigma -> infinity with
    mu = (1 - a) sigma^2 -> -infinity: the data are straight or convex on log-log axes and
    determine no log-normal (on the demo's 79 fragments the old fit stopped at mu = -5328,
    sigma = 142, where its likelihood was rounding error in the normal's far tail)."""
    from scipy.optimize import minimize

    sizes, counts = np.unique(np.asarray(k, dtype=float), return_counts=True)
    if len(sizes) < MIN_SIZES:
        return LognormalFit(math.nan, math.nan,
                            f"fewer than {MIN_SIZES} distinct sizes ({len(sizes)}) on "
                            f"{k_min}..{k_max}")

    def nll_ab(p):
        return -float(np.sum(counts * curved_logpmf(sizes, p[0], p[1], k_min, k_max)))

    bounds = [(ALPHA_RANGE[0] - 8.0, ALPHA_RANGE[1]), (0.0, 50.0)]
    best = flat = None
    for a0 in (0.0, 1.0, 2.0, 3.0):
        r = minimize(nll_ab, [a0, 0.2], method="L-BFGS-B", bounds=bounds)
        best = r if best is None or r.fun < best.fun else best
        r0 = minimize(lambda p: nll_ab([p[0], 0.0]), [a0], method="L-BFGS-B",
                      bounds=bounds[:1])
        flat = r0 if flat is None or r0.fun < flat.fun else flat
    gain = float(flat.fun - best.fun)
    if not gain >= CURVATURE_GAIN:
        return LognormalFit(math.nan, math.nan,
                            f"no log-normal: its best fit is its sigma -> infinity limit (a "
                            f"power law; ln L gain of the curvature {max(gain, 0.0):.2f} < "
                            f"{CURVATURE_GAIN})")
    a, b = (float(x) for x in best.x)
    start = [(1.0 - a) / (2.0 * b), -0.5 * math.log(2.0 * b)]

    def nll(p):
        lp = lognormal_logpmf(sizes, p[0], math.exp(p[1]), k_max, k_min)
        return -float(np.sum(counts * np.maximum(np.nan_to_num(lp, nan=-1e300), -1e300)))

    polished = minimize(nll, start, method="Nelder-Mead",
                        options={"xatol": 1e-8, "fatol": 1e-10, "maxiter": 4000})
    p = polished.x if polished.fun <= nll(start) else start
    return LognormalFit(float(p[0]), float(math.exp(p[1])))


def compare(k, alpha: float, mu: float, sigma: float, k_min: int, k_max: int
            ) -> tuple[float, float]:
    """Vuong's normalised log-likelihood ratio (power law vs log-normal, both on
    [k_min, k_max]) and its p-value, by ``powerlaw``'s ``loglikelihood_ratio``; NaN, NaN when
    the log-normal was refused (mu, sigma NaN)."""
    from powerlaw import loglikelihood_ratio

    k = np.asarray(k, dtype=float)
    k = k[k >= k_min]
    if not (math.isfinite(mu) and math.isfinite(sigma)):
        return math.nan, math.nan  # no log-normal to compare with (fit_lognormal's note)
    with np.errstate(divide="ignore"):
        l1 = np.log(power_law_pmf(k, alpha, k_min, k_max))
        l2 = np.maximum(lognormal_logpmf(k, mu, sigma, k_max, k_min), -690.0)
    if np.allclose(l1, l2, rtol=0, atol=1e-12):
        return 0.0, 1.0
    r, p = loglikelihood_ratio(l1, l2, nested=False, normalized_ratio=True)
    return float(r), float(p)


def alpha_interval(alpha: float, n: int, k_min: int, k_max: int,
                   z: float = 1.959964) -> tuple[float, float]:
    """The 95 % interval alpha +- z / sqrt(n Var_alpha(ln k)) of the bounded discrete law."""
    p = power_law_pmf(np.arange(k_min, k_max + 1), alpha, k_min, k_max)
    lk = np.log(np.arange(k_min, k_max + 1, dtype=float))
    var = float(np.sum(p * lk ** 2) - np.sum(p * lk) ** 2)
    if not (n > 0 and var > 0):
        return math.nan, math.nan
    half = z / math.sqrt(n * var)
    return alpha - half, alpha + half


def _power_law_fit(powerlaw, k, k_min: int, k_max: int) -> tuple[float, float]:
    """(alpha, KS distance) of ``powerlaw``'s bounded discrete power law on [k_min, k_max]."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with np.errstate(all="ignore"):
            fit = powerlaw.Fit(k, discrete=True, xmin=float(k_min), xmax=float(k_max), verbose=0,
                               parameter_ranges={"alpha": list(ALPHA_RANGE)})
            return float(fit.power_law.alpha), float(fit.power_law.D)


def _tail_fit(powerlaw, k, k_max: int) -> tuple[int, float, float]:
    """(k_min, alpha, KS distance): the cut-off of smallest KS distance among the sizes with at
    least :data:`MIN_FRAGMENTS` fragments and two distinct sizes at or above them and a range
    k_max / k_min of :data:`MIN_SPAN` or more (Clauset et al. 2009, section 3.3; ``powerlaw.Fit``'s own search also tries tails of one or two
    fragments, and fails on some).  Each candidate is fitted by ``powerlaw``."""
    best = (1, math.nan, math.inf)
    for c in np.unique(k):
        tail = k[k >= c]
        if len(tail) < MIN_FRAGMENTS or len(np.unique(tail)) < 2 or k_max < MIN_SPAN * c:
            break  # the tails only shrink from here
        try:
            alpha, d = _power_law_fit(powerlaw, k, int(c), k_max)
        except (ValueError, ZeroDivisionError, FloatingPointError):
            continue
        if math.isfinite(d) and d < best[2]:
            best = (int(c), alpha, d)
    return best


def fit_sizes(sizes, k_max: int) -> SizeFit | None:
    """Fit the fragment sizes ``sizes`` [elements] (module doc); those above ``k_max`` are left
    out.  None when fewer than :data:`MIN_FRAGMENTS` fragments or :data:`MIN_SIZES` distinct sizes
    remain, or k_max < :data:`MIN_SPAN` (no decade to fit)."""
    import powerlaw

    k = np.asarray(sizes, dtype=float)
    k = k[(k >= 1) & (k <= k_max)]
    if (k_max < max(MIN_SIZES, MIN_SPAN) or len(k) < MIN_FRAGMENTS
            or len(np.unique(k)) < MIN_SIZES):
        return None
    k_min, alpha, ks = _tail_fit(powerlaw, k, k_max)
    if not math.isfinite(alpha):
        return None
    alpha_whole = _power_law_fit(powerlaw, k, 1, k_max)[0]
    whole = fit_lognormal(k, k_max)
    mu, sigma = whole.mu, whole.sigma
    ratio, p = compare(k, alpha_whole, mu, sigma, 1, k_max)
    tail = fit_lognormal(k[k >= k_min], k_max, k_min)
    tail_ratio, tail_p = compare(k, alpha, tail.mu, tail.sigma, k_min, k_max)
    preferred = ("undecided" if not whole.fitted
                 else "power_law" if ratio > 0 else "lognormal")
    n_tail = int(np.count_nonzero(k >= k_min))
    low, high = alpha_interval(alpha, n_tail, k_min, k_max)
    return SizeFit(n=len(k), k_max=int(k_max), k_min=k_min, n_tail=n_tail, alpha=alpha,
                   alpha_low=low, alpha_high=high, ks_distance=ks, alpha_whole=alpha_whole,
                   lognormal_mu=mu, lognormal_sigma=sigma, ratio=ratio, p_value=p,
                   preferred=preferred, decided=bool(whole.fitted and p < DECIDED_P),
                   tail_ratio=float(tail_ratio), tail_p_value=float(tail_p),
                   lognormal_mode=_mode(mu, sigma), lognormal_note=whole.note,
                   tail_note=tail.note)


def _mode(mu: float, sigma: float) -> float:
    if not (math.isfinite(mu) and math.isfinite(sigma)):
        return math.nan
    with np.errstate(over="ignore", under="ignore"):
        return float(np.exp(np.clip(mu - sigma ** 2, -745.0, 709.0)))

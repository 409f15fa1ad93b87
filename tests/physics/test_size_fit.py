"""Fits of the fragment size distribution (granfrag.analysis.size_fit) on samples of known law.

The samples are drawn here, by inverse sampling of the exact pmf, not by the module under test."""
import numpy as np
import pytest

from granfrag.analysis.size_fit import (alpha_interval, curved_logpmf, fit_lognormal, fit_sizes,
                                        lognormal_pmf, power_law_pmf)


def bounded_power_law(rng, alpha, k_max, n):
    """n draws of p(k) = k^-alpha / sum_{j=1}^{k_max} j^-alpha, k = 1 .. k_max."""
    k = np.arange(1, k_max + 1)
    p = k ** -float(alpha)
    return rng.choice(k, size=n, p=p / p.sum())


def test_power_law_exponent_recovered():
    """alpha = 1.8 on 1..500, 20000 fragments: within 0.05 (the 95 % interval is about +-0.01),
    the interval covers the truth, the KS cut-off stays at the bottom of a pure power law."""
    rng = np.random.default_rng(20261224)
    fit = fit_sizes(bounded_power_law(rng, 1.8, 500, 20000), 500)
    assert abs(fit.alpha - 1.8) < 0.05
    assert fit.alpha_low < 1.8 < fit.alpha_high
    assert fit.alpha_high - fit.alpha_low < 0.05
    assert fit.k_min <= 3
    assert abs(fit.alpha_whole - 1.8) < 0.05


@pytest.mark.parametrize("seed", [1, 2])
def test_lognormal_called_lognormal(seed):
    """Sizes round(exp(N(2.5, 0.8))) on 1..500, 5000 fragments: the log-normal wins, decided
    (p < 0.1), with mu and sigma near the truth (rounding moves them by well under 0.1)."""
    rng = np.random.default_rng(seed)
    k = np.rint(np.exp(rng.normal(2.5, 0.8, 6000)))
    k = k[(k >= 1) & (k <= 500)][:5000]
    fit = fit_sizes(k, 500)
    assert fit.preferred == "lognormal" and fit.decided and fit.ratio < 0
    assert abs(fit.lognormal_mu - 2.5) < 0.1 and abs(fit.lognormal_sigma - 0.8) < 0.1
    assert fit.lognormal_mode == pytest.approx(np.exp(2.5 - 0.8 ** 2), rel=0.3)  # 6.4 elements


def test_power_law_preferred_on_its_own_data():
    """A steep power law (alpha = 2.5) over three decades: the ratio's sign favours the power law."""
    rng = np.random.default_rng(7)
    fit = fit_sizes(bounded_power_law(rng, 2.5, 1000, 20000), 1000)
    assert fit.ratio > 0 and fit.preferred == "power_law"


def test_sizes_above_kmax_and_small_samples():
    """Intact grains (k = K > k_max) stay out of the fit; too few fragments give None."""
    rng = np.random.default_rng(3)
    k = np.r_[bounded_power_law(rng, 1.8, 56, 3000), np.full(500, 57)]
    fit = fit_sizes(k, 56)
    assert fit.n == 3000 and fit.k_max == 56
    assert fit_sizes([1, 2, 3, 1, 2], 56) is None
    assert fit_sizes(np.ones(100), 56) is None


def test_pmfs_normalised_and_interval_from_fisher_information():
    """Both pmfs sum to 1 on their ranges; the interval's half-width is 1.96 / sqrt(n Var ln k),
    Var taken here by direct sums."""
    k = np.arange(1, 58)
    assert power_law_pmf(k, 1.8, 1, 57).sum() == pytest.approx(1.0, abs=1e-12)
    assert power_law_pmf(k, 1.8, 4, 57)[:3].sum() == 0.0
    assert lognormal_pmf(k, 1.0, 0.7, 57).sum() == pytest.approx(1.0, abs=1e-12)
    w = k ** -1.8 / np.sum(k ** -1.8)
    var = np.sum(w * np.log(k) ** 2) - np.sum(w * np.log(k)) ** 2
    lo, hi = alpha_interval(1.8, 400, 1, 57)
    assert (hi - lo) / 2 == pytest.approx(1.959964 / np.sqrt(400 * var), rel=1e-9)


def test_cut_off_keeps_a_decade_below_the_largest_pieces():
    """A power law of 1.8 on 1..158 with a bump of 20 large pieces at 150-158 (grains that lost
    a few elements): k_min stays within a decade of k_max (<= 15), where the KS distance over
    the bump alone would have picked a cut-off near 150 and a steep, meaningless exponent."""
    rng = np.random.default_rng(11)
    k = np.r_[bounded_power_law(rng, 1.8, 158, 400), rng.integers(150, 159, 20)]
    fit = fit_sizes(k, 158)
    assert fit.k_min <= 15 and fit.n_tail >= 10
    assert 1.0 < fit.alpha < 2.5


def test_lognormal_refused_where_the_data_show_no_curvature():
    """The demo's bed (examples/quick.toml, 79 pieces of 1..56 elements at 2.5 ms; the first fit
    ran off to mu = -5328, sigma = 142 and its mode to 5e-324): no log-normal, stated, NaN
    parameters and ratio, preferred "undecided"; the power law's fit is unchanged by it.  A pure
    power law (2.0 on 1..56, 400 draws) is refused the same way: its sigma -> infinity limit is
    the best log-normal."""
    sizes = [1, 2, 3, 4, 5, 6, 8, 13, 16, 33, 44, 48, 52, 53, 54, 55, 56]
    counts = [40, 8, 4, 2, 1, 1, 1, 2, 1, 1, 1, 1, 1, 1, 3, 5, 6]
    fit = fit_sizes(np.repeat(sizes, counts), 56)
    assert fit.preferred == "undecided" and not fit.decided
    assert "sigma -> infinity" in fit.lognormal_note
    assert all(np.isnan(v) for v in (fit.lognormal_mu, fit.lognormal_sigma, fit.ratio,
                                      fit.p_value, fit.lognormal_mode))
    assert 1.0 < fit.alpha < 1.6 and fit.n == 79
    pure = fit_sizes(bounded_power_law(np.random.default_rng(5), 2.0, 56, 400), 56)
    assert pure.preferred == "undecided" and np.isnan(pure.lognormal_mu)
    assert abs(pure.alpha - 2.0) < 0.2


def test_lognormal_of_few_sizes_refused_and_curved_samples_stay_finite():
    """Two distinct sizes: refused with its reason.  A small curved sample (60 draws of
    round(exp(N(1.5, 0.7)))) gives finite parameters within 0.5 of the truth and a mode above
    one element, never a run-away."""
    few = fit_lognormal(np.repeat([1.0, 2.0], [30, 10]), 56)
    assert not few.fitted and "fewer than 3 distinct sizes (2)" in few.note
    assert np.isnan(few.mu) and np.isnan(few.sigma)
    rng = np.random.default_rng(4)
    k = np.rint(np.exp(rng.normal(1.5, 0.7, 80)))
    k = k[(k >= 1) & (k <= 56)][:60]
    fit = fit_sizes(k, 56)
    assert fit.lognormal_note == "" and fit.preferred in ("lognormal", "power_law")
    assert abs(fit.lognormal_mu - 1.5) < 0.5 and abs(fit.lognormal_sigma - 0.7) < 0.5
    assert fit.lognormal_mode > 1.0


def test_lognormal_logpmf_finite_far_in_the_tail():
    """At mu = -5328, sigma = 142 (the old run-away) the exact pmf, taken in logarithms, still
    sums to 1 and matches its b-form (a = 1 - mu/sigma^2, b = 1/(2 sigma^2)) by quadrature."""
    k = np.arange(1, 57)
    p = lognormal_pmf(k, -5328.0, 142.0, 56)
    assert p.sum() == pytest.approx(1.0, abs=1e-9)
    a, b = 1 + 5328.0 / 142.0 ** 2, 1 / (2 * 142.0 ** 2)
    assert np.allclose(np.log(p), curved_logpmf(k, a, b, 1, 56), atol=1e-6)

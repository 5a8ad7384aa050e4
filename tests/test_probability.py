"""Binomial intervals against their defining equations, coverage of a known probability
(P[U1 + U2 > 1.5] = 1/8), and surrogate probabilities with surrogate-error intervals."""

import warnings

import numpy as np
import pytest
from scipy import optimize, stats

from surrogates import GPRegressor, PCERegressor
from uqbrake.stats.probability import (clopper_pearson_interval, mc_probability, surrogate_probability,
                                 wilson_interval)

UNIFORMS = [stats.uniform(0, 1)] * 2
P_TRUE = 0.125  # P[U1 + U2 > 1.5]: the triangle of legs 1/2


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (37, 400), (500, 1000)])
def test_wilson_is_the_inverted_score_test(k, n):
    # Wilson's bounds are the roots p of (k/n - p)^2 = z^2 p (1 - p) / n.
    z = stats.norm.ppf(0.975)
    lo, hi = wilson_interval(k, n, 0.95)
    g = lambda p: (k / n - p) ** 2 - z * z * p * (1 - p) / n  # noqa: E731
    eps = 1e-13  # g vanishes at p = k/n only when k = 0 or n: bracket just inside
    roots = [optimize.brentq(g, 0.0, min(k / n, 1 - eps), xtol=1e-14) if k > 0 else 0.0,
             optimize.brentq(g, max(k / n, eps), 1.0, xtol=1e-14) if k < n else 1.0]
    np.testing.assert_allclose([lo, hi], roots, atol=1e-10)


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (37, 400)])
def test_clopper_pearson_tail_equations(k, n):
    lo, hi = clopper_pearson_interval(k, n, 0.95)
    if k > 0:
        assert stats.binom.sf(k - 1, n, lo) == pytest.approx(0.025, rel=1e-8)
    else:
        assert lo == 0.0
    if k < n:
        assert stats.binom.cdf(k, n, hi) == pytest.approx(0.025, rel=1e-8)
    else:
        assert hi == 1.0


def test_intervals_cover_a_known_probability():
    rng = np.random.default_rng(0)
    hits = {"wilson": 0, "clopper-pearson": 0}
    reps, n = 400, 200
    for _ in range(reps):
        U = rng.random((n, 2))
        for method in hits:
            est = mc_probability(U.sum(axis=1), 1.5, method=method)
            hits[method] += est.low[0] <= P_TRUE <= est.high[0]
    # Nominal 95 %: with 400 repetitions the observed coverage has a std of ~1.1 %; Clopper-Pearson
    # is conservative by construction.
    assert hits["wilson"] / reps > 0.92
    assert hits["clopper-pearson"] / reps >= 0.95


def test_surrogate_probability_of_an_exact_pce_covers_the_truth():
    rng = np.random.default_rng(1)
    X = rng.random((30, 2))
    pce = PCERegressor(UNIFORMS, max_degree=2, n_bootstrap=20, random_state=0).fit(X, X.sum(axis=1))
    est = surrogate_probability(pce, UNIFORMS, threshold=1.5, n_samples=10**6, seed=3)
    assert est.n == 10**6
    # The surrogate is exact, so only sampling error remains: ~0.0007 half-width at 1e6 samples.
    assert est.low[0] <= P_TRUE <= est.high[0]
    assert est.high[0] - est.low[0] < 0.0015
    assert abs(est.surrogate_low[0]) < 1e-12 and abs(est.surrogate_high[0]) < 1e-12
    again = surrogate_probability(pce, UNIFORMS, threshold=1.5, n_samples=10**6, seed=3)
    assert again.to_dict() == est.to_dict()


def test_gp_surrogate_error_widens_the_interval():
    # A GP of sin(8 x1) + x2 on 12 points is uncertain: its posterior draws move P by more
    # than the sampling error of 1e5 samples, and the total interval still covers the truth.
    f = lambda X: np.sin(8 * X[:, 0]) + X[:, 1]  # noqa: E731
    rng = np.random.default_rng(2)
    X = rng.random((12, 2))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sklearn bound warnings
        gp = GPRegressor(random_state=0).fit(X, f(X))
    est = surrogate_probability(gp, UNIFORMS, threshold=1.2, n_samples=10**5, seed=4, n_draws=200,
                                n_draw_points=500)
    Xr = rng.random((10**6, 2))
    p_true = np.mean(f(Xr) > 1.2)
    sampling = est.sampling_high[0] - est.sampling_low[0]
    assert est.high[0] - est.low[0] > 5 * sampling  # measured: 0.146 against 0.006
    assert est.low[0] <= p_true <= est.high[0], (est.low, est.p, est.high, p_true)


def test_several_outputs_and_errors():
    est = mc_probability(np.array([[1.0, -1.0], [2.0, 1.0], [-1.0, -2.0], [3.0, -3.0]]))
    np.testing.assert_allclose(est.p, [0.75, 0.25])
    with pytest.raises(ValueError, match="0 <= k <= n"):
        wilson_interval(5, 3)
    with pytest.raises(ValueError, match="interval method"):
        mc_probability(np.ones(3), method="jeffreys")

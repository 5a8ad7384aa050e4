"""Binomial intervals against their defining equations and closed forms, direct MC estimates from
counts, presence scaling, coverage of a known probability (P[U1 + U2 > 1.5] = 1/8), and surrogate
probabilities with surrogate-error intervals."""

import warnings

import numpy as np
import pytest
from scipy import optimize, stats

from surrogates import GPRegressor, PCERegressor
from uqbrake.stats.probability import (ProbabilityEstimate, clopper_pearson_interval, count_probability,
                                      mc_probability, presence_scaled, surrogate_probability, wilson_interval)

UNIFORMS = [stats.uniform(0, 1)] * 2
P_TRUE = 0.125  # P[U1 + U2 > 1.5]: the triangle of legs 1/2


def test_clopper_pearson_against_beta_quantiles_and_edge_cases():
    lo, hi = clopper_pearson_interval(7, 20, 0.95)
    assert lo == pytest.approx(stats.beta(7, 14).ppf(0.025), rel=1e-12)
    assert hi == pytest.approx(stats.beta(8, 13).ppf(0.975), rel=1e-12)
    # k = 0: [0, 1 - (alpha/2)^(1/n)]; k = n: [(alpha/2)^(1/n), 1] (closed forms)
    lo0, hi0 = clopper_pearson_interval(0, 30, 0.95)
    assert lo0 == 0.0 and hi0 == pytest.approx(1 - 0.025 ** (1 / 30), rel=1e-12)
    lon, hin = clopper_pearson_interval(30, 30, 0.95)
    assert hin == 1.0 and lon == pytest.approx(0.025 ** (1 / 30), rel=1e-12)
    # vectorised, and the interval really covers at its nominal level or more (exact binomial sum)
    n, p = 25, 0.3
    k = np.arange(n + 1)
    lo, hi = clopper_pearson_interval(k, n, 0.9)
    coverage = stats.binom.pmf(k, n, p)[(lo <= p) & (p <= hi)].sum()
    assert coverage >= 0.9


def test_wilson_formula_and_its_limits():
    k, n, z = 12, 40, stats.norm.ppf(0.975)
    p = k / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    lo, hi = wilson_interval(k, n)
    assert (lo, hi) == pytest.approx((centre - half, centre + half), rel=1e-12)
    lo0, hi0 = wilson_interval(0, 10)
    assert lo0 == pytest.approx(0.0, abs=1e-15) and hi0 == pytest.approx(z**2 / (10 + z**2), rel=1e-12)
    with pytest.raises(ValueError, match="0 <= k <= n"):
        wilson_interval(5, 4)


def test_count_probability_is_k_over_n_with_the_binomial_interval():
    for method, interval in (("wilson", wilson_interval), ("clopper-pearson", clopper_pearson_interval)):
        est = count_probability(7, 20, confidence=0.9, method=method)
        lo, hi = interval(7, 20, 0.9)
        assert est.p.tolist() == [7 / 20] and est.n == 20 and est.method == method
        assert (est.low[0], est.high[0]) == (lo, hi) == (est.sampling_low[0], est.sampling_high[0])
        assert np.isnan(est.surrogate_low).all() and np.isnan(est.surrogate_high).all()
    # vectorised over k; mc_probability counts and then does the same
    v = np.array([[1.0, -1.0], [2.0, 1.0], [-1.0, -2.0], [3.0, -3.0]])
    a, b = count_probability([3, 1], 4), mc_probability(v)
    for name in ("p", "low", "high"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes()
    with pytest.raises(ValueError, match="0 <= k <= n"):
        count_probability(5, 4)


def test_presence_scaled_scales_every_part():
    est = ProbabilityEstimate([0.5], [0.4], [0.7], [0.45], [0.55], [-0.05], [0.1], 1000, 0.95, "wilson")
    s = presence_scaled(est, 30, 40)
    for name in ("p", "low", "high", "sampling_low", "sampling_high", "surrogate_low", "surrogate_high"):
        assert getattr(s, name)[0] == (30 / 40) * getattr(est, name)[0]
    assert (s.n, s.confidence, s.method) == (1000, 0.95, "wilson")
    assert presence_scaled(est, 40, 40).p[0] == 0.5
    with pytest.raises(ValueError, match="n_present = 0, n = 40"):
        presence_scaled(est, 0, 40)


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

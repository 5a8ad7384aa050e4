"""Probability of instability of the classified surrogate: the mean of the classifier's
P[unstable | x] over the inputs, not the fraction of inputs whose most likely label is unstable.

A label that stays random given the inputs (i.i.d. roughness that is not an input, as in the FE
study) is the case the sign of the latent function gets wrong: P = 0 for a minority class."""

import warnings

import numpy as np
import pytest
from scipy import stats

from surrogates import ClassifiedGrowthSurrogate, GPRegressor
from uqbrake.stats.probability import (binomial_interval, clopper_pearson_interval, surrogate_probability,
                                       wilson_interval)

UNIFORMS = [stats.uniform()] * 2
N_TRAIN = 100


def _fit(X, labels, sigma):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ClassifiedGrowthSurrogate(GPRegressor(n_restarts_optimizer=0, random_state=0)).fit(
            X, sigma, unstable=labels)


@pytest.fixture(scope="module")
def random_labels():
    """Label Bernoulli(0.2) independent of x; growth rate +1 or -1 (plus noise) by label."""
    rng = np.random.default_rng(0)
    X = rng.random((N_TRAIN, 2))
    lab = rng.random(N_TRAIN) < 0.2
    sigma = np.where(lab, 1.0, -1.0) + 0.1 * rng.standard_normal(N_TRAIN)
    return X, lab, _fit(X, lab, sigma)


@pytest.fixture(scope="module")
def step_labels():
    """Label 1[x0 > 0.3] on U(0, 1)^2: exact P = 0.7."""
    rng = np.random.default_rng(0)
    X = rng.random((N_TRAIN, 2))
    lab = X[:, 0] > 0.3
    sigma = np.where(lab, X[:, 0] - 0.3, -0.1 - 0.1 * X[:, 1])
    return X, lab, _fit(X, lab, sigma)


def test_random_labels_give_their_rate_not_zero(random_labels):
    X, lab, model = random_labels
    est = surrogate_probability(model, UNIFORMS, n_samples=20000, seed=1, n_draws=200)
    frac = lab.mean()  # 0.21 here; its binomial std over 100 labels is 0.04
    assert est.p[0] == pytest.approx(frac, abs=0.02)
    assert est.p[0] == pytest.approx(0.2, abs=0.05)
    assert est.low[0] <= 0.2 <= est.high[0]
    # the sampling part: a Bernoulli(p(x)) mixture, binomial interval at k = n P
    lo, hi = wilson_interval(20000 * est.p[0], 20000, whole=False)
    np.testing.assert_allclose([est.sampling_low[0], est.sampling_high[0]], [lo, hi], rtol=1e-12)
    # the surrogate error (latent draws through the link) widens it
    assert est.low[0] < est.sampling_low[0] and est.high[0] > est.sampling_high[0]
    # counting the most likely label instead gives 0, the failure seen on the FE study
    Xt = np.random.default_rng(2).random((5000, 2))
    assert np.mean(model.predict(Xt) > 0) == 0.0
    assert np.all(model.probability(Xt) < 0.5)


def test_step_labels_give_the_exact_probability(step_labels):
    _, _, model = step_labels
    est = surrogate_probability(model, UNIFORMS, n_samples=20000, seed=1, n_draws=200)
    # measured 0.672 [0.559, 0.730]: the classifier's probabilities blur the step over its length scale
    assert est.p[0] == pytest.approx(0.7, abs=0.04)
    assert est.low[0] <= 0.7 <= est.high[0]
    assert est.high[0] - est.low[0] < 0.25
    p = model.probability(np.array([[0.05, 0.5], [0.95, 0.5]]))
    assert p[0] < 0.1 and p[1] > 0.9  # confident away from the step (measured 0.056, 0.95)


def test_seeded_reproducibility(step_labels):
    _, _, model = step_labels
    kw = dict(n_samples=5000, n_draws=50, chunk_size=1000)
    a = surrogate_probability(model, UNIFORMS, seed=7, **kw)
    b = surrogate_probability(model, UNIFORMS, seed=7, **kw)
    c = surrogate_probability(model, UNIFORMS, seed=8, **kw)
    assert a.to_dict() == b.to_dict()
    assert a.p[0] != c.p[0]


def test_draws_agree_with_the_probability(step_labels):
    _, _, model = step_labels
    Xt = np.random.default_rng(3).random((200, 2))
    p = model.probability(Xt)
    assert p.shape == (200,) and np.all((p >= 0) & (p <= 1))
    pd = model.probability_draws(Xt, n_draws=4000, seed=4)
    assert pd.shape == (4000, 200)
    # mean of sigmoid(f_b) against scikit-learn's probit approximation of E[sigmoid(f)]
    np.testing.assert_allclose(pd.mean(axis=0), p, atol=0.01)
    # growth-rate draws: Bernoulli labels given the drawn probabilities, 4000 draws: std <= 0.008
    d = model.predict_draws(Xt, n_draws=4000, seed=4)
    assert d.shape == (4000, 200, 1)
    np.testing.assert_allclose(np.mean(d[..., 0] > 0, axis=0), p, atol=0.04)
    np.testing.assert_array_equal(d, model.predict_draws(Xt, n_draws=4000, seed=4))
    # each side keeps its regression's value
    up = d[..., 0] > 0
    np.testing.assert_array_equal(np.where(up, d[..., 0], 0), np.where(up, model._growth(Xt, np.ones(200, bool)), 0))


def test_constant_label_and_threshold_mismatch():
    rng = np.random.default_rng(5)
    X = rng.random((20, 2))
    model = _fit(X, np.zeros(20, bool), -1.0 - X[:, 0])
    assert np.all(model.probability(X) == 0.0)
    # no classifier: draws of a rate constant in x, Jeffreys Beta(1/2, 20 + 1/2) for 0 of 20
    pd = model.probability_draws(X[:3], n_draws=20000, seed=1)
    assert pd.shape == (20000, 3) and np.all(pd[:, 0] == pd[:, 2])
    assert pd.mean() == pytest.approx(0.5 / 21, rel=0.03)
    assert np.quantile(pd[:, 0], 0.975) == pytest.approx(stats.beta.ppf(0.975, 0.5, 20.5), rel=0.03)
    est = surrogate_probability(model, UNIFORMS, n_samples=1000, seed=0, n_draws=4000)
    # P is the label, 0; its interval reaches the Jeffreys bound of 0 unstable of 20 labels
    assert est.p[0] == 0.0 and 0.0 <= est.surrogate_low[0] < 1e-3 and est.low[0] == 0.0
    assert est.surrogate_high[0] == pytest.approx(stats.beta.ppf(0.975, 0.5, 20.5), rel=0.05)
    assert est.high[0] == pytest.approx(np.hypot(wilson_interval(0, 1000)[1], est.surrogate_high[0]), rel=1e-12)
    with pytest.raises(ValueError, match="threshold 0.5 differs"):
        surrogate_probability(model, UNIFORMS, threshold=0.5, n_samples=10)


def test_real_counts_in_the_binomial_intervals():
    # whole k: the same as before; real k: between its neighbours, containing k / n
    for method in ("wilson", "clopper-pearson"):
        w = np.array(binomial_interval(30, 100, method=method), float)
        np.testing.assert_allclose(binomial_interval(30.0, 100, method=method, whole=False), w, rtol=1e-12)
        lo, hi = binomial_interval(30.4, 100, method=method, whole=False)
        lo0, hi0 = binomial_interval(30, 100, method=method)
        lo1, hi1 = binomial_interval(31, 100, method=method)
        assert lo0 < lo < lo1 and hi0 < hi < hi1 and lo < 0.304 < hi
    with pytest.raises(ValueError, match="whole numbers"):
        clopper_pearson_interval(30.4, 100)

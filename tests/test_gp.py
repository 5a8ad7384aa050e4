"""GPs: interpolation with tiny noise, std against the covariance diagonal, the batched torch GP
against scikit-learn on the same hyperparameters and at the likelihood optimum, seeded draws."""

import warnings

import numpy as np
import pytest

from surrogates import BatchedGPRegressor, GPHyperparameters, GPRegressor


def toy(X):
    return np.column_stack([np.sin(3 * X[:, 0]) + X[:, 1] ** 2, np.cos(2 * X[:, 1]) * X[:, 2], X.sum(axis=1)])


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(0)
    X = rng.random((40, 3))
    return X, toy(X), rng.random((25, 3))


@pytest.fixture(scope="module")
def sk_gp(data):
    X, Y, _ = data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # bound warnings of sklearn's optimiser
        return GPRegressor(random_state=0, n_restarts_optimizer=1).fit(X, Y)


def test_interpolates_training_points_with_tiny_noise(data):
    X, Y, _ = data
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gp = GPRegressor(noise_variance=1e-10, noise_variance_bounds=(1e-12, 1e-9), random_state=0).fit(X, Y)
    mean, std = gp.predict(X, return_std=True)
    # Noise <= 1e-9 of the standardised variance: residual and std at the data ~ sqrt(1e-9) or less.
    np.testing.assert_allclose(mean, Y, atol=1e-4 * np.abs(Y).max())
    assert np.all(std < 1e-3 * Y.std(axis=0))


@pytest.mark.parametrize("which", ["sklearn", "torch"])
def test_std_is_sqrt_of_covariance_diagonal(data, sk_gp, which):
    X, Y, Xq = data
    gp = sk_gp if which == "sklearn" else BatchedGPRegressor(optimizer=None,
                                                             hyperparameters=sk_gp.hyperparameters_).fit(X, Y)
    mean, std = gp.predict(Xq, return_std=True)
    mean2, cov = gp.predict(Xq, return_cov=True)
    assert cov.shape == (3, 25, 25)
    np.testing.assert_allclose(mean2, mean, rtol=1e-12)
    # Variances are differences prior - explained, so round-off is relative to the prior variance.
    prior = gp.hyperparameters_.signal_variance * gp.y_scale_**2
    np.testing.assert_allclose(std**2, np.maximum(np.diagonal(cov, axis1=1, axis2=2).T, 0), rtol=1e-8,
                               atol=1e-12 * prior.max())
    np.testing.assert_allclose(cov, np.transpose(cov, (0, 2, 1)), atol=1e-12)


def test_batched_torch_matches_sklearn_on_same_hyperparameters(data, sk_gp):
    X, Y, Xq = data
    bt = BatchedGPRegressor(optimizer=None, hyperparameters=sk_gp.hyperparameters_).fit(X, Y)
    m1, s1 = sk_gp.predict(Xq, return_std=True)
    m2, s2 = bt.predict(Xq, return_std=True)
    # Same formulas in float64: agreement to round-off, which for variances (prior - explained)
    # is relative to the prior variance (the linear third output sits at s^2 ~ 1e3). The means are
    # two Cholesky solves with K of condition ~1e13 (linear output): below 1e-8 relative on earlier
    # machines, 1.06e-8 (the linear output) on an AMD EPYC CI machine, so 1e-7.
    np.testing.assert_allclose(m2, m1, rtol=1e-7, atol=1e-10)
    prior = sk_gp.hyperparameters_.signal_variance * sk_gp.y_scale_**2
    np.testing.assert_allclose(s2**2, s1**2, rtol=1e-6, atol=1e-12 * prior.max())
    # K has condition ~ s^2 / tau^2 ~ 1e13 for the linear output: log det agrees to ~1e-6 relative.
    np.testing.assert_allclose(bt.log_marginal_likelihood_, sk_gp.log_marginal_likelihood_, rtol=1e-5)


def test_batched_optimum_reaches_sklearn_likelihood(data, sk_gp):
    X, Y, Xq = data
    bt = BatchedGPRegressor(random_state=0, n_restarts=1, max_iter=150).fit(X, Y)
    # Both maximise the same likelihood from different starts (measured: equal to 1e-6 nats, one
    # output 0.0014 nats better): within 0.01 nats.
    assert np.all(bt.log_marginal_likelihood_ > sk_gp.log_marginal_likelihood_ - 0.01), (
        bt.log_marginal_likelihood_, sk_gp.log_marginal_likelihood_)
    rel = np.sqrt(np.mean((bt.predict(Xq) - toy(Xq)) ** 2, axis=0)) / toy(Xq).std(axis=0)
    assert np.all(rel < 0.05), rel


def test_adam_improves_the_likelihood(data):
    X, Y, _ = data
    start = BatchedGPRegressor(optimizer=None, hyperparameters=GPHyperparameters(
        np.full((3, 3), 0.5), np.ones(3), np.full(3, 1e-4))).fit(X, Y)
    adam = BatchedGPRegressor(optimizer="adam", n_restarts=0, max_iter=100, lr=0.05).fit(X, Y)
    assert np.all(adam.log_marginal_likelihood_ > start.log_marginal_likelihood_ + 1.0)


@pytest.mark.parametrize("which", ["sklearn", "torch"])
def test_draws_are_seeded_and_match_the_posterior(data, sk_gp, which):
    X, Y, Xq = data
    gp = sk_gp if which == "sklearn" else BatchedGPRegressor(optimizer=None,
                                                             hyperparameters=sk_gp.hyperparameters_).fit(X, Y)
    a = gp.predict_draws(Xq[:5], n_draws=4000, seed=1)
    b = gp.predict_draws(Xq[:5], n_draws=4000, seed=1)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (4000, 5, 3)
    mean, std = gp.predict(Xq[:5], return_std=True)
    # 4000 draws: the sample mean is within 5 standard errors, the std within 10 %.
    assert np.all(np.abs(a.mean(axis=0) - mean) < 5 * std / np.sqrt(4000) + 1e-12)
    np.testing.assert_allclose(a.std(axis=0), std, rtol=0.1)


def test_one_dimensional_targets_and_errors(data):
    X, Y, Xq = data
    bt = BatchedGPRegressor(optimizer=None, hyperparameters=GPHyperparameters(
        np.full((1, 3), 0.5), [1.0], [1e-4])).fit(X, Y[:, 0])
    assert bt.predict(Xq).shape == (25,)
    assert bt.predict(Xq, return_std=True)[1].shape == (25,)
    with pytest.raises(ValueError, match="optimizer must be one of"):
        BatchedGPRegressor(optimizer="sgd").fit(X, Y)
    with pytest.raises(ValueError, match="hyperparameters are for shape"):
        BatchedGPRegressor(optimizer=None, hyperparameters=GPHyperparameters(
            np.ones((2, 3)), [1.0, 1.0], [0.0, 0.0])).fit(X, Y)


@pytest.mark.parametrize("nu", [1.5, 2.5])
def test_analytic_likelihood_gradient_matches_autograd(nu):
    import torch

    gp = BatchedGPRegressor(nu=nu)
    gen = torch.Generator().manual_seed(0)
    X = torch.rand(30, 3, dtype=torch.float64, generator=gen)
    Y = torch.randn(4, 30, dtype=torch.float64, generator=gen)
    u = [torch.randn(4, 3, dtype=torch.float64, generator=gen).requires_grad_(),
         torch.randn(4, dtype=torch.float64, generator=gen).requires_grad_(),
         (torch.randn(4, dtype=torch.float64, generator=gen) - 5).requires_grad_()]
    nll, _, _ = gp._nlml(torch, X, Y, *(torch.exp(v) for v in u))
    nll.sum().backward()
    D = (X[:, None, :] - X[None, :, :]) ** 2
    nll2, grads = gp._nlml_grad(torch, D, Y, *(torch.exp(v).detach() for v in u))
    # Two evaluations of the same float64 formulas: agreement to ~1e-9 (gradients are O(10)).
    np.testing.assert_allclose(nll2.numpy(), nll.detach().numpy(), rtol=1e-10)
    for v, g in zip(u, grads, strict=True):
        np.testing.assert_allclose(g.numpy(), v.grad.numpy(), rtol=1e-7, atol=1e-8)


def test_clone_and_seeded_refit_are_identical(data):
    from sklearn.base import clone

    X, Y, Xq = data
    a = BatchedGPRegressor(n_restarts=2, max_iter=60, random_state=5)
    b = clone(a)
    assert b.get_params() == a.get_params()
    pa, pb = a.fit(X, Y).predict(Xq), b.fit(X, Y).predict(Xq)
    np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(a.hyperparameters_.length_scale, b.hyperparameters_.length_scale)


@pytest.mark.parametrize("which", ["sklearn", "torch"])
def test_constant_output_has_zero_spread(data, which):
    # A coupling pair's Re(t) is exactly 0 for an undamped model: its draws must not scatter at
    # the prior level (they would flip the sign of a growth rate of 0 in half the draws).
    X, Y, Xq = data
    Yc = np.column_stack([Y[:, 0], np.zeros(len(Y))])
    gp = (GPRegressor(random_state=0) if which == "sklearn" else BatchedGPRegressor(max_iter=50)).fit(X, Yc)
    mean, std = gp.predict(Xq, return_std=True)
    draws = gp.predict_draws(Xq[:10], n_draws=5, seed=0)
    assert np.all(mean[:, 1] == 0) and np.all(std[:, 1] == 0) and np.all(draws[:, :, 1] == 0)
    assert np.all(std[:, 0] > 0)

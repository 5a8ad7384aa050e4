"""Polynomials orthonormal to an input's own distribution (three-term recurrence) and the PCE on
them: chaospy's analytic recurrences as the peer, independent quadrature for the truncated ones."""

import numpy as np
import pytest

from surrogates.basis import design_matrix
from surrogates.germ import as_input_map, native_input_map
from surrogates.pce import PCERegressor
from surrogates.recurrence import recurrence_of
from surrogates.sobol import sobol_from_coefficients
from uqbrake.inputs.distributions import Beta, LogNormal, Normal, TruncatedCauchy, TruncatedNormal, Uniform

PAPER = [TruncatedCauchy(loc=0.39, scale=0.034, low=0.30, high=0.55), LogNormal(mean=2.99e9, cv=0.2),
         LogNormal(mean=2.48e9, cv=0.47)]


@pytest.mark.parametrize("m", [LogNormal(mean=2.48e9, cv=0.47), Normal(mean=1.0, std=0.1),
                               Beta(alpha=35.79, beta=15.39, loc=0.0, scale=360.0), Uniform(low=0.1, high=0.4)])
def test_quadrature_recurrence_equals_chaospys_analytic_one(m):
    """The marginal names its chaospy twin (analytic recurrence); the same marginal as a bare scipy
    distribution takes the discretised Stieltjes path: the two agree."""
    r = recurrence_of(m, 7)
    q = recurrence_of(m._scipy(), 7)
    assert r.shift == pytest.approx(q.shift, rel=1e-12) and r.scale == pytest.approx(q.scale, rel=1e-10)
    np.testing.assert_allclose(q.alpha, r.alpha, atol=1e-10)
    np.testing.assert_allclose(q.beta, r.beta, rtol=1e-10)


@pytest.mark.parametrize("m", [TruncatedCauchy(loc=0.39, scale=0.034, low=0.30, high=0.55),
                               TruncatedNormal(mean=0.4, std=0.1, low=0.3, high=0.7)])
def test_truncated_marginals_get_orthonormal_polynomials(m):
    """chaospy's truncation is not used (it mishandles the Cauchy); orthonormality checked by a
    finer Gauss-Legendre rule of the density than the one that built the recurrence."""
    lo, hi = m.support
    u, w = np.polynomial.legendre.leggauss(1500)
    x = lo + 0.5 * (hi - lo) * (u + 1.0)
    w = w * 0.5 * (hi - lo) * m.pdf(x)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    r = recurrence_of(m, 8)
    T = r.table(r.to_germ(x), 8)
    np.testing.assert_allclose(T.T @ (w[:, None] * T), np.eye(9), atol=1e-9)
    assert r.to_germ(r.from_germ(np.array([0.3, -1.2])))[1] == pytest.approx(-1.2)


def test_native_basis_of_a_uniform_is_legendre():
    m = Uniform(low=0.1, high=0.4)
    x = np.linspace(0.1, 0.4, 9)[:, None]
    A = np.arange(6)[:, None]
    iso = as_input_map([m])
    nat = native_input_map([m], 5)
    np.testing.assert_allclose(design_matrix(nat.to_germ(x), A, nat.families),
                               design_matrix(iso.to_germ(x), A, iso.families), atol=1e-10)


def test_native_pce_is_exact_for_a_polynomial_of_the_physical_inputs():
    """y quadratic in (mu, E_z, G_xz) with the paper's marginals: on the inputs' own polynomials a
    degree-2 PCE is exact; on the iso-probabilistic germ the inverse CDFs must be approximated too."""
    im = as_input_map(PAPER)
    X, Xt = im.sample(80, seed=1), im.sample(5000, seed=2)

    def f(X):
        return X[:, 0] * X[:, 1] / 1e9 + (X[:, 2] / 1e9) ** 2 - 0.5 * X[:, 0]

    err = {}
    for basis in ("isoprobabilistic", "native"):
        p = PCERegressor(PAPER, max_degree=4, n_bootstrap=0, basis=basis).fit(X, f(X))
        err[basis] = np.sqrt(np.mean((p.predict(Xt) - f(Xt)) ** 2)) / np.std(f(Xt))
        if basis == "native":
            assert int(p.degree_[0]) == 2 and 1 - p.loo_error_[0] > 1 - 1e-12
    assert err["native"] < 1e-10 and err["isoprobabilistic"] > 0.01
    with pytest.raises(ValueError, match="basis must be one of"):
        PCERegressor(PAPER, basis="nope").fit(X, f(X))


def test_native_pce_sobol_indices_of_a_linear_model_are_its_variance_shares():
    """y = 3 z_1 + z_2 (standardised lognormal and truncated Cauchy inputs): S_1 = 9/10, S_2 = 1/10."""
    marg = PAPER[:2]
    im = as_input_map(marg)
    X = im.sample(60, seed=4)
    rec = native_input_map(marg, 3).families
    y = 3 * rec[0].to_germ(X[:, 0]) + rec[1].to_germ(X[:, 1])
    p = PCERegressor(marg, max_degree=3, n_bootstrap=0, basis="native").fit(X, y)
    S1, ST = sobol_from_coefficients(p.coef_, p.multi_indices_)
    np.testing.assert_allclose(np.ravel(S1), [0.9, 0.1], atol=1e-10)
    np.testing.assert_allclose(np.ravel(ST), [0.9, 0.1], atol=1e-10)

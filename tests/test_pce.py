"""PCE: orthonormal bases, truncation sets, LOO against brute force, exact recovery, Ishigami and
Sobol-G indices against their closed forms, shared design for many outputs, bootstrap seeds."""

import math

import numpy as np
import pytest
from scipy import stats
from scipy.stats import qmc

from surrogates import (InputMap, PCERegressor, design_matrix, group_sobol_from_coefficients, loo_error,
                        loo_residuals, multi_indices, nested_loo, second_order_from_coefficients,
                        sobol_from_coefficients, univariate_table)

ISHIGAMI_A, ISHIGAMI_B = 7.0, 0.1


def ishigami(X, a=ISHIGAMI_A, b=ISHIGAMI_B):
    return np.sin(X[:, 0]) + a * np.sin(X[:, 1]) ** 2 + b * X[:, 2] ** 4 * np.sin(X[:, 0])


def ishigami_indices(a=ISHIGAMI_A, b=ISHIGAMI_B):
    """Closed-form first-order, total and S13 indices of the Ishigami function on U(-pi, pi)^3."""
    V1 = 0.5 * (1 + b * np.pi**4 / 5) ** 2
    V2 = a**2 / 8
    V13 = b**2 * np.pi**8 * (1 / 18 - 1 / 50)
    V = V1 + V2 + V13
    return np.array([V1, V2, 0]) / V, np.array([V1 + V13, V2, V13]) / V, V13 / V


def lhs(n, marginals, seed):
    U = qmc.LatinHypercube(d=len(marginals), seed=seed).random(n)
    return np.column_stack([m.ppf(U[:, j]) for j, m in enumerate(marginals)])


ISHIGAMI_MARGINALS = [stats.uniform(-np.pi, 2 * np.pi)] * 3


@pytest.fixture(scope="module")
def ishigami_pce():
    X = lhs(300, ISHIGAMI_MARGINALS, seed=1)
    return PCERegressor(ISHIGAMI_MARGINALS, max_degree=10, n_bootstrap=30, random_state=0).fit(X, ishigami(X))


@pytest.mark.parametrize("family, rule", [("legendre", np.polynomial.legendre.leggauss),
                                          ("hermite", np.polynomial.hermite_e.hermegauss)])
def test_univariate_bases_are_orthonormal(family, rule):
    # A 20-point Gauss rule integrates the degree <= 16 products exactly; error is round-off.
    z, w = rule(20)
    w = w / w.sum()
    T = univariate_table(z, 8, family)
    np.testing.assert_allclose(T.T @ (w[:, None] * T), np.eye(9), atol=1e-12)


def test_multi_index_sets():
    assert multi_indices(5, 4).shape == (math.comb(9, 4), 5)
    # q = 0.5, degree 4 in 2-D: sqrt(a1) + sqrt(a2) <= 2 keeps the axes and (1, 1) only.
    A = {tuple(r) for r in multi_indices(2, 4, q=0.5)}
    expected = {(k, 0) for k in range(5)} | {(0, k) for k in range(1, 5)} | {(1, 1)}
    assert A == expected
    assert tuple(multi_indices(3, 3)[0]) == (0, 0, 0)


def test_input_map_round_trip_and_families():
    from uqbrake.inputs.distributions import Beta, Normal, TruncatedCauchy

    marg = [stats.norm(2.0, 0.5), stats.beta(2, 5, loc=1, scale=3), stats.lognorm(0.3, scale=2.0),
            Normal(mean=1.0, std=2.0), TruncatedCauchy(loc=0.3, scale=0.1, low=0.1, high=0.6),
            Beta(alpha=2.0, beta=3.0, loc=0.0, scale=2.0)]
    imap = InputMap(marg)
    assert imap.families == ("hermite", "legendre", "legendre", "hermite", "legendre", "legendre")
    X = imap.sample(500, seed=3)
    Z = imap.to_germ(X)
    np.testing.assert_allclose(imap.from_germ(Z), X, rtol=1e-9, atol=1e-12)
    # The germ of a normal input is its standardised value (affine map).
    np.testing.assert_allclose(Z[:, 0], (X[:, 0] - 2.0) / 0.5, atol=1e-9)
    assert np.all(np.abs(Z[:, [1, 2, 4, 5]]) <= 1.0)


def test_exact_recovery_of_a_polynomial():
    # y is a degree-3 polynomial of a uniform and a normal input: the expansion is exact, so the
    # fit reproduces it to round-off and the LOO error vanishes.
    marg = [stats.uniform(1.0, 2.0), stats.norm(0.5, 2.0)]
    f = lambda X: 1 + X[:, 0] ** 3 - 2 * X[:, 0] * X[:, 1] + 0.5 * X[:, 1] ** 2  # noqa: E731
    X = lhs(40, marg, seed=2)
    pce = PCERegressor(marg, max_degree=5, n_bootstrap=0).fit(X, f(X))
    Xt = InputMap(marg).sample(200, seed=4)
    np.testing.assert_allclose(pce.predict(Xt), f(Xt), rtol=1e-10, atol=1e-10)
    assert pce.loo_error_[0] < 1e-20
    # Mean by hand: E[x^3] for U(1, 3) is (3^4 - 1)/(4 * 2) = 10; E[x0 x1] = 2 * 0.5; E[x1^2] = 4.25.
    assert pce.mean_[0] == pytest.approx(1 + 10 - 2 * 2 * 0.5 + 0.5 * 4.25, rel=1e-10)
    assert pce.multi_indices_.sum(axis=1).max() == 3


def test_loo_formula_equals_brute_force():
    rng = np.random.default_rng(0)
    Psi = rng.standard_normal((30, 6))
    y = Psi @ rng.standard_normal(6) + 0.3 * rng.standard_normal(30)
    brute = np.empty(30)
    for i in range(30):
        keep = np.arange(30) != i
        c = np.linalg.lstsq(Psi[keep], y[keep], rcond=None)[0]
        brute[i] = y[i] - Psi[i] @ c
    np.testing.assert_allclose(loo_residuals(Psi, y), brute, rtol=1e-10, atol=1e-12)
    assert loo_error(Psi, y) == pytest.approx(np.mean(brute**2) / np.var(y, ddof=1), rel=1e-10)


def test_nested_loo_matches_direct_formula_on_every_prefix():
    rng = np.random.default_rng(1)
    Psi = rng.standard_normal((25, 8))
    y = rng.standard_normal(25)
    errs, coef = nested_loo(Psi, y, corrected=True)
    for k in range(1, 9):
        assert errs[k - 1] == pytest.approx(loo_error(Psi[:, :k], y, corrected=True), rel=1e-10)
        np.testing.assert_allclose(coef(k), np.linalg.lstsq(Psi[:, :k], y, rcond=None)[0], rtol=1e-9, atol=1e-12)
    # T(P, n) = n / (n - P) (1 + tr((Psi^T Psi)^-1)) > 1: correction makes the error larger.
    assert np.all(errs > np.array([loo_error(Psi[:, :k], y) for k in range(1, 9)]))


def test_ishigami_sobol_from_coefficients(ishigami_pce):
    S1, ST, S13 = ishigami_indices()
    s1, st = sobol_from_coefficients(ishigami_pce.coef_, ishigami_pce.multi_indices_)
    # Degree-10 sparse PCE on 300 LHS points: indices within 0.01 of the closed form (measured ~1e-4).
    np.testing.assert_allclose(s1[:, 0], S1, atol=0.01)
    np.testing.assert_allclose(st[:, 0], ST, atol=0.01)
    S2 = second_order_from_coefficients(ishigami_pce.coef_, ishigami_pce.multi_indices_)[:, :, 0]
    assert S2[0, 2] == pytest.approx(S13, abs=0.01)
    assert abs(S2[0, 1]) < 1e-3 and abs(S2[1, 2]) < 1e-3
    assert ishigami_pce.q2_[0] > 0.999
    # Variance against the closed form V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2.
    V = ISHIGAMI_A**2 / 8 + ISHIGAMI_B * np.pi**4 / 5 + ISHIGAMI_B**2 * np.pi**8 / 18 + 0.5
    assert ishigami_pce.variance_[0] == pytest.approx(V, rel=0.01)


def test_ishigami_prediction_error_and_omp():
    X = lhs(300, ISHIGAMI_MARGINALS, seed=1)
    Xt = InputMap(ISHIGAMI_MARGINALS).sample(2000, seed=9)
    for solver in ("lar", "omp"):
        pce = PCERegressor(ISHIGAMI_MARGINALS, max_degree=10, solver=solver, n_bootstrap=0).fit(X, ishigami(X))
        rel = np.sqrt(np.mean((pce.predict(Xt) - ishigami(Xt)) ** 2)) / np.std(ishigami(Xt))
        assert rel < 0.01, (solver, rel)
        # The LOO error estimates the validation error within an order of magnitude.
        assert 0.1 < pce.loo_error_[0] / rel**2 < 10, (solver, pce.loo_error_[0], rel**2)


def sobol_g(X, a):
    return np.prod((np.abs(4 * X - 2) + a) / (1 + a), axis=1)


def test_sobol_g_group_indices():
    a = np.array([0.0, 1.0, 4.5, 9.0])
    marg = [stats.uniform(0, 1)] * 4
    X = lhs(600, marg, seed=5)
    pce = PCERegressor(marg, max_degree=12, n_bootstrap=0).fit(X, sobol_g(X, a))
    Vi = 1 / (3 * (1 + a) ** 2)
    V = np.prod(1 + Vi) - 1
    groups = {"first_two": [0, 1], "last_two": [2, 3]}
    got = group_sobol_from_coefficients(pce.coef_, pce.multi_indices_, groups)
    for name, idx in groups.items():
        rest = [j for j in range(4) if j not in idx]
        closed = (np.prod(1 + Vi[idx]) - 1) / V
        total = 1 - (np.prod(1 + Vi[rest]) - 1) / V
        # The |4x - 2| kink limits the polynomial fit; 0.03 is ~3x the measured error.
        assert got[name][0][0] == pytest.approx(closed, abs=0.03), name
        assert got[name][1][0] == pytest.approx(total, abs=0.03), name
    s1, st = sobol_from_coefficients(pce.coef_, pce.multi_indices_)
    np.testing.assert_allclose(s1[:, 0], Vi / V, atol=0.03)


def test_many_outputs_share_one_design_and_match_single_fits():
    X = lhs(150, ISHIGAMI_MARGINALS, seed=6)
    Y = np.column_stack([ishigami(X), np.sin(X[:, 1]) * X[:, 0], X[:, 2] ** 2])
    multi = PCERegressor(ISHIGAMI_MARGINALS, max_degree=6, n_bootstrap=0).fit(X, Y)
    assert multi.coef_.shape == (multi.multi_indices_.shape[0], 3)
    Xt = InputMap(ISHIGAMI_MARGINALS).sample(100, seed=7)
    for j in range(3):
        single = PCERegressor(ISHIGAMI_MARGINALS, max_degree=6, n_bootstrap=0).fit(X, Y[:, j])
        np.testing.assert_allclose(multi.predict(Xt)[:, j], single.predict(Xt), rtol=1e-9, atol=1e-9)
        assert multi.loo_error_[j] == pytest.approx(single.loo_error_[0], rel=1e-9)
    # x2^2 is exactly a degree-2 polynomial in the germ.
    assert multi.degree_[2] == 2 and multi.loo_error_[2] < 1e-20


def test_bootstrap_is_seeded_and_spreads():
    X = lhs(60, ISHIGAMI_MARGINALS, seed=8)
    y = ishigami(X)
    fit = lambda seed: PCERegressor(ISHIGAMI_MARGINALS, max_degree=5, n_bootstrap=20,  # noqa: E731
                                    random_state=seed).fit(X, y)
    a, b, c = fit(3), fit(3), fit(4)
    np.testing.assert_array_equal(a.bootstrap_coef_, b.bootstrap_coef_)
    assert not np.array_equal(a.bootstrap_coef_, c.bootstrap_coef_)
    Xt = InputMap(ISHIGAMI_MARGINALS).sample(50, seed=1)
    mean, std = a.predict(Xt, return_std=True)
    draws = a.predict_draws(Xt)
    assert draws.shape == (20, 50, 1)
    np.testing.assert_allclose(std, draws[:, :, 0].std(axis=0, ddof=1), rtol=1e-12)
    assert np.all(std > 0)


def test_design_matrix_and_errors():
    with pytest.raises(ValueError, match="solver must be one of"):
        PCERegressor(ISHIGAMI_MARGINALS, solver="magic").fit(np.zeros((5, 3)), np.zeros(5))
    with pytest.raises(ValueError, match="shapes disagree"):
        design_matrix(np.zeros((4, 2)), multi_indices(3, 2), ["legendre"] * 3)
    with pytest.raises(TypeError, match="needs callable"):
        InputMap([object()])


def test_clone_refits_identically():
    from sklearn.base import clone

    X = lhs(80, ISHIGAMI_MARGINALS, seed=2)
    a = PCERegressor(ISHIGAMI_MARGINALS, max_degree=5, n_bootstrap=5, random_state=1).fit(X, ishigami(X))
    b = clone(a).fit(X, ishigami(X))
    np.testing.assert_array_equal(a.coef_, b.coef_)
    np.testing.assert_array_equal(a.bootstrap_coef_, b.bootstrap_coef_)

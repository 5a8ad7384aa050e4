"""Sobol indices: analytic PCE and SALib-on-surrogate against Ishigami's closed form, SALib group
indices against PCE group indices, indices of Hoffmann's instability indicator against quadrature
of the closed-form onset, and the bar charts."""

import numpy as np
import pytest
from scipy import integrate, stats
from scipy.stats import qmc

from surrogates import PairInvariantSurrogate, PCERegressor
from uqbrake.report.sobol_plot import plot_sobol_bars
from uqbrake.stats.sensitivity import SobolResult, pce_sobol, salib_sobol

ISH = [stats.uniform(-np.pi, 2 * np.pi)] * 3
A, B = 7.0, 0.1


def ishigami(X):
    return np.sin(X[:, 0]) + A * np.sin(X[:, 1]) ** 2 + B * X[:, 2] ** 4 * np.sin(X[:, 0])


def ishigami_exact():
    V1, V2, V13 = 0.5 * (1 + B * np.pi**4 / 5) ** 2, A**2 / 8, B**2 * np.pi**8 * (1 / 18 - 1 / 50)
    V = V1 + V2 + V13
    return np.array([V1, V2, 0.0]) / V, np.array([V1 + V13, V2, V13]) / V


def lhs(n, marginals, seed):
    U = qmc.LatinHypercube(d=len(marginals), seed=seed).random(n)
    return np.column_stack([m.ppf(U[:, j]) for j, m in enumerate(marginals)])


@pytest.fixture(scope="module")
def ishigami_pce():
    X = lhs(300, ISH, seed=1)
    return PCERegressor(ISH, max_degree=10, n_bootstrap=40, random_state=0).fit(X, ishigami(X))


def test_pce_indices_and_bootstrap_intervals(ishigami_pce):
    S1, ST = ishigami_exact()
    res = pce_sobol(ishigami_pce, names=["x1", "x2", "x3"], outputs=["ishigami"],
                    groups={"x1x3": ["x1", "x3"]})
    np.testing.assert_allclose(res.S1[:, 0], S1, atol=0.01)
    np.testing.assert_allclose(res.ST[:, 0], ST, atol=0.01)
    # Closed index of {x1, x3} = S1 + S3 + S13 = 1 - S2; its total = 1 - S2 too (x2 enters alone).
    closed, total = res.groups["x1x3"]
    assert closed[0] == pytest.approx(1 - S1[1], abs=0.01)
    assert total[0] == pytest.approx(1 - S1[1], abs=0.01)
    assert res.S2[0, 2, 0] == pytest.approx(ST[0] - S1[0], abs=0.01)
    # Bootstrap half-widths: positive and small for a Q2 = 0.99999 fit.
    assert np.all(res.S1_conf[:2] > 0) and np.all(res.ST_conf < 0.01)
    d = res.to_dict()["outputs"]["ishigami"]
    assert set(d) == {"S1", "ST", "S1_conf", "ST_conf", "groups"} and d["S1"]["x2"] == res.S1[1, 0]


def test_salib_on_the_pce_surrogate(ishigami_pce):
    S1, ST = ishigami_exact()
    res = salib_sobol(ishigami_pce.predict, ISH, n_base=2**13, names=["x1", "x2", "x3"], seed=7)
    assert res.method == "salib" and res.S1.shape == (3, 1)
    # Saltelli/Jansen estimators with 8192 base points: within 0.03 and within 2 bootstrap half-widths
    # plus the surrogate's ~1e-4 bias.
    np.testing.assert_allclose(res.S1[:, 0], S1, atol=0.03)
    np.testing.assert_allclose(res.ST[:, 0], ST, atol=0.03)
    assert np.all(np.abs(res.S1[:, 0] - S1) <= 2 * res.S1_conf[:, 0] + 1e-3)
    assert np.all(np.abs(res.ST[:, 0] - ST) <= 2 * res.ST_conf[:, 0] + 1e-3)
    again = salib_sobol(ishigami_pce.predict, ISH, n_base=2**13, names=["x1", "x2", "x3"], seed=7)
    np.testing.assert_array_equal(again.S1, res.S1)


def test_salib_group_indices_agree_with_pce_groups():
    a = np.array([0.0, 1.0, 4.5, 9.0])
    marg = [stats.uniform(0, 1)] * 4
    g = lambda X: np.prod((np.abs(4 * X - 2) + a) / (1 + a), axis=1)  # noqa: E731
    X = lhs(600, marg, seed=5)
    pce = PCERegressor(marg, max_degree=12, n_bootstrap=0).fit(X, g(X))
    names = ["x1", "x2", "rough_1", "rough_2"]
    groups = {"rough": "rough_*"}  # a shell pattern selects all roughness latent variables
    analytic = pce_sobol(pce, names=names, groups=groups).groups["rough"]
    res = salib_sobol(pce.predict, marg, n_base=2**13, names=names, groups=groups, seed=1)
    assert res.names == ("x1", "x2", "rough")
    k = res.names.index("rough")
    Vi = 1 / (3 * (1 + a) ** 2)
    exact = (np.prod(1 + Vi[2:]) - 1) / (np.prod(1 + Vi) - 1)
    assert res.S1[k, 0] == pytest.approx(analytic[0][0], abs=0.02)
    assert res.ST[k, 0] == pytest.approx(analytic[1][0], abs=0.02)
    assert analytic[0][0] == pytest.approx(exact, abs=0.01)


def _indicator_exact():
    """First-order indices of 1[mu > mu_c(k22)], mu ~ U(0.1, 0.4), k22 ~ U(1.1, 1.3), by quadrature:
    mu_c = 2.5 (k22 - 1)^2 + 0.1 (undamped onset with k11 = 1, k12 = k21 = 0.1, k3 = 1)."""
    muc = lambda k: 2.5 * (k - 1) ** 2 + 0.1  # noqa: E731
    p_k = lambda k: (0.4 - muc(k)) / 0.3  # E[I | k22]  # noqa: E731
    p_mu = lambda mu: np.clip((1 + np.sqrt(max(mu - 0.1, 0) / 2.5) - 1.1) / 0.2, 0, 1)  # E[I | mu]  # noqa: E731
    P = integrate.quad(p_k, 1.1, 1.3)[0] / 0.2
    V = P * (1 - P)
    Vk = integrate.quad(lambda k: p_k(k) ** 2, 1.1, 1.3)[0] / 0.2 - P**2
    Vmu = integrate.quad(lambda m: p_mu(m) ** 2, 0.1, 0.4, points=[0.125, 0.325])[0] / 0.3 - P**2
    return np.array([Vmu / V, Vk / V]), np.array([1 - Vk / V, 1 - Vmu / V])


def test_indicator_indices_of_hoffmann_remedy():
    from oracle.cea import UNSTABLE_TOL, solve_dense
    from oracle.lumped import hoffmann_qep

    marg = [stats.uniform(0.1, 0.3), stats.uniform(1.1, 0.2)]
    X = lhs(100, marg, seed=3)
    pairs = np.array([solve_dense(*hoffmann_qep(mu, k22=k)).eigenvalues for mu, k in X])
    model = PairInvariantSurrogate(PCERegressor(marg, max_degree=10, n_bootstrap=0)).fit(X, pairs)
    res = salib_sobol(model.predict, marg, n_base=2**14, names=["mu", "k22"], outputs=["sigma>0"],
                      indicator_threshold=UNSTABLE_TOL, seed=2)
    S1, ST = _indicator_exact()
    # 16384 base points on a 0/1 output: estimator std ~0.01; 0.03 = 3 sigma.
    np.testing.assert_allclose(res.S1[:, 0], S1, atol=0.03)
    np.testing.assert_allclose(res.ST[:, 0], ST, atol=0.03)
    assert S1[0] > 0.5 > S1[1] > 0.05  # friction dominates, the stiffness still matters


def test_bar_charts_are_written(tmp_path, ishigami_pce):
    res = pce_sobol(ishigami_pce, names=["x1", "x2", "x3"], outputs=["mode 1/a"])
    paths = plot_sobol_bars(res, tmp_path, prefix="ish")
    assert sorted(p.name for p in paths) == ["ish_mode_1_a.png", "ish_mode_1_a.svg"]
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    svg = paths[1].read_text()
    assert "<svg" in svg and svg.count("<path") > 6  # six bars at least


def test_result_validation():
    with pytest.raises(ValueError, match="must have shape"):
        SobolResult(("a", "b"), np.zeros((3, 1)), np.zeros((2, 1)), np.zeros((2, 1)), np.zeros((2, 1)),
                    ("y",), "pce")
    with pytest.raises(ValueError, match="groups overlap"):
        salib_sobol(lambda X: X[:, 0], ISH, names=["a", "b", "c"], groups={"g": ["a", "b"], "h": "b"}, n_base=8)
    with pytest.raises(ValueError, match="matches no input"):
        salib_sobol(lambda X: X[:, 0], ISH, names=["a", "b", "c"], groups={"g": ["z"]}, n_base=8)

"""The square-root kink of a coupling pair: plain PCE / GP of max Re(lambda) against the
pair-invariant remedy, on Hoffmann's undamped 2-dof model (experiments/hoffmann_mc.toml inputs:
mu ~ U(0.1, 0.4), k22 ~ U(1.1, 1.3)), trained on 100 LHS runs of the dense CEA."""

import warnings

import numpy as np
import pytest
from scipy import integrate, stats
from scipy.stats import qmc

from oracle.cea import UNSTABLE_TOL, solve_dense
from oracle.lumped import hoffmann_onset_undamped, hoffmann_qep
from surrogates import (ClassifiedGrowthSurrogate, GPRegressor, PairInvariantSurrogate, PCERegressor, pair_invariants,
                        pair_roots)

MARGINALS = [stats.uniform(0.1, 0.3), stats.uniform(1.1, 0.2)]  # mu, k22
# sigma > UNSTABLE_TOL |lambda| as in the CEA, with |lambda| ~ 1 rad/s here.
THRESHOLD = UNSTABLE_TOL


def exact_pair(X):
    """Closed-form positive-frequency eigenvalues of the undamped model (m = 1, k11 = 1, k12 = k21 = 0.1,
    k3 = 1): lambda^2 = s with s^2 + (1 + k22) s + a0 = 0, a0 = k22 - 0.1 (0.1 - mu)."""
    mu, k22 = X[:, 0], X[:, 1]
    a2, a0 = 1.0 + k22, k22 - 0.1 * (0.1 - mu)
    disc = np.sqrt(a2**2 - 4 * a0 + 0j)
    s = np.stack([(-a2 + disc) / 2, (-a2 - disc) / 2], axis=-1)
    lam = np.sqrt(s)
    return np.where(lam.imag < 0, -lam, lam)


def exact_probability():
    """P[mu > mu_c(k22)] by quadrature over k22 of the closed-form onset."""
    f = lambda k22: (0.4 - hoffmann_onset_undamped(k22=k22)) / 0.3  # noqa: E731
    return integrate.quad(f, 1.1, 1.3)[0] / 0.2


@pytest.fixture(scope="module")
def study():
    U = qmc.LatinHypercube(d=2, seed=3).random(100)
    X = np.column_stack([m.ppf(U[:, j]) for j, m in enumerate(MARGINALS)])
    pairs = []
    for mu, k22 in X:
        res = solve_dense(*hoffmann_qep(mu, k22=k22))
        assert res.n_modes == 2
        pairs.append(res.eigenvalues)
    pairs = np.array(pairs)
    rng = np.random.default_rng(5)
    Xt = np.column_stack([m.ppf(rng.random(20_000)) for m in MARGINALS])
    return X, pairs, Xt, exact_pair(Xt).real.max(axis=1)


def test_closed_form_matches_the_cea_and_the_onset(study):
    X, pairs, _, _ = study
    np.testing.assert_allclose(np.sort(pairs.real, 1), np.sort(exact_pair(X).real, 1), atol=1e-12)
    unstable = pairs.real.max(axis=1) > THRESHOLD
    onset = np.array([hoffmann_onset_undamped(k22=k) for k in X[:, 1]])
    np.testing.assert_array_equal(unstable, X[:, 0] > onset)


def test_invariants_round_trip():
    rng = np.random.default_rng(0)
    lam = rng.standard_normal((50, 2)) + 1j * rng.standard_normal((50, 2))
    back = pair_roots(pair_invariants(lam))
    np.testing.assert_allclose(np.sort_complex(back), np.sort_complex(lam), atol=1e-12)


def _errors(model, Xt, sig, p_ref):
    pred = model.predict(Xt)
    return {"rmse": float(np.sqrt(np.mean((pred - sig) ** 2)) / sig.std()),
            "p_error": float(abs(np.mean(pred > THRESHOLD) - p_ref))}


def test_remedy_beats_plain_pce_and_gp(study):
    X, pairs, Xt, sig = study
    p_mc = float(np.mean(sig > THRESHOLD))  # same 20 000 points: no sampling error in the comparison
    p_exact = exact_probability()
    assert p_mc == pytest.approx(p_exact, abs=4 * np.sqrt(p_exact * (1 - p_exact) / len(sig)))
    growth = pairs.real.max(axis=1)
    pce = PCERegressor(MARGINALS, max_degree=10, n_bootstrap=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sklearn GP bound warnings
        gp = GPRegressor(random_state=0)
        res = {
            "plain PCE": _errors(pce.fit(X, growth), Xt, sig, p_mc),
            "plain GP": _errors(GPRegressor(random_state=0).fit(X, growth), Xt, sig, p_mc),
            "remedy PCE": _errors(PairInvariantSurrogate(pce).fit(X, pairs), Xt, sig, p_mc),
            "remedy GP": _errors(PairInvariantSurrogate(gp).fit(X, pairs), Xt, sig, p_mc),
            "classifier+GP": _errors(ClassifiedGrowthSurrogate(gp, threshold=THRESHOLD).fit(X, growth), Xt, sig,
                                     p_mc),
        }
    print(f"\nP exact {p_exact:.4f}, P on the 20 000 test points {p_mc:.4f}")
    for k, v in res.items():
        print(f"{k:13s}: relative RMSE of max Re lambda {v['rmse']:.2e}, |P error| {v['p_error']:.4f}")
    # Measured: plain PCE 1.2e-1 / 0.18, plain GP 6.3e-2 / 0.20, remedy PCE ~6e-5 / <1e-3,
    # remedy GP ~2e-6 / <1e-3. Bounds leave an order of magnitude of room.
    for base in ("PCE", "GP"):
        plain, remedy = res[f"plain {base}"], res[f"remedy {base}"]
        assert remedy["rmse"] < 0.01 * plain["rmse"], (base, remedy, plain)
        assert remedy["p_error"] < 0.005 < 0.05 < plain["p_error"], (base, remedy, plain)
    # Classifier (GP classifier, 1.4 % of points misclassified near the onset) + GP of sigma^2 on the
    # unstable side: measured RMSE ~1e-5 and |P error| 0.014; needs no pairing, but the onset
    # surface is only as good as the classifier.
    cls = res["classifier+GP"]
    assert cls["rmse"] < 0.01 * res["plain GP"]["rmse"]
    assert cls["p_error"] < 0.03 < 0.05 < res["plain GP"]["p_error"]


def test_remedy_probability_interval_from_pce_bootstrap(study):
    from uqbrake.stats.probability import surrogate_probability

    X, pairs, _, _ = study
    model = PairInvariantSurrogate(PCERegressor(MARGINALS, max_degree=10, n_bootstrap=50, random_state=1))
    est = surrogate_probability(model.fit(X, pairs), MARGINALS, threshold=THRESHOLD, n_samples=200_000,
                                seed=2, n_draws=50, n_draw_points=2000)
    p = exact_probability()
    assert est.low[0] <= p <= est.high[0], (est.low, est.p, est.high, p)
    assert est.high[0] - est.low[0] < 0.01


def test_gp_posterior_intervals_cover_only_with_the_remedy(study):
    # The plain GP's posterior draws do not see its own kink bias: its 95 % interval on P misses
    # the exact value by far (measured [0.78, 0.87] against 0.639), the remedy's covers it.
    from uqbrake.stats.probability import surrogate_probability

    X, pairs, _, _ = study
    p = exact_probability()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        plain = GPRegressor(random_state=0).fit(X, pairs.real.max(axis=1))
        remedy = PairInvariantSurrogate(GPRegressor(random_state=0)).fit(X, pairs)
    kw = dict(threshold=THRESHOLD, n_samples=200_000, seed=1, n_draws=50, n_draw_points=1000)
    est_plain = surrogate_probability(plain, MARGINALS, **kw)
    est_remedy = surrogate_probability(remedy, MARGINALS, **kw)
    assert est_plain.low[0] > p + 0.1, (est_plain.low, est_plain.high, p)
    assert est_remedy.low[0] <= p <= est_remedy.high[0], (est_remedy.low, est_remedy.high, p)

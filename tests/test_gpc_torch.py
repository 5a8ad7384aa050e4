"""The torch Laplace GP classifier (surrogates/gpc_torch.py) against scikit-learn's, batched outputs,
hyperparameters on a subset for large designs, and its use in the classified surrogate."""

import warnings

import numpy as np
import pytest

from surrogates.classified import TORCH_CLASSIFIER_ABOVE, ClassifiedGrowthSurrogate
from surrogates.gpc_torch import LaplaceGPClassifier


def _problem(n, seed=0, d=3):
    """Labels of a logistic model: P[y | x] = sigmoid(4 (x0 + x1 / 2 - 0.8)) on U(0, 1)^d."""
    rng = np.random.default_rng(seed)
    X = rng.random((n, d))
    p = 1.0 / (1.0 + np.exp(-4.0 * (X[:, 0] + 0.5 * X[:, 1] - 0.8)))
    return X, rng.random(n) < p, p


def _sklearn(X, y):
    from sklearn.exceptions import ConvergenceWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        return ClassifiedGrowthSurrogate(None)._default_classifier(X.shape[1]).fit(X, y)


@pytest.fixture(scope="module")
def peer():
    X, y, _ = _problem(150)
    return X, y, _sklearn(X, y), LaplaceGPClassifier().fit(X, y)


def test_the_laplace_evidence_equals_scikit_learns(peer):
    X, y, sk, me = peer
    gpc = sk[-1]
    theta = np.exp(gpc.kernel_.theta)  # (amplitude, length scales) on the same box scaling
    assert me.log_marginal_likelihood(theta[1:][None, :], theta[:1])[0] == pytest.approx(
        gpc.log_marginal_likelihood_value_, abs=1e-8)
    # the learned optimum is as good as scikit-learn's (L-BFGS on its own gradient)
    assert me.log_marginal_likelihood_[0] >= gpc.log_marginal_likelihood_value_ - 0.1


def test_probabilities_agree_with_scikit_learn(peer):
    X, y, sk, me = peer
    Xt = np.random.default_rng(5).random((4000, 3))
    p_sk, p_me = sk.predict_proba(Xt)[:, 1], me.probability(Xt)
    assert np.abs(p_sk - p_me).max() < 0.03
    assert p_me.mean() == pytest.approx(p_sk.mean(), abs=0.005)
    assert np.mean(me.predict(Xt) == (p_me > 0.5)) > 0.99  # the latent mean's sign vs E[sigmoid] > 1/2
    assert me.predict_proba(Xt).shape == (4000, 2)


def test_outputs_fitted_together_equal_outputs_fitted_alone():
    X, y1, _ = _problem(120, seed=1)
    _, y2, _ = _problem(120, seed=2)
    both = LaplaceGPClassifier().fit(X, np.column_stack([y1, y2]).astype(int))
    Xt = np.random.default_rng(3).random((500, 3))
    for j, y in enumerate((y1, y2)):
        one = LaplaceGPClassifier().fit(X, y)
        np.testing.assert_allclose(both.length_scale_[j], one.length_scale_[0], rtol=1e-5)
        np.testing.assert_allclose(both.probability(Xt)[:, j], one.probability(Xt), atol=1e-6)
    mean, cov = both.latent_posterior(Xt[:7], full_cov=True)
    assert mean.shape == (7, 2) and cov.shape == (2, 7, 7)
    with pytest.raises(ValueError, match="hold one label only"):
        LaplaceGPClassifier().fit(X, np.column_stack([y1, np.zeros(120)]))
    with pytest.raises(ValueError, match="two classes"):
        LaplaceGPClassifier().fit(X, np.ones(120, bool))


def test_hyperparameters_on_a_subset_recover_the_probability_of_a_large_design():
    """700 points, hyperparameters on 150 of them: the mean probability over fresh inputs is the
    logistic model's own (the exact E[sigmoid] by Monte Carlo) within 0.02."""
    X, y, _ = _problem(700, seed=4)
    me = LaplaceGPClassifier(max_hyper=150).fit(X, y)
    Xt = np.random.default_rng(6).random((20000, 3))
    exact = np.mean(1.0 / (1.0 + np.exp(-4.0 * (Xt[:, 0] + 0.5 * Xt[:, 1] - 0.8))))
    assert me.probability(Xt).mean() == pytest.approx(exact, abs=0.02)
    assert me.length_scale_[0, 2] > 1.0  # the irrelevant input is found flat


def test_the_classified_surrogate_takes_the_torch_classifier_for_large_designs():
    n = TORCH_CLASSIFIER_ABOVE + 20
    X, y, _ = _problem(n, seed=7)
    sigma = np.where(y, 1.0 + X[:, 0], -1.0 - X[:, 1])
    model = ClassifiedGrowthSurrogate(_LinearStub()).fit(X, sigma)
    assert isinstance(model.classifier_, LaplaceGPClassifier)
    Xt = np.random.default_rng(8).random((300, 3))
    draws = model.probability_draws(Xt, n_draws=400, seed=1)
    assert draws.shape == (400, 300)
    assert np.abs(draws.mean(axis=0) - model.probability(Xt)).max() < 0.08  # E over draws = the quadrature
    assert np.array_equal(model.predict(Xt) > 0, model.predict_unstable(Xt))


class _LinearStub:
    """A least-squares regressor (the sides' regression is not under test here)."""

    def fit(self, X, y):
        A = np.column_stack([np.ones(len(X)), X])
        self.coef_ = np.linalg.lstsq(A, y, rcond=None)[0]
        return self

    def predict(self, X):
        return np.column_stack([np.ones(len(X)), X]) @ self.coef_

    def get_params(self, deep=True):
        return {}

    def set_params(self, **params):
        return self


def test_a_study_fits_its_families_classifiers_as_one_batch(tmp_path):
    """Hoffmann, 60 MC realisations (the batch threshold lowered to 10): every family with both
    labels gets one column of one batch, equal to its own torch fit, and the classified entry built
    on it gives the probability of the entry that fits scikit-learn's classifier itself."""
    from uqbrake.analysis.family_fit import fit_family_entry
    from uqbrake.analysis.store_fit import batched_classifiers
    from uqbrake.analysis.study import analyze_stores
    from uqbrake.run.runner import run_study
    from uqbrake.study.spec import parse_spec

    from test_runner import HOFFMANN

    run_study(parse_spec(HOFFMANN.format(n=60, seed=4), source="h.toml"), tmp_path / "s", progress=False)
    a = analyze_stores([tmp_path / "s"], None, rotor_mn=False)
    (st,) = a.studies
    rows = a.tracking.family_rows()
    fams = [f["family"] for f in a.summary["families"]]
    views = batched_classifiers(st, rows, fams, min_points=10)
    assert views and batched_classifiers(st, rows, fams) == {}  # 60 realisations: below the default threshold
    X = np.asarray(st.params, float)
    for fam, view in views.items():
        own = LaplaceGPClassifier().fit(X, view.labels_)
        np.testing.assert_allclose(view.probability(X), own.probability(X), atol=1e-6)
        spec = a.specs[st.law]
        batched = fit_family_entry(st, rows, spec, fam, "classified", n_mc=4000, sobol=False, classifier=view)
        alone = fit_family_entry(st, rows, spec, fam, "classified", n_mc=4000, sobol=False)
        assert batched["p_unstable_surrogate"] == pytest.approx(alone["p_unstable_surrogate"], abs=0.02)
    with pytest.raises(ValueError, match="fitted to other labels"):
        ClassifiedGrowthSurrogate(_LinearStub(), classifier=view, prefit=True).fit(X, np.where(view.labels_, -1.0, 1.0))

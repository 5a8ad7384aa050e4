"""The estimator pieces behind ``uqbrake fit --surrogate gp|classified``: GP leave-one-out residuals,
classifier labels and latent draws, prefixes and absent families in :mod:`uqbrake.analysis.family_fit`."""

import numpy as np
import pytest
from scipy import stats

from surrogates import ClassifiedGrowthSurrogate, GPRegressor


def _data(n=40, seed=3):
    rng = np.random.default_rng(seed)
    X = rng.random((n, 2))
    return X, np.sin(3 * X[:, 0]) + 0.5 * X[:, 1] ** 2


def test_gp_loo_residuals_equal_refits_without_each_point():
    from sklearn.gaussian_process import GaussianProcessRegressor

    X, y = _data()
    gp = GPRegressor(random_state=0).fit(X, y)
    r = gp.loo_residuals()
    assert r.shape == (len(y),)
    e = gp.estimators_[0]
    Xs = (X - gp.x_offset_) / gp.x_scale_
    ys = (y - gp.y_mean_) / gp.y_scale_
    for i in (0, 7, 39):
        keep = np.arange(len(y)) != i
        ref = GaussianProcessRegressor(e.kernel_, alpha=e.alpha, optimizer=None).fit(Xs[keep], ys[keep])
        # same hyperparameters; the held-out point predicted with the noise-free latent mean
        pred = ref.predict(Xs[i:i + 1])[0] * gp.y_scale_[0] + gp.y_mean_[0]
        assert r[i] == pytest.approx(y[i] - pred, rel=1e-6, abs=1e-9)


def _growth(X):
    return np.where(X[:, 0] > 0.5, np.sqrt(np.maximum(X[:, 0] - 0.5, 0.0)), 0.0)  # plateau at 0, sqrt onset


def test_classified_learns_given_labels_not_the_sign_of_round_off():
    rng = np.random.default_rng(0)
    X = rng.random((60, 2))
    sigma = _growth(X) + 1e-17 * rng.standard_normal(60)  # stable side: 0 up to round-off
    labels = X[:, 0] > 0.5
    model = ClassifiedGrowthSurrogate(GPRegressor(random_state=0)).fit(X, sigma, unstable=labels)
    Xt = rng.random((2000, 2))
    acc = np.mean(model.predict_unstable(Xt) == (Xt[:, 0] > 0.5))
    assert acc > 0.95
    with pytest.raises(ValueError, match="unstable must have shape"):
        model.fit(X, sigma, unstable=labels[:-1])


def test_classified_latent_draws_match_the_classifier():
    rng = np.random.default_rng(1)
    X = rng.random((50, 2))
    sigma = _growth(X)
    model = ClassifiedGrowthSurrogate(GPRegressor(random_state=0)).fit(X, sigma, unstable=sigma > 0)
    Xt = rng.random((300, 2))
    f = model.latent_draws(Xt, n_draws=4000, seed=2)
    assert f.shape == (4000, 300)
    # the classifier predicts the sign of the latent mean: the draws' majority agrees with it
    # wherever the draws are not split near evenly
    frac_up = np.mean(f > 0, axis=0)
    clear = np.abs(frac_up - 0.5) > 0.1
    assert clear.sum() > 200
    assert np.all((frac_up[clear] > 0.5) == model.predict_unstable(Xt)[clear])
    # same seed, same draws; growth-rate draws take each side's mean regression, their side a
    # Bernoulli draw given sigmoid(f): unstable wherever the latent draw is far above 0
    np.testing.assert_array_equal(f, model.latent_draws(Xt, n_draws=4000, seed=2))
    d = model.predict_draws(Xt[:5], n_draws=3, seed=0)
    assert d.shape == (3, 5, 1)
    f5 = model.latent_draws(Xt[:5], n_draws=3, seed=0)
    assert np.all((d[..., 0] > 0)[np.abs(f5) > 10] == (f5 > 0)[np.abs(f5) > 10])


def test_classified_latent_draws_need_a_gp_classifier():
    from sklearn.linear_model import LogisticRegression

    rng = np.random.default_rng(1)
    X = rng.random((30, 2))
    sigma = _growth(X)
    model = ClassifiedGrowthSurrogate(GPRegressor(random_state=0), classifier=LogisticRegression()).fit(X, sigma)
    with pytest.raises(TypeError, match="LogisticRegression"):
        model.latent_draws(X, 2)


def test_presence_fraction_scales_the_surrogate_probability(tmp_path):
    """A family absent from some training realisations: its surrogate is fitted where present and
    its probability scaled by the presence fraction (absent = stable)."""
    from pathlib import Path

    from uqbrake.cli import main
    from uqbrake.analysis.family_fit import fit_family_entry, prefix_study
    from uqbrake.analysis.occurrence import read_study, track_studies
    from uqbrake.analysis.study import load_store_spec

    spec_path = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"
    assert main(["run", str(spec_path), "--out", str(tmp_path / "s"), "--n", "60", "--no-progress"]) == 0
    st = read_study(tmp_path / "s")
    rows = track_studies([st]).family_rows()
    fam = int(rows.loc[rows["unstable"], "family"].iloc[0])
    spec = load_store_spec(st.root)
    drop = set(st.ids[::3])  # the family "absent" from every third realisation
    partial = rows[~((rows["family"] == fam) & rows["realisation"].isin(drop))]
    keep = [i for i, rid in enumerate(st.ids) if rid not in drop]
    present = type(st)(st.law, st.root, tuple(st.ids[i] for i in keep), tuple(st.records[i] for i in keep),
                       st.param_names, st.params[keep])
    opts = dict(n_mc=2000, seed=4, sobol=False)
    a = fit_family_entry(st, partial, spec, fam, "gp", **opts)
    b = fit_family_entry(present, rows, spec, fam, "gp", **opts)
    frac = len(keep) / st.n
    assert a["n_train"] == b["n_train"] == len(keep) and a["n"] == st.n
    assert a["p_unstable_surrogate"] == pytest.approx(frac * b["p_unstable_surrogate"], rel=1e-12)
    assert a["p_ci_surrogate"] == pytest.approx([frac * v for v in b["p_ci_surrogate"]], rel=1e-12)
    # direct occurrence: unstable where present, over all realisations
    k = int(partial.loc[(partial["family"] == fam), "unstable"].sum())
    assert a["p_unstable"] == k / st.n
    # prefixes are the first realisations in design order
    pre = prefix_study(st, 10)
    assert pre.ids == st.ids[:10] and pre.n == 10
    with pytest.raises(ValueError, match=r"\[1, 60\]"):
        prefix_study(st, 61)
    assert "needs at least" in fit_family_entry(pre, rows[rows["realisation"].isin(pre.ids[:4])], spec, fam, "gp")


def test_unknown_kind_is_refused():
    from uqbrake.analysis.family_fit import make_surrogate

    with pytest.raises(ValueError, match="'kriging'"):
        make_surrogate("kriging", [stats.uniform()])


def test_classified_learns_input_dependent_absence_as_stable(tmp_path):
    """A family 'absent' wherever mu > 0.35 (absent = stable): the classified surrogate learns the
    band, the presence-fraction scaling of the plain regressions cannot."""
    from pathlib import Path

    from uqbrake.cli import main
    from uqbrake.analysis.family_fit import fit_family_entry
    from uqbrake.analysis.occurrence import read_study, track_studies
    from uqbrake.analysis.study import load_store_spec

    spec_path = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"
    lhs = tmp_path / "lhs.toml"
    lhs.write_text(spec_path.read_text().replace('method = "mc"', 'method = "lhs"'))
    assert main(["run", str(lhs), "--out", str(tmp_path / "s"), "--n", "100", "--no-progress"]) == 0
    st = read_study(tmp_path / "s")
    rows = track_studies([st]).family_rows()
    fam = int(rows.loc[rows["unstable"], "family"].iloc[0])
    mu = dict(zip(st.ids, st.params[:, list(st.param_names).index("mu")], strict=True))
    rows = rows[~((rows["family"] == fam) & (rows["realisation"].map(mu) > 0.35))]
    # exact: P[mu_c(k22) < mu < 0.35], mu_c = 2.5 (k22 - 1)^2 + 0.1 <= 0.325; E[mu_c] = 0.208333...
    exact = (0.35 - (2.5 * (0.3**3 - 0.1**3) / 0.6 + 0.1)) / 0.3
    e = fit_family_entry(st, rows, load_store_spec(st.root), fam, "classified", n_mc=20000, sobol=False)
    assert e["n_train"] < st.n
    lo, hi = e["p_ci_surrogate"]
    assert lo <= exact <= hi
    assert e["p_unstable_surrogate"] == pytest.approx(exact, abs=0.04)
    with pytest.raises(ValueError, match="labelled unstable but have no finite"):
        ClassifiedGrowthSurrogate(GPRegressor()).fit(st.params[:3], [np.nan, 1.0, 0.0], unstable=[True, True, False])


def test_salib_entry_per_input_and_groups_of_an_additive_model():
    """f = x0 + 2 x1 + x2 on U(0, 1)^3: S1 = ST = (1, 4, 1) / 6, the group {x1, x2} 5/6."""
    from types import SimpleNamespace

    from uqbrake.analysis.family_fit import salib_entry

    model = SimpleNamespace(predict=lambda X: X[:, 0] + 2 * X[:, 1] + X[:, 2])
    names = ["x0", "x1", "x2"]
    out = salib_entry(model, [stats.uniform()] * 3, names, {"g": ["x1", "x2"]}, seed=0, n_base=2**12,
                       confidence=0.95)
    ref = dict(zip(names, np.array([1, 4, 1]) / 6, strict=True))
    for nm in names:
        assert out["S1"][nm] == pytest.approx(ref[nm], abs=0.03)
        assert out["ST"][nm] == pytest.approx(ref[nm], abs=0.03)
        assert 0 < out["S1_conf"][nm] < 0.1
    assert set(out["groups"]) == {"g"}
    assert out["groups"]["g"]["S1"] == pytest.approx(5 / 6, abs=0.03)
    assert out["groups"]["g"]["ST"] == pytest.approx(5 / 6, abs=0.03)

"""Weighted least squares and regularised Gauss-Newton on synthetic data with known truth."""

import numpy as np
import pytest

from uqbrake.calibration import AnnularRotorModel, CalibrationProblem, chi2_pvalue, fit, shape_map, synthesize


@pytest.fixture(scope="module")
def model():
    return AnnularRotorModel()


def _problem(model, meas):
    return CalibrationProblem(model, meas, smap=shape_map(meas, model.observation_points,
                                                          model.observation_directions, tol=1e-6))


def test_noise_free_data_are_fitted_exactly(model):
    truth = {"E": 1.07 * model.modulus, "rho": 0.96 * model.density}
    meas = synthesize(model, truth, noise_rel=1e-3, seed=0)
    exact = meas.__class__(labels=meas.labels, freq_hz=model(truth).freq_hz, sigma_hz=meas.sigma_hz,
                           shapes=model(truth).shapes, points=meas.points)
    res = fit(_problem(model, exact), ["E", "rho"])
    assert res.theta["E"] == pytest.approx(truth["E"], rel=1e-7)
    assert res.theta["rho"] == pytest.approx(truth["rho"], rel=1e-7)
    assert res.chi2 < 1e-8


@pytest.mark.parametrize("method", ["trf", "gauss-newton"])
def test_estimates_and_their_covariance_over_seeds(model, method):
    # 12 noisy data sets: the standardised errors must look N(0, 1), i.e. the stated covariance is right
    truth = {"E": 1.05 * model.modulus, "rho": 0.98 * model.density}
    z = []
    for seed in range(12):
        meas = synthesize(model, truth, noise_rel=5e-4, seed=seed)
        res = fit(_problem(model, meas), ["E", "rho"], method=method)
        z.append([(res.theta[n] - truth[n]) / res.std[n] for n in ("E", "rho")])
        assert res.success
    z = np.array(z)
    # |mean| of 12 N(0,1) draws < 3/sqrt(12) = 0.87, sample std in [0.5, 1.6] (chi2_11 0.1 %..99.9 %)
    assert np.all(np.abs(z.mean(axis=0)) < 0.87), z.mean(axis=0)
    assert np.all((z.std(axis=0, ddof=1) > 0.5) & (z.std(axis=0, ddof=1) < 1.6)), z.std(axis=0, ddof=1)


def test_trf_and_gauss_newton_agree(model):
    meas = synthesize(model, {"E": 0.93 * model.modulus, "rho": 1.02 * model.density, "added_mass": 0.04},
                      noise_rel=5e-4, seed=4)
    pr = _problem(model, meas)
    a = fit(pr, ["E", "rho", "added_mass"], method="trf")
    b = fit(pr, ["E", "rho", "added_mass"], method="gauss-newton")
    for n in a.names:
        assert b.theta[n] == pytest.approx(a.theta[n], rel=1e-6)
    assert b.chi2 == pytest.approx(a.chi2, rel=1e-8)
    assert a.p_value == pytest.approx(chi2_pvalue(a.chi2, a.dof)) and a.dof == meas.n_modes - 3


def test_regularisation_pulls_towards_the_prior(model):
    # Tikhonov on ||u - u0||^2 (u = log(theta / nominal)): the norm of the step shrinks as mu grows,
    # chi2 grows, and a huge mu leaves the prior in place
    meas = synthesize(model, {"E": 1.1 * model.modulus, "rho": 1.03 * model.density}, noise_rel=5e-4, seed=2)
    pr = _problem(model, meas)

    def unorm(res):
        return np.hypot(np.log(res.theta["E"] / model.modulus), np.log(res.theta["rho"] / model.density))

    fits = [fit(pr, ["E", "rho"], method="gauss-newton", regularisation=mu) for mu in (0.0, 1e7, 1e8, 1e13)]
    norms = [unorm(r) for r in fits]
    chi2 = [r.chi2 for r in fits]
    assert np.all(np.diff(norms) < 0), norms
    assert np.all(np.diff(chi2) > 0), chi2
    assert norms[-1] < 1e-4


def test_held_out_modes_are_predicted_not_fitted(model):
    meas = synthesize(model, {"E": 1.05 * model.modulus}, noise_rel=5e-4, seed=3)
    pr = _problem(model, meas)
    res = fit(pr, ["E"], modes=np.arange(0, pr.reference_pairing.n_pairs, 2))
    assert res.measured_index.size == (pr.reference_pairing.n_pairs + 1) // 2
    assert res.freq_model_hz.size == pr.reference_pairing.n_pairs and res.dof == res.measured_index.size - 1


def test_stated_noise_is_required(model):
    meas = synthesize(model, noise_rel=5e-4, seed=0)
    bare = meas.__class__(labels=meas.labels, freq_hz=meas.freq_hz)
    with pytest.raises(ValueError, match="sigma_hz"):
        CalibrationProblem(model, bare)
    with pytest.raises(KeyError, match="unknown parameters"):
        fit(_problem(model, meas), ["Young"])


class _BareModel:
    """Only the minimal seam: parameters, candidates, __call__ (no sensitivities)."""

    def __init__(self, inner):
        self.inner = inner
        self.parameters = inner.parameters
        self.candidates = inner.candidates

    def __call__(self, theta):
        return self.inner(theta)


def test_models_without_sensitivities_fit_by_finite_differences(model):
    from uqbrake.calibration import diagnose

    meas = synthesize(model, {"E": 1.05 * model.modulus, "rho": 0.97 * model.density, "added_mass": 0.06},
                      noise_rel=5e-4, seed=5)
    bare = _BareModel(model)
    assert not hasattr(bare, "frequency_sensitivities")
    pa = _problem(model, meas)
    pb = CalibrationProblem(bare, meas, smap=pa.smap)
    a = fit(pa, ["E", "rho", "added_mass"])
    b = fit(pb, ["E", "rho", "added_mass"])
    for n in a.names:
        assert b.theta[n] == pytest.approx(a.theta[n], rel=1e-6)
        assert b.std[n] == pytest.approx(a.std[n], rel=1e-4)
    d = diagnose(pb, holdout=0, top_k=2)
    assert d.effect == "added_mass" and d.baseline.cv is None

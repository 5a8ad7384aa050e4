"""Synthetic measured data: seeded, stated noise matches drawn noise, effects and modifications on."""

import numpy as np
import pytest

from uqbrake.calibration import AnnularRotorModel, CalibrationProblem, diagnose, shape_map, synthesize


@pytest.fixture(scope="module")
def model():
    return AnnularRotorModel()


def test_same_seed_same_bits_and_noise_statistics(model):
    a = synthesize(model, {"added_mass": 0.05}, noise_rel=1e-3, shape_noise=0.1, seed=3)
    b = synthesize(model, {"added_mass": 0.05}, noise_rel=1e-3, shape_noise=0.1, seed=3)
    c = synthesize(model, {"added_mass": 0.05}, noise_rel=1e-3, shape_noise=0.1, seed=4)
    np.testing.assert_array_equal(a.freq_hz, b.freq_hz)
    np.testing.assert_array_equal(a.shapes, b.shapes)
    assert not np.array_equal(a.freq_hz, c.freq_hz)
    # pooled over 40 seeds, the standardised frequency errors are N(0, 1): stated noise = drawn noise
    exact = model({"added_mass": 0.05})
    key = {(lab, c): f for lab, c, f in zip(exact.labels, exact.components, exact.freq_hz, strict=True)}
    z = []
    for seed in range(40):
        m = synthesize(model, {"added_mass": 0.05}, noise_rel=1e-3, with_shapes=False, seed=seed)
        z += [(f - key[(lab, c)]) / s
              for lab, c, f, s in zip(m.labels, m.components, m.freq_hz, m.sigma_hz, strict=True)]
    z = np.array(z)
    # 1200 draws: mean within 4/sqrt(1200) = 0.12, std within 0.9..1.1
    assert abs(z.mean()) < 0.12 and 0.9 < z.std() < 1.1


def test_modes_subset_and_absolute_noise(model):
    m = synthesize(model, noise_rel=0.0, noise_abs_hz=2.0, modes=[0, 3, 5], seed=0)
    assert m.n_modes == 3 and np.all(m.sigma_hz == 2.0)
    with pytest.raises(ValueError, match="stated noise must be > 0"):
        synthesize(model, noise_rel=0.0, seed=0)


def test_gauss_newton_diagnosis_agrees_with_trf(model):
    meas = synthesize(model, {"E": 1.04 * model.modulus, "hat_compliance": 0.5}, noise_rel=5e-4, seed=9)
    pr = CalibrationProblem(model, meas, smap=shape_map(meas, model.observation_points, tol=1e-6))
    a = diagnose(pr, method="trf", top_k=1)
    b = diagnose(pr, method="gauss-newton", top_k=1)
    assert a.effect == b.effect == "hat_compliance"
    assert b.magnitude == pytest.approx(a.magnitude, rel=1e-5)
    # the declared-only fit has rho on its upper bound: the active set keeps Gauss-Newton descending
    assert a.baseline.fit.theta["rho"] == pytest.approx(1.15 * model.density)
    assert b.baseline.fit.chi2 == pytest.approx(a.baseline.fit.chi2, rel=1e-8)

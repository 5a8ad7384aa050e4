"""MAC terms in the calibration objective: a mirror-symmetric chain that frequencies cannot resolve."""

import numpy as np
import pytest
import scipy.linalg

from uqbrake.calibration import CalibrationProblem, ModalPrediction, Parameter, fit, shape_map, synthesize
from uqbrake.calibration.model import full_theta

TRUTH = {"k1": 1.6, "k4": 0.8}
MIRROR = {"k1": 0.8, "k4": 1.6}


class Chain:
    """Three unit masses on four springs, ground - k1 - m - k2 - m - k3 - m - k4 - ground [N/m, kg].

    With ``k2 = k3`` swapping ``k1`` and ``k4`` mirrors the chain: the same frequencies, mirrored shapes.
    """

    parameters = (Parameter("k1", 1.0, 0.3, 3.0, "log", "N/m"), Parameter("k4", 1.0, 0.3, 3.0, "log", "N/m"))
    candidates = ()
    observation_points = np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]])
    observation_directions = np.tile([0.0, 0.0, 1.0], (3, 1))

    def __call__(self, theta=None):
        t = full_theta(self, theta)
        k1, k2, k3, k4 = t["k1"], 1.0, 1.0, t["k4"]
        K = np.array([[k1 + k2, -k2, 0.0], [-k2, k2 + k3, -k3], [0.0, -k3, k3 + k4]])
        w, X = scipy.linalg.eigh(K)
        return ModalPrediction(np.sqrt(w) / (2 * np.pi), ("1", "2", "3"), X, ("chain",) * 3)


@pytest.fixture(scope="module")
def data():
    model = Chain()
    meas = synthesize(model, TRUTH, noise_rel=1e-3, shape_noise=0.01, seed=3)
    smap = shape_map(meas, model.observation_points, model.observation_directions, tol=1e-9)
    return model, meas, smap


def test_mirror_has_the_same_frequencies_and_different_shapes():
    m = Chain()
    a, b = m(TRUTH), m(MIRROR)
    np.testing.assert_allclose(a.freq_hz, b.freq_hz, rtol=1e-12)
    mac = np.abs(np.sum(a.shapes * b.shapes, axis=0)) ** 2  # unit-norm shapes
    assert mac.min() < 0.9, mac


@pytest.mark.parametrize("start", [MIRROR, {"k1": 0.9, "k4": 1.3}])
def test_mac_terms_resolve_what_frequencies_cannot(data, start):
    model, meas, smap = data
    freq_only = fit(CalibrationProblem(model, meas, smap=smap), ["k1", "k4"], theta0=start)
    with_mac = fit(CalibrationProblem(model, meas, smap=smap, mac_weight=1e4), ["k1", "k4"], theta0=start)
    err = lambda r: max(abs(r.theta[k] / TRUTH[k] - 1) for k in TRUTH)  # noqa: E731
    print(f"start {start}: max relative parameter error, frequencies only {err(freq_only):.3f}, "
          f"with 1-MAC terms {err(with_mac):.4f}; chi2_mac {with_mac.chi2_mac:.2f}")
    # frequencies alone fit the mirror image to the noise level ...
    assert err(freq_only) > 0.4
    assert freq_only.chi2 < 20.0
    # ... the MAC terms pick the truth, within the linearised interval
    assert err(with_mac) < 0.02
    for k in TRUTH:
        lo, hi = with_mac.interval(k)
        assert lo <= TRUTH[k] <= hi, (k, lo, hi)
    assert with_mac.chi2_mac > 0.0 and with_mac.n_data == 2 * meas.n_modes
    assert with_mac.dof == 2 * meas.n_modes - 2
    assert np.nanmin(with_mac.mac) > 0.99


def test_recovers_parameters_from_its_own_shapes_at_nominal_start(data):
    model, meas, smap = data
    res = fit(CalibrationProblem(model, meas, smap=smap, mac_weight=1e4), ["k1", "k4"])
    for k in TRUTH:
        assert abs(res.theta[k] / TRUTH[k] - 1) < 0.02, (k, res.theta[k])


def test_mac_weight_needs_shapes(data):
    model, meas, _ = data
    with pytest.raises(ValueError, match="smap"):
        CalibrationProblem(model, meas, mac_weight=1.0)
    with pytest.raises(ValueError, match="mac_weight"):
        CalibrationProblem(model, meas, smap=data[2], mac_weight=-1.0)


def test_spec_takes_mac_weight(tmp_path):
    from uqbrake.calibration import load_calibration_spec

    p = tmp_path / "s.toml"
    p.write_text('[model]\nkind = "annular_rotor"\n[calibration]\nmac_weight = 250.0\n')
    assert load_calibration_spec(p).mac_weight == 250.0

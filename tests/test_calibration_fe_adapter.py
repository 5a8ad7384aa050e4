"""The FE brake oracle behind the calibration seam: exact matrix sensitivities, labels, effects."""

import numpy as np
import pytest

from uqbrake.calibration.model import full_theta

pytest.importorskip("oracle.fe")


@pytest.fixture(scope="module")
def model():
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    return FEBrakeCalibrationModel(level="coarse", n_modes=16)


def test_sensitivities_match_finite_differences(model):
    theta = full_theta(model, {"thermal_gradient": 100.0, "added_mass": 0.05, "rotor_stiffness_scale": 1.05})
    names = ["rotor_stiffness_scale", "rotor_density_scale", "thermal_gradient", "added_mass"]
    exact = model.frequency_sensitivities(theta, names)
    for j, n in enumerate(names):
        h = 1e-4 * max(abs(theta[n]), 1.0)
        up, dn = dict(theta), dict(theta)
        up[n] += h
        dn[n] -= h
        fd = (model(up).freq_hz - model(dn).freq_hz) / (2 * h)
        # eigenvalues from ARPACK at machine precision: the difference quotient is good to ~1e-6
        assert np.max(np.abs(fd - exact[:, j])) < 1e-5 * np.max(np.abs(exact[:, j])), n


def test_rotor_scaling_and_labels(model):
    a = model()
    b = model({"rotor_stiffness_scale": 1.1})
    rotor = np.array([lab.startswith("(") for lab in a.labels])
    assert rotor.any() and (~rotor).any()
    # only rotor-dominated modes get (m, n) labels; every mode stiffens, rotor modes most
    assert all(c == "rotor_out_of_plane" for c, r in zip(a.components, rotor) if r)
    rel = b.freq_hz / a.freq_hz - 1
    assert np.all(rel > -1e-9) and np.all(rel < np.sqrt(1.1) - 1 + 1e-9)
    assert rel[rotor].mean() > rel[~rotor].mean()

"""The calibration seam and the annular rotor test model: records, symmetry, exact sensitivities."""


import numpy as np
import pytest

from uqbrake.calibration import (
    AnnularRotorModel, CandidateEffect, ModalPrediction, Parameter, finite_difference_sensitivities,
    full_theta,
)


@pytest.fixture(scope="module")
def model():
    return AnnularRotorModel()


def test_records_validate():
    with pytest.raises(ValueError, match="log scale needs lower > 0"):
        Parameter("E", 1.0, 0.0, 2.0, "log")
    with pytest.raises(ValueError, match="lower <= nominal <= upper"):
        Parameter("E", 3.0, 1.0, 2.0)
    with pytest.raises(ValueError, match="probe"):
        CandidateEffect("mass", 0.0, 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="2 labels for 3"):
        ModalPrediction(np.array([1.0, 2.0, 3.0]), ("a", "b"))


def test_full_theta_rejects_unknown_names(model):
    t = full_theta(model, {"added_mass": 0.1})
    assert t["added_mass"] == 0.1 and t["E"] == model.modulus and t["rotation_speed"] == 0.0
    with pytest.raises(KeyError, match="unknown parameter 'mass'"):
        full_theta(model, {"mass": 1.0})


def test_five_candidates_off_by_default_reproduce_nominal(model):
    assert len(model.candidates) >= 5
    off = model(full_theta(model, {c.name: c.off for c in model.candidates}))
    nominal = model()
    np.testing.assert_array_equal(off.freq_hz, nominal.freq_hz)


def test_symmetric_families_are_exact_doublets_without_pad():
    # without pad and point mass the rotor is axisymmetric: every m >= 1 mode is a cos/sin doublet
    m = AnnularRotorModel(pad_k=0.0)
    p = m()
    cos = {lab: f for lab, f, c in zip(p.labels, p.freq_hz, p.components, strict=True) if c == "cos"}
    sin = {lab: f for lab, f, c in zip(p.labels, p.freq_hz, p.components, strict=True) if c == "sin"}
    shared = sorted(set(cos) & set(sin))
    assert len(shared) >= 10
    for lab in shared:
        assert abs(cos[lab] - sin[lab]) <= 1e-8 * cos[lab], lab


def test_added_mass_leaves_sin_family_untouched(model):
    # the point mass sits at theta = pi, a node of every sin(m theta): sin modes must not move
    a, b = model(), model({"added_mass": 0.2})
    sa = np.array([f for f, c in zip(a.freq_hz, a.components, strict=True) if c == "sin"])
    sb = np.array([f for f, c in zip(b.freq_hz, b.components, strict=True) if c == "sin"])
    ca = np.array([f for f, c in zip(a.freq_hz, a.components, strict=True) if c == "cos"])
    cb = np.array([f for f, c in zip(b.freq_hz, b.components, strict=True) if c == "cos"])
    np.testing.assert_allclose(sb, sa, rtol=1e-12)
    assert np.all(cb[: ca.size] < ca[: cb.size] * (1 - 1e-4))


def test_modulus_scaling_without_springs_is_sqrt():
    # a plate without hat and pad springs: f ∝ sqrt(E / rho) exactly
    m = AnnularRotorModel(pad_k=0.0, hat_k_t=0.0, hat_k_r=0.0, fmax_hz=1e9)
    a = m().freq_hz
    b = m({"E": 1.21 * m.modulus}).freq_hz
    keep = a > 100.0  # drop the three rigid-body modes of the free plate
    np.testing.assert_allclose(b[keep] / a[keep], 1.1, rtol=1e-9)


def test_sensitivities_match_finite_differences(model):
    theta = full_theta(model, {"thermal_gradient": 100.0, "hat_compliance": 0.4, "added_mass": 0.05,
                               "lining_pressure": 2.0, "rotation_speed": 150.0})
    names = [p.name for p in model.parameters] + [c.name for c in model.candidates]
    exact = model.frequency_sensitivities(theta, names)
    fd = finite_difference_sensitivities(model, theta, names, rel_step=1e-4)
    scale = np.max(np.abs(exact), axis=0)
    # central differences with h = 1e-4 |theta|: truncation ~h^2 (1e-8 relative) plus the eigen-
    # solver round-off over h, measured at ~2e-6 for the weakest column (rotation_speed)
    err = np.max(np.abs(exact - fd), axis=0) / scale
    assert np.all(err < 1e-4), dict(zip(names, err, strict=True))
    assert np.all(scale > 0)


def test_rotation_stiffens_low_modes_most(model):
    # geometric stiffness ~ sigma k^2 against bending ~ D k^4: the relative rise falls with m
    a, b = model(), model({"rotation_speed": 400.0})
    rel = {(lab, c): fb / fa - 1 for lab, c, fa, fb in zip(a.labels, a.components, a.freq_hz, b.freq_hz, strict=True)}
    assert all(v > 0 for v in rel.values())
    # from m = 3 on (at m <= 2 the hat springs share the strain energy)
    series = [rel[(f"({m},0)", "sin")] for m in range(3, 10)]
    assert np.all(np.diff(series) < 0), series
    assert series[0] > 3 * series[-1]

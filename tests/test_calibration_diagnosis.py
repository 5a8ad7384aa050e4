"""Residual diagnosis on synthetic data: each candidate named and recovered, noise, and a change
outside the library left unexplained (never a false name)."""

import math

import numpy as np
import pytest

from uqbrake.calibration import (
    VERDICT_EFFECT, VERDICT_NOISE, VERDICT_UNEXPLAINED, AnnularRotorModel, CalibrationProblem, diagnose,
    information_criteria, sector_stiffness, shape_map, synthesize,
)

NOISE = 5e-4  # 0.05 % frequency noise, stated to the calibration
MAGNITUDES = {
    "thermal_gradient": (120.0, 300.0),
    "hat_compliance": (0.3, 1.0),
    "added_mass": (0.03, 0.1),
    "lining_pressure": (1.5, 5.0),
    "rotation_speed": (300.0, 500.0),
}


@pytest.fixture(scope="module")
def model():
    return AnnularRotorModel()


def _truth(model):
    return {"E": 1.04 * model.modulus, "rho": 0.985 * model.density}


def _problem(model, meas, mac=True):
    smap = shape_map(meas, model.observation_points, model.observation_directions, tol=1e-6) if mac else None
    return CalibrationProblem(model, meas, smap=smap)


def _log(name, d):
    s = (f"{name}: {d.text}; mean |err| before {np.mean(np.abs(d.nominal.error_pct)):.3f} %, calibrated "
         f"{np.mean(np.abs(d.baseline.fit.error_pct)):.3f} %, final {np.mean(np.abs(d.final.error_pct)):.3f} %; "
         f"chi2/dof {d.baseline.fit.chi2:.1f}/{d.baseline.fit.dof} -> {d.final.chi2:.1f}/{d.final.dof}")
    print(s)


def test_library_has_five_distinct_candidates(model):
    assert set(MAGNITUDES) == {c.name for c in model.candidates}


@pytest.mark.parametrize("level", [0, 1])
@pytest.mark.parametrize("name", sorted(MAGNITUDES))
def test_each_candidate_is_named_and_recovered(model, name, level):
    magnitude = MAGNITUDES[name][level]
    seed = 100 + 10 * sorted(MAGNITUDES).index(name) + level
    meas = synthesize(model, {**_truth(model), name: magnitude}, noise_rel=NOISE, seed=seed)
    d = diagnose(_problem(model, meas), level=0.99)
    _log(f"{name}={magnitude}", d)
    assert d.baseline.fit.p_value < 1e-6  # the effect is visible beyond the declared parameters
    assert d.ranking[0].name == name  # after the refits
    assert max(d.ranking, key=lambda s: s.explained_chi2).name == name  # by the linear projection alone
    assert d.verdict == VERDICT_EFFECT and d.effect == name
    lo, hi = d.interval
    assert lo <= magnitude <= hi, (lo, magnitude, hi)
    assert d.final.p_value >= 0.01  # the error after falls to the noise level
    # held-out modes: predicted to the noise level (mean z^2 ~ 1), and far better than without
    assert d.chosen.cv.score < 3.0 and d.chosen.cv.score < 0.2 * d.baseline.cv.score
    # declared parameters come back too
    for p in ("E", "rho"):
        assert abs(d.final.theta[p] - _truth(model)[p]) < 4 * d.final.std[p]


@pytest.mark.parametrize("mac", [True, False])
def test_no_effect_is_explained_by_noise(model, mac):
    meas = synthesize(model, _truth(model), noise_rel=NOISE, seed=7)
    d = diagnose(_problem(model, meas, mac=mac))
    _log("no effect", d)
    assert d.verdict == VERDICT_NOISE and d.effect is None and d.chosen is None and d.comparisons == ()
    assert d.baseline.fit.p_value >= 0.01
    assert np.mean(np.abs(d.final.error_pct)) < 2 * 100 * NOISE


def test_change_outside_the_library_is_not_attributed(model):
    # two stiff ribs (bending stiffness x1.5 over 80..100 deg and its mirror), in exported matrices
    dk = sector_stiffness(model, factor=1.5, theta_range=(math.radians(80), math.radians(100)))
    meas = synthesize(model.modified(extra_k=dk), _truth(model), noise_rel=NOISE, seed=8)
    d = diagnose(_problem(model, meas))
    _log("ribs", d)
    assert d.baseline.fit.p_value < 1e-6
    assert d.verdict == VERDICT_UNEXPLAINED and d.effect is None and d.chosen is None
    assert d.comparisons and not any(c.accepted for c in d.comparisons)
    # the best refit still leaves a residual far above the noise
    assert min(c.fit.chi2 for c in d.comparisons) > 10 * d.baseline.fit.dof


def test_information_criteria_values():
    aicc, bic = information_criteria(30.0, 20, 3)
    assert aicc == pytest.approx(30 + 6 + 24 / 16)
    assert bic == pytest.approx(30 + 3 * math.log(20))
    assert information_criteria(1.0, 3, 2)[0] == math.inf


def test_two_effects_are_added_one_at_a_time(model):
    truth = {**_truth(model), "added_mass": 0.05, "lining_pressure": 2.0}
    meas = synthesize(model, truth, noise_rel=NOISE, seed=31)
    d = diagnose(_problem(model, meas), level=0.99)
    _log("added_mass + lining_pressure", d)
    assert d.verdict == VERDICT_EFFECT and set(d.effects) == {"added_mass", "lining_pressure"}
    for e in d.effects:
        lo, hi = d.interval_of(e)
        assert lo <= truth[e] <= hi, (e, lo, truth[e], hi)
    assert d.final.p_value >= 0.01 and d.text.startswith("effects ")
    # with one effect at most, the same data are not explained: no single name is forced
    one = diagnose(_problem(model, meas), max_effects=1)
    assert one.verdict == VERDICT_UNEXPLAINED and one.effect is None


def test_a_declared_candidate_is_calibrated_and_left_out_of_the_library(model):
    """Declaring a candidate effect makes it a calibrated parameter: it is fitted with the declared
    ones (the truth's magnitude comes back) and is not ranked as a missing effect."""
    name = sorted(MAGNITUDES)[0]
    magnitude = MAGNITUDES[name][1]
    meas = synthesize(model, {**_truth(model), name: magnitude}, noise_rel=NOISE, seed=3)
    d = diagnose(_problem(model, meas), declared=["E", "rho", name])
    assert d.verdict == VERDICT_NOISE
    assert name not in {r.name for r in d.ranking}
    assert abs(d.baseline.fit.theta[name] - magnitude) < 4 * d.baseline.fit.std[name]

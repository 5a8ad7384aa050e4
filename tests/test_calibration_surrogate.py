"""Calibration on surrogates of a design of experiments, and the choice of declared parameters.

The model is analytic (plate-like modes ``f_m ~ m^2 sqrt(E) h / R^2 (1 + 0.05 m h)``), so the
surrogate's accuracy, the fit's recovery of a known truth and the selection's choice can be
checked against closed forms: ``E`` and ``R`` enter only through ``sqrt(E) / R^2``, so the data
determine ``h`` and one of them, never both; ``dummy`` enters nowhere.
"""

import numpy as np
import pytest

from uqbrake.calibration.declared_selection import select_declared
from uqbrake.calibration.fit import CalibrationProblem, fit
from uqbrake.calibration.geometry import design_points
from uqbrake.calibration.measured import MeasuredModes
from uqbrake.calibration.model import ModalPrediction, Parameter, full_theta
from uqbrake.calibration.surrogate_model import SurrogateCalibrationModel, target_frequencies

ORDERS = tuple(range(2, 10))
LABELS = tuple(f"({m},0)" for m in ORDERS)
PARAMS = (
    Parameter("E", 1.0, 0.8, 1.25, "log", "-", "modulus factor"),
    Parameter("h", 1.0, 0.8, 1.2, "linear", "-", "thickness factor"),
    Parameter("R", 1.0, 0.9, 1.1, "linear", "-", "radius factor"),
    Parameter("dummy", 0.5, 0.0, 1.0, "linear", "-", "enters nowhere"),
)
TRUTH = {"E": 1.1, "h": 0.93, "R": 1.03}


class Plate:
    parameters = PARAMS
    candidates = ()

    def __call__(self, theta=None):
        t = full_theta(self, theta)
        m = np.array(ORDERS, float)
        f = 100.0 * m**2 * np.sqrt(t["E"]) * t["h"] / t["R"] ** 2 * (1.0 + 0.05 * m * t["h"])
        return ModalPrediction(f, LABELS)


def _design(n, seed):
    plate = Plate()
    thetas = design_points(PARAMS, n, np.random.default_rng(seed))
    F = np.array([target_frequencies(plate(t).labels, plate(t).freq_hz, [(lab, 0) for lab in LABELS])
                  for t in thetas])
    return thetas, F


@pytest.fixture(scope="module")
def surrogate():
    thetas, F = _design(40, 1)
    return SurrogateCalibrationModel(PARAMS, thetas, F, [(lab, 0) for lab in LABELS], max_degree=3)


def _measured(noise_rel, seed):
    f = Plate()(TRUTH).freq_hz
    rng = np.random.default_rng(seed)
    return MeasuredModes(labels=LABELS, freq_hz=f * (1.0 + noise_rel * rng.standard_normal(f.size)),
                         sigma_hz=noise_rel * f)


def test_target_frequencies_takes_the_rank_within_a_label_and_marks_missing_ones():
    got = target_frequencies(["(2,0)", "pad#1", "(2,0)", "(3,0)"], [1100.0, 900.0, 1000.0, 2000.0],
                             [("(2,0)", 0), ("(2,0)", 1), ("(3,0)", 1), ("(4,0)", 0)])
    np.testing.assert_array_equal(got[:2], [1000.0, 1100.0])
    assert np.isnan(got[2]) and np.isnan(got[3])


def test_surrogate_reproduces_the_analytic_frequencies_within_its_stated_error(surrogate):
    rng = np.random.default_rng(7)
    worst = 0.0
    for t in design_points(PARAMS, 30, rng):
        exact = Plate()(t).freq_hz
        got = surrogate(t).freq_hz
        worst = max(worst, float(np.max(np.abs(np.log(got / exact)) / np.maximum(surrogate.rel_error, 1e-12))))
    assert np.all(surrogate.rel_error < 2e-3), surrogate.rel_error
    assert np.all(surrogate.q2 > 0.999)
    assert worst < 6.0  # out-of-sample errors of the order of the stated LOO error


def test_sobol_indices_see_that_dummy_enters_nowhere_and_h_everywhere(surrogate):
    S = surrogate.sobol_total()
    assert S.shape == (4, len(LABELS))
    assert np.all(S[3] < 1e-3)
    assert np.all(S[1] > 0.2)
    # the sqrt(E) share of log f: var(0.5 log E) against var(log h) + var(2 log R), ~ equal for every mode
    assert np.ptp(S[0]) < 0.05


def test_calibration_on_the_surrogate_recovers_the_truth_inside_its_intervals(surrogate):
    meas = _measured(0.002, 3)
    meas = MeasuredModes(labels=meas.labels, freq_hz=meas.freq_hz,
                         sigma_hz=surrogate.noise_with_surrogate(meas.freq_hz, meas.sigma_hz, meas.labels))
    problem = CalibrationProblem(surrogate, meas)
    res = fit(problem, ("E", "h"), theta0={"R": TRUTH["R"]})
    for name in ("E", "h"):
        lo, hi = res.interval(name)
        assert lo <= TRUTH[name] <= hi, (name, res.theta[name], (lo, hi))
    assert res.p_value > 0.01


def test_noise_with_surrogate_adds_the_surrogate_error_in_quadrature(surrogate):
    f = np.array([400.0, 900.0, 5.0])
    s = np.array([1.0, 2.0, 3.0])
    got = surrogate.noise_with_surrogate(f, s, ["(2,0)", "(3,0)", "(11,0)"])
    np.testing.assert_allclose(got[:2], np.hypot(s[:2], surrogate.rel_error[:2] * f[:2]))
    assert got[2] == s[2]  # no target of that label: the stated noise alone


def test_selection_takes_h_and_one_of_the_degenerate_pair_never_dummy(surrogate):
    problem = CalibrationProblem(surrogate, _measured(0.002, 5))
    sel = select_declared(problem, ("E", "h", "R", "dummy"), holdout=2, seed=0)
    chosen = set(sel.chosen.names)
    assert "h" in chosen and "dummy" not in chosen
    assert len(chosen & {"E", "R"}) == 1, sel.chosen.names
    assert sel.chosen.heldout_mean_abs_pct < 0.5
    scores = [s.heldout_score for s in sel.path]
    assert all(b < a for a, b in zip(scores, scores[1:], strict=False))
    assert "lowers" in sel.stop_reason or "carry" in sel.stop_reason


def test_design_points_outside_the_box_and_sparse_targets_are_refused():
    thetas, F = _design(12, 2)
    bad = [dict(t) for t in thetas]
    bad[4]["h"] = 1.5
    with pytest.raises(ValueError, match=r"design point 4: h = 1\.5 lies outside \[0\.8, 1\.2\]"):
        SurrogateCalibrationModel(PARAMS, bad, F, [(lab, 0) for lab in LABELS])
    F2 = F.copy()
    F2[:5, 0] = np.nan
    with pytest.raises(ValueError, match=r"target \(2,0\) \(rank 0\) is present at 7 design points, "
                                         r"expected at least 10"):
        SurrogateCalibrationModel(PARAMS, thetas, F2, [(lab, 0) for lab in LABELS])
    with pytest.raises(ValueError, match=r"frequencies must have shape \(12, 8\)"):
        SurrogateCalibrationModel(PARAMS, thetas, F[:, :3], [(lab, 0) for lab in LABELS])


def test_frequency_sensitivities_are_the_surrogates_derivatives(surrogate):
    from uqbrake.calibration.model import finite_difference_sensitivities, full_theta

    t = full_theta(surrogate, {"E": 1.07, "h": 0.9, "R": 1.04})
    got = surrogate.frequency_sensitivities(t, ["E", "h", "R", "dummy"])
    ref = finite_difference_sensitivities(surrogate, t, ["E", "h", "R", "dummy"], rel_step=1e-6)
    np.testing.assert_allclose(got, ref, rtol=1e-5, atol=1e-6 * np.abs(ref).max())
    # against the analytic model: d f / d h of f ~ h (1 + 0.05 m h)
    m = np.array(ORDERS, float)
    exact = 100.0 * m**2 * np.sqrt(1.07) / 1.04**2 * (1.0 + 0.1 * m * 0.9)
    np.testing.assert_allclose(got[:, 1], exact, rtol=5e-3)


def test_frequency_sensitivities_on_a_bound_are_two_sided(surrogate):
    """At h and R on their bounds the derivative is the polynomial's, not a one-sided half of it."""
    t = {"E": 1.07, "h": 0.8, "R": 1.1, "dummy": 0.5}
    got = surrogate.frequency_sensitivities(t, ["h", "R"])
    m = np.array(ORDERS, float)
    exact_h = 100.0 * m**2 * np.sqrt(1.07) / 1.1**2 * (1.0 + 0.1 * m * 0.8)
    exact_r = -2.0 * 100.0 * m**2 * np.sqrt(1.07) * 0.8 / 1.1**3 * (1.0 + 0.05 * m * 0.8)
    np.testing.assert_allclose(got[:, 0], exact_h, rtol=2e-2)
    np.testing.assert_allclose(got[:, 1], exact_r, rtol=2e-2)


def test_follow_target_keeps_one_branch_where_the_label_count_changes():
    """Two branches f1 = 1000 (1 + 0.1 u1) and f2 = 1300 (1 - 0.05 u2) share a label; at some points
    only one of them carries it, and the k-th-mode rule would jump between them."""
    from uqbrake.calibration.surrogate_model import follow_target

    rng = np.random.default_rng(2)
    U = rng.uniform(-1, 1, (40, 3))
    f1 = 1000 * (1 + 0.1 * U[:, 0])
    f2 = 1300 * (1 - 0.05 * U[:, 1])
    cands = []
    for i in range(40):
        c = [f1[i], f2[i]] if i % 4 else ([f2[i]] if i % 8 == 0 else [f1[i]])
        cands.append(sorted(c))
    got = follow_target(U, cands, 1, f1[1])
    has1 = np.array([np.isclose(f1[i], c).any() for i, c in enumerate(cands)])
    np.testing.assert_allclose(got[has1], f1[has1])
    assert np.all(np.isnan(got[~has1]))  # f2 alone is 20-40 % away: left out, not taken
    rank0 = np.array([c[0] for c in cands])
    assert np.sum(~np.isclose(rank0, f1)) > 0  # the rank rule would have mixed the branches


def test_exhaustive_selection_agrees_here_and_scores_every_subset(surrogate):
    problem = CalibrationProblem(surrogate, _measured(0.002, 5))
    sel = select_declared(problem, ("E", "h", "dummy"), holdout=2, seed=0, search="exhaustive", max_params=2)
    assert "h" in sel.chosen.names and "dummy" not in sel.chosen.names
    assert [len(t) for t in sel.tried] == [3, 3]  # every subset of sizes 1 and 2
    assert sel.path[1].names == ("h",)
    with pytest.raises(ValueError, match="search must be"):
        select_declared(problem, ("E",), search="greedy")

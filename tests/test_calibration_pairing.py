"""Pairing model and measured modes: MAC with permuted modes, labels, nothing dropped silently."""

import numpy as np
import pytest

from uqbrake.calibration import AnnularRotorModel, MeasuredModes, pair_by_label, pair_by_mac, shape_map, synthesize


@pytest.fixture(scope="module")
def model():
    return AnnularRotorModel()


def test_mac_pairing_recovers_a_permutation(model):
    pred = model()
    meas = synthesize(model, {"E": 1.03 * model.modulus}, noise_rel=1e-3, shape_noise=0.05, seed=11)
    perm = np.random.default_rng(5).permutation(meas.n_modes)
    shuffled = meas.subset(perm)
    shuffled_labels, shuffled_comps = shuffled.labels, shuffled.components
    # hide labels: pairing must come from the shapes alone
    shuffled = MeasuredModes(labels=tuple(f"m{k}" for k in range(shuffled.n_modes)), freq_hz=shuffled.freq_hz,
                             sigma_hz=shuffled.sigma_hz, shapes=shuffled.shapes, points=shuffled.points)
    smap = shape_map(shuffled, model.observation_points, model.observation_directions, tol=1e-6)
    pr = pair_by_mac(pred, shuffled, smap)
    assert pr.n_pairs == meas.n_modes and pr.unpaired_measured == ()
    # each measured row pairs with the model mode of its hidden (label, family)
    truth = [(shuffled_labels[i], shuffled_comps[i]) for i in pr.measured]
    assert [(pred.labels[j], pred.components[j]) for j in pr.model] == truth
    assert pr.mac.min() > 0.99  # 5 % shape noise on 72 points


def test_mac_below_threshold_is_reported_unpaired(model):
    pred = model()
    meas = synthesize(model, modes=[0, 1, 2], noise_rel=1e-3, seed=0)
    rng = np.random.default_rng(1)
    junk = meas.shapes.copy()
    junk[:, 1] = rng.standard_normal(junk.shape[0])  # a measured "mode" like no model mode
    meas = MeasuredModes(labels=meas.labels, freq_hz=meas.freq_hz, sigma_hz=meas.sigma_hz, shapes=junk,
                         points=meas.points)
    smap = shape_map(meas, model.observation_points, tol=1e-6)
    pr = pair_by_mac(pred, meas, smap, min_mac=0.5)
    assert pr.measured.tolist() == [0, 2] and pr.model.tolist() == [0, 2]
    assert [i for i, _ in pr.unpaired_measured] == [1] and "min_mac" in pr.unpaired_measured[0][1]


def test_label_pairing_orders_within_label_and_reports_extras(model):
    pred = model()
    meas = MeasuredModes(labels=("(2,0)", "(2,0)", "(2,0)", "(11,0)", "(3,0)"),
                         freq_hz=[950.0, 1040.0, 1200.0, 9999.0, 1330.0])
    pr = pair_by_label(pred, meas)
    two = [j for j, lab in enumerate(pred.labels) if lab == "(2,0)"]
    assert len(two) == 2
    got = dict(zip(pr.measured.tolist(), pr.model.tolist(), strict=True))
    assert got[0] == two[0] and got[1] == two[1]  # frequency order within the label
    assert pred.labels[got[4]] == "(3,0)" and pred.freq_hz[got[4]] == min(
        f for f, lab in zip(pred.freq_hz, pred.labels, strict=True) if lab == "(3,0)")
    unpaired = dict(pr.unpaired_measured)
    assert set(unpaired) == {2, 3}
    assert "model has 2 mode(s) labelled (2,0), measured has 3" in unpaired[2]
    assert "model has 0 mode(s) labelled (11,0)" in unpaired[3]


def test_label_pairing_uses_components_when_both_sides_have_them(model):
    pred = model()
    meas = MeasuredModes(labels=("(2,0)",), freq_hz=[1040.0], components=("cos",))
    pr = pair_by_label(pred, meas)
    j = int(pr.model[0])
    assert pred.labels[j] == "(2,0)" and pred.components[j] == "cos"


def test_frequency_gate_reports_implausible_pairs(model):
    pred = model()
    j = pred.labels.index("(3,0)")
    meas = MeasuredModes(labels=("(3,0)", "(3,0)"), freq_hz=[pred.freq_hz[j] * 1.05, 9000.0])
    pr = pair_by_label(pred, meas, max_rel_gap=0.3)
    assert pr.measured.tolist() == [0] and pr.model.tolist() == [j]
    (i, why), = pr.unpaired_measured
    assert i == 1 and "% away (gate 30 %)" in why

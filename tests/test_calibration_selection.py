"""The closed loop on harder data: two effects at once, one large effect, changes outside the library
that break the rotor's symmetry, mirror-image candidates, and data with no effect.

The annular rotor (uqbrake.calibration.AnnularRotorModel: 30 modes, doublets split by the pad)
stands in for the brake; the shapes are its transverse motion at the observation points. Truth
values, seeds and noise differ from tests/test_calibration_diagnosis.py."""

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse as sp

from uqbrake.calibration import (
    VERDICT_AMBIGUOUS, VERDICT_EFFECT, VERDICT_NOISE, VERDICT_UNEXPLAINED, AnnularRotorModel, CalibrationProblem,
    diagnose, sector_stiffness, shape_map, synthesize,
)
from uqbrake.calibration.diagnosis import screen_subsets
from uqbrake.calibration.fit import fit

NOISE = 5e-4        # frequency noise, stated to the calibration
SHAPE_NOISE = 0.01  # shape noise per point, relative to the shape's RMS: w = 1 / eps^2


@pytest.fixture(scope="module")
def model():
    return AnnularRotorModel()


def _declared(model):
    return {"E": 0.97 * model.modulus, "rho": 1.01 * model.density}


def _problem(model, meas, shapes: bool):
    smap = shape_map(meas, model.observation_points, model.observation_directions, tol=1e-6)
    return CalibrationProblem(model, meas, smap=smap, mac_weight=1 / SHAPE_NOISE**2 if shapes else 0.0)


def _diagnose(model, truth_model, truth, seed, shapes, **kw):
    meas = synthesize(truth_model, truth, noise_rel=NOISE, shape_noise=SHAPE_NOISE, seed=seed)
    d = diagnose(_problem(model, meas, shapes), holdout=6, level=0.99, **kw)
    print(f"{sorted(set(truth) - {'E', 'rho'})} seed {seed} shapes {shapes}: {d.text}; "
          + "; ".join(f"{'+'.join(c.effects)}: chi2 {c.fit.chi2:.1f}, P {c.probability:.2f}" for c in d.comparisons))
    return d


@pytest.mark.parametrize("pair, seed, shapes", [
    pytest.param({"added_mass": 0.04, "rotation_speed": 350.0}, 201, True, marks=pytest.mark.slow),  # 19 s
    ({"hat_compliance": 0.45, "thermal_gradient": 260.0}, 202, False),
    # (seed 203 gives chi2 49.0 on 26 dof at the global optimum of the right pair, p = 0.004: the
    # chi-square test's own false-alarm rate at alpha = 0.01, so "unexplained" there is by design)
    ({"lining_pressure": 4.0, "thermal_gradient": 180.0}, 204, False),
])
def test_two_effects_at_once_are_both_named_with_intervals_covering_the_truth(model, pair, seed, shapes):
    d = _diagnose(model, model, {**_declared(model), **pair}, seed, shapes)
    assert d.verdict == VERDICT_EFFECT and set(d.effects) == set(pair)
    for e, v in pair.items():
        lo, hi = d.interval_of(e)
        assert lo <= v <= hi, (e, lo, v, hi)
    # neither effect alone explains the data: the pair was needed, and every single refit says why
    singles = [c for c in d.comparisons if len(c.effects) == 1]
    assert singles and all(c.reasons for c in singles)
    assert d.chosen.probability >= 0.9 and d.final.p_value >= 0.01


def test_the_linear_screen_finds_the_pair_that_forward_selection_needs_two_steps_for(model):
    pair = {"lining_pressure": 4.0, "thermal_gradient": 180.0}
    meas = synthesize(model, {**_declared(model), **pair}, noise_rel=NOISE, seed=204)
    problem = _problem(model, meas, False)
    base = fit(problem, ("E", "rho"))
    best = screen_subsets(problem, base, model.candidates, 2, keep=1)[0]
    assert set(best[0]) == set(pair)
    # the bounded linear fit lands within 30 % of the truth: a good start for the refit
    for e, v in pair.items():
        assert best[1][e] == pytest.approx(v, rel=0.3)


@pytest.mark.parametrize("name, value", [("hat_compliance", 3.0), ("added_mass", 0.3)])
def test_one_large_effect_is_named_alone(model, name, value):
    d = _diagnose(model, model, {**_declared(model), name: value}, 211, False, max_effects=2)
    assert d.verdict == VERDICT_EFFECT and d.effects == (name,)
    lo, hi = d.interval
    assert lo <= value <= hi
    # the search stopped at one effect: no set of two was refitted
    assert all(len(c.effects) == 1 for c in d.comparisons)


def _off_library(model, kind):
    """A truth model with a change the candidate library cannot express (each breaks the axial symmetry)."""
    if kind == "stiff sector":
        return model.modified(extra_k=sector_stiffness(model, factor=1.5, theta_range=(0.3, 0.6)))
    if kind == "crack":  # a narrow radial sector at 30 % bending stiffness
        return model.modified(extra_k=sector_stiffness(model, factor=0.3, theta_range=(1.0, 1.05)))
    # a point mass of 60 g mid-span at 70 degrees (the library's balance weight sits on the rim at 180)
    return replace(model, mass_radius=0.5 * (model.inner_radius + model.outer_radius), mass_angle=math.radians(70))


# the crack runs in CI; the stiff sector and the moved mass (26 s together) with -m slow
@pytest.mark.parametrize("kind", [pytest.param("stiff sector", marks=pytest.mark.slow), "crack",
                                  pytest.param("moved mass", marks=pytest.mark.slow)])
def test_symmetry_breaking_changes_outside_the_library_get_no_name(model, kind):
    truth = _declared(model) | ({"added_mass": 0.06} if kind == "moved mass" else {})
    d = _diagnose(model, _off_library(model, kind), truth, 221, True)
    assert d.baseline.fit.p_value < 1e-6  # the change is visible
    assert d.verdict in (VERDICT_UNEXPLAINED, VERDICT_AMBIGUOUS) and d.effect is None and d.effects == ()
    assert not any(c.accepted for c in d.comparisons)
    if d.best_partial is not None:  # reported as such, and the text says it is not the answer
        assert "not the answer" in d.text


@pytest.mark.parametrize("seed", [301, 302, 303])
def test_no_effect_names_none(model, seed):
    d = _diagnose(model, model, _declared(model), seed, seed == 303)
    assert d.verdict == VERDICT_NOISE and d.effects == () and d.comparisons == ()


def mirror_grid(nx=7, ny=5):
    """A grid of nodes joined by springs, clamped along x = 0 and mirror-symmetric about its middle
    row, with two mirror-image corner sets 'left' and 'right' (3 translations per node)."""
    from uqbrake.calibration.matrix_model import DofSets

    nodes = [(i, j) for j in range(ny) for i in range(nx)]
    idx = {p: k for k, p in enumerate(nodes)}
    n = 3 * len(nodes)
    rows, cols, vals = [], [], []
    for (i, j), a in idx.items():
        for di, dj in ((1, 0), (0, 1)):
            if (i + di, j + dj) in idx:
                b = idx[(i + di, j + dj)]
                for d, k in enumerate((60e6, 80e6, 0.4e6)):
                    ia, ib = 3 * a + d, 3 * b + d
                    rows += [ia, ib, ia, ib]
                    cols += [ia, ib, ib, ia]
                    vals += [k, k, -k, -k]
        if i == 0:
            for d in range(3):
                rows.append(3 * a + d)
                cols.append(3 * a + d)
                vals.append(5e7)
    K = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    M = sp.identity(n, format="csr") * 0.05
    xyz = np.repeat(np.array([(0.01 * i, 0.01 * j, 0.0) for i, j in nodes]), 3, axis=0)
    node_of = np.repeat(np.arange(len(nodes)), 3)
    sets = {"body": np.arange(n), "left": np.flatnonzero(node_of == idx[(nx - 1, 0)]),
            "right": np.flatnonzero(node_of == idx[(nx - 1, ny - 1)])}
    return K, M, DofSets(xyz, np.tile([1, 2, 3], len(nodes)), sets, components=("body",))


def test_mirror_image_candidates_are_ambiguous_by_frequencies_and_told_apart_by_shapes():
    from uqbrake.calibration.matrix_model import MatrixCalibrationModel, candidate_library, component_term
    from uqbrake.calibration.model import Parameter

    K, M, dofs = mirror_grid()
    declared = [(Parameter("stiffness", 1.0, 0.5, 2.0, "log", "-", "body stiffness scale"),
                 component_term("stiffness", "K", K, dofs.sets["body"]))]
    effects = [e for e in candidate_library(K, M, dofs, declared=["stiffness"]) if e[0].name.startswith("point_mass")]
    model = MatrixCalibrationModel(K, M, dofs, declared=declared, effects=effects, n_modes=10, observe_direction=3)
    assert {c.name for c in model.candidates} >= {"point_mass_left", "point_mass_right"}
    truth = {"stiffness": 1.1, "point_mass_right": 0.03}
    meas = synthesize(model, truth, noise_rel=NOISE, shape_noise=SHAPE_NOISE, seed=5)
    smap = shape_map(meas, model.observation_points, model.observation_directions, tol=1e-9)
    freq_only = diagnose(CalibrationProblem(model, meas, smap=smap), holdout=3)
    print("frequencies:", freq_only.text)
    assert freq_only.verdict == VERDICT_AMBIGUOUS and freq_only.effects == ()
    assert {c.effects for c in freq_only.alternatives} == {("point_mass_left",), ("point_mass_right",)}
    assert all(0.2 < c.probability < 0.8 for c in freq_only.alternatives)
    with_shapes = diagnose(CalibrationProblem(model, meas, smap=smap, mac_weight=1 / SHAPE_NOISE**2), holdout=3)
    print("with shapes:", with_shapes.text)
    assert with_shapes.verdict == VERDICT_EFFECT and with_shapes.effects == ("point_mass_right",)
    lo, hi = with_shapes.interval
    assert lo <= 0.03 <= hi


def test_parameters_the_data_cannot_fix_together_get_unbounded_intervals(model):
    """E, rho, the hat springs and the pad springs scale together without changing any frequency:
    a fit of all four must not report small intervals (a pseudo-inverse would drop that direction)."""
    truth = {**_declared(model), "hat_compliance": 0.6, "lining_pressure": 3.0}
    meas = synthesize(model, truth, noise_rel=NOISE, seed=58)
    res = fit(_problem(model, meas, False), ("E", "rho", "hat_compliance", "lining_pressure"), theta0=truth)
    assert res.p_value > 0.01
    assert res.condition > 1e6
    assert res.std["hat_compliance"] > 1.0 and res.std["lining_pressure"] > 1.0

"""Calibration of an assembled user model (K, M and DOF sets): exact sensitivities against finite
differences, a declared component scale recovered, an undeclared effect named by the diagnosis."""

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.modal_perturbation import frequency_sensitivities, normal_modes, point_mass, translation_mass
from uqbrake.calibration import CalibrationProblem, diagnose, shape_map, synthesize
from uqbrake.calibration.diagnosis import VERDICT_EFFECT
from uqbrake.calibration.matrix_model import (DofSets, MatrixCalibrationModel, MatrixTerm, candidate_library,
                                              component_term)
from uqbrake.calibration.model import Parameter, finite_difference_sensitivities


def plate_model(nx=8, ny=5):
    """A grid of nodes (3 translations each) joined by springs: a 'rotor' region and a 'pad' region,
    clamped along one edge. In-plane springs are 150-200 times stiffer than out-of-plane ones, so the
    lowest modes are out-of-plane (z), the direction a modal test measures; regions differ."""
    rng = np.random.default_rng(3)
    nodes = [(i, j) for j in range(ny) for i in range(nx)]
    idx = {p: k for k, p in enumerate(nodes)}
    n = 3 * len(nodes)
    rows, cols, vals = [], [], []

    def spring(a, b, d, k):
        ia, ib = 3 * a + d, 3 * b + d
        for r, c, v in ((ia, ia, k), (ib, ib, k), (ia, ib, -k), (ib, ia, -k)):
            rows.append(r)
            cols.append(c)
            vals.append(v)

    for (i, j), a in idx.items():
        for di, dj in ((1, 0), (0, 1), (1, 1)):
            if (i + di, j + dj) in idx:
                b = idx[(i + di, j + dj)]
                region = 1.0 if i < nx - 3 else 0.6
                for d in range(3):
                    spring(a, b, d, region * (60e6, 80e6, 0.4e6)[d] * (1 + 0.05 * rng.random()))
    for j in range(ny):  # clamped edge: springs to ground at i = 0
        for d in range(3):
            r = 3 * idx[(0, j)] + d
            rows.append(r)
            cols.append(r)
            vals.append(5e7)
    K = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
    mass = np.repeat(0.05 * (1 + 0.2 * rng.random(len(nodes))), 3)
    M = sp.diags(mass).tocsr()
    xyz = np.repeat(np.array([(0.01 * i, 0.01 * j, 0.0) for i, j in nodes]), 3, axis=0)
    direction = np.tile([1, 2, 3], len(nodes))
    node_of = np.repeat(np.arange(len(nodes)), 3)
    pad_nodes = [idx[p] for p in nodes if p[0] >= nx - 3]
    rotor = np.flatnonzero(~np.isin(node_of, pad_nodes))
    pad = np.flatnonzero(np.isin(node_of, pad_nodes))
    tip = np.flatnonzero(node_of == idx[(nx - 1, ny - 1)])
    dofs = DofSets(xyz, direction, {"rotor": rotor, "pad": pad, "tip": tip}, components=("rotor", "pad"))
    return K, M, dofs


@pytest.fixture(scope="module")
def model():
    K, M, dofs = plate_model()
    declared = [(Parameter("rotor_stiffness", 1.0, 0.5, 2.0, "log", "-", "rotor block scale"),
                 component_term("rotor_stiffness", "K", K, dofs.sets["rotor"]))]
    effects = candidate_library(K, M, dofs, declared=["rotor_stiffness"], links=[("rotor", "pad")])
    return MatrixCalibrationModel(K, M, dofs, declared=declared, effects=effects, n_modes=14)


def test_point_mass_and_translation_mass_are_what_they_say():
    K, M, dofs = plate_model(4, 3)
    x = dofs.translations("tip")[dofs.direction[dofs.translations("tip")] == 1]
    B = point_mass(dofs.n, dofs.translations("tip"))
    assert translation_mass(B, x) == pytest.approx(1.0, rel=1e-14)
    allx = np.flatnonzero(dofs.direction == 1)
    assert translation_mass(M, allx) == pytest.approx(M.diagonal()[allx].sum(), rel=1e-14)


def test_exact_sensitivities_equal_finite_differences(model):
    names = ["rotor_stiffness", "pad_mass", "point_mass_tip", "spring_tip", "link_rotor_pad"]
    probes = {c.name: c.probe for c in model.candidates}
    # magnitudes away from 0, so that the central differences' steps (1e-6 of the value) are sized
    theta = {"rotor_stiffness": 1.1, "pad_mass": 1.05, "point_mass_tip": probes["point_mass_tip"],
             "spring_tip": probes["spring_tip"], "link_rotor_pad": probes["link_rotor_pad"]}
    from uqbrake.calibration.model import full_theta

    th = full_theta(model, theta)
    exact = model.frequency_sensitivities(th, names)
    fd = finite_difference_sensitivities(model, th, names, rel_step=1e-6)
    scale = np.abs(exact).max(axis=0)
    assert np.all(np.abs(exact - fd) <= 1e-5 * scale + 1e-9), np.abs(exact - fd).max(axis=0) / scale


def test_sensitivity_of_a_single_spring_mass_is_analytic():
    k, m = 4.0e4, 0.7
    f, phi, w2 = normal_modes(sp.csr_matrix([[k]]), sp.csr_matrix([[m]]), 1)
    assert f[0] == pytest.approx(np.sqrt(k / m) / (2 * np.pi), rel=1e-14)
    d = frequency_sensitivities(phi, w2, [sp.csr_matrix([[1.0]]), None], [None, sp.csr_matrix([[1.0]])])
    # f = sqrt(k/m)/2pi: df/dk = f/(2k), df/dm = -f/(2m)
    assert d[0, 0] == pytest.approx(f[0] / (2 * k), rel=1e-12)
    assert d[0, 1] == pytest.approx(-f[0] / (2 * m), rel=1e-12)


def test_components_label_the_modes(model):
    pred = model()
    assert set(pred.components) == {"rotor", "pad"}
    assert pred.labels[0].split()[1] == "1" and pred.freq_hz.size == 14
    assert pred.shapes.shape == (model.observation_rows.size, 14)
    assert np.all(model.dofs.direction[model.observation_rows] == 3)


def test_declared_scale_recovered_and_undeclared_point_mass_named(model):
    m_tot = translation_mass(model.M, np.flatnonzero(model.dofs.direction == 1))
    truth = {"rotor_stiffness": 1.12, "point_mass_tip": 0.03 * m_tot}
    meas = synthesize(model, truth, noise_rel=5e-4, seed=11)
    smap = shape_map(meas, model.observation_points, model.observation_directions, tol=1e-9)
    d = diagnose(CalibrationProblem(model, meas, smap=smap), level=0.99, seed=0)
    print(d.text)
    assert d.verdict == VERDICT_EFFECT and d.effect == "point_mass_tip"
    assert d.ranking[0].name == "point_mass_tip"
    final = d.final
    lo, hi = d.interval_of("rotor_stiffness")
    assert lo <= 1.12 <= hi
    assert final.theta["rotor_stiffness"] == pytest.approx(1.12, rel=0.01)
    assert final.theta["point_mass_tip"] == pytest.approx(truth["point_mass_tip"], rel=0.1)
    assert np.mean(np.abs(final.error_pct)) < np.mean(np.abs(d.baseline.fit.error_pct))


def test_mismatched_sets_and_duplicate_names_are_refused():
    K, M, dofs = plate_model(4, 3)
    from uqbrake.errors import UqbrakeError

    small = sp.identity(5, format="csr")
    with pytest.raises(UqbrakeError, match=r"K is 5 x 5; the DOF sets describe 36 DOFs"):
        MatrixCalibrationModel(small, small, dofs)
    t = MatrixTerm("a", dK=K)
    with pytest.raises(UqbrakeError, match=r"repeated: \['a'\]"):
        MatrixCalibrationModel(K, M, dofs, declared=[(Parameter("a", 1.0, 0.5, 2.0), t)],
                               effects=candidate_library(K, M, dofs)[:0] + ((candidate_library(K, M, dofs)[0][0]
                                                                             .__class__("a", 0.0, 0.0, 1.0, 0.5), t),))
    with pytest.raises(ValueError, match="components must be disjoint"):
        DofSets(dofs.xyz, dofs.direction, {"a": [0, 1], "b": [1, 2]}, components=("a", "b"))


def _write_abaqus_model(folder, nx=8, ny=5):
    """The plate model as a user would have it: ABAQUS MATRIX INPUT files and an .inp of its nodes and
    sets (node labels k + 1)."""
    from oracle.formats.abaqus_inp import write_abaqus_inp
    from oracle.formats.abaqus_matrix import write_abaqus_matrix
    from oracle.formats.nodes import NodeTable

    K, M, dofs = plate_model(nx, ny)
    node_of = np.arange(dofs.n) // 3
    labels = np.column_stack([node_of + 1, dofs.direction])
    folder.mkdir(parents=True, exist_ok=True)
    write_abaqus_matrix(folder / "plate_STIF1.mtx", K, labels)
    write_abaqus_matrix(folder / "plate_MASS1.mtx", M, labels)
    ids = np.arange(dofs.n // 3) + 1
    xyz = dofs.xyz[::3]
    sets = {name: np.unique(node_of[rows]) + 1 for name, rows in dofs.sets.items()}
    write_abaqus_inp(folder / "plate.inp", NodeTable(ids, xyz, sets, {}), sets)
    return K, M, dofs


SPEC = """
[model]
kind = "matrices"
[model.options]
dir = "model"
M = ["plate_MASS1.mtx"]
K = [{ file = "plate_STIF1.mtx", name = "structure" }]
inp = "plate.inp"
components = ["rotor", "pad"]
declared = { rotor_stiffness = "K:rotor" }
links = [["rotor", "pad"]]
n_modes = 14
[calibration]
point_tol = 1e-6
level = 0.99
seed = 0
"""


def test_calibrate_an_abaqus_model_from_the_command_line(tmp_path, capsys):
    """From ABAQUS-format files alone: the declared rotor stiffness recovered, the undeclared point mass
    named, the measured modes given as UFF."""
    import json

    from uqbrake.calibration.measured import write_measured_uff
    from uqbrake.calibration.spec import build_model, load_calibration_spec
    from uqbrake.cli import main

    _write_abaqus_model(tmp_path / "model")
    (tmp_path / "cal.toml").write_text(SPEC)
    model = build_model(load_calibration_spec(tmp_path / "cal.toml"))
    assert model.dofs.n == 120 and {c.name for c in model.candidates} >= {"point_mass_tip", "link_rotor_pad"}
    m_tot = translation_mass(model.M, np.flatnonzero(model.dofs.direction == 1))
    truth = {"rotor_stiffness": 1.12, "point_mass_tip": 0.03 * m_tot}
    write_measured_uff(synthesize(model, truth, noise_rel=5e-4, seed=11), tmp_path / "measured.uff")
    rc = main(["calibrate", str(tmp_path / "cal.toml"), "--measured", str(tmp_path / "measured.uff"),
               "--no-store", "--json", "-"])
    out = capsys.readouterr().out
    assert rc == 0
    rep = json.loads(out)
    assert rep["verdict"] == "effect" and rep["effect"] == "point_mass_tip", rep["text"]
    lo, hi = rep["interval"]
    assert lo <= truth["point_mass_tip"] <= hi and rep["pairing"] == "mac"
    # modes whose shapes the two changes mix (MAC < 0.5 against the nominal model) stay unpaired, with why
    assert rep["n_paired"] >= 8 and all("MAC" in u["reason"] for u in rep["unpaired_measured"])
    before = np.mean([abs(m["before_pct"]) for m in rep["modes"]])
    final = np.mean([abs(m["final_pct"]) for m in rep["modes"]])
    assert final < 0.2 * before  # the error before and after: the loop closed
    # the same model built straight from the arrays gives the same frequencies
    K, M, _ = plate_model()
    assert abs(model.K - K).max() == 0 and abs(model.M - M).max() == 0


def test_matrices_model_options_are_checked(tmp_path):
    from uqbrake.calibration.matrix_spec import matrix_calibration_model
    from uqbrake.errors import UqbrakeError

    _write_abaqus_model(tmp_path / "model", 4, 3)
    base = dict(dir="model", M=["plate_MASS1.mtx"], K=["plate_STIF1.mtx"], inp="plate.inp")
    with pytest.raises(UqbrakeError, match=r"unknown keys \['colour'\]"):
        matrix_calibration_model(tmp_path, **base, colour="red")
    with pytest.raises(UqbrakeError, match=r"declared.s = 'K:nowhere'.*|no set 'nowhere'"):
        matrix_calibration_model(tmp_path, **base, declared={"s": "K:nowhere"})
    with pytest.raises(UqbrakeError, match=r"expected 'K:SET', 'M:SET'"):
        matrix_calibration_model(tmp_path, **base, declared={"s": "stiffness of the rotor"})
    with pytest.raises(UqbrakeError, match="needs its DOF map"):
        matrix_calibration_model(tmp_path, **{k: v for k, v in base.items() if k != "inp"})
    with pytest.raises(UqbrakeError, match="not found"):
        matrix_calibration_model(tmp_path, **{**base, "M": ["missing.mtx"]})


def test_sparse_normal_modes_above_fmin_are_the_analytic_chain_modes():
    """Above DENSE_LIMIT DOFs the sparse shift-invert path, asked for modes above a frequency that
    many lower modes lie under, gives the fixed-fixed chain's omega_k = 2 sqrt(k/m) sin(k pi / (2(n+1)))."""
    from oracle.modal_perturbation import DENSE_LIMIT

    n, k, m = DENSE_LIMIT + 300, 1.0e6, 0.01
    K = sp.diags([np.full(n - 1, -k), np.full(n, 2 * k), np.full(n - 1, -k)], [-1, 0, 1]).tocsr()
    M = sp.identity(n, format="csr") * m
    exact = 2 * np.sqrt(k / m) * np.sin(np.arange(1, n + 1) * np.pi / (2 * (n + 1))) / (2 * np.pi)
    fmin = 0.5 * (exact[39] + exact[40])  # 40 modes below it: more than the first request of 5 + 12
    f, phi, w2 = normal_modes(K, M, 5, fmin_hz=fmin)
    assert np.allclose(f, exact[40:45], rtol=1e-9)
    assert np.allclose(phi.T @ (M @ phi), np.eye(5), atol=1e-9)


def test_the_ritz_reduced_model_matches_the_full_one():
    """On a Ritz basis (nominal modes and each change's static correction) the frequencies of a
    changed model are the full model's to 1e-5 relative (upper bounds), with far fewer unknowns,
    and the reduced model's exact sensitivities equal its finite differences."""
    from uqbrake.calibration.model import full_theta

    K, M, dofs = plate_model(24, 14)  # 1008 DOFs
    declared = [(Parameter("rotor_stiffness", 1.0, 0.5, 2.0), component_term("rotor_stiffness", "K", K,
                                                                              dofs.sets["rotor"]))]
    effects = candidate_library(K, M, dofs, declared=["rotor_stiffness"])
    full = MatrixCalibrationModel(K, M, dofs, declared=declared, effects=effects, n_modes=8)
    red = MatrixCalibrationModel(K, M, dofs, declared=declared, effects=effects, n_modes=8, reduce=True)
    assert red.basis_size < dofs.n / 3
    probes = {c.name: c.probe for c in red.candidates}
    theta = {"rotor_stiffness": 1.08, "point_mass_tip": probes["point_mass_tip"], "pad_stiffness": 1.2}
    f_full, f_red = full(theta).freq_hz, red(theta).freq_hz
    assert np.all(f_red >= f_full * (1 - 1e-12)) and np.allclose(f_red, f_full, rtol=1e-5)
    th = full_theta(red, theta)
    names = ["rotor_stiffness", "pad_stiffness", "point_mass_tip"]
    exact = red.frequency_sensitivities(th, names)
    fd = finite_difference_sensitivities(red, th, names, rel_step=1e-6)
    assert np.allclose(exact, fd, rtol=1e-5, atol=1e-6 * np.abs(exact).max())

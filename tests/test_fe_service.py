"""FE brake oracle: model_info / model_cea / export and the ``uqbrake model`` verb (coarse mesh)."""

import json

import meshio
import numpy as np
import pytest
import scipy.io

from oracle.fe.model import ENERGY_GROUPS
from oracle.fe.realisation import evaluate
from oracle.fe.service import export_modes_vtu, load_model, model_cea, split_overrides
from oracle.fe.spec import load_spec
from uqbrake.cli import main

COARSE = {"mesh.level": "coarse"}


def test_overrides_split_into_spec_fields_and_parameters():
    spec, params = split_overrides(load_spec(), {"mesh.level": "coarse", "E_z": "3.5 GPa", "mu_c": "0.41",
                                                 "rotor.outer_radius": "165 mm"})
    assert spec.level == "coarse" and spec["rotor.outer_radius"] == pytest.approx(0.165)
    assert params == {"E_z": pytest.approx(3.5e9), "mu_c": pytest.approx(0.41)}
    with pytest.raises(ValueError, match="unknown override"):
        split_overrides(load_spec(), {"nope": 1})


def test_model_info_cli_json(capsys):
    assert main(["model", "info", "DEFAULT", "--set", "mesh.level=coarse", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    m = load_model(load_spec(level="coarse"))
    assert info["n_dof"] == m.n_dof and info["contact_pairs"] == m.pairs.n
    assert info["masses_kg"]["rotor"] == pytest.approx(m.masses["rotor"])
    assert main(["model", "info", "DEFAULT", "--set", "bogus=1"]) == 2


def test_export_writes_readable_matrices_tables_and_mesh(tmp_path, capsys):
    assert main(["model", "export", "DEFAULT", "--out", str(tmp_path), "--set", "mesh.level=coarse",
                 "--set", "mu_c=0.4"]) == 0
    m = load_model(load_spec(level="coarse"))
    M = scipy.io.mmread(str(tmp_path / "M.mtx")).tocsr()
    assert abs(M - m.M).max() == 0.0
    K = scipy.io.mmread(str(tmp_path / "K.mtx")).tocsr()
    assert abs(K - K.T).max() <= 1e-14 * abs(K).max()
    Kf = scipy.io.mmread(str(tmp_path / "Kf.mtx")).tocsr()
    assert Kf.nnz > 0 and Kf.shape == K.shape
    mesh = meshio.read(str(tmp_path / "mesh.vtu"))
    g = m.geometry
    assert len(mesh.cells[0].data) == g.rotor.n_elements + g.inner_pad.n_elements + g.outer_pad.n_elements
    assert set(np.unique(mesh.cell_data["component"][0])) == {0, 1, 2}
    dofs = (tmp_path / "dofs.csv").read_text().splitlines()
    assert len(dofs) == m.n_dof + 1
    rows = [r.split(",") for r in dofs[1:]]
    rot = [r for r in rows if r[3].endswith("_rotation")]
    # the two lumped rigid bodies: three rotations each, labelled as such; every other DOF a translation
    assert sorted((r[3], r[2]) for r in rot) == sorted((c, a) for c in ("calliper_rotation", "bracket_rotation")
                                                       for a in ("rx", "ry", "rz"))
    assert {r[2] for r in rows if not r[3].endswith("_rotation")} == {"x", "y", "z"}


def test_model_cea_lists_modes_with_energy_fractions():
    out = model_cea(None, {**COARSE, "mu_c": 0.0}, fmin=1000.0, fmax=3000.0)
    assert out["n_dof"] == load_model(load_spec(level="coarse")).n_dof
    assert out["n_unstable"] == 0 and len(out["eigenvalues"]) > 5
    for e in out["eigenvalues"]:
        assert set(e["energy_fractions"]) == set(ENERGY_GROUPS)
        assert sum(e["energy_fractions"].values()) == pytest.approx(1.0, abs=1e-9)
        assert e["dominant"] == max(e["energy_fractions"], key=e["energy_fractions"].get)
    assert out["contact"]["equilibrium_error"] < 1e-6
    json.dumps(out)  # JSON-ready


def test_mode_vtu_holds_real_and_imaginary_parts(tmp_path):
    m = load_model(load_spec(level="coarse"))
    res, ex = evaluate(m, {"mu_c": 0.4}, fmin=1000.0, fmax=3000.0, full_shapes=True)
    X = ex["mode_shapes_full"][:, :2]
    path = export_modes_vtu(m, X, tmp_path / "modes.vtu")
    back = meshio.read(path)
    free_solid = m.free[m.free < 3 * back.points.shape[0]]
    re = back.point_data["mode_0_real"].reshape(-1)[free_solid]
    np.testing.assert_allclose(re, X[: free_solid.size, 0].real, atol=1e-12)
    assert np.abs(back.point_data["mode_1_imag"]).max() > 0


def test_rotor_mode_labels_and_picture(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from oracle.fe.modes import plot_rotor_mode, rotor_mode_labels

    m = load_model(load_spec(level="coarse"))
    res, ex = evaluate(m, {"mu_c": 0.0}, fmin=1000.0, fmax=3000.0, full_shapes=True)
    labels = rotor_mode_labels(m, ex["mode_shapes_full"])
    # a synthetic (3, 0) shape: w = cos(3 theta) on the whole rotor is labelled (3, 0)
    pol = m.geometry.rotor.polar
    x = np.zeros(m.n_dof, complex)
    idx = m.free_index(3 * np.arange(m.geometry.rotor.n_nodes) + 2)
    ok = idx >= 0
    x[idx[ok]] = np.cos(3 * pol[ok, 1])
    assert rotor_mode_labels(m, x[:, None]) == [(3, 0)]
    assert len(labels) == res.n_modes
    ax = plot_rotor_mode(m, ex["mode_shapes_full"][:, 0], title="mode 0")
    ax.figure.savefig(tmp_path / "m.png")
    assert (tmp_path / "m.png").stat().st_size > 1000

"""The FE calliper and bracket in the assembled brake (``calliper.model = "fe"``): the spec's choices
and presets, the parts' masses and DOFs, the joints' total stiffnesses against the spec, six
rigid-body modes of the free-free assembly, the grounded model with the contact preload, design
scales and calibration candidates of the new parts, ``uqbrake model info``."""

import json

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fe_helpers import tied_contact
from oracle.fe.housing import BRACKET_TAGS, CALLIPER_TAGS, HOUSING_MATERIALS, bracket_tag, calliper_tag, cell_volumes
from oracle.fe.model import COMPONENTS, build_model
from oracle.fe.spec import load_spec


def _fe_spec(**choices):
    return load_spec(level="coarse").replace(choices={"calliper.model": "fe", **choices})


@pytest.fixture(scope="module")
def fe():
    return build_model(_fe_spec())


def _dofs_of(model, component: str, direction=None) -> np.ndarray:
    comp = model.node_component[model.free // 3]
    sel = comp == COMPONENTS.index(component)
    if direction is not None:
        sel &= model.free % 3 == direction
    return np.nonzero(sel)[0]


def test_spec_default_is_rigid_and_presets_fill_the_materials():
    s = load_spec(level="coarse")
    assert s.choice("calliper.model") == "rigid"
    assert s["housing.calliper_material.E"] == HOUSING_MATERIALS["cast_iron"].E
    al = s.replace(choices={"calliper.material": "aluminium"})
    assert al["housing.calliper_material.density"] == HOUSING_MATERIALS["aluminium"].density
    assert al["housing.bracket_material.density"] == HOUSING_MATERIALS["cast_iron"].density
    # a value given with the preset change is kept, the others refilled
    mixed = s.replace(choices={"bracket.material": "aluminium"}, values={"housing.bracket_material.E": 80e9})
    assert mixed["housing.bracket_material.E"] == 80e9
    assert mixed["housing.bracket_material.nu"] == HOUSING_MATERIALS["aluminium"].nu
    # the choice and the dimensions fix the mesh: part of the topology key; the material is not
    keys = {s.topology_key(), _fe_spec().topology_key(),
            _fe_spec().replace(values={"housing.side_arc": 0.03}).topology_key()}
    assert len(keys) == 3
    assert al.topology_key() == s.topology_key()
    assert s.replace(values={"housing.side_arc": 0.03}).topology_key() == s.topology_key()  # rigid: no housing mesh
    with pytest.raises(ValueError, match=r"calliper.model must be one of \('rigid', 'fe'\), got 'flexible'"):
        s.replace(choices={"calliper.model": "flexible"})


def test_parts_masses_are_density_times_exact_volume_and_dofs_are_listed(fe):
    g = fe.housing.grid
    for part, tag_of, tags in (("calliper", calliper_tag, CALLIPER_TAGS), ("bracket", bracket_tag, BRACKET_TAGS)):
        exact = sum(cell_volumes(g, tag_of).values())
        assert set(cell_volumes(g, tag_of)) == set(tags.values())
        assert fe.volumes[part] == pytest.approx(exact, rel=1e-4)
        assert fe.masses[part] == pytest.approx(fe.densities[part] * fe.volumes[part], rel=1e-10)
        assert _dofs_of(fe, part).size == 3 * getattr(fe.housing, part).n_nodes
    assert fe.lumped == {} and fe.rotation_dofs.size == 0
    # observation: the FE parts are observed at spread nodes, all three directions each
    obs_comp = fe.node_component[fe.free[fe.observation_dofs] // 3]
    for c in ("calliper", "bracket"):
        assert np.count_nonzero(obs_comp == COMPONENTS.index(c)) == 3 * 24


def test_joint_totals_equal_the_spec_stiffnesses(fe):
    """A unit translation of one part against the rest strains exactly one joint family: its
    energy ``u^T K u`` is the spec's total stiffness (the face weights sum to one)."""
    s = fe.spec

    def energy(K, component, direction):
        u = np.zeros(fe.n_dof)
        u[_dofs_of(fe, component, direction)] = 1.0
        return float(u @ (K @ u))

    K_pf, K_pin, K_mount = fe.springs["piston_finger"], fe.springs["pins"], fe.springs["mount"]
    assert energy(K_pf, "inner_pad", 2) == pytest.approx(s["calliper.piston_stiffness"], rel=1e-12)
    assert energy(K_pf, "outer_pad", 2) == pytest.approx(s["calliper.finger_stiffness"], rel=1e-12)
    assert energy(K_pin, "calliper", 2) == pytest.approx(s["calliper.pin_axial_stiffness"], rel=1e-12)
    for d in range(3):
        assert energy(K_mount, "bracket", d) == pytest.approx(s["bracket.mount_stiffness"], rel=1e-12)
    # axial clips: four ears, each axial stiffness once
    assert energy(fe.springs["abutment"], "bracket", 2) == pytest.approx(4 * s["abutment.axial_stiffness"],
                                                                         rel=1e-12)
    # the static model keeps the in-plane clips and the mount only
    K_stat_springs = fe.K_static_fixed - (fe.K_fixed - sum(fe.springs.values(), sp.csr_matrix(fe.K_fixed.shape)))
    assert energy(K_stat_springs, "bracket", 2) == pytest.approx(s["bracket.mount_stiffness"], rel=1e-12)


def test_free_free_assembly_has_six_rigid_body_modes_and_its_total_mass():
    """Rotor, pads, FE calliper and FE bracket, nothing grounded, contact tied: exactly six modes below
    1 Hz (measured below 1e-3 Hz), the seventh elastic (measured 219 Hz; asserted > 100 Hz); a rigid
    translation carries the sum of density times volume of every part; no joint strains under a
    rigid motion."""
    m = build_model(_fe_spec(**{"rotor.mounting": "free", "bracket.mounting": "free"}))
    s = m.spec
    K = (m.K_fixed + m.lining_stiffness(s["pads.lining.E_x"], s["pads.lining.E_z"], s["pads.lining.G_xz"])
         + tied_contact(m)).tocsr()
    w2 = spla.eigsh(K, 8, m.M, sigma=-((2 * np.pi * 5.0) ** 2), return_eigenvectors=False)
    f = np.sort(np.sqrt(np.abs(w2)) / (2 * np.pi))
    assert np.count_nonzero(f < 1.0) == 6 and f[6] > 100.0, f
    R = m.rigid_body_motions()
    total = sum(m.densities[c] * m.volumes[c] for c in m.volumes)
    assert R[:, 0] @ (m.M @ R[:, 0]) == pytest.approx(total, rel=1e-12)
    for name, Ks in m.springs.items():
        assert np.abs(Ks @ R).max() <= 1e-12 * max(abs(Ks).max(), 1.0) * np.abs(R).max(), name


def test_grounded_fe_model_preloads_and_its_housing_takes_part(fe):
    """The default mounting with the contact preload: the pressure's total force reaches the rotor
    (equilibrium), no zero-energy motion is left, and modes of the calliper and of the bracket
    appear among the lowest ten (measured on this coarse mesh: the lowest at 145 Hz, a calliper
    mode on its pins; the first bracket mode at 235 Hz; the rigid bodies' lowest is at 367 Hz)."""
    from oracle.fe.model import ENERGY_GROUPS
    from oracle.fe.realisation import energy_fractions, realisation_matrices

    mats = realisation_matrices(fe, {})
    st = mats["contact"]
    assert st.total_force == pytest.approx(fe.spec["operating.pressure"] * fe.loaded_area.sum(), rel=1e-6)
    assert st.equilibrium_error.max() < 1e-6
    w2, V = spla.eigsh(mats["K"].tocsc(), 10, fe.M.tocsc(), sigma=-((2 * np.pi * 5.0) ** 2))
    f = np.sort(np.sqrt(np.abs(w2)) / (2 * np.pi))
    assert f[0] > 100.0, f
    dom = np.argmax(energy_fractions(fe, V), axis=1)
    assert {ENERGY_GROUPS.index("calliper"), ENERGY_GROUPS.index("bracket")} <= set(dom.tolist())


def test_design_parts_of_the_fe_model_add_up_to_its_matrices(fe):
    from oracle.fe.design import design_matrices

    parts = design_matrices(fe)
    K = sum((k for _, k in parts.values() if k is not None), fe.springs["hub"])
    M = sum(m for m, _ in parts.values() if m is not None)
    assert abs(K - fe.K_fixed).max() <= 1e-12 * abs(fe.K_fixed).max()
    assert abs(M - fe.M).max() <= 1e-12 * abs(fe.M).max()
    # the new parts are the FE bodies' own: nonzero only on their DOFs
    for name, comp in (("calliper_stiffness", "calliper"), ("bracket_stiffness", "bracket")):
        Kp = parts[name][1].tocoo()
        assert Kp.nnz > 0 and set(np.unique(fe.node_component[fe.free[Kp.row] // 3])) == {COMPONENTS.index(comp)}


def test_calibration_candidates_of_the_fe_parts_have_exact_derivatives(fe):
    """The FE model's calibration library holds the four new candidates; d f / d s of the calliper's
    modulus factor equals a central difference of the sparse eigensolve (the other three share its
    code path: one matrix part each)."""
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    cm = FEBrakeCalibrationModel(brake_model=fe, n_modes=8)
    names = [c.name for c in cm.candidates]
    assert {"calliper_modulus", "bracket_modulus", "pin_stiffness", "knuckle_stiffness"} <= set(names)
    names = ["calliper_modulus"]
    dfd = cm.frequency_sensitivities({}, names)
    h = 1e-4
    for j, name in enumerate(names):
        fd = (cm({name: 1.0 + h}).freq_hz - cm({name: 1.0 - h}).freq_hz) / (2 * h)
        np.testing.assert_allclose(dfd[:, j], fd, rtol=1e-4, atol=1e-6 * np.abs(fd).max())
        assert np.abs(fd).max() > 0.0, name


def test_model_info_lists_the_fe_parts(capsys):
    from uqbrake.cli import main

    assert main(["model", "info", "DEFAULT", "--set", "mesh.level=coarse", "--set", "calliper.model=fe",
                 "--json", "-"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["calliper_model"] == "fe"
    assert info["dofs"]["calliper"] > 1000 and info["dofs"]["bracket"] > 1000
    assert info["masses_kg"]["calliper"] > 1.0 and info["elements"]["bracket"] > 0
    assert main(["model", "info", "DEFAULT", "--set", "mesh.level=coarse", "--json", "-"]) == 0
    rigid = json.loads(capsys.readouterr().out)
    assert rigid["dofs"]["calliper"] == 6 and "calliper" not in rigid["elements"]


def test_shipped_fe_variant_is_current_and_differs_from_the_default_in_the_choice_only():
    from oracle.fe.spec import default_spec_path
    from oracle.fe.variants import FE_HOUSING_SPEC_PATH, fe_housing_spec_text

    assert FE_HOUSING_SPEC_PATH.read_text() == fe_housing_spec_text(default_spec_path().read_text()), \
        "oracle/fe/default_brake_fe_housing.toml is stale: run `python -m oracle.fe.variants`"
    default, variant = load_spec(), load_spec(FE_HOUSING_SPEC_PATH)
    assert variant.choice("calliper.model") == "fe"
    assert variant.values == default.values and variant.tables == default.tables
    assert {k: v for k, v in variant.choices.items() if k != "calliper.model"} == \
        {k: v for k, v in default.choices.items() if k != "calliper.model"}


def test_exported_cells_include_the_fe_parts(fe, tmp_path):
    import meshio

    from oracle.fe.export_formats import hexahedron_corners
    from oracle.fe.service import export_modes_vtu

    cells, comp, _ = hexahedron_corners(fe)
    for c, mesh in ((3, fe.housing.calliper), (4, fe.housing.bracket)):
        assert np.count_nonzero(comp == c) == mesh.n_elements
        assert np.all(fe.node_component[cells[comp == c]] == c)
    X = fe.rigid_body_motions()[:, :1].astype(complex)
    out = meshio.read(export_modes_vtu(fe, X, tmp_path / "m.vtu"))
    assert out.points.shape[0] == fe.n_nodes and len(out.cells_dict["hexahedron"]) == cells.shape[0]
    np.testing.assert_allclose(out.point_data["mode_0_real"].ravel()[fe.free], X[:, 0].real)


def test_calibration_spec_reads_a_relative_brake_spec_from_its_folder(tmp_path, monkeypatch):
    """``[model.options] spec`` of an ``fe_brake`` calibration is relative to the calibration spec."""
    import uqbrake.calibration.fe_adapter as fe_adapter
    from uqbrake.calibration.spec import build_model as build_calibration_model, load_calibration_spec

    seen = {}
    monkeypatch.setattr(fe_adapter, "FEBrakeCalibrationModel", lambda **kw: seen.update(kw) or "model")
    (tmp_path / "cal").mkdir()
    cfg = tmp_path / "cal" / "c.toml"
    cfg.write_text('[model]\nkind = "fe_brake"\n[model.options]\nspec = "../brake.toml"\nlevel = "coarse"\n'
                   '[calibration]\ndeclared = ["E_z"]\n')
    assert build_calibration_model(load_calibration_spec(cfg)) == "model"
    assert seen == {"spec": str(tmp_path / "cal" / "../brake.toml"), "level": "coarse"}

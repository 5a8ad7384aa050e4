"""DOF maps: validation, CSV files, the FE brake's map, labels and MAC rows of matrices studies, VTU shapes."""

import numpy as np
import pytest

from oracle.dofmap import BRAKE_COMPONENTS, DofMap, DofMapError, from_brake_model, from_node_table
from uqbrake.inputs.csvfile import CSVInputError
from uqbrake.inputs.dof_map_csv import read_dof_map_csv, write_dof_map_csv


def small_map():
    return DofMap([1, 1, 2, 2, 3], [1, 3, 1, 6, 2], [1, 2, 3], [[0, 0, 0], [1, 0, 0], [0, 1, 0.5]],
                  {"a": [1, 2], "b": [2, 3]})


def test_validation_names_the_offenders():
    xyz = [[0, 0, 0], [1, 0, 0]]
    with pytest.raises(DofMapError, match=r"each \(node, dof\) may appear once; repeated: \(1, 2\)"):
        DofMap([1, 1, 2], [2, 2, 1], [1, 2], xyz)
    with pytest.raises(DofMapError, match=r"dof must lie in 1\.\.6 .*rows 1 have 7"):
        DofMap([1, 1], [1, 7], [1, 2], xyz)
    with pytest.raises(DofMapError, match="nodes without: 5, 9"):
        DofMap([1, 5, 9], [1, 1, 1], [1, 2], xyz)
    with pytest.raises(DofMapError, match="set 'pad' holds nodes without coordinates: 4"):
        DofMap([1], [1], [1, 2], xyz, {"pad": [1, 4]})


def test_rows_components_first_match_and_translations():
    dm = small_map()
    np.testing.assert_array_equal(dm.rows_of("b"), [2, 3, 4])
    np.testing.assert_array_equal(dm.rows_of(["a"], dofs=[1]), [0, 2])
    # node 2 is in both sets: the first listed wins
    assert list(dm.component_names(["a", "b"])) == ["a", "a", "a", "a", "b"]
    assert list(dm.component_names(["b"])) == ["other", "other", "b", "b", "b"]
    np.testing.assert_array_equal(dm.component_codes(["b", "a"]), [1, 1, 0, 0, 0])
    np.testing.assert_array_equal(dm.translations(), [[0, -1, 1], [2, -1, -1], [-1, 4, -1]])
    np.testing.assert_array_equal(dm.rotations()[:, 2], [-1, 3, -1])
    with pytest.raises(DofMapError, match=r"unknown node sets \['c'\]; the map has \['a', 'b'\]"):
        dm.rows_of("c")


def test_csv_round_trip_and_errors(tmp_path):
    dm = small_map()
    path = write_dof_map_csv(tmp_path / "m.csv", dm)
    back = read_dof_map_csv(path)
    np.testing.assert_array_equal(back.node, dm.node)
    np.testing.assert_array_equal(back.dof, dm.dof)
    np.testing.assert_array_equal(back.dof_xyz(), dm.dof_xyz())
    assert {k: list(v) for k, v in back.sets.items()} == {"a": [1, 2], "b": [2, 3]}
    (tmp_path / "bad.csv").write_text("node,dof,x,y,z,component\n1,1,0,0,0,a\n# comment\n1,7,0,0,0,a\n")
    with pytest.raises(CSVInputError, match=r"bad.csv: line 4, column 'dof': '7' is not a DOF number 1\.\.6"):
        read_dof_map_csv(tmp_path / "bad.csv")
    (tmp_path / "dup.csv").write_text("node,dof,x,y,z,component\n1,1,0,0,0,a\n1,1,0,0,0,a\n")
    with pytest.raises(CSVInputError, match="line 3: node 1 dof 1 repeats line 2"):
        read_dof_map_csv(tmp_path / "dup.csv")
    (tmp_path / "pos.csv").write_text("node,dof,x,y,z\n1,1,0,0,0\n1,2,0,0,1\n")
    with pytest.raises(CSVInputError, match="line 3, columns 'x,y,z': node 1 at"):
        read_dof_map_csv(tmp_path / "pos.csv")


def test_from_node_table_is_duck_typed():
    class Table:
        ids = np.array([10, 20])
        xyz = np.array([[0.0, 0, 0], [0, 0, 1]])
        node_sets = {"PAD": np.array([20])}

    dm = from_node_table(np.array([[10, 1], [20, 3], [20, 5]]), Table())
    assert dm.n_dof == 3 and list(dm.rows_of("PAD")) == [1, 2]
    with pytest.raises(DofMapError, match=r"shape \(n_dof, 2\)"):
        from_node_table(np.zeros((3, 3), int), Table())


def ring_map(axis=0):
    """Two rings (radii 0.1, 0.15) of 24 nodes about coordinate axis ``axis``, face at s = 0 and a
    second face at s = 0.01; each node with ux, uy, uz."""
    th = np.repeat(np.arange(24) * 2 * np.pi / 24, 1)
    pts = []
    for s in (0.0, 0.01):
        for r in (0.1, 0.15):
            for t in th:
                p = np.zeros(3)
                u, v = [(1, 2), (2, 0), (0, 1)][axis]
                p[u], p[v], p[axis] = r * np.cos(t), r * np.sin(t), s
                pts.append(p)
    pts = np.array(pts) + [1.0, 2.0, 3.0]
    ids = np.arange(len(pts)) + 1
    node = np.repeat(ids, 3)
    dof = np.tile([1, 2, 3], len(pts))
    return DofMap(node, dof, ids, pts, {"disc": ids})


def test_rotor_mn_on_a_ring_about_x():
    from uqbrake.analysis.dof_labels import map_rotor_surface
    from uqbrake.modes.labels import nodal_counts
    from uqbrake.oracles.dof_map_spec import RotorAxis

    dm = ring_map(axis=0)
    surf = map_rotor_surface(dm, RotorAxis("disc", (1.0, 0.0, 0.0), (1.0, 2.0, 3.0)))
    assert surf.obs_index.size == 48 and set(dm.dof[surf.obs_index]) == {1}  # axial ux on the face s = 0
    x = np.zeros((dm.n_dof, 2), complex)
    x[surf.obs_index, 0] = np.cos(3 * surf.theta)
    x[surf.obs_index, 1] = np.cos(2 * surf.theta) * np.where(surf.radius > 0.12, 1.0, -1.0)
    m, n = nodal_counts(x[surf.obs_index], surf)
    assert list(m) == [3, 2] and list(n) == [0, 1]


@pytest.fixture(scope="module")
def coarse_brake():
    from oracle.fe.model import build_model
    from oracle.fe.spec import load_spec

    return build_model(load_spec(level="coarse"))  # about 5 s


def test_from_brake_model_reproduces_the_energy_groups(coarse_brake):
    from oracle.fe.model import ENERGY_GROUPS
    from uqbrake.analysis.dof_labels import component_tags
    from uqbrake.modes.labels import ENERGY_GROUP_CODES
    from uqbrake.oracles.dof_map_spec import DofMapSettings, RotorAxis

    m = coarse_brake
    dm = from_brake_model(m)
    assert dm.n_dof == m.n_dof
    np.testing.assert_array_equal(dm.node, np.asarray(m.free) // 3 + 1)
    settings = DofMapSettings("", BRAKE_COMPONENTS, RotorAxis("rotor", (0.0, 0.0, 1.0)))
    tags, codes = component_tags(dm, settings)
    expect = np.array([ENERGY_GROUP_CODES[ENERGY_GROUPS[g]] for g in m.dof_group], dtype=object)
    np.testing.assert_array_equal(tags, expect)
    assert set(codes) >= set(ENERGY_GROUP_CODES.values())


def test_brake_labels_through_its_dof_map_equal_the_built_in_ones(coarse_brake):
    """The acceptance test: the FE brake re-described by its DOF map and mass matrix gets the same
    family components, energy shares and (m, n) as the built-in path (records' energy groups and
    the FE model's rotor face)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from oracle.cea.result import CEAResult
    from oracle.fe.model import ENERGY_GROUPS
    from oracle.fe.realisation import energy_fractions
    from uqbrake.analysis.dof_labels import component_tags, map_rotor_surface, observed_map
    from uqbrake.analysis.occurrence import family_labels, fe_rotor_surface
    from uqbrake.modes.tracking import track_modes
    from uqbrake.oracles.dof_map_spec import DofMapSettings, RotorAxis

    m = coarse_brake
    K = sp.csr_matrix(m.K_fixed + sum(m.K_lining))  # frictionless, linings bonded: real modes suffice here
    w2, X = spla.eigsh(K, k=8, M=m.M, sigma=(2 * np.pi * 1000) ** 2)
    X = X.astype(complex)
    ef = energy_fractions(m, X)
    lam = 1j * np.sqrt(np.abs(w2)) - 1e-3
    res = CEAResult(lam, X, np.zeros(lam.size), "dense",
                    diagnostics={"energy_groups": list(ENERGY_GROUPS), "energy_fractions": ef.tolist()})
    reals = {"s:0": res, "s:1": res}
    tr = track_modes(reals, reference="s:0")
    built_in = family_labels(tr, reals)
    dm = from_brake_model(m)
    settings = DofMapSettings("", BRAKE_COMPONENTS, RotorAxis("rotor", (0.0, 0.0, 1.0)))
    tags, codes = component_tags(dm, settings)
    mapped = family_labels(tr, reals, components=tags, codes=codes, mass=m.M)
    assert sorted(built_in) == sorted(mapped) and len(mapped) == 8
    for f in built_in:
        assert mapped[f].component == built_in[f].component
        assert mapped[f].fraction == pytest.approx(built_in[f].fraction, rel=1e-10, abs=1e-12)
    assert {lb.component for lb in mapped.values()} - {"R", "IN", "TH", "IP", "OP", "C", "B"} == set()
    # rotor surface at the FE model's observation DOFs: the same rows, angles and radii
    obs = np.asarray(m.observation_dofs)
    fe = fe_rotor_surface(m)
    mp = map_rotor_surface(observed_map(dm, obs), settings.rotor)
    np.testing.assert_array_equal(mp.obs_index, fe.obs_index)
    np.testing.assert_allclose(mp.theta, fe.theta, atol=1e-12)
    np.testing.assert_allclose(mp.radius, fe.radius, atol=1e-15)


CHAIN = """
[study]
name = "chain"
seed = 0
n = 3
[design]
method = "mc"
[oracle]
name = "matrices"
dir = "."
method = "dense"
M = [{ file = "M.mtx" }]
K = [{ file = "K.mtx", scale = "W" }]
EXTRA
[parameters.W]
dist = "uniform"
low = 1.0
high = 1.1
[output]
mode_shapes = true
"""


def chain_files(tmp_path):
    """Four DOFs, uncoupled: nodes 1 (ux, uy) in 'body', 2 (ux, uy) in 'pad'; every mode lies in one
    component, so its share there is 1."""
    from oracle.matrix_io import write_matrix

    write_matrix(tmp_path / "M.mtx", np.diag([1.0, 2.0, 1.0, 3.0]))
    write_matrix(tmp_path / "K.mtx", np.diag([1.0e6, 4.0e6, 9.0e6, 2.5e7]))
    write_dof_map_csv(tmp_path / "dofmap.csv", DofMap([1, 1, 2, 2], [1, 2, 1, 2], [1, 2],
                                                        [[0, 0, 0], [1, 0, 0]], {"body": [1], "pad": [2]}))


def run_chain(tmp_path, extra):
    from uqbrake.run.runner import run_study
    from uqbrake.study.spec import load_spec

    (tmp_path / "s.toml").write_text(CHAIN.replace("EXTRA", extra))
    spec = load_spec(tmp_path / "s.toml")
    run_study(spec, tmp_path / "store", progress=False)
    return spec, tmp_path / "store"


def test_matrices_store_keeps_the_map_and_labels_families(tmp_path):
    from uqbrake.analysis.dof_labels import store_dof_map
    from uqbrake.analysis.occurrence import read_study, store_mac_rows, track_studies
    from uqbrake.analysis.study import study_family_labels

    chain_files(tmp_path)
    spec, root = run_chain(tmp_path, 'dof_map = "dofmap.csv"\ncomponents = ["pad", "body"]\nmac_dofs = ["pad"]')
    assert spec.oracle.options["dof_map"]["components"] == ["pad", "body"]
    dm = store_dof_map(root)
    assert dm is not None and dm.n_dof == 4 and list(dm.rows_of("pad")) == [2, 3]
    st = read_study(root)
    tr = track_studies([st])
    labels, surface, notes = study_family_labels(tr, [st], spec, rotor_mn=False)
    assert surface is None and notes == ()
    comps = sorted((lb.component, round(lb.fraction, 12)) for lb in labels.values())
    assert comps == [("body", 1.0), ("body", 1.0), ("pad", 1.0), ("pad", 1.0)]
    # MAC rows: the spec's default and a named set
    assert store_mac_rows(root, "auto") == (2, 3)
    assert store_mac_rows(root, "body") == (0, 1)
    assert store_mac_rows(root, "all") is None
    from uqbrake.errors import UqbrakeError

    with pytest.raises(UqbrakeError, match=r"unknown node sets \['rotor'\]"):
        store_mac_rows(root, "rotor")


def test_matrices_store_without_a_map_says_so_once(tmp_path):
    from uqbrake.analysis.dof_labels import NO_MAP_NOTE, store_dof_map
    from uqbrake.analysis.occurrence import read_study, store_mac_rows, track_studies
    from uqbrake.analysis.study import study_family_labels
    from uqbrake.errors import UqbrakeError

    chain_files(tmp_path)
    spec, root = run_chain(tmp_path, "")
    assert store_dof_map(root) is None
    st = read_study(root)
    tr = track_studies([st])
    labels, surface, notes = study_family_labels(tr, [st], spec)
    assert notes == (NO_MAP_NOTE,) and surface is None
    assert all(lb.component == "" and lb.mn is None for lb in labels.values())
    with pytest.raises(UqbrakeError, match="--mac-dofs pad: .* keeps no DOF map"):
        store_mac_rows(root, "pad")


def test_spec_refuses_a_map_of_another_size_and_unknown_sets(tmp_path):
    from uqbrake.errors import SpecError
    from uqbrake.study.spec import parse_spec

    chain_files(tmp_path)
    write_dof_map_csv(tmp_path / "three.csv", DofMap([1, 1, 2], [1, 2, 1], [1, 2], [[0, 0, 0], [1, 0, 0]]))
    size = r"one line per matrix row \(4, the matrices being 4 x 4\); it has 3"
    for extra, needle in (('dof_map = "three.csv"', size),
                          ('dof_map = "dofmap.csv"\ncomponents = ["disc"]', r"unknown \['disc'\]"),
                          ('components = ["pad"]', "need one"),
                          ('dof_map = "dofmap.csv"\nrotor = { set = "pad", axis = [0, 1, 1] }', "coordinate axis"),
                          ('dof_map = "dofmap.csv"\nrotor = { set = "pad", axis = [0, 0, 1] }', "it has 0")):
        with pytest.raises(SpecError, match=needle):
            parse_spec(CHAIN.replace("EXTRA", extra), source="s.toml", base_dir=tmp_path)


def test_vtu_round_trip(tmp_path):
    import meshio

    from oracle.shapes_vtu import modes_csv_path, write_modes_vtu

    dm = small_map()
    rng = np.random.default_rng(0)
    X = rng.normal(size=(3, 2)) + 1j * rng.normal(size=(3, 2))
    rows = [0, 3, 4]  # node 1 ux, node 2 rz, node 3 uy
    write_modes_vtu(tmp_path / "m.vtu", dm, X, [812.4, 2500.6], [-1.0, 3.5], rows=rows, components=["b", "a"])
    mesh = meshio.read(tmp_path / "m.vtu")
    np.testing.assert_allclose(mesh.points, dm.xyz)
    np.testing.assert_array_equal(mesh.point_data["component"], [1, 0, 0])
    re, im = mesh.point_data["mode_1_2501Hz_re"], mesh.point_data["mode_1_2501Hz_im"]
    assert re[0, 0] == pytest.approx(X[0, 1].real) and im[2, 1] == pytest.approx(X[2, 1].imag)
    assert mesh.point_data["mode_0_812Hz_rot_re"][1, 2] == pytest.approx(X[1, 0].real)
    assert np.count_nonzero(re) == 2  # the other DOFs are 0
    text = open(modes_csv_path(tmp_path / "m.vtu")).read().splitlines()
    assert text[0] == "# component codes: 0=b;1=a" and text[3].split(",")[3] == "3.5"


def test_cli_cea_writes_the_shapes_on_the_map(tmp_path, capsys):
    import meshio

    from uqbrake.cli import main

    chain_files(tmp_path)
    vtu = tmp_path / "modes.vtu"
    assert main(["cea", "--mass", str(tmp_path / "M.mtx"), "--stiffness", str(tmp_path / "K.mtx"), "--method",
                 "dense", "--dof-map", str(tmp_path / "dofmap.csv"), "--vtu", str(vtu)]) == 0
    mesh = meshio.read(vtu)
    names = sorted(k for k in mesh.point_data if k.endswith("_re"))
    assert len(names) == 4 and mesh.points.shape == (2, 3)
    assert main(["cea", "--mass", str(tmp_path / "M.mtx"), "--stiffness", str(tmp_path / "K.mtx"), "--method",
                 "dense", "--vtu", str(vtu)]) == 2
    assert "--vtu needs --dof-map" in capsys.readouterr().err

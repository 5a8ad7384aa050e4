"""FE brake oracle: spec, meshes, element kernel, assembled model."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla
from scipy import optimize
from scipy import special as sps

from oracle.fe.assembly import mass_matrix, stiffness_matrices
from oracle.fe.materials import isotropic_D, transversely_isotropic_D, voigt_basis, voigt_coefficients
from oracle.fe.mesh import subdivide, swept_hex_mesh
from oracle.fe.model import build_model
from oracle.fe.spec import load_spec
from oracle.fe.units import quantity


@pytest.fixture(scope="module")
def coarse():
    return build_model(load_spec(level="coarse"))


def _annulus(a, b, h, n_theta, n_r, n_z=1):
    return swept_hex_mesh(np.linspace(a, b, n_r + 1), np.linspace(0, 2 * np.pi, n_theta + 1),
                          np.linspace(0, h, n_z + 1), lambda r, t, z: np.zeros(r.shape, int), full_circle=True)


def _free_frequencies(mesh, D, rho, k=14):
    (K,) = stiffness_matrices(mesh, [D])
    M = mass_matrix(mesh, rho)
    w = spla.eigsh(K, k, M, sigma=-((2 * np.pi * 5.0) ** 2), return_eigenvectors=False)
    return np.sort(np.sqrt(np.abs(w)) / (2 * np.pi))


def test_units_convert_and_reject_wrong_dimension():
    assert quantity("10 km/h", "m/s") == pytest.approx(10 / 3.6)
    assert quantity("2.99 GPa", "Pa") == pytest.approx(2.99e9)
    with pytest.raises(ValueError, match="expected a quantity in m"):
        quantity("30 MPa", "m", "rotor.ring_thickness")
    with pytest.raises(ValueError, match="has no unit"):
        quantity(0.03, "m")


def test_subdivide_keeps_break_points_exactly():
    g = subdivide([0.04, 0.06985, 0.092], 0.01)
    assert 0.06985 in g and g[0] == 0.04 and g[-1] == 0.092
    assert np.all(np.diff(g) <= 0.01 + 1e-15)


def test_lining_D_is_linear_in_its_five_coefficients_and_inverts_compliance():
    D = transversely_isotropic_D(10.66e9, 2.99e9, 2.48e9, 0.25, 0.1)
    c = voigt_coefficients(D)
    np.testing.assert_allclose(np.tensordot(c, voigt_basis(), axes=1), D, rtol=0, atol=1e-6 * D.max())
    # uniaxial stress along z gives strain sigma / E_z and lateral strain -nu_zx sigma / E_z
    eps = np.linalg.solve(D, np.array([0, 0, 1e6, 0, 0, 0]))
    assert eps[2] == pytest.approx(1e6 / 2.99e9, rel=1e-12)
    assert eps[0] == pytest.approx(-0.1 * 1e6 / 2.99e9, rel=1e-12)
    with pytest.raises(ValueError, match="not positive definite"):
        transversely_isotropic_D(10e9, 1e9, 1e9, 0.25, 0.9)


def test_element_kernel_any_D_matches_linear_split():
    """Assembling with each basis matrix and combining equals assembling the combined D."""
    m = _annulus(0.1, 0.15, 0.01, 8, 1)
    D = transversely_isotropic_D(10.66e9, 2.99e9, 2.48e9, 0.25, 0.1)
    parts = stiffness_matrices(m, list(voigt_basis()))
    (K,) = stiffness_matrices(m, [D])
    Kc = sum(ck * Kk for ck, Kk in zip(voigt_coefficients(D), parts, strict=True))
    assert abs(K - Kc).max() <= 1e-12 * abs(K).max()
    assert abs(K - K.T).max() <= 1e-14 * abs(K).max()


def test_element_subsets_add_up_and_an_empty_subset_is_a_zero_matrix():
    """K of a split element set is the sum of its parts; no elements gives zeros of full size."""
    m = _annulus(0.1, 0.15, 0.01, 8, 1)
    D = isotropic_D(115e9, 0.26)
    first = np.arange(m.n_elements) < m.n_elements // 3
    (K,) = stiffness_matrices(m, [D])
    (Ka,) = stiffness_matrices(m, [D], first)
    (Kb,) = stiffness_matrices(m, [D], ~first)
    assert abs(K - Ka - Kb).max() <= 1e-12 * abs(K).max()
    (K0,) = stiffness_matrices(m, [D], np.zeros(m.n_elements, bool))
    assert K0.shape == K.shape and K0.nnz == 0


def test_free_rotor_and_pad_have_six_rigid_body_modes(coarse):
    for mesh, D, rho in ((coarse.geometry.rotor, isotropic_D(115e9, 0.26), 7200.0),
                         (coarse.geometry.inner_pad, isotropic_D(210e9, 0.3), 7850.0)):
        f = _free_frequencies(mesh, D, rho, k=8)
        # rigid modes come out at round-off level (< 0.1 Hz), the first elastic one far above
        assert np.all(f[:6] < 0.1), f[:6]
        assert f[6] > 500.0, f[6]


def test_total_mass_equals_density_times_volume_per_component(coarse):
    m = coarse
    rho, vol = m.densities, m.volumes
    expected_rotor = sum(rho[k] * vol[k] for k in ("rotor_ring", "ring_cheeks", "top_hat"))
    assert m.masses["rotor"] == pytest.approx(expected_rotor, rel=1e-12)
    for side in ("inner", "outer"):
        exp = rho[f"{side}_lining"] * vol[f"{side}_lining"] + rho[f"{side}_backplate"] * vol[f"{side}_backplate"]
        assert m.masses[f"{side}_pad"] == pytest.approx(exp, rel=1e-12)
    s = m.spec
    # the quadrature volume of the curved mesh matches the analytic annulus to 1e-5
    ring = np.pi * (s["rotor.outer_radius"] ** 2 - s["rotor.ring_inner_radius"] ** 2) * s["rotor.ring_thickness"]
    assert vol["rotor_ring"] + vol["ring_cheeks"] == pytest.approx(ring, rel=1e-5)
    lining = (0.5 * m.geometry.lining_arc * (s["pads.outer_radius"] ** 2 - s["pads.inner_radius"] ** 2)
              * s["pads.lining_thickness"])
    assert vol["inner_lining"] == pytest.approx(lining, rel=1e-5)
    assert m.masses["calliper"] == s["calliper.mass"]


def test_lining_nodes_face_rotor_nodes_one_to_one(coarse):
    p = coarse.pairs
    xyz_pad = coarse.coords[coarse.free[p.pad_dof] // 3]
    xyz_rot = coarse.coords[coarse.free[p.rotor_dof] // 3]
    np.testing.assert_allclose(xyz_pad, xyz_rot, atol=1e-12)
    assert np.unique(p.rotor_dof).size == p.n
    # tributary areas are positive and add up to the two lining faces
    assert np.all(p.area > 0)
    s = coarse.spec
    face = 0.5 * coarse.geometry.lining_arc * (s["pads.outer_radius"] ** 2 - s["pads.inner_radius"] ** 2)
    assert p.area.sum() == pytest.approx(2 * face, rel=1e-5)


def test_topology_is_fixed_per_spec_and_level():
    a = build_model(load_spec(level="coarse"))
    b = build_model(load_spec(level="coarse").replace(values={"pads.lining.E_z": 5e9}))
    assert a.n_dof == b.n_dof and np.array_equal(a.pairs.pad_dof, b.pairs.pad_dof)
    assert np.array_equal(a.observation_dofs, b.observation_dofs)


def test_start_modes_is_an_optional_solver_setting_outside_the_topology(tmp_path):
    """``mesh.<level>.start_modes`` (the first ARPACK request before the nominal modes came from
    block Lanczos): specs that set it stay valid, it changes no topology, and 0 is still refused."""
    from oracle.fe.spec import default_spec_path

    shipped = {lv: load_spec(level=lv).mesh_params()["start_modes"] for lv in ("coarse", "default", "fine")}
    assert shipped == {"coarse": 40, "default": 40, "fine": 40}  # the default of an absent field
    text = default_spec_path().read_text()
    assert "start_modes" not in text and "[mesh.fine]\n" in text
    older = text.replace("[mesh.fine]\n", "[mesh.fine]\nstart_modes = 270\n")
    (tmp_path / "older.toml").write_text(older)
    s = load_spec(tmp_path / "older.toml", level="fine")
    assert s.mesh_params()["start_modes"] == 270
    # a solver setting: the mesh, the DOFs and so the topology key do not depend on it
    assert s.topology_key() == load_spec(level="fine").topology_key()
    (tmp_path / "bad.toml").write_text(older.replace("start_modes = 270", "start_modes = 0"))
    with pytest.raises(ValueError, match=r"mesh.fine.start_modes must be at least 1, got 0"):
        load_spec(tmp_path / "bad.toml")


def _kirchhoff_annulus_hz(n, a, b, h, E, nu, rho, k_lo, k_hi):
    """Thin-plate free-free annulus: lowest root of the 4x4 Bessel determinant in [k_lo, k_hi]."""
    D = E * h**3 / (12 * (1 - nu**2))

    def rows(k, r):
        cols = []
        for f in (sps.jvp, sps.yvp, sps.ivp, sps.kvp):
            R = [f(n, k * r, m) * k**m for m in range(4)]
            Mr = R[2] + nu * (R[1] / r - n * n * R[0] / r**2)
            Vr = (R[3] + R[2] / r - R[1] / r**2 - n * n * R[1] / r**2 + 2 * n * n * R[0] / r**3
                  - (1 - nu) * n * n * (R[1] / r**2 - R[0] / r**3))
            cols.append((Mr, Vr))
        return np.array(cols).T

    def det(k):
        A = np.vstack([rows(k, a), rows(k, b)])
        return np.linalg.det(A / np.abs(A).max(axis=0))

    ks = np.linspace(k_lo, k_hi, 300)
    d = np.array([det(k) for k in ks])
    j = np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0][0]
    k = optimize.brentq(det, ks[j], ks[j + 1])
    return k**2 * np.sqrt(D / (rho * h)) / (2 * np.pi)


def test_annular_plate_converges_to_kirchhoff_reference():
    """Thin annulus (b/a = 2, h = 4 mm): (2,0) and (3,0) doublets converge from above, the error
    falls by at least 3x per halving of the cells (observed ~3.7-4, i.e. rate ~2 for one
    27-node element through a thin plate), and the finest mesh lies within 0.6 % / 1.2 % of the
    Kirchhoff value (the 3D solid sits a little below thin-plate theory; the rest is mesh error)."""
    a, b, h, E, nu, rho = 0.08, 0.16, 0.004, 210e9, 0.3, 7850.0
    ref = {2: _kirchhoff_annulus_hz(2, a, b, h, E, nu, rho, 6.0, 19.0),
           3: _kirchhoff_annulus_hz(3, a, b, h, E, nu, rho, 17.0, 30.0)}
    assert ref[3] == pytest.approx(444.7, abs=0.1)  # published-type check of the determinant itself
    f = [_free_frequencies(_annulus(a, b, h, nt, nr), isotropic_D(E, nu), rho) for nt, nr in ((8, 1), (16, 2), (32, 4))]
    for ndiam, idx, tol in ((2, 6, 0.006), (3, 9, 0.012)):
        seq = np.array([fi[idx] for fi in f])
        pairs = np.array([fi[idx + 1] for fi in f])
        # doublets: equal up to the eigensolver's accuracy on these low modes (measured 1e-10 to 1.2e-7
        # relative between runs; ||K|| / (omega^2 ||M||) is ~1e6 here), so 1e-6
        np.testing.assert_allclose(seq, pairs, rtol=1e-6)
        d = -np.diff(seq)
        assert np.all(d > 0), seq  # monotone from above
        assert d[0] / d[1] > 3.0, seq
        assert abs(seq[-1] / ref[ndiam] - 1) < tol, (seq, ref[ndiam])


def test_refinement_levels_from_one_parameter():
    from oracle.fe.geometry import build_geometry

    dofs = {}
    for lv in ("coarse", "default"):
        g = build_geometry(load_spec(level=lv))
        dofs[lv] = 3 * (g.rotor.n_nodes + g.inner_pad.n_nodes + g.outer_pad.n_nodes)
    assert dofs["coarse"] < 20_000  # unit tests (16,254 with the three-layer ring: cheeks, vanes, cheeks)
    assert dofs["default"] >= 50_000  # the speed goal is stated for at least 50k DOF


def test_lumped_bodies_have_six_dofs_last_and_outside_the_observation_dofs(coarse):
    """Each lumped body adds a rotation node after every other node: its 3 rotation DOFs are the
    last free DOFs, so the indices of all other DOFs (observation and contact DOFs included) are
    those of a model without them; observation DOFs hold the lumped translations only."""
    m = coarse
    rd = m.rotation_dofs
    np.testing.assert_array_equal(rd, np.arange(m.n_dof - 6, m.n_dof))
    assert np.intersect1d(m.observation_dofs, rd).size == 0
    for b in m.lumped.values():
        for node in (b.node, b.rotation_node):
            np.testing.assert_array_equal(m.coords[node], b.position)
            assert np.all(m.free_index(3 * node + np.arange(3)) >= 0)


def test_rigid_attachment_moves_a_point_with_the_body():
    from oracle.fe.model import LumpedBody
    from oracle.fe.springs import rigid_attachment

    body = LumpedBody("calliper", node=7, rotation_node=9, position=np.array([0.1, 0.2, 0.015]), mass=1.0,
                      inertia=np.eye(3))
    x = body.position + np.array([0.03, -0.05, 0.02])
    dofs, G = rigid_attachment(body, x)
    np.testing.assert_array_equal(dofs, [21, 22, 23, 27, 28, 29])
    q = np.random.default_rng(3).standard_normal(6)
    np.testing.assert_allclose(G @ q, q[:3] + np.cross(q[3:], x - body.position), rtol=1e-14)


def test_spring_families_add_up_and_give_the_declared_rotational_stiffnesses(coarse):
    """``springs`` holds every spring of ``K_fixed`` (the lumped rows are springs only); the clip,
    piston/finger and pin springs are unstrained by rigid motions; the bracket mount is
    ``mount_stiffness`` per translation and ``mount_stiffness * mount_lever^2`` per rotation; a calliper
    yaw (about the axis, bracket at rest) strains the radial springs of the two guide pins:
    2 (pin_stiffness / 2) (pin_spacing / 2)^2."""
    m, s = coarse, coarse.spec
    lumped_rows = np.nonzero(m.node_component[m.free // 3] >= 3)[0]
    S = sum(m.springs.values())
    assert abs(m.K_fixed[lumped_rows] - S[lumped_rows]).max() <= 1e-12 * abs(m.K_fixed[lumped_rows]).max()
    R = m.rigid_body_motions()
    for name in ("abutment", "piston_finger", "pins"):
        Ks = m.springs[name]
        assert abs(Ks).max() > 0 and np.abs(Ks @ R).max() <= 1e-9 * abs(Ks).max() * np.abs(R).max(), name
    br, cal = m.lumped["bracket"], m.lumped["calliper"]
    Km = m.springs["mount"]
    for j in range(3):
        q = np.zeros(m.n_dof)
        q[m.free_index(3 * br.node + j)] = 1.0
        assert q @ (Km @ q) == pytest.approx(s["bracket.mount_stiffness"], rel=1e-12)
        q[:] = 0.0
        q[m.free_index(3 * br.rotation_node + j)] = 1.0
        assert q @ (Km @ q) == pytest.approx(s["bracket.mount_stiffness"] * s["bracket.mount_lever"] ** 2, rel=1e-12)
    q = np.zeros(m.n_dof)
    q[m.free_index(3 * cal.rotation_node + 2)] = 1.0
    expected = s["calliper.pin_stiffness"] * (0.5 * s["calliper.pin_spacing"]) ** 2
    assert q @ (m.springs["pins"] @ q) == pytest.approx(expected, rel=1e-12)


def _iron_ring(spec):
    """The spec with the ring material set to the hat's isotropic iron, written as orthotropic in
    (r, theta, z) so that the vane layer goes through the cylindrical assembly path."""
    E, nu, rho = spec["rotor.hat_material.E"], spec["rotor.hat_material.nu"], spec["rotor.hat_material.density"]
    G = E / (2 * (1 + nu))
    return spec.replace(values={"rotor.ring_material.E_in_plane": E, "rotor.ring_material.E_normal": E,
                                "rotor.ring_material.G_transverse": G, "rotor.ring_material.E_circumferential": E,
                                "rotor.ring_material.G_radial_axial": G, "rotor.ring_material.G_in_plane": G,
                                "rotor.ring_material.nu_in_plane": nu, "rotor.ring_material.nu_normal": nu,
                                "rotor.ring_material.density": rho})


def test_layered_ring_of_one_material_equals_the_solid_ring_on_the_same_grid():
    # 30 mm ring, 7.5 mm cells: the homogenised ring's grid planes (7.5, 15, 22.5 mm) are exactly
    # the layered ring's (cheek faces 7.5 and 22.5 mm, one cut of the vane layer at 15 mm), so with
    # cheeks and vane layer of the same iron the two models are the same matrices
    base = _iron_ring(load_spec(level="coarse"))
    base = base.replace(values={"rotor.ring_thickness": 0.030, "mesh.coarse.h_axial": 0.0075,
                                "rotor.cheek_thickness": 0.0})
    solid = build_model(base)
    layered = build_model(base.replace(values={"rotor.cheek_thickness": 0.0075}))
    assert solid.M.shape == layered.M.shape
    for a, b in ((solid.M, layered.M), (solid.K_fixed, layered.K_fixed)):
        assert abs(a - b).max() <= 1e-12 * abs(a).max()
    s = base
    annulus = np.pi * (s["rotor.outer_radius"] ** 2 - s["rotor.ring_inner_radius"] ** 2)
    assert solid.volumes["ring_cheeks"] == 0.0
    assert layered.volumes["ring_cheeks"] == pytest.approx(2 * 0.0075 * annulus, rel=1e-5)
    assert layered.volumes["rotor_ring"] == pytest.approx(0.015 * annulus, rel=1e-5)
    assert layered.masses["rotor"] == pytest.approx(solid.masses["rotor"], rel=1e-12)


def test_layered_ring_mass_is_cheeks_plus_vane_layer():
    s = load_spec(level="coarse").replace(values={"rotor.cheek_thickness": 0.009})
    m = build_model(s)
    rho, vol = m.densities, m.volumes
    assert rho["ring_cheeks"] == s["rotor.hat_material.density"]
    expected = sum(rho[k] * vol[k] for k in ("rotor_ring", "ring_cheeks", "top_hat"))
    assert m.masses["rotor"] == pytest.approx(expected, rel=1e-12)
    annulus = np.pi * (s["rotor.outer_radius"] ** 2 - s["rotor.ring_inner_radius"] ** 2)
    assert vol["ring_cheeks"] == pytest.approx(2 * 0.009 * annulus, rel=1e-5)
    assert vol["rotor_ring"] == pytest.approx((s["rotor.ring_thickness"] - 0.018) * annulus, rel=1e-5)
    # the cheek thickness fixes the mesh: it is part of the topology key
    assert s.topology_key() != s.replace(values={"rotor.cheek_thickness": 0.008}).topology_key()


def test_cheek_thickness_is_refused_outside_zero_to_half_the_ring(tmp_path):
    from oracle.fe.geometry import build_geometry
    from oracle.fe.spec import default_spec_path

    s = load_spec(level="coarse")
    half = 0.5 * s["rotor.ring_thickness"]
    with pytest.raises(ValueError, match=rf"cheek_thickness {half:.4g} m must leave a vane layer.*below {half:.4g} m"):
        build_geometry(s.replace(values={"rotor.cheek_thickness": half}))
    shipped = default_spec_path().read_text()
    text = shipped.replace('cheek_thickness = "9 mm"', 'cheek_thickness = "-1 mm"')
    assert text != shipped
    (tmp_path / "neg.toml").write_text(text)
    with pytest.raises(ValueError, match=r"rotor.cheek_thickness must be at least 0 m, got -0.001 m"):
        load_spec(tmp_path / "neg.toml")

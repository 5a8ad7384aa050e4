"""FE brake oracle: the free-free assembly (six rigid-body modes, total mass).

Every connection to ground removed: ``rotor.mounting = "free"`` (no bolt-circle clamp, no hub
springs) and ``bracket.mounting = "free"`` (no bracket mount). Contact springs are normal-only in
operation, which lets the rotor slide and spin in its plane against the pads (three more
zero-energy motions), so the rigid-body check ties every contact pair in all three directions with
the penalty stiffness (a standard assembly check: the parts then form one body).

The lumped calliper and bracket are rigid bodies of 6 DOFs whose springs attach through rigid-body
kinematics (:mod:`oracle.fe.model`), so the complete free-free assembly has six zero modes; with
translation-only lumped nodes it would have three, its rotations at 146, 209 and 336 Hz on the
coarse mesh.
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from fe_helpers import tied_contact
from oracle.fe.model import COMPONENTS, build_model
from oracle.fe.spec import load_spec

#: spring elements of the lumped parts (abutment clips, calliper) [N/m]
LUMPED_SPRINGS = ("abutment.tangential_stiffness", "abutment.radial_stiffness", "abutment.axial_stiffness",
                  "calliper.piston_stiffness", "calliper.finger_stiffness", "calliper.pin_stiffness",
                  "calliper.pin_axial_stiffness")


def _free_spec(**values):
    return load_spec(level="coarse").replace(choices={"rotor.mounting": "free", "bracket.mounting": "free"},
                                             values=values)


@pytest.fixture(scope="module")
def free():
    return build_model(_free_spec())


def _rigid(model, dofs=None):
    """Rigid translations x, y, z and rotations about the x, y, z axes through the origin, (n, 6),
    built here from the coordinates and the DOF map (independently of the model's own
    :meth:`~oracle.fe.model.BrakeModel.rigid_body_motions`): a displacement DOF of a node at ``X``
    gets ``e_j`` and ``e_j x X``, a rotation DOF of a lumped body gets 0 and ``e_j``."""
    dofs = np.arange(model.n_dof) if dofs is None else dofs
    node = model.free[dofs] // 3
    X = model.coords[node]
    d = model.free[dofs] % 3
    is_rot = np.isin(np.asarray(COMPONENTS)[model.node_component[node]], ["calliper_rotation", "bracket_rotation"])
    R = np.zeros((dofs.size, 6))
    for j in range(3):
        R[(d == j) & ~is_rot, j] = 1.0
        R[~is_rot, 3 + j] = np.cross(np.eye(3)[j], X)[np.arange(dofs.size), d][~is_rot]
        R[(d == j) & is_rot, 3 + j] = 1.0
    return R


def _lowest(K, M, k=12):
    """Lowest ``k`` eigenvalues omega^2 [rad^2/s^2] of (K, M), shift-invert about -(2 pi 5 Hz)^2."""
    return np.sort(spla.eigsh(K, k, M, sigma=-((2 * np.pi * 5.0) ** 2), return_eigenvectors=False))


def _stiffness(model):
    s = model.spec
    return (model.K_fixed + model.lining_stiffness(s["pads.lining.E_x"], s["pads.lining.E_z"], s["pads.lining.G_xz"])
            + tied_contact(model)).tocsr()


def test_free_free_model_has_no_clamped_dof_and_its_mass_is_density_times_volume(free):
    grounded = build_model(load_spec(level="coarse"))
    assert free.n_dof == 3 * free.n_nodes and grounded.n_dof < 3 * grounded.n_nodes
    s = free.spec
    expected = sum(free.densities[c] * free.volumes[c] for c in free.volumes) + s["calliper.mass"] + s["bracket.mass"]
    R = _rigid(free)
    for j in range(3):  # translation along each axis: r^T M r is the total mass
        assert R[:, j] @ (free.M @ R[:, j]) == pytest.approx(expected, rel=1e-12)
    # the free-free stiffness, springs and all, does not resist a rigid translation (to round-off)
    K = _stiffness(free)
    nK = sp.linalg.norm(K)
    for j in range(3):
        assert np.linalg.norm(K @ R[:, j]) <= 1e-13 * nK * np.linalg.norm(R[:, j])


def test_free_free_solid_assembly_has_six_rigid_body_modes():
    """Rotor and both pads (nominal lining), contact tied, lumped springs off and the lumped nodes
    left out: exactly six eigenvalues at round-off (measured |omega^2| <= 2e-12 omega_7^2, all
    below 1.4e-3 Hz; asserted <= 1e-9 omega_7^2, far below any elastic mode), the seventh an
    elastic mode (measured 956 Hz; asserted > 500 Hz), and the rigid motions are exactly
    zero-energy."""
    m = build_model(_free_spec(**{k: 0.0 for k in LUMPED_SPRINGS}))
    solid = np.nonzero(m.node_component[m.free // 3] <= 2)[0]  # rotor, inboard pad, outboard pad
    K = _stiffness(m)[solid][:, solid]
    M = m.M[solid][:, solid].tocsr()
    w2 = _lowest(K, M, k=10)
    assert np.all(np.abs(w2[:6]) <= 1e-9 * w2[6]), w2
    assert np.sqrt(w2[6]) / (2 * np.pi) > 500.0, np.sqrt(w2[6]) / (2 * np.pi)
    R = _rigid(m, solid)
    nK = sp.linalg.norm(K)
    assert np.all(np.linalg.norm(K @ R, axis=0) <= 1e-12 * nK * np.linalg.norm(R, axis=0))


def test_free_free_model_rigid_motions_match_the_models_own_and_rotary_inertia_is_declared(free):
    np.testing.assert_allclose(free.rigid_body_motions(), _rigid(free), rtol=0, atol=1e-15)
    s = free.spec
    for name, body in free.lumped.items():
        rd = free.free_index(3 * body.rotation_node + np.arange(3))
        M_rot = free.M[rd][:, rd].toarray()
        np.testing.assert_allclose(M_rot, body.inertia, rtol=1e-14)
        k = [s[f"{name}.gyration_radius_{a}"] for a in ("radial", "tangential", "axial")]
        np.testing.assert_allclose(np.linalg.eigvalsh(M_rot), np.sort(s[f"{name}.mass"] * np.square(k)), rtol=1e-12)
        # the rotation DOFs carry no translational mass and couple to nothing else in M
        others = np.setdiff1d(np.arange(free.n_dof), rd)
        assert abs(free.M[rd][:, others]).max() == 0.0


def test_free_free_complete_assembly_has_six_rigid_body_modes(free):
    """Rotor, pads, calliper and bracket, every spring on, contact tied: exactly six modes below
    1 Hz (measured: all below 1.5e-3 Hz, |omega^2| <= 3.2e-11 omega_7^2), the seventh elastic
    (measured 250 Hz, a calliper mode on its springs; asserted > 100 Hz), and the six computed
    modes span the analytic rigid-body space: every M-normalised rigid motion lies in their span to
    1e-6 (the principal angles between the two 6-dimensional spaces are below 1e-3 rad)."""
    K, M = _stiffness(free), free.M
    w2, V = spla.eigsh(K, 10, M, sigma=-((2 * np.pi * 5.0) ** 2))
    order = np.argsort(w2)
    w2, V = w2[order], V[:, order]
    f = np.sqrt(np.abs(w2)) / (2 * np.pi)
    assert np.count_nonzero(f < 1.0) == 6 and f[6] > 100.0, f
    # M-orthonormal rigid basis from the analytic motions, projected onto the six computed modes
    R = _rigid(free)
    L = np.linalg.cholesky(R.T @ (M @ R))
    Rn = np.linalg.solve(L, R.T).T  # Rn^T M Rn = I
    C = V[:, :6].T @ (M @ Rn)  # V^T M V = I from eigsh: C is the projection of Rn on span(V_6)
    s = np.linalg.svd(C, compute_uv=False)
    assert np.all(np.abs(s - 1.0) <= 1e-6), s
    # and every spring of the lumped bodies is unstrained by a rigid motion
    nK = sp.linalg.norm(K)
    assert np.all(np.linalg.norm(K @ R, axis=0) <= 1e-12 * nK * np.linalg.norm(R, axis=0))
    for name, Ks in free.springs.items():
        assert np.abs(Ks @ R).max() <= 1e-12 * max(abs(Ks).max(), 1.0) * np.abs(R).max(), name


def test_grounded_model_has_no_zero_energy_motion_and_the_lumped_bodies_take_part():
    """The default (grounded) mounting, nominal contact, no friction: the 6-DOF bracket mount and the
    two guide pins leave no free motion (measured lowest mode 463 Hz, a calliper mode, coarse;
    asserted > 100 Hz), and the lowest mode is a calliper motion (over half its kinetic energy)."""
    from oracle.fe.realisation import energy_fractions, realisation_matrices

    m = build_model(load_spec(level="coarse"))
    K = realisation_matrices(m, {})["K"]
    w2, V = spla.eigsh(K.tocsc(), 3, m.M.tocsc(), sigma=-((2 * np.pi * 5.0) ** 2))
    f = np.sort(np.sqrt(np.abs(w2)) / (2 * np.pi))
    assert f[0] > 100.0, f
    e = energy_fractions(m, V[:, [np.argmin(w2)]])[0]
    from oracle.fe.model import ENERGY_GROUPS

    assert e[ENERGY_GROUPS.index("calliper")] > 0.5, dict(zip(ENERGY_GROUPS, e, strict=True))

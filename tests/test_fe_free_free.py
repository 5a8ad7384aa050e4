"""FE brake oracle: the free-free assembly (issue 3 verification: six rigid-body modes, total mass).

Every connection to ground removed: ``rotor.mounting = "free"`` (no bolt-circle clamp, no hub
springs) and ``bracket.mounting = "free"`` (no bracket mount springs). Contact springs are
normal-only in operation, which lets the rotor slide and spin in its plane against the pads
(three more zero-energy motions), so the rigid-body check ties every contact pair in all three
directions with the penalty stiffness (a standard assembly check: the parts then form one body).

Found on the way (kept as a strict xfail below): the lumped calliper and bracket nodes carry only
translations, and their springs (abutment clips, piston and fingers, guide pins) join
non-coincident points along fixed directions. A rigid rotation stretches such a spring, so the
complete free-free assembly has three zero modes (the translations), not six; the rotations come
out as modes at 146, 209 and 336 Hz on the coarse mesh (94-96 % of each is rigid-body motion, by
M-weighted projection). The solid parts with the tied contact do have exactly six.
"""

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from oracle.fe.model import build_model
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
    """Rigid translations x, y, z and rotations about x, y, z (about the origin), (n, 6)."""
    dofs = np.arange(model.n_dof) if dofs is None else dofs
    X = model.coords[model.free[dofs] // 3]
    d = model.free[dofs] % 3
    R = np.zeros((dofs.size, 6))
    for j in range(3):
        R[d == j, j] = 1.0
        R[:, 3 + j] = np.cross(np.eye(3)[j], X)[np.arange(dofs.size), d]
    return R


def _tied_contact(model):
    """Penalty springs k_i = stiffness_per_area * area_i between every pad node and its rotor node,
    along x, y and z [N/m]."""
    p = model.pairs
    k = model.spec["contact.stiffness_per_area"] * p.area
    rows, cols, vals = [], [], []
    for P, R in ((p.pad_dof, p.rotor_dof), (p.pad_xy[:, 0], p.rotor_xy[:, 0]), (p.pad_xy[:, 1], p.rotor_xy[:, 1])):
        rows += [P, P, R, R]
        cols += [P, R, P, R]
        vals += [k, -k, -k, k]
    n = model.n_dof
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def _lowest(K, M, k=12):
    """Lowest ``k`` eigenvalues omega^2 [rad^2/s^2] of (K, M), shift-invert about -(2 pi 5 Hz)^2."""
    return np.sort(spla.eigsh(K, k, M, sigma=-((2 * np.pi * 5.0) ** 2), return_eigenvectors=False))


def _stiffness(model):
    s = model.spec
    return (model.K_fixed + model.lining_stiffness(s["pads.lining.E_x"], s["pads.lining.E_z"], s["pads.lining.G_xz"])
            + _tied_contact(model)).tocsr()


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


@pytest.mark.xfail(strict=True, reason="lumped calliper/bracket springs join non-coincident nodes along fixed "
                   "directions, so rigid rotations strain them: 3 zero modes, the rotations at 146, 209, 336 Hz "
                   "(coarse); a fix needs rotational DOFs (or rigid offsets) on the lumped nodes")
def test_free_free_complete_assembly_has_six_rigid_body_modes(free):
    w2 = _lowest(_stiffness(free), free.M, k=10)
    assert np.all(np.abs(w2[:6]) <= 1e-9 * w2[6]), np.sqrt(np.abs(w2)) / (2 * np.pi)

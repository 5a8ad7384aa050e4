"""Observation DOFs of the FE brake: what they cover, and rotor (m, n) labels from them.

The rotor of the coarse brake model alone (bolt circle clamped, no pads in contact) has pure
out-of-plane (m, 0) and (m, 1) modes in the squeal band. Labelled from the observation DOFs
(three rings of each friction face), they must get the same (m, n) as from the dense field of every
node of the lower friction face (48 angles x 11 radii), and the (m, 0) family must come out for
m = 0..9 (m = 2..9 in frequency order) with nodal circles 0; the (m, 1) modes in band,
(0,1) .. (4,1), must get n = 1.
"""

import numpy as np
import pytest
import scipy.sparse.linalg as sla

from uqbrake.modes.labels import RotorSurface, nodal_counts
from uqbrake.analysis.occurrence import fe_rotor_surface

fe_model = pytest.importorskip("oracle.fe.model")
fe_spec = pytest.importorskip("oracle.fe.spec")


@pytest.fixture(scope="module")
def coarse():
    return fe_model.build_model(fe_spec.load_spec(level="coarse"))


@pytest.fixture(scope="module")
def rotor_modes(coarse):
    """Lowest 40 real modes of the clamped rotor: frequencies [Hz], shapes on all free DOFs."""
    m = coarse
    rot = np.flatnonzero(m.node_component[m.free // 3] == 0)
    w2, V = sla.eigsh(m.K_fixed[rot][:, rot], k=40, M=m.M[rot][:, rot], sigma=0.0, which="LM")
    X = np.zeros((m.n_dof, V.shape[1]))
    X[rot] = V
    return np.sqrt(np.abs(w2)) / (2 * np.pi), X


def test_observation_dofs_cover_three_rotor_rings_hat_and_pad_grids(coarse):
    m = coarse
    obs = m.observation_dofs
    node = m.free[obs] // 3
    assert obs.size == 690 and np.all(np.diff(obs) > 0)
    # all 3 DOFs of every observed node
    assert np.all(np.bincount(node)[np.unique(node)] == 3)
    # rotor: 2 faces x 3 rings x 24 angles + 24 hat nodes; pads: 2 surfaces x 3 x 5 each; 2 lumped
    np.testing.assert_array_equal(np.bincount(m.node_component[node], minlength=5) // 3, [168, 30, 30, 1, 1])
    # energy groups: out-of-plane / in-plane ring DOFs, hat, pads, calliper, bracket
    np.testing.assert_array_equal(np.bincount(m.dof_group[obs], minlength=7), [144, 288, 72, 90, 90, 3, 3])
    surf = fe_rotor_surface(m)
    radii = np.unique(np.round(surf.radius, 9))
    s = m.spec
    np.testing.assert_allclose(radii[[0, -1]], [s["rotor.ring_inner_radius"], s["rotor.outer_radius"]])
    assert radii.size == 3 and np.all(np.bincount(surf.rings()) == 24)


def _dense_surface(m):
    """Axial DOFs of every node of the friction ring's lower face (z = 0)."""
    node, d = m.free // 3, m.free % 3
    c = m.coords[node]
    r = np.hypot(c[:, 0], c[:, 1])
    sel = ((m.node_component[node] == 0) & (d == 2) & (np.abs(c[:, 2]) < 1e-9)
           & (r >= m.spec["rotor.ring_inner_radius"] - 1e-9))
    return RotorSurface(np.flatnonzero(sel), np.arctan2(c[sel, 1], c[sel, 0]), r[sel])


def test_rotor_modes_get_nodal_diameters_and_circles_from_the_observation_dofs(coarse, rotor_modes):
    m = coarse
    f, X = rotor_modes
    surf = fe_rotor_surface(m)
    mo, no = nodal_counts(X[m.observation_dofs][surf.obs_index], surf)
    dense = _dense_surface(m)
    assert dense.obs_index.size > 5 * surf.obs_index.size
    md, nd = nodal_counts(X[dense.obs_index], dense)
    # share of the ring's out-of-plane DOFs in each mode's kinetic energy
    e = X * (m.M @ X)
    share = e[m.dof_group == 0].sum(axis=0) / e.sum(axis=0)
    # 0.4: with the radial-vane layer orthotropic in (r, theta, z) the ring's (m,1) modes carry
    # 48-53 % of their energy out of plane ((1,1) 0.48, (2,1) 0.50, (0,1) 0.51, (3,1) 0.53)
    bending = share > 0.4
    assert bending.sum() >= 25
    np.testing.assert_array_equal(mo[bending], md[bending])
    np.testing.assert_array_equal(no[bending], nd[bending])
    # (m, 0) bending modes (no nodal circle on the dense face): m = 0..9, frequency rising with m
    circ0 = bending & (nd == 0)
    assert np.all(no[circ0] == 0)
    assert set(mo[circ0].tolist()) == set(range(10))
    first_f = [f[circ0 & (mo == k)].min() for k in range(2, 10)]
    assert np.all(np.diff(first_f) > 0)
    # (m, 1) bending modes in band: (0,1) .. (4,1)
    circ1 = bending & (nd == 1) & (f < 10_000.0)
    assert np.all(no[circ1] == 1)
    assert {0, 1, 2, 3} <= set(mo[circ1].tolist())  # (4,1) is above 10 kHz with the three-layer ring

"""The FE brake oracle behind the calibration seam: rebuilt effect parts, exact matrix sensitivities
(each checked against a finite difference of the eigenvalues on the coarse mesh), labels, the Ritz basis."""

import numpy as np
import pytest

from uqbrake.calibration.model import full_theta
from fd_helpers import central_difference

pytest.importorskip("oracle.fe")

#: every parameter and candidate, at a point with every effect on (so that cross terms are exercised)
ALL_ON = {"rotor_stiffness_scale": 1.05, "thermal_gradient": 100.0, "added_mass": 0.05, "mount_compliance": 0.2,
          "abutment_stiffness": 1.3, "shim_compliance": 0.4, "calliper_mass": 0.3}
NAMES = ["rotor_stiffness_scale", "rotor_density_scale", "E_z", "thermal_gradient", "added_mass",
         "mount_compliance", "abutment_stiffness", "shim_compliance", "calliper_mass"]


@pytest.fixture(scope="module")
def model():
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    return FEBrakeCalibrationModel(level="coarse", n_modes=12)


@pytest.fixture(scope="module")
def ritz(model):
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    return FEBrakeCalibrationModel(brake_model=model.model, n_modes=12, basis="ritz")


def test_candidates_off_by_default(model):
    names = [c.name for c in model.candidates]
    assert len(names) >= 5 and len(set(names)) == len(names)
    K0, M0 = model.matrices()
    K1, M1 = model.matrices({c.name: c.off for c in model.candidates})
    assert abs(K1 - K0).max() == 0.0 and abs(M1 - M0).max() == 0.0
    for c in model.candidates:  # each effect changes the matrices at its probe
        K, M = model.matrices({c.name: c.probe})
        assert abs(K - K0).max() + abs(M - M0).max() > 0.0, c.name


def test_rebuilt_parts_match_the_oracle_entries_only_they_fill(model):
    """Pad-bracket coupling comes only from the abutment clips, pad-calliper coupling only from the
    piston/finger springs, the calliper node's mass only from ``calliper.mass``."""
    from oracle.fe import effects as fe

    m = model.model
    comp = m.node_component[m.free // 3]
    # a lumped body's DOFs: its translations (3, 4) and, where it is rigid, its rotations (5, 6)
    pad, cal, br = (np.flatnonzero((comp == 1) | (comp == 2)), np.flatnonzero((comp == 3) | (comp == 5)),
                    np.flatnonzero((comp == 4) | (comp == 6)))
    Ka, Kp = fe.abutment_springs(m), fe.calliper_springs(m)
    ref = m.K_fixed[pad][:, br].toarray()
    assert np.abs(ref).max() > 0 and np.abs(Ka[pad][:, br].toarray() - ref).max() <= 1e-12 * np.abs(ref).max()
    ref = m.K_fixed[pad][:, cal].toarray()
    assert np.abs(ref).max() > 0 and np.abs(Kp[pad][:, cal].toarray() - ref).max() <= 1e-12 * np.abs(ref).max()
    np.testing.assert_allclose(fe.lumped_mass(m, "calliper")[cal][:, cal].toarray() * m.spec["calliper.mass"],
                               m.M[cal][:, cal].toarray(), rtol=1e-14, atol=1e-14 * m.spec["calliper.mass"])
    # the flange part is symmetric, positive semi-definite, inside the rotor block and below it
    Kf = fe.flange_stiffness(m)
    assert abs(Kf - Kf.T).max() <= 1e-12 * abs(Kf).max()
    assert set(np.unique(comp[Kf.tocoo().row])) == {0}
    x = np.random.default_rng(0).standard_normal(m.n_dof)
    x[comp != 0] = 0.0
    assert 0.0 < x @ (Kf @ x) < x @ (m.K_fixed @ x)
    # each spring family is a set of springs: zero energy under a rigid motion of everything
    # (with rigid lumped bodies all six; with point bodies a translation)
    if hasattr(m, "rigid_body_motions"):
        R = m.rigid_body_motions()
    else:
        R = np.zeros((3 * m.n_nodes, 1))
        R[2::3] = 1.0
        R = R[m.free]
    for K in (Ka, Kp):
        assert np.abs(K @ R).max() <= 1e-9 * abs(K).max()


def test_lining_modulus_matches_the_oracle_realisation(model):
    from oracle.fe import realisation_matrices

    Ez = 2.0 * model.parameters[2].nominal
    K, _ = model.matrices({"E_z": Ez})
    ref = realisation_matrices(model.model, {"E_z": Ez})["K"]
    assert abs(K - ref).max() <= 1e-10 * abs(ref).max()


# the rotor's stiffness and density scales (35 s together) run with -m slow; the rotor-scale
# derivatives of the FE model are also checked against differences in tests/test_fe_sensitivity.py
@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n.startswith("rotor_") else n
                                  for n in NAMES])
def test_sensitivity_matches_finite_difference_of_eigenvalues(model, name):
    theta = full_theta(model, ALL_ON)
    exact = model.frequency_sensitivities(theta, [name])[:, 0]
    h = 1e-4 * max(abs(theta[name]), 1.0)
    up, dn = dict(theta), dict(theta)
    up[name] += h
    dn[name] -= h
    fd = (model(up).freq_hz - model(dn).freq_hz) / (2 * h)
    scale = np.max(np.abs(exact))
    print(f"{name}: max |df/dtheta| {scale:.4g} Hz/unit, max |exact - FD| {np.max(np.abs(fd - exact)):.3g}")
    assert scale > 0.0
    # eigenvalues from ARPACK at machine precision: the difference quotient is good to ~1e-6,
    # except for a mode closer to a neighbour than the step moves it (a near-degenerate doublet
    # of the rotor: an avoided crossing inside +-h bends both curves); those are checked again
    # with a step 100x shorter
    f0 = model(theta).freq_hz
    gap = np.min(np.abs(f0[:, None] - f0[None, :]) + np.diag(np.full(f0.size, np.inf)), axis=1)
    close = gap < 100 * h * scale
    assert np.count_nonzero(~close) >= f0.size // 2
    assert np.max(np.abs(fd - exact)[~close]) < 1e-5 * scale, name
    if close.any():
        h2 = h / 100
        up[name], dn[name] = theta[name] + h2, theta[name] - h2
        fd2 = (model(up).freq_hz - model(dn).freq_hz) / (2 * h2)
        assert np.max(np.abs(fd2 - exact)[close]) < 1e-4 * scale, name


def test_rotor_scaling_and_labels(model):
    a = model()
    b = model({"rotor_stiffness_scale": 1.1})
    rotor = np.array([lab.startswith("(") for lab in a.labels])
    assert rotor.any() and (~rotor).any()
    # only rotor-dominated modes get (m, n) labels; every mode stiffens, rotor modes most
    assert all(c == "rotor_out_of_plane" for c, r in zip(a.components, rotor, strict=True) if r)
    rel = b.freq_hz / a.freq_hz - 1
    assert np.all(rel > -1e-9) and np.all(rel < np.sqrt(1.1) - 1 + 1e-9)
    assert rel[rotor].mean() > rel[~rotor].mean()


def test_ritz_basis_reproduces_the_full_eigensolve(model, ritz):
    a, b = model(), ritz()
    np.testing.assert_allclose(b.freq_hz, a.freq_hz, rtol=1e-9)
    assert b.labels == a.labels and b.components == a.components
    a, b = model(ALL_ON), ritz(ALL_ON)
    err = np.max(np.abs(b.freq_hz / a.freq_hz - 1))
    print(f"Ritz basis ({ritz._ritz['V'].shape[1]} vectors) vs full eigensolve with every effect on: {err:.2e}")
    assert 0.0 <= err < 2e-3  # Rayleigh-Ritz: from above, second order in the change
    assert np.all(b.freq_hz >= a.freq_hz * (1 - 1e-9))


def test_ritz_sensitivities_are_exact_for_the_projected_model(ritz):
    theta = full_theta(ritz, ALL_ON)
    exact = ritz.frequency_sensitivities(theta, NAMES)
    for j, name in enumerate(NAMES):
        fd = central_difference(ritz, theta, name)
        assert np.max(np.abs(fd - exact[:, j])) < 1e-5 * np.max(np.abs(exact[:, j])), name


def test_ring_sector_stiffness_is_a_local_ring_change(model):
    """The outside-the-library change: symmetric, only on ring DOFs inside its sector, no rigid-motion
    energy, negative semi-definite below factor 1, and (factor - 1) times the sector's share of the
    rotor's own stiffness."""
    from oracle.fe.effects import ring_sector_stiffness

    m = model.model
    dk = ring_sector_stiffness(m, factor=0.3, theta_range=(-np.pi / 6, np.pi / 6))
    up = ring_sector_stiffness(m, factor=2.0, theta_range=(-np.pi / 6, np.pi / 6))
    assert abs(dk - dk.T).max() <= 1e-12 * abs(dk).max()
    assert abs(up / 1.0 - dk / -0.7).max() <= 1e-12 * abs(up).max()  # linear in factor - 1
    rows = np.unique(dk.tocoo().row)
    node = m.free[rows] // 3
    assert set(np.unique(m.node_component[node])) == {0}
    th = np.arctan2(m.coords[node, 1], m.coords[node, 0])
    assert np.all(np.abs(th) <= np.pi / 6 + 0.2)  # nodes of elements centred in the sector
    R = m.rigid_body_motions() if hasattr(m, "rigid_body_motions") else None
    if R is not None:
        assert np.abs(dk @ R).max() <= 1e-8 * abs(dk).max()
    x = np.random.default_rng(1).standard_normal(m.n_dof)
    assert x @ (dk @ x) < 0.0 < x @ (up @ x)
    # the adapter adds it to every evaluation: the ring softens, frequencies drop
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    soft = FEBrakeCalibrationModel(brake_model=m, n_modes=12, extra_k=dk)
    K0, _ = model.matrices()
    K1, _ = soft.matrices()
    assert abs((K1 - K0) - dk).max() <= 1e-12 * abs(K0).max()
    assert np.all(soft().freq_hz <= model().freq_hz * (1 + 1e-9))

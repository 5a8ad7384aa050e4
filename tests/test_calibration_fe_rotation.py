"""Rotor rotation as a candidate effect of the FE brake: the gyroscopic eigensolvers against an
analytic spinning mass, the rotor's gyroscopic and in-plane mass matrices, the Ritz basis against the
full quadratic eigensolve, exact sensitivities against finite differences, and the diagnosis of data
made with the rotor spinning."""

import math

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.fe import rotation as fr
from uqbrake.calibration.model import full_theta
from fd_helpers import central_difference

#: the speed factor of the synthetic data: s = 200 is Omega = 1481 rad/s (14,100 rpm) for the
#: study's 7.41 rad/s (10 km/h, 375 mm tyre); at the study's own speed the effect is ~1e-5 of the
#: frequencies, far below any measurement noise, so the test uses a magnitude the data can show
SPIN = 200.0
#: the second magnitude: 1.5 times SPIN, inside the candidate's bound 400. The shift grows about as
#: s^2 (spin softening): measured on this model (16 Ritz modes, coarse), the largest frequency shift
#: is 1.08 % at s = 200 (2 of 16 modes beyond 0.4 %) and 2.34 % at s = 300 (6 of 16), a clearly
#: different data set. A lower second speed is not used: at s = 120 the largest shift is 0.40 % and
#: at s = 100 0.28 %, one or two noise widths (0.2 %) on a single mode, too little to name the effect
SPIN_2 = 300.0


def test_spinning_point_mass_splits_by_the_spin():
    """A mass on isotropic springs in the rotating frame: omega = omega_0 -/+ Omega exactly."""
    m, k, Om = 2.0, 8.0e4, 37.0
    w0 = math.sqrt(k / m)
    K = (k - m * Om**2) * np.eye(2)
    M = m * np.eye(2)
    G = 2.0 * m * Om * np.array([[0.0, -1.0], [1.0, 0.0]])
    w, X = fr.gyroscopic_modes(K, M, G, 2)
    np.testing.assert_allclose(w, [w0 - Om, w0 + Om], rtol=1e-12)
    # travelling (circular) modes: |x| equal in x and y, a quarter period apart
    np.testing.assert_allclose(np.abs(X[0]), np.abs(X[1]), rtol=1e-10)


def test_sparse_solver_and_derivative_on_a_random_gyroscopic_system():
    rng = np.random.default_rng(3)
    n = 40
    A = rng.standard_normal((n, n))
    K = A @ A.T + n * np.eye(n)
    B = rng.standard_normal((n, n))
    M = B @ B.T / n + np.eye(n)
    C = rng.standard_normal((n, n))
    G = 0.5 * (C - C.T)
    w, X = fr.gyroscopic_modes(K, M, G, 5)
    ws, Xs = fr.sparse_gyroscopic_modes(sp.csr_matrix(K), sp.csr_matrix(M), sp.csr_matrix(G), 5)
    np.testing.assert_allclose(ws, w, rtol=1e-10)
    # the dense state-space eigenvalues agree
    Z = np.zeros((n, n))
    ev = np.linalg.eigvals(np.block([[Z, np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, G)]]))
    np.testing.assert_allclose(np.sort(ev.imag[ev.imag > 0])[:5], w, rtol=1e-9)
    # exact derivative against a central difference, for a change of K, M and G at once
    E = rng.standard_normal((n, n))
    dK, dM, dG = E + E.T, np.diag(rng.random(n)), 0.5 * (E - E.T)
    h = 1e-6
    up = fr.gyroscopic_modes(K + h * dK, M + h * dM, G + h * dG, 5)[0]
    dn = fr.gyroscopic_modes(K - h * dK, M - h * dM, G - h * dG, 5)[0]
    exact = fr.frequency_derivative(w, X, K, M, dK, dM, dG)
    np.testing.assert_allclose(exact, (up - dn) / (2 * h), rtol=1e-6, atol=1e-9)


pytest.importorskip("oracle.fe")


@pytest.fixture(scope="module")
def model():
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    return FEBrakeCalibrationModel(level="coarse", n_modes=16, basis="ritz")


def test_rotor_gyroscopic_and_in_plane_mass(model):
    m = model.model
    assert model.spin_rate == pytest.approx(m.spec["operating.rotation_sign"] * m.spec["operating.vehicle_speed"]
                                            / m.spec["operating.rolling_radius"], rel=1e-15)
    G1, Mxy, Mr = model._G_1, model._M_xy, model._M_r
    assert abs(G1 + G1.T).max() <= 1e-15 * abs(G1).max()
    comp = m.free % 3
    ex, ey, ez = ((comp == c).astype(float) for c in range(3))
    rotor_x_mass = ex @ (Mr @ ex)
    # a uniform in-plane velocity of the rotor feels the Coriolis force 2 Omega m_rotor across it
    assert ey @ (G1 @ ex) == pytest.approx(2.0 * rotor_x_mass, rel=1e-9)
    assert ex @ (G1 @ ex) == 0.0
    # the free rotor mass is most of the rotor's mass (the bolt circle is clamped)
    assert 0.8 * m.masses["rotor"] < rotor_x_mass <= m.masses["rotor"] * (1 + 1e-12)
    assert ex @ (Mxy @ ex) == pytest.approx(rotor_x_mass, rel=1e-12) and ez @ (Mxy @ ez) == 0.0
    # spin softening is in the stiffness, gyroscopic coupling separate, both off by default
    K0, _ = model.matrices()
    K1, _ = model.matrices({"rotor_rotation": SPIN})
    assert (abs((K0 - K1) - (SPIN * model.spin_rate) ** 2 * Mxy).max()
            <= 1e-9 * abs(Mxy).max() * (SPIN * model.spin_rate) ** 2)
    assert abs(model.gyroscopic()).max() == 0.0
    assert abs(model.gyroscopic({"rotor_rotation": SPIN}) - SPIN * model.spin_rate * G1).max() == 0.0


@pytest.mark.slow
def test_ritz_basis_reproduces_the_full_quadratic_eigensolve(model):
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    full = FEBrakeCalibrationModel(brake_model=model.model, n_modes=16)
    a, b = full({"rotor_rotation": SPIN}), model({"rotor_rotation": SPIN})
    a0 = model()
    err = np.max(np.abs(b.freq_hz / a.freq_hz - 1))
    shift = np.max(np.abs(a.freq_hz / a0.freq_hz - 1))
    print(f"rotor_rotation {SPIN}: largest shift {100 * shift:.2f} %, Ritz vs full quadratic eigensolve {err:.2e}")
    assert shift > 5e-3  # visible against 2e-3 noise
    assert err < 0.1 * shift
    # labels agree on every mode more than 0.5 % from its neighbours; within a closer cluster the
    # modes are hybrids whose dominant part is a coin toss (measured: an outer-pad / rotor (0,0)
    # pair at 1360.2 and 1362.0 Hz, 0.13 % apart, labelled (0,0) twice by the full solve and
    # outer_pad#2 + (0,0) by the Ritz solve)
    f = np.asarray(a.freq_hz)
    gap = np.diff(f) / f[:-1]
    isolated = np.r_[True, gap > 5e-3] & np.r_[gap > 5e-3, True]
    assert isolated.sum() >= 12
    assert ([lab for lab, k in zip(b.labels, isolated, strict=True) if k]
            == [lab for lab, k in zip(a.labels, isolated, strict=True) if k])


def test_rotation_sensitivities_match_finite_differences(model):
    theta = full_theta(model, {"rotor_rotation": SPIN, "rotor_density_scale": 1.02, "abutment_stiffness": 1.3,
                               "calliper_mass": 0.3, "thermal_gradient": 80.0})
    names = ["rotor_rotation", "rotor_density_scale", "rotor_stiffness_scale", "E_z", "abutment_stiffness",
             "calliper_mass", "thermal_gradient"]
    exact = model.frequency_sensitivities(theta, names)
    for j, name in enumerate(names):
        fd = central_difference(model, theta, name)
        scale = np.max(np.abs(exact[:, j]))
        print(f"{name}: max |df/dtheta| {scale:.4g} Hz/unit, max |exact - FD| {np.max(np.abs(fd - exact[:, j])):.3g}")
        assert scale > 0.0
        assert np.max(np.abs(fd - exact[:, j])) < 1e-5 * scale, name
    # at rest the derivative in the speed factor vanishes (frequencies are even in Omega)
    at_rest = model.frequency_sensitivities(full_theta(model), ["rotor_rotation"])
    assert np.max(np.abs(at_rest)) < 1e-9 * np.max(np.abs(exact[:, 0]))


def _check_spinning_rotor(model, spin, seed):
    """Data from the rotor spinning at ``spin`` times the study's speed (and a 5 % stiffer rotor),
    0.2 % frequency noise: the declared parameters cannot absorb it; rotor_rotation is ranked first,
    named, its speed factor recovered within its interval, the fitted modes at the noise level
    (chi-square passes) and the held-out modes predicted at least fourfold better."""
    from uqbrake.calibration import VERDICT_EFFECT, CalibrationProblem, diagnose, shape_map, synthesize

    truth = {"rotor_stiffness_scale": 1.05, "rotor_rotation": spin}
    meas = synthesize(model, truth, noise_rel=2e-3, shape_noise=0.01, seed=seed)
    smap = shape_map(meas, model.observation_points, model.observation_directions, tol=1e-9)
    problem = CalibrationProblem(model, meas, smap=smap, max_rel_gap=0.3)
    assert problem.reference_pairing.n_pairs >= 14, problem.reference_pairing.unpaired_measured
    d = diagnose(problem, holdout=4, top_k=2, max_effects=1)
    lo, hi = d.interval if d.chosen else (float("nan"), float("nan"))
    print(f"rotor_rotation = {spin}: verdict {d.text}; mean |error| nominal "
          f"{np.mean(np.abs(d.nominal.error_pct)):.3f} %, "
          f"declared fitted {np.mean(np.abs(d.baseline.fit.error_pct)):.3f} % (chi2 {d.baseline.fit.chi2:.1f} on "
          f"{d.baseline.fit.dof} dof), with the effect {np.mean(np.abs(d.final.error_pct)):.3f} % (chi2 "
          f"{d.final.chi2:.1f} on {d.final.dof} dof); interval [{lo:.1f}, {hi:.1f}]; held-out score "
          f"{d.baseline.cv.score:.2f} -> {d.chosen.cv.score if d.chosen else float('nan'):.2f}; ranking "
          + ", ".join(f"{sc.name} {sc.explained_chi2:.1f}" for sc in d.ranking))
    assert d.ranking[0].name == "rotor_rotation"
    assert d.verdict == VERDICT_EFFECT and d.effects == ("rotor_rotation",)
    assert lo <= spin <= hi, (lo, spin, hi)
    assert d.chosen.fit.p_value >= d.alpha
    assert d.chosen.cv.score < 0.25 * d.baseline.cv.score


def test_spinning_rotor_in_the_data_is_ranked_first_and_named(model):
    _check_spinning_rotor(model, SPIN, seed=1)


def test_spinning_rotor_at_another_speed_is_ranked_first_and_named(model):
    _check_spinning_rotor(model, SPIN_2, seed=2)

"""Friction-oscillator grid: frictionless spectrum, slope-law damping, LuGre states, Coulomb onset."""

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

from oracle.cea import solve_dense
from oracle.friction import CoulombFriction, LuGreFriction, VelocityDependentFriction
from oracle.lumped import (
    OscillatorGrid,
    critical_friction_by_cea,
    grid_dofs,
    grid_hoffmann_blocks,
    grid_laplacian,
    hoffmann_onset,
    oscillator_grid_qep,
)

VEL = VelocityDependentFriction(mu_s=0.45, mu_k=0.35, v_s=1.0)


def _hoffmann_kwargs(block):
    return {k: v for k, v in block.items() if k != "ell"}


def _match(a, b):
    """Pair two eigenvalue lists one-to-one by distance; returns a[i], b[j]."""
    i, j = linear_sum_assignment(np.abs(a[:, None] - b[None, :]))
    return a[i], b[j]


def test_laplacian_of_3x3_grid():
    L = grid_laplacian(3, 3)
    np.testing.assert_array_equal(L, L.T)
    np.testing.assert_array_equal(L.sum(axis=1), 0)
    # eigenvalues of the path P3 are 0, 1, 3; the grid's are their pairwise sums
    p3 = np.array([0.0, 1.0, 3.0])
    np.testing.assert_allclose(np.linalg.eigvalsh(L), np.sort((p3[:, None] + p3[None, :]).ravel()), atol=1e-12)
    assert np.diag(L).tolist() == [2, 3, 2, 3, 4, 3, 2, 3, 2]


@pytest.mark.parametrize("damped", [False, True])
def test_no_friction_no_instability(damped):
    grid = OscillatorGrid(c_x=2.0, c_y=2.0) if damped else OscillatorGrid()
    res = solve_dense(*oscillator_grid_qep(CoulombFriction(0.0), grid))
    assert res.n_modes == 18
    assert not res.unstable.any()
    if damped:
        assert res.growth_rate.max() < 0
    else:  # real parts are round-off only
        assert np.max(np.abs(res.growth_rate) / np.abs(res.eigenvalues)) < 1e-12


@pytest.mark.parametrize("seed", [0, 1])
def test_frictionless_spectrum_matches_symmetric_eigensolver(seed):
    grid = OscillatorGrid(stiffness_scatter=0.1)
    M, C, K = oscillator_grid_qep(CoulombFriction(0.0), grid, seed=seed)
    np.testing.assert_array_equal(K, K.T)
    omega = np.sqrt(sla.eigh(K, M, eigvals_only=True))
    res = solve_dense(M, C, K)
    np.testing.assert_allclose(res.omega, omega, rtol=1e-12)


def test_frictionless_spectrum_matches_laplacian_blocks():
    """Without scatter the grid is one Hoffmann block per Laplacian eigenvalue (an independent route)."""
    res = solve_dense(*oscillator_grid_qep(CoulombFriction(0.0)))
    omega = []
    for block in grid_hoffmann_blocks(OscillatorGrid()):
        Kb = np.array([[block["k11"], block["k12"]], [block["k21"], block["k22"]]])
        omega.extend(np.sqrt(np.linalg.eigvalsh(Kb) / block["m"]))
    np.testing.assert_allclose(res.omega, np.sort(omega), rtol=1e-12)
    assert 2000 < res.frequency_hz.min() and res.frequency_hz.max() < 3000  # as documented


def test_scatter_is_reproducible_and_seeded():
    grid = OscillatorGrid(stiffness_scatter=0.05)
    K1 = oscillator_grid_qep(VEL, grid, seed=42)[2]
    K2 = oscillator_grid_qep(VEL, grid, seed=np.random.default_rng(42))[2]
    K3 = oscillator_grid_qep(VEL, grid, seed=43)[2]
    np.testing.assert_array_equal(K1, K2)
    assert np.abs(K1 - K3).max() > 1e3
    # scatter stays inside its documented half-width
    K0 = oscillator_grid_qep(VEL, OscillatorGrid())[2]
    x = grid_dofs(grid)["x"]
    rel = np.abs(np.diag(K1)[x] - np.diag(K0)[x]) / (grid.k_x + grid.k_d / 2)
    assert rel.max() <= 0.05 + 1e-12


def test_velocity_law_single_oscillator_damping_is_exact():
    """1 x 1 grid with no inclined spring: K is triangular, the x mode is m s^2 + N0 mu' s + k_x."""
    grid = OscillatorGrid(n_rows=1, n_cols=1, k_d=0.0)
    res = solve_dense(*oscillator_grid_qep(VEL, grid))
    cf = grid.N0 * float(VEL.dmu_dv(grid.v0))
    assert cf < 0  # falling friction: negative damping
    lam_x = -cf / (2 * grid.m) + 1j * np.sqrt(grid.k_x / grid.m - (cf / (2 * grid.m)) ** 2)
    lam = res.eigenvalues[np.argmin(np.abs(res.eigenvalues - lam_x))]
    assert lam == pytest.approx(lam_x, rel=1e-12)
    assert res.unstable.sum() == 1  # the y mode is untouched: sigma = 0


def test_velocity_law_first_order_perturbation():
    """k_c = 0 keeps K symmetric; friction damping c_f on the x DOFs shifts each real part by
    -c_f sum_x phi^2 / 2 (phi mass-normalised).

    Since lambda(-c_f) = -conj(lambda(c_f)) for this real pencil, the second-order term is purely
    imaginary and the error in the real part is O(c_f^3): relative to the shift, O(c_f^2)."""
    grid = OscillatorGrid(k_c=0.0, stiffness_scatter=0.1)  # scatter separates the modes (gaps > 50 rad/s)
    M, C, K = oscillator_grid_qep(CoulombFriction(0.0), grid, seed=7)
    _, phi = sla.eigh(K, M)
    x = grid_dofs(grid)["x"]
    errors = []
    for dmu in (1e-2, 5e-3, 2.5e-3):
        law = VelocityDependentFriction(0.4 + dmu, 0.4, 1.0)
        cf = grid.N0 * float(law.dmu_dv(grid.v0))
        res = solve_dense(*oscillator_grid_qep(law, grid, seed=7))
        predicted = -cf * np.sum(phi[x] ** 2, axis=0) / 2
        assert np.all(predicted > 0)
        errors.append(np.abs(res.growth_rate - predicted).max() / np.abs(predicted).max())
    assert errors[0] < 1e-4
    # halving c_f quarters the relative error (measured ratios about 4.0)
    assert errors[0] / errors[1] > 3.5 and errors[1] / errors[2] > 3.5


def test_velocity_law_adds_negative_damping_below_coulomb_onset():
    grid = OscillatorGrid(c_x=2.0, c_y=2.0)
    mu0 = float(VEL.mu(grid.v0))
    assert mu0 < 0.4  # below the Coulomb onset of the grid
    assert not solve_dense(*oscillator_grid_qep(CoulombFriction(mu0), grid)).unstable.any()
    res = solve_dense(*oscillator_grid_qep(VEL, grid))
    assert res.unstable.sum() >= 9


def test_coulomb_onset_of_grid_is_smallest_hoffmann_block_onset():
    grid = OscillatorGrid()
    blocks = grid_hoffmann_blocks(grid)
    closed = min(hoffmann_onset(**_hoffmann_kwargs(b)) for b in blocks)
    found = critical_friction_by_cea(lambda mu: oscillator_grid_qep(CoulombFriction(mu), grid), 0.0, 1.0)
    assert found == pytest.approx(closed, rel=1e-8, abs=0)
    assert 0.3 <= found <= 0.6  # the documented, realistic range
    assert closed == pytest.approx(grid.k_d / (2 * grid.k_c), rel=1e-12)  # block ell = 3, as documented


def test_equal_damping_onset_of_grid():
    grid = OscillatorGrid(c_x=20.0, c_y=20.0)
    closed = min(hoffmann_onset(**_hoffmann_kwargs(b)) for b in grid_hoffmann_blocks(grid))
    found = critical_friction_by_cea(lambda mu: oscillator_grid_qep(CoulombFriction(mu), grid), 0.0, 1.0)
    assert found == pytest.approx(closed, rel=1e-7, abs=0)
    assert found > 0.4


def _lugre(sigma0):
    return LuGreFriction(mu_c=0.35, mu_s=0.45, v_s=1.0, sigma0=sigma0, sigma1=1.0, sigma2=0.01)


def test_lugre_grid_matrices_and_eliminated_problem():
    """Each CEA eigenvalue of the augmented LuGre grid solves the structural problem with the
    bristles eliminated, C_xx += N0 (H(lambda) - H(0))."""
    grid = OscillatorGrid(stiffness_scatter=0.05)
    law = _lugre(1e5)
    Ma, Ca, Ka = oscillator_grid_qep(law, grid, seed=3)
    assert Ma.shape == (27, 27)
    z = grid_dofs(grid, lugre=True)["z"]
    np.testing.assert_array_equal(Ma[z], 0.0)
    res = solve_dense(Ma, Ca, Ka)
    assert res.n_modes == 18
    M, C, K = oscillator_grid_qep(law, grid, seed=3, lugre_states=False)
    x = grid_dofs(grid)["x"]
    lin = law.linearize(grid.v0)
    for lam in res.eigenvalues:
        Cl = C.astype(complex)
        Cl[x, x] += grid.N0 * (lin.transfer(lam) - lin.dc_gain)
        s = np.linalg.svd(lam**2 * M + lam * Cl + K, compute_uv=False)
        assert s[-1] / s[0] < 1e-11


def test_lugre_fast_bristles_approach_slope_law():
    """b = sigma0 v0 / g grows with sigma0; the gap to the slope-law grid falls like 1/sigma0."""
    grid = OscillatorGrid(stiffness_scatter=0.05)
    gaps = []
    for sigma0 in (1e7, 1e8, 1e9):
        law = _lugre(sigma0)
        aug = solve_dense(*oscillator_grid_qep(law, grid, seed=3)).eigenvalues
        slope = solve_dense(*oscillator_grid_qep(law, grid, seed=3, lugre_states=False)).eigenvalues
        a, b = _match(aug, slope)
        gaps.append(np.abs(a - b).max() / np.abs(slope.real).max())
    assert gaps[-1] < 1e-4
    np.testing.assert_allclose(np.array(gaps[:-1]) / np.array(gaps[1:]), 10.0, rtol=0.05)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n_rows=0), r"n_rows must be an integer >= 1, got 0"),
        (dict(n_cols=2.5), r"n_cols must be an integer >= 1, got 2\.5"),
        (dict(m=-1.0), r"mass m must be > 0, got -1\.0"),
        (dict(k_c=-5.0), r"k_c must be >= 0, got -5\.0"),
        (dict(v0=0.0), r"v0 must be > 0 .*, got 0\.0"),
        (dict(stiffness_scatter=1.0), r"stiffness_scatter must lie in \[0, 1\), got 1\.0"),
    ],
)
def test_grid_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        OscillatorGrid(**kwargs)


def test_non_square_grid_sizes():
    grid = OscillatorGrid(n_rows=2, n_cols=4)
    M, C, K = oscillator_grid_qep(VEL, grid)
    assert M.shape == (16, 16)
    assert len(grid_hoffmann_blocks(grid)) == 8

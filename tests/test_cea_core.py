"""CEA core: analytic eigenvalues, full-space vs dense vs projection on non-symmetric systems."""

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.cea import (
    CEAResult,
    match_eigenvalues,
    projection_convergence,
    real_modes,
    solve_cea,
    solve_dense,
    solve_full,
    solve_projection,
)
from oracle.factorize import cholmod_available, lu_factor, spd_factor


def oscillators(k, m, c):
    """Decoupled oscillators: eigenvalues -c/2m +- i sqrt(k/m - (c/2m)^2) exactly."""
    k, m, c = map(np.asarray, (k, m, c))
    lam = -c / (2 * m) + 1j * np.sqrt(k / m - (c / (2 * m)) ** 2)
    return sp.diags(m), sp.diags(c), sp.diags(k), np.sort_complex(lam)


def random_friction_system(n, seed, mu=0.6, n_contacts=8):
    """A brake-like test system: SPD chain stiffness with lightly coupled random springs, a
    friction stiffness that couples a few "tangential" DOFs to "normal" ones (non-symmetric,
    local, as contact friction is) and light Rayleigh damping (sparse)."""
    rng = np.random.default_rng(seed)
    main = 2.0 + rng.uniform(0, 1.0, n)
    off = -1.0 * np.ones(n - 1)
    Ks = sp.diags([off, main, off], [-1, 0, 1]).tolil() * 1e7
    t = rng.choice(n - 1, size=n_contacts, replace=False)
    Kf = sp.lil_matrix((n, n))
    for i in t:  # tangential force on DOF i from normal displacement of DOF i+1 (mu * k_contact)
        Kf[i, i + 1] += mu * 2e7
    K = (Ks + Kf).tocsr()
    M = sp.diags(rng.uniform(0.5, 1.5, n))
    C = 1e-8 * Ks + 0.5 * M
    return M.tocsr(), sp.csr_matrix(C), K


def test_dense_matches_analytic_oscillators():
    M, C, K, lam = oscillators([4.0e6, 9.0e6, 1.6e7], [1.0, 2.0, 0.5], [10.0, 0.0, 30.0])
    r = solve_dense(M, C, K)
    np.testing.assert_allclose(np.sort_complex(r.eigenvalues), lam, rtol=1e-12)
    np.testing.assert_allclose(r.damping_ratio, -r.eigenvalues.real / np.abs(r.eigenvalues))
    assert not r.unstable.any()  # the undamped oscillator (real part 0 up to round-off) is not flagged
    assert r.residuals.max() < 1e-13


def test_full_matches_analytic_and_finds_each_eigenvalue_once():
    n = 40
    k = np.linspace(1.0, 40.0, n) ** 2 * (2 * np.pi * 100) ** 2  # 100 Hz ... 4 kHz
    M, C, K, lam = oscillators(k, np.ones(n), 0.5 * np.ones(n))
    r = solve_full(M, C, K, fmin=250.0, fmax=2050.0, k=4, max_k=8)  # forces splits
    f = lam.imag / 2 / np.pi
    expected = lam[(f >= 250.0) & (f <= 2050.0)]
    assert r.n_modes == expected.size  # exactly once: no duplicates from neighbouring bands
    np.testing.assert_allclose(r.eigenvalues, np.sort_complex(expected), rtol=1e-10)
    assert r.diagnostics["n_splits"] > 0


def test_full_vs_dense_on_random_nonsymmetric_system():
    M, C, K = random_friction_system(150, seed=3)
    d = solve_dense(M, C, K, fmin=100.0, fmax=700.0)
    for width in (None, 150.0):
        r = solve_full(M, C, K, fmin=100.0, fmax=700.0, band_width_hz=width)
        assert r.n_modes == d.n_modes
        # both are backward stable (residuals ~1e-14): eigenvalues agree to ~1e-12 |lambda|
        np.testing.assert_allclose(r.eigenvalues, d.eigenvalues, rtol=1e-9)
        assert r.residuals.max() < 1e-10
    assert d.unstable.any() and not d.unstable.all()  # the test system has both kinds


def test_full_is_seed_reproducible_and_band_list_checked():
    M, C, K = random_friction_system(80, seed=1)
    a = solve_full(M, C, K, fmax=500.0, seed=7)
    b = solve_full(M, C, K, fmax=500.0, seed=7)
    assert np.array_equal(a.eigenvalues, b.eigenvalues)
    with pytest.raises(ValueError, match="overlap"):
        solve_full(M, C, K, bands=[(0, 200), (150, 300)], fmax=None)
    with pytest.raises(ValueError, match="fmin"):
        solve_full(M, C, K, fmin=300.0, fmax=200.0)


def test_projection_converges_to_full_on_random_system():
    """Real parts converge slower than frequencies; with the whole space both are exact."""
    M, C, K = random_friction_system(150, seed=3)
    ref = solve_full(M, C, K, fmin=0.0, fmax=600.0)
    rows = projection_convergence(M, C, K, [40, 80, 149], reference=ref, fmax=600.0)
    # a basis of n - 1 real modes spans nearly the whole space: converged (frequency 1e-3,
    # real part 5 %) and every reference mode is matched
    last = rows[-1]
    assert last.n_matched == last.n_ref and last.converged
    assert not rows[0].converged  # 40 modes cannot hold the 46 modes of the band
    errs = [r.max_real_abs_err for r in rows]
    assert errs[-1] < errs[1] < errs[0]
    assert rows[-1].unstable_found == rows[-1].unstable_ref > 0


def test_projection_with_full_basis_equals_dense():
    M, C, K = random_friction_system(60, seed=5)
    d = solve_dense(M, C, K, fmax=400.0)
    p = solve_projection(M, C, K, n_modes=59, enrich="static", fmax=400.0)
    assert p.diagnostics["basis_size"] == 60
    i, j = match_eigenvalues(d.eigenvalues, p.eigenvalues)
    assert i.size == d.n_modes == p.n_modes
    np.testing.assert_allclose(p.eigenvalues[j], d.eigenvalues[i], rtol=1e-8)


def test_static_enrichment_reduces_real_part_error():
    M, C, K = random_friction_system(200, seed=11)
    ref = solve_full(M, C, K, fmin=0.0, fmax=300.0)
    plain = projection_convergence(M, C, K, [60], reference=ref, fmax=300.0)[0]
    rich = projection_convergence(M, C, K, [60], reference=ref, fmax=300.0, enrich="static")[0]
    assert rich.max_real_abs_err < 0.5 * plain.max_real_abs_err


def test_real_modes_mass_normalised_and_backends_agree():
    M, C, K = random_friction_system(500, seed=2)
    b1 = real_modes(K, M, 12, backend="superlu")
    Phi = b1.vectors
    np.testing.assert_allclose(Phi.T @ (M @ Phi), np.eye(12), atol=1e-10)
    import scipy.linalg as sla

    Ks = (0.5 * (K + K.T)).toarray()
    w2 = sla.eigh(Ks, M.toarray(), eigvals_only=True, subset_by_index=[0, 11])
    np.testing.assert_allclose(b1.omega2, w2, rtol=1e-9)
    if cholmod_available():
        b2 = real_modes(K, M, 12, backend="cholmod")
        np.testing.assert_allclose(b2.omega2, b1.omega2, rtol=1e-10)
        assert b2.diagnostics["backend"] == "cholmod"


def test_real_modes_with_a_given_factor_are_the_same_bits():
    from oracle.cea.realmodes import shifted_factor

    M, C, K = random_friction_system(500, seed=3)
    F = shifted_factor(K, M, 50.0)
    a = real_modes(K, M, 20)
    b = real_modes(K, M, 20, factor=F)
    c = real_modes(K, M, 30, factor=F)  # the same factor again, for a larger request
    assert not a.diagnostics["factor_reused"] and b.diagnostics["factor_reused"]
    np.testing.assert_array_equal(a.omega2, b.omega2)
    np.testing.assert_array_equal(a.vectors, b.vectors)
    np.testing.assert_allclose(c.omega2[:20], a.omega2, rtol=1e-10)
    small = shifted_factor(K[:100, :100], M[:100, :100], 50.0)
    with pytest.raises(ValueError, match="factor is of size 100, the problem of size 500"):
        real_modes(K, M, 20, factor=small)


def test_mode_growth_factorises_once(monkeypatch):
    """The nominal-mode growth (40 modes, then 1.5x + 8 until the last is above the cut-off)
    factorises K_s - sM once for all its ARPACK runs, and ends with what one request of the
    final size gives."""
    from types import SimpleNamespace

    import oracle.fe.realisation as rl

    M, C, K = random_friction_system(1500, seed=4)
    calls = []
    real = rl.shifted_factor
    monkeypatch.setattr(rl, "shifted_factor", lambda *a, **k: calls.append(1) or real(*a, **k))
    model = SimpleNamespace(M=M, n_dof=M.shape[0])
    f40 = real_modes(K, M, 40).frequency_hz[-1]
    fcut = 1.01 * real_modes(K, M, 100).frequency_hz[-1]  # needs 40 -> 68 -> 110
    basis, F = rl._grow_basis(model, K, fcut, 50.0, 40)
    assert f40 < fcut and basis.n_modes == 110 and basis.frequency_hz[-1] >= fcut
    assert len(calls) == 1
    direct = real_modes(K, M, 110, factor=F)
    np.testing.assert_array_equal(basis.omega2, direct.omega2)


@pytest.mark.parametrize("backend", ["superlu", "cholmod"])
def test_spd_factor_solves(backend):
    if backend == "cholmod" and not cholmod_available():
        pytest.skip("scikit-sparse not installed (pure-scipy fallback is tested)")
    M, C, K = random_friction_system(300, seed=4)
    A = (0.5 * (K + K.T)).tocsc()
    F = spd_factor(A, backend=backend)
    b = np.random.default_rng(0).standard_normal((300, 3))
    np.testing.assert_allclose(A @ F.solve(b), b, rtol=1e-9, atol=1e-9)


def test_lu_factor_singular_message():
    A = sp.csc_matrix(np.array([[1.0, 0.0], [0.0, 0.0]]))
    with pytest.raises(ValueError, match="singular|failed"):
        lu_factor(A)


def test_input_validation_messages():
    M = sp.eye(3)
    with pytest.raises(ValueError, match=r"stiffness matrix K has shape \(2, 2\), expected \(3, 3\)"):
        solve_cea(M, None, sp.eye(2), method="dense")
    bad = sp.eye(3).tolil()
    bad[1, 1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        solve_cea(M, None, bad, method="dense")
    with pytest.raises(ValueError, match="method must be one of"):
        solve_cea(M, None, M, method="qz")
    with pytest.raises(ValueError, match="needs fmax"):
        solve_cea(sp.eye(10), None, sp.eye(10), method="full")
    with pytest.raises(ValueError, match="n_modes"):
        solve_cea(sp.eye(10), None, sp.eye(10), method="projection", fmax=1.0)


def test_result_record_validation_and_unstable_tolerance():
    with pytest.raises(ValueError, match="positive-frequency"):
        CEAResult(np.array([1 - 1j]), np.ones((2, 1)), np.zeros(1), "dense")
    r = CEAResult(np.array([1e-12 + 1e3j, 5.0 + 2e3j]), np.ones((2, 2)), np.zeros(2), "dense")
    # 1e-12 is round-off next to |lambda| = 1e3; 5/2e3 = 2.5e-3 is a real growth rate
    assert r.unstable.tolist() == [False, True]
    assert r.eigenvalues.flags.writeable is False
    sub = r.select(r.unstable)
    assert sub.n_modes == 1 and sub.frequency_hz[0] == pytest.approx(2e3 / (2 * np.pi))
    d = r.to_dict()
    assert set(d["eigenvalues"][0]) == {"freq_hz", "real", "imag", "damping_ratio", "unstable", "residual"}

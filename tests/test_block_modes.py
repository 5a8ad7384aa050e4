"""Block shift-invert Lanczos (oracle/cea/block_modes.py) against dense references and ARPACK."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from oracle.cea.block_modes import modes_below
from oracle.cea.realmodes import real_modes


def _chain(n: int, rng: np.random.Generator):
    """A free-free spring chain with random masses and stiffnesses (one rigid-body mode) [SI]."""
    k = rng.uniform(0.5, 2.0, n - 1) * 1e6
    K = sp.diags([np.r_[k, 0] + np.r_[0, k], -k, -k], [0, 1, -1]).tocsr()
    M = sp.diags(rng.uniform(0.5, 2.0, n)).tocsr()
    return K, M


@pytest.mark.parametrize("block", [1, 7, 32])
def test_every_mode_below_the_cut_and_the_first_above_as_the_dense_solver(block):
    """A 900-DOF chain: all 61 modes below the cut (the rigid-body mode included) and the first above,
    frequencies to 1e-9 relative and the same M-orthonormal shapes (up to sign), whatever the block."""
    K, M = _chain(900, np.random.default_rng(3))
    w2, V = sla.eigh(K.toarray(), M.toarray())
    fcut = (w2[60] * w2[61]) ** 0.25 / (2 * np.pi)
    nb = int(np.sum(w2 <= (2 * np.pi * fcut) ** 2))
    assert nb == 61
    out = modes_below(K, M, fcut, shift_hz=5.0, block=block)
    assert out.n_modes == nb + 1
    f_ref = np.sqrt(np.clip(w2[:nb + 1], 0, None)) / (2 * np.pi)
    np.testing.assert_allclose(out.frequency_hz[1:], f_ref[1:], rtol=1e-9)
    assert abs(out.omega2[0]) < 1e-6 * w2[1]
    X = out.vectors
    np.testing.assert_allclose(X.T @ (M @ X), np.eye(nb + 1), atol=1e-10)
    cos = np.abs(np.sum(X[:, 1:] * (M @ V[:, 1:nb + 1]), axis=0))
    assert np.abs(cos - 1).max() < 1e-8
    d = out.diagnostics
    assert d["max_residual"] <= 1e-12 and d["max_true_residual"] < 1e-8 and d["solver"] == "block_lanczos"


def test_doublets_are_found_in_full():
    """Repeated eigenvalues (two identical uncoupled chains: every mode a doublet) are found with
    their multiplicity, with a block of 1 as with a block of 8."""
    K1, M1 = _chain(300, np.random.default_rng(5))
    K, M = sp.block_diag([K1, K1]).tocsr(), sp.block_diag([M1, M1]).tocsr()
    w2 = sla.eigh(K1.toarray(), M1.toarray(), eigvals_only=True)
    fcut = (w2[25] * w2[26]) ** 0.25 / (2 * np.pi)
    nb = int(np.sum(w2 <= (2 * np.pi * fcut) ** 2))
    for block in (1, 8):
        out = modes_below(K, M, fcut, shift_hz=5.0, block=block)
        assert out.n_modes >= 2 * nb
        f = out.frequency_hz[:2 * nb]
        ref = np.repeat(np.sqrt(np.clip(w2[:nb], 0, None)) / (2 * np.pi), 2)
        np.testing.assert_allclose(f[2:], ref[2:], rtol=1e-9)


def test_same_modes_as_arpack_on_the_small_fe_brake():
    """On the small FE brake mesh (tests/fe_helpers.py): the modes below 10 kHz of block Lanczos and of
    ARPACK agree to 1e-10 in frequency and span the same space; the same seed gives the same bits."""
    from fe_helpers import small_spec

    from oracle.fe.model import build_model
    from oracle.fe.realisation import realisation_matrices

    model = build_model(small_spec())
    K = realisation_matrices(model, {}, None)["K"]
    fcut = 10_000.0
    a = real_modes(K, model.M, 120, shift_hz=50.0)
    nb = int(np.sum(a.frequency_hz <= fcut))
    assert 20 < nb < 110
    b = modes_below(K, model.M, fcut, shift_hz=50.0, block=16)
    np.testing.assert_allclose(b.frequency_hz[:nb + 1], a.frequency_hz[:nb + 1], rtol=1e-10, atol=1e-6)
    c = np.linalg.svd(a.vectors[:, :nb].T @ (model.M @ b.vectors[:, :nb]), compute_uv=False)
    assert np.abs(c - 1).max() < 1e-9
    again = modes_below(K, model.M, fcut, shift_hz=50.0, block=16)
    np.testing.assert_array_equal(again.vectors, b.vectors)


def test_bad_input_and_no_convergence_are_refused():
    K, M = _chain(200, np.random.default_rng(1))
    with pytest.raises(ValueError, match="block must be >= 1"):
        modes_below(K, M, 100.0, block=0)
    with pytest.raises(ValueError, match="fcut_hz must be > 0"):
        modes_below(K, M, -1.0)
    with pytest.raises(ValueError, match="expected equal square shapes"):
        modes_below(K[:100, :100], M, 100.0)
    with pytest.raises(RuntimeError, match="not converged"):
        modes_below(K, M, 40.0, block=2, max_vectors=6)

r"""Every real mode below a cut-off by block shift-invert Lanczos: the nominal modes of a large mesh.

ARPACK (:func:`oracle.cea.realmodes.real_modes`) applies the shift-invert operator
:math:`A^{-1}M`, :math:`A = K_s - sM`, to one vector at a time and wants the number of modes in
advance. Here the operator is applied to a block of ``b`` vectors at once (a sparse solve with
``b`` right-hand sides costs little more than one: :data:`BLOCK`), and the Krylov space grows block
by block, restarted from its best Ritz vectors when it holds :data:`SPACE` vectors, until every
Ritz pair below the cut-off, and the first one above it, has converged:

1. :math:`Q_0` random (seeded ``Generator``), M-orthonormal;
2. :math:`X = A^{-1}MQ_j`; its coefficients on every earlier block are the projected operator's
   column :math:`H_{:,j} = Q^TMX` (two passes of M-orthogonalisation, both added to ``H``); the
   rest, M-orthonormalised, is :math:`Q_{j+1}B_{j+1}`;
3. Ritz pairs of :math:`H` (symmetric: the operator is self-adjoint in the M inner product),
   :math:`\theta_i, z_i`, :math:`\omega_i^2 = s + 1/\theta_i`; the residual of :math:`y_i = Qz_i`
   is :math:`\|A^{-1}My_i - \theta_iy_i\|_M = \|B_{j+1}z_{i,\mathrm{last}}\|` (the Krylov
   relation, no product of size ``n``);
4. stop when every pair with :math:`\omega_i^2 \le \omega_{cut}^2` and the next one above have
   relative residuals :math:`\le` ``tol`` (Lanczos converges from the end of the spectrum nearest
   the shift, so a mode below the cut that was missed would show as an unconverged pair below
   the converged one above it);
5. when the space is full, *thick restart* (Wu and Simon 2000): keep the Ritz vectors wanted and a
   quarter as many beyond (at least a block), ``H`` becomes their diagonal of Ritz values, and the
   residual block :math:`Q_{j+1}` continues the Krylov relation.

The modes returned are the converged pairs up to and including the first above the cut, M-normalised
exactly; their true relative residuals :math:`\|K\varphi - \omega^2M\varphi\| / (\|K\varphi\| +
(|\omega^2| + |s|)\|M\varphi\|)` are in the diagnostics (one sparse product with the modes). Full
reorthogonalisation keeps ``Q`` M-orthonormal to round-off, so no spurious copies of converged modes
appear.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse as sp

from oracle.cea.realmodes import ModalBasis, shifted_factor, symmetric_part
from oracle.linalg import sparse_times_dense

__all__ = ["modes_below", "BLOCK", "TOL", "SPACE"]

#: right-hand sides per block. Default mesh (80,922 DOF, 2 threads, 167 modes to 20 kHz): a CHOLMOD
#: solve costs 92.6 ms for one right-hand side and 13-15 ms per right-hand side for 16 to 128; block
#: Lanczos took 31.8 s (608 solves) with blocks of 16, 37.5 s (992) with 32, 60.9 s (1728) with
#: 64, against 237-276 s for ARPACK's growing requests (timed apart); back to back, coarse mesh 8.8 s
#: against 23.7 s
BLOCK = 16
#: relative residual of the operator's Ritz pairs at which a mode counts as converged
TOL = 1e-12
#: Krylov vectors held before a restart (fine mesh: two 484k x 512 arrays, 4 GB)
SPACE = 512


def _m_orthonormal(X: np.ndarray, M: sp.spmatrix, drop: float = 1e-10):
    """``(Q, B)`` with ``X = Q B`` (columns spanning ``X``'s range, ``Q^T M Q = I``), from the M-Gram's
    eigendecomposition; directions with Gram eigenvalue below ``drop`` times the largest are left out."""
    MX = sparse_times_dense(M, X)
    G = X.T @ MX
    ev, U = np.linalg.eigh(0.5 * (G + G.T))
    keep = ev > drop * ev.max()
    Ui = U[:, keep] / np.sqrt(ev[keep])[None, :]
    return X @ Ui, MX @ Ui, (U[:, keep] * np.sqrt(ev[keep])[None, :]).T


def modes_below(K, M, fcut_hz: float, *, shift_hz: float = 50.0, factor=None, block: int = BLOCK, tol: float = TOL,
                rng: np.random.Generator | None = None, space: int = SPACE, max_vectors: int | None = None,
                progress=None) -> ModalBasis:
    """Every real mode of :math:`(K_s, M)` below ``fcut_hz`` and the first above it.

    Parameters
    ----------
    K, M : sparse, shape (n, n)
        Stiffness (its symmetric part is used) [N/m] and mass [kg].
    fcut_hz : float [Hz]
        Cut-off.
    shift_hz : float [Hz]
        Shift :math:`s = -(2\\pi f_s)^2` of :math:`A = K_s - sM`.
    factor : oracle.factorize.Factor, optional
        :func:`~oracle.cea.realmodes.shifted_factor` of the same problem (else made here).
    block : int
        Vectors per block (``1 <= block``).
    tol : float
        Relative residual of the operator's Ritz pairs at convergence.
    rng : numpy.random.Generator, optional
        Start block (default: ``numpy.random.default_rng(0)``, so the same inputs give the same bits).
    space : int
        Largest Krylov space held (RAM: two ``n x space`` float64 arrays); when it is full the
        space restarts from its best Ritz vectors. Grown where the modes wanted need more.
    max_vectors : int, optional
        Operator applications (right-hand sides) before giving up (default ``max(40 space, 4000)``).
    progress : callable, optional
        ``progress(stage: str)`` after each block.

    Returns
    -------
    ModalBasis
        Modes in increasing order; ``diagnostics``: ``backend``, ``shift_hz``, ``block``, ``space``,
        ``n_solves`` (right-hand sides), ``n_restarts``, ``max_residual`` (operator, relative),
        ``max_true_residual`` (:math:`\\|K\\varphi - \\omega^2 M\\varphi\\|` over
        :math:`\\|K\\varphi\\| + (|\\omega^2| + |s|)\\|M\\varphi\\|`), ``t_factor_s``, ``t_total_s``.

    Raises
    ------
    ValueError
        On a bad ``block``, ``fcut_hz`` or shapes.
    RuntimeError
        Where ``max_vectors`` operator applications leave the modes below the cut unconverged.
    """
    t0 = time.perf_counter()
    M = sp.csr_matrix(M)
    Ks = symmetric_part(K)
    n = M.shape[0]
    if Ks.shape != (n, n):
        raise ValueError(f"K has shape {Ks.shape}, M {M.shape}; expected equal square shapes")
    if not block >= 1:
        raise ValueError(f"block must be >= 1, got {block}")
    if not fcut_hz > 0:
        raise ValueError(f"fcut_hz must be > 0, got {fcut_hz}")
    s = -((2 * np.pi * shift_hz) ** 2)
    if factor is None:
        factor = shifted_factor(Ks, M, shift_hz, symmetrize=False)
    elif factor.n != n:
        raise ValueError(f"factor is of size {factor.n}, the problem of size {n}")
    t_fac = time.perf_counter() - t0
    rng = np.random.default_rng(0) if rng is None else rng
    block = min(block, n - 1)
    space = min(max(int(space), 3 * block), n - 1)
    max_vectors = max(40 * space, 4000) if max_vectors is None else int(max_vectors)
    say = progress or (lambda _s: None)
    w2cut = (2 * np.pi * fcut_hz) ** 2
    # the Krylov space and its mass products, column blocks of two Fortran-order arrays
    Q, MQ = np.empty((n, space), order="F"), np.empty((n, space), order="F")
    q0, mq0, _ = _m_orthonormal(rng.standard_normal((n, block)), M)
    d = q0.shape[1]
    Q[:, :d], MQ[:, :d] = q0, mq0
    b = d  # width of the last block
    H = np.zeros((0, 0))
    solves = restarts = 0
    while True:
        X = np.asarray(factor.solve(MQ[:, d - b:d])).reshape(n, b)
        solves += b
        Hcol = np.zeros((d, b))
        for _pass in range(2):  # full M-orthogonalisation against the space, twice
            c = MQ[:, :d].T @ X
            X -= Q[:, :d] @ c
            Hcol += c
        Hn = np.zeros((d, d))
        Hn[:d - b, :d - b] = H
        # the last block's column and, the operator being self-adjoint, its transpose as the row
        Hn[:d - b, d - b:] = Hcol[:d - b]
        Hn[d - b:, :d - b] = Hcol[:d - b].T
        Hn[d - b:, d - b:] = 0.5 * (Hcol[d - b:] + Hcol[d - b:].T)
        H = Hn
        Qn, MQn, B = _m_orthonormal(X, M)
        del X
        theta, Z = np.linalg.eigh(H)
        theta, Z = theta[::-1], Z[:, ::-1]  # largest theta: nearest the shift, lowest omega^2
        w2 = s + 1.0 / theta
        res = np.linalg.norm(B @ Z[d - b:], axis=0) / np.abs(theta)
        below = np.flatnonzero(w2 <= w2cut)
        nxt = below[-1] + 1 if below.size else 0
        want = np.arange(min(nxt + 1, d))
        done = nxt < d and np.all(res[want] <= tol) and np.all(theta[want] > 0)
        say(f"block Lanczos: {solves} solves, {below.size} below the cut, largest residual {res[want].max():.1e}")
        if done:
            break
        bn = Qn.shape[1]
        if solves >= max_vectors or bn == 0:
            raise RuntimeError(f"block Lanczos: {solves} solves (max_vectors {max_vectors}) and "
                               f"{np.sum(res[want] > tol)} of the {want.size} modes up to the first above "
                               f"{fcut_hz:g} Hz not converged to {tol:g} (largest residual {res[want].max():.2e}); "
                               "expected convergence")
        if d + bn > space:
            # thick restart: keep the Ritz vectors wanted and a quarter as many beyond (at least a
            # block); the residual block continues the Krylov relation
            k = min(want.size + max(block, want.size // 4), d)
            if k + 2 * bn > space:  # more modes wanted than the space holds: grow it
                space = k + 4 * bn
                Q2, MQ2 = np.empty((n, space), order="F"), np.empty((n, space), order="F")
                Q2[:, :d], MQ2[:, :d] = Q[:, :d], MQ[:, :d]
                Q, MQ = Q2, MQ2
                del Q2, MQ2
            Y = Q[:, :d] @ Z[:, :k]
            Q[:, :k] = Y
            Y = MQ[:, :d] @ Z[:, :k]
            MQ[:, :k] = Y
            del Y
            H = np.diag(theta[:k])
            d = k
            restarts += 1
        Q[:, d:d + bn], MQ[:, d:d + bn] = Qn, MQn
        d += bn
        b = bn
    k = want.size
    V = Q[:, :d] @ Z[:, :k]
    del Q, MQ
    order = np.argsort(w2[:k])
    w2, V = w2[:k][order], V[:, order]
    MV = sparse_times_dense(M, V)
    nrm = np.sqrt(np.einsum("ij,ij->j", V, MV))[None, :]
    V /= nrm
    MV /= nrm
    KV = sparse_times_dense(Ks, V)
    true = np.linalg.norm(KV - MV * w2[None, :], axis=0) / np.maximum(
        np.linalg.norm(KV, axis=0) + (np.abs(w2) + abs(s)) * np.linalg.norm(MV, axis=0), 1e-300)
    return ModalBasis(vectors=np.ascontiguousarray(V), omega2=w2, diagnostics={
        "backend": factor.backend, "shift_hz": shift_hz, "block": int(block), "space": int(space),
        "n_solves": int(solves), "n_restarts": int(restarts), "max_residual": float(res[want].max()),
        "max_true_residual": float(true.max()), "t_factor_s": t_fac, "t_total_s": time.perf_counter() - t0,
        "solver": "block_lanczos"})

r"""Out-of-core build of the fixed static basis (:mod:`oracle.fe.static_basis`) for large meshes.

The in-RAM build holds the right-hand sides ``F``, their solves ``S`` and ``T, MT, K_0T`` (each
``n`` x ~``N`` float64) at once: 11 GB apiece on the fine mesh (484k DOFs, 2795 corrections). This
module computes the same basis and reduced forms, but streams the tall arrays through block-major
files on disk (:class:`oracle.fe.block_file.BlockFile`: a row block is one contiguous read, a
column chunk one run per block) and keeps only ``O(n x chunk) + O(row_block x N) + O(N^2)`` in
RAM. It forms no tall product but ``S`` and ``MS``: every tall array a reduced form needs is a
combination of six *atoms*,

.. math::

    T' = [\Phi,\; SW], \qquad MT' = [M\Phi,\; MS\,W], \qquad
    K_0T' = [K_0\Phi,\; (F - A\Phi Y + s\,MS)\,W],

with :math:`A = K_0 - sM` the factorised matrix, :math:`S = A^{-1}F - \Phi Y` the solves with
the nominal modes projected out (``Y``: the accumulated projection coefficients, so that
:math:`AS = F - A\Phi Y` exactly) and ``W`` the rank cut of the corrections' M-Gram. ``F`` lives
on the lining and pair DOFs ``P`` only, so its products are ``p``-row products. Hence

1. *solves*, per column chunk: right-hand sides (their rows ``P`` kept), :math:`A^{-1}F`,
   :math:`\Phi` projected out twice (``Y`` accumulated), ``S`` and ``MS`` written to disk;
2. *Gram*, per row block: the Gram of the atoms :math:`U = [\Phi, M\Phi, K_0\Phi, S, MS]` per
   energy group (one symmetric rank-k update each; their sum is the whole Gram), and the rows of
   ``S``, ``MS`` at ``P`` and the observation DOFs;
3. *reduced forms*: with ``F``'s Grams on the rows ``P``, every reduced form is
   :math:`C_X^T\,\mathcal{G}\,C_Y` for small coefficient matrices ``C`` (``N^2``-sized algebra):
   the M-Gram of ``T'`` and its Cholesky factor ``L``, ``K_fixed`` (:math:`T'^TK_0T'` less the
   lining and contact part on ``P``), ``H_MM, H_MK, H_KK, H_TT``, the group Grams and the rows at
   ``P``, the pairs and the observation DOFs, all mapped to the M-orthonormal :math:`T = T'L^{-T}`;
4. ``T`` itself, :math:`[\Phi, S]\,\hat W` with :math:`\hat W = \mathrm{diag}(I, W)L^{-T}`, kept
   as its factors (:class:`oracle.fe.combined_basis.CombinedBasis`: ``S`` stays in its block file,
   and products and rows of ``T`` are formed on request; nothing per realisation asks).

The in-RAM build forms :math:`MT`, :math:`K_0T` and their Grams directly and re-orthonormalises the
formed basis; the two agree to round-off and the rank cut (``tests/test_fe_static_basis.py``
compares both builds on a small mesh: Ritz values to 2e-10, complex modes to 1e-11). The reduced
forms here are those of the exact M-orthonormal coordinates; the tall ``T``, combined from ``S``,
is M-orthonormal only to about 1e-6 (5e-7 on the small mesh, 1.6e-6 on the coarse one): the
directions near the rank cut carry the round-off of their Gram divided by their eigenvalue. Full
shapes and design terms read ``T``; nothing per realisation does. Its dense products are one
symmetric rank-k update of width ``w = 3m + 2 n_corr`` per row (``n w^2`` flops, about ``4 n
n_corr^2``) against about ``9 n N^2`` for the six Grams of the formed basis, and it forms no sparse
product of the basis, nor the basis itself. The temporary files are unlinked as soon as they are
open, so nothing is left on disk after the process ends (``S``'s file lives as long as the returned
``StaticBasis.T``).
"""

from __future__ import annotations

import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from oracle.fe.block_file import BlockFile
from oracle.fe.combined_basis import CombinedBasis
from oracle.fe.static_rhs import correction_rhs, n_corrections
from oracle.linalg import SplitColumns, nonzero_rows, sparse_times_dense, symmetric_part

__all__ = ["build_static_basis_ooc"]

#: rows per block of the row passes
ROW_BLOCK = 8192


def _quad(Ca: np.ndarray, G: np.ndarray, Cb: np.ndarray) -> np.ndarray:
    """:math:`C_a^T G C_b` over the rows where ``Ca`` and ``Cb`` are nonzero (the atoms they use)."""
    ra = np.flatnonzero(np.any(Ca != 0, axis=1))
    rb = np.flatnonzero(np.any(Cb != 0, axis=1))
    return Ca[ra].T @ (G[np.ix_(ra, rb)] @ Cb[rb])


def build_static_basis_ooc(model, nom, *, P: np.ndarray, c0, rank_tol: float, chunk: int = 128,
                           row_block: int = ROW_BLOCK, directory: str | None = None, say=None):
    r"""The fields of a :class:`~oracle.fe.static_basis.StaticBasis`, built through disk.

    Parameters
    ----------
    model : BrakeModel
    nom : oracle.fe.ritz.NominalModes
    P : ndarray of int, shape (p,)
        :func:`~oracle.fe.static_basis.static_dofs` of the model.
    c0 : sequence of float, length n_voigt [Pa]
        Nominal lining Voigt coefficients (the right-hand sides' scales).
    rank_tol : float
        Relative M-Gram eigenvalue cut (as the in-RAM build).
    chunk : int
        Columns per sparse solve (RAM: a few ``n x chunk`` arrays).
    row_block : int
        Rows per block of the row passes (RAM: a few ``row_block x (3m + 2 n_corr)`` arrays).
    directory : str, optional
        Where the (immediately unlinked) temporary files are created.
    say : callable, optional
        ``say(stage: str)`` progress callback.

    Returns
    -------
    fields : dict
        Keyword arguments of ``StaticBasis`` but ``diagnostics``.
    counts : dict
        ``n_corrections`` (right-hand sides), ``n_attachment`` (directions kept by the rank cut),
        and the stages' times [s]: ``t_solves_s``, ``t_gram_s``, ``t_forms_s``, and the solves' parts
        ``t_solves_{rhs,factor,project,mass,write}_s`` and the Gram's reads ``t_gram_read_s``.

    Raises
    ------
    ValueError
        Where the nominal stiffness differs from ``model.K_fixed`` outside the rows and columns
        ``P``, or a right-hand side has an entry outside ``P`` (the identities above need both).
    """
    t0 = time.perf_counter()
    say = say or (lambda _s: None)
    M = sp.csr_matrix(model.M)
    K0 = sp.csr_matrix(nom.K0)
    P = np.asarray(P, dtype=np.int64)
    Phi, MPhi = nom.Phi, nom.MPhi
    n, m = Phi.shape
    s = float(nom.s)
    pairs = model.pairs
    obs = np.asarray(model.observation_dofs, dtype=np.int64)
    ncol = n_corrections(model, m)
    # the lining and contact part of K0 (what K_fixed leaves out) must live on P x P
    D = sp.csr_matrix(K0 - sp.csr_matrix(model.K_fixed))
    D.eliminate_zeros()
    outside = np.setdiff1d(np.union1d(nonzero_rows(D), nonzero_rows(D.T.tocsr())), P)
    if outside.size:
        raise ValueError(f"K0 - K_fixed has {outside.size} rows outside the {P.size} lining and contact DOFs "
                         f"(first: {outside[0]}); expected none")
    D_PP = D[P][:, P].tocsr()
    del D
    KPhi = sparse_times_dense(K0, Phi)
    times = {}
    # 1. solves, in column chunks: S and MS to block-major files, F's rows P and Y in RAM
    S_f, MS_f = BlockFile(n, ncol, row_block, directory), BlockFile(n, ncol, row_block, directory)
    F_P = np.empty((P.size, ncol))
    Y = np.zeros((m, ncol))
    parts = dict.fromkeys(("rhs", "factor", "project", "mass", "write"), 0.0)  # the solves' parts [s]
    tic = time.perf_counter()

    def lap(part):
        nonlocal tic
        toc = time.perf_counter()
        parts[part] += toc - tic
        tic = toc

    for j0 in range(0, ncol, chunk):
        j1 = min(j0 + chunk, ncol)
        say(f"solves {j0}-{j1} of {ncol}")
        F = correction_rhs(model, Phi, c0, j0, j1)
        F_P[:, j0:j1] = F[P]
        if np.count_nonzero(F) != np.count_nonzero(F_P[:, j0:j1]):
            raise ValueError(f"right-hand sides {j0}-{j1}: entries outside the {P.size} lining and contact DOFs; "
                             "expected none")
        lap("rhs")
        X = np.asarray(nom.factor.solve(F)).reshape(n, -1)
        del F
        lap("factor")
        for _pass in range(2):  # S <- (I - Phi Phi^T M) S, twice; A S = F - A Phi Y exactly
            C = MPhi.T @ X
            X -= Phi @ C
            Y[:, j0:j1] += C
        lap("project")
        MX = sparse_times_dense(M, X)
        lap("mass")
        S_f.write_columns(j0, X)
        MS_f.write_columns(j0, MX)
        del X, MX
        lap("write")
    times.update({f"t_solves_{k}_s": v for k, v in parts.items()})
    Fs = SplitColumns(F_P)  # F on the rows P: a pair load has two entries, a lining load fills the lining rows
    del F_P
    times["t_solves_s"] = time.perf_counter() - t0
    # 2. the atoms' Gram per energy group, and the rows of S and MS at P and the observations
    say("Gram of the atoms")
    t1 = time.perf_counter()
    groups = np.asarray(model.dof_group)
    ng = int(groups.max()) + 1
    w = 3 * m + 2 * ncol
    iPhi, iMPhi, iKPhi = slice(0, m), slice(m, 2 * m), slice(2 * m, 3 * m)
    iS, iMS = slice(3 * m, 3 * m + ncol), slice(3 * m + ncol, w)
    Gg = np.zeros((ng, w, w))
    S_P, MS_P, S_obs = np.empty((P.size, ncol)), np.empty((P.size, ncol)), np.empty((obs.size, ncol))
    t_read = 0.0
    for k in range(S_f.n_blocks):
        r = S_f.rows(k)
        Ut = np.empty((w, r.stop - r.start))  # the block's atoms, one per row
        Ut[iPhi], Ut[iMPhi], Ut[iKPhi] = Phi[r].T, MPhi[r].T, KPhi[r].T
        tr = time.perf_counter()
        Ut[iS] = S_f.read_block(k).T
        Ut[iMS] = MS_f.read_block(k).T
        t_read += time.perf_counter() - tr
        for idx, out, src in ((P, S_P, iS), (P, MS_P, iMS), (obs, S_obs, iS)):
            inb = np.flatnonzero((idx >= r.start) & (idx < r.stop))
            out[inb] = Ut[src, idx[inb] - r.start].T
        g = groups[r]
        for gi in range(ng):
            sel = np.flatnonzero(g == gi)
            if sel.size:
                Ug = Ut[:, sel]
                Gg[gi] += Ug @ Ug.T
        del Ut
    MS_f.close()
    Phi_P, MPhi_P, KPhi_P = Phi[P], MPhi[P], KPhi[P]
    del KPhi  # (n x m) no longer needed: its rows at P stay
    Gu = Gg.sum(axis=0)
    # the rank cut of the corrections' unit-M-norm columns: W (n_corr x r) with S W M-orthonormal
    G = Gu[iS, iMS]
    cn = np.sqrt(np.maximum(np.diag(G).copy(), 1e-300))
    ev, U = np.linalg.eigh(symmetric_part(G / np.outer(cn, cn)))
    keep = ev > rank_tol * ev.max()
    W = U[:, keep] / np.sqrt(ev[keep])[None, :] / cn[:, None]
    r_kept = W.shape[1]
    N = m + r_kept
    del G, U
    times["t_gram_s"] = time.perf_counter() - t1
    times["t_gram_read_s"] = t_read
    # 3. reduced forms: coefficients of T', MT', K0T' on the atoms [U, F]
    say(f"reduced forms ({N} columns)")
    t1 = time.perf_counter()
    iF = slice(w, w + ncol)
    YW = Y @ W
    CT, CM, CK = (np.zeros((w + ncol, N)) for _ in range(3))
    CT[iPhi, :m] = np.eye(m)
    CT[iS, m:] = W
    CM[iMPhi, :m] = np.eye(m)
    CM[iMS, m:] = W
    CK[iKPhi, :m] = np.eye(m)
    CK[iKPhi, m:] = -YW
    CK[iMPhi, m:] = s * YW
    CK[iMS, m:] = s * W
    CK[iF, m:] = W
    # the group Grams of T' (energy shares; the first group's is the total less the rest), then
    # the atoms' Gram with F's products on the rows P
    Bg = [_quad(CT[:w], Gg[gi], CM[:w]) for gi in range(1, ng)]
    del Gg
    Gx = np.empty((w + ncol, w + ncol))
    Gx[:w, :w] = Gu
    del Gu
    for sl, atom in ((iPhi, Phi_P), (iMPhi, MPhi_P), (iKPhi, KPhi_P), (iS, S_P), (iMS, MS_P)):
        Gx[iF, sl] = Fs.t_times(atom)
    Gx[:w, iF] = Gx[iF, :w].T
    Gx[iF, iF] = Fs.gram()
    Gt = _quad(CT, Gx, CM)
    # rows of T', MT', K0T' at P and of T' at the observation DOFs
    T_P = np.hstack([Phi_P, S_P @ W])
    MT_P = np.hstack([MPhi_P, MS_P @ W])
    KT_P = np.hstack([KPhi_P, Fs.times(W) - KPhi_P @ YW + MPhi_P @ (s * YW) + MS_P @ (s * W)])
    T_obs = np.hstack([Phi[obs], S_obs @ W])
    del S_P, MS_P, S_obs, Phi_P, MPhi_P, KPhi_P
    forms = {"K_fixed": _quad(CT, Gx, CK) - T_P.T @ np.asarray(D_PP @ T_P), "H_MM": _quad(CM, Gx, CM),
             "H_MK": _quad(CM, Gx, CK), "H_KK": _quad(CK, Gx, CK), "H_TT": _quad(CT, Gx, CT)}
    del Gx, CT, CM, CK
    # M-orthonormalise: T = T' L^{-T}, every form and row set mapped by L
    L = np.linalg.cholesky(0.5 * (Gt + Gt.T))

    def right(A):  # A L^{-T}
        return sla.solve_triangular(L, A.T, lower=True).T

    def both(A):  # L^{-1} A L^{-T}
        return right(right(A).T).T

    forms = {k: both(v) for k, v in forms.items()}
    T_P, MT_P, KT_P, T_obs = right(T_P), right(MT_P), right(KT_P), right(T_obs)
    B_groups = np.stack([symmetric_part(both(B)) for B in Bg]).astype(np.float32)
    del Bg
    times["t_forms_s"] = time.perf_counter() - t1
    # 4. T = [Phi, S] W_hat, W_hat = diag(I, W) L^{-T}, kept as its factors (S stays on disk; full
    # shapes and design terms read its products and rows, oracle.fe.combined_basis)
    Wh = np.zeros((m + ncol, N))
    Wh[:m, :m] = np.eye(m)
    Wh[m:, m:] = W
    Wh = right(Wh)
    T = CombinedBasis(Phi, Wh[:m], S_f, Wh[m:])
    loc = np.searchsorted(P, pairs.pad_dof), np.searchsorted(P, pairs.rotor_dof)
    return {
        "T": T, "P": P, "T_P": T_P, "K_fixed": symmetric_part(forms["K_fixed"]),
        "K_lining": np.stack([symmetric_part(T_P.T @ np.asarray(sp.csr_matrix(Kk)[P][:, P] @ T_P))
                              for Kk in model.K_lining]),
        "pad_z": T_P[loc[0]], "rotor_z": T_P[loc[1]], "H_MM": symmetric_part(forms["H_MM"]),
        "H_MK": forms["H_MK"], "H_KK": symmetric_part(forms["H_KK"]), "MT_P": MT_P, "KT_P": KT_P,
        "H_TT": symmetric_part(forms["H_TT"]), "B_groups": B_groups, "T_obs": T_obs, "n_nominal": m,
        "K0_sparse": K0,
    }, {"n_corrections": int(ncol), "n_attachment": int(r_kept), **times}

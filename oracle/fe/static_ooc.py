r"""Out-of-core build of the fixed static basis (:mod:`oracle.fe.static_basis`) for large meshes.

The in-RAM build holds the right-hand sides ``F``, their solves ``S`` and ``T, MT, K_0T`` (each
``n`` x ~``N`` float64) at once: 11 GB apiece on the fine mesh (433k DOFs, 3105 corrections). This
module computes the same basis with the same algorithm, but streams every tall array through
block-major files on disk (:class:`oracle.fe.block_file.BlockFile`: a row block is one contiguous
read, a column chunk one run per block) and keeps only ``O(n x chunk) + O(row_block x N) + O(N^2)``
in RAM:

1. *solves*, per column chunk: right-hand sides, :math:`A^{-1}F`, :math:`\Phi` projected out twice,
   the chunk and its mass product written to disk;
2. *Gram*, per row block: :math:`G = S^TMS`; the rank cut of the unit-M-norm columns gives
   :math:`W` (``n_corr`` x ``r``) with :math:`S W` M-orthonormal (the rank cut of the in-RAM build);
3. *basis*, per row block: :math:`T' = [\Phi, SW]`; then per column chunk :math:`MT', K_0T',
   K_{fixed}T'` to disk;
4. *reduced forms*, per row block: every Gram of ``T'`` (``K_fixed``, ``H_MM, H_MK, H_KK, H_TT``,
   the M-Gram per energy group, whose sum is the whole M-Gram) and the rows at ``P``, the pairs and
   the observation DOFs;
5. the Cholesky factor ``L`` of the M-Gram maps all of them to the M-orthonormal
   :math:`T = T'L^{-T}` (``L`` is close to the identity: ``S W`` is M-orthonormal and
   M-orthogonal to :math:`\Phi`), and ``T`` is written per row block to a memory map stored one
   column per row (what full shapes read).

The in-RAM build forms :math:`MT = M(T'L^{-T})`, this one :math:`(MT')L^{-T}`: the two agree to
round-off (``tests/test_fe_static_basis.py`` compares both builds on a small mesh). The temporary
files are unlinked as soon as they are open, so nothing is left on disk after the process ends;
the returned ``StaticBasis.T`` is a read-only map (full shapes on request read it; nothing per
realisation does).
"""

from __future__ import annotations

import os
import tempfile
import time

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from oracle.fe.block_file import BlockFile
from oracle.fe.static_rhs import correction_rhs, n_corrections
from oracle.linalg import symmetric_part

__all__ = ["build_static_basis_ooc", "tall_map"]

#: rows per block of the row passes
ROW_BLOCK = 8192


def tall_map(shape: tuple, directory: str | None = None) -> np.memmap:
    """A float64 read-write memory map of ``shape`` on an already unlinked temporary file.

    The file lives in ``directory`` (default: the system temp dir) only until it is mapped; its disk
    space is freed when the map is garbage collected.
    """
    fd, path = tempfile.mkstemp(prefix="uqbrake-static-", suffix=".f64", dir=directory)
    try:
        nbytes = int(np.prod(shape)) * 8
        os.ftruncate(fd, max(nbytes, 8))
        mm = np.memmap(path, dtype=np.float64, mode="r+", shape=tuple(int(s) for s in shape))
    finally:
        os.close(fd)
        os.unlink(path)
    return mm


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
        Columns per sparse solve / sparse product (RAM: a few ``n x chunk`` arrays).
    row_block : int
        Rows per block of the row passes (RAM: a few ``row_block x N`` arrays).
    directory : str, optional
        Where the (immediately unlinked) temporary maps are created.
    say : callable, optional
        ``say(stage: str)`` progress callback.

    Returns
    -------
    fields : dict
        Keyword arguments of ``StaticBasis`` but ``diagnostics``.
    counts : dict
        ``n_corrections`` (right-hand sides), ``n_attachment`` (directions kept by the rank cut),
        and the stages' times [s]: ``t_solves_s``, ``t_gram_s``, ``t_basis_s``, ``t_forms_s``,
        ``t_orthonormal_s``.
    """
    t0 = time.perf_counter()
    say = say or (lambda _s: None)
    M = sp.csr_matrix(model.M)
    K0 = sp.csr_matrix(nom.K0)
    Kfix = sp.csr_matrix(model.K_fixed)
    Phi, MPhi = nom.Phi, nom.MPhi
    n, m = Phi.shape
    pairs = model.pairs
    ncol = n_corrections(model, m)
    times = {}
    # 1. solves, in column chunks, to block-major files of S and MS
    S_f, MS_f = BlockFile(n, ncol, row_block, directory), BlockFile(n, ncol, row_block, directory)
    for j0 in range(0, ncol, chunk):
        j1 = min(j0 + chunk, ncol)
        say(f"solves {j0}-{j1} of {ncol}")
        X = np.asarray(nom.factor.solve(correction_rhs(model, Phi, c0, j0, j1))).reshape(n, -1)
        for _pass in range(2):  # S <- (I - Phi Phi^T M) S, twice
            X -= Phi @ (MPhi.T @ X)
        S_f.write_columns(j0, X)
        MS_f.write_columns(j0, np.asarray(M @ X))
        del X
    times["t_solves_s"] = time.perf_counter() - t0
    # 2. Gram of S (row blocks) and the rank cut of its unit-M-norm columns
    say("Gram of the corrections")
    t1 = time.perf_counter()
    G = np.zeros((ncol, ncol))
    for k in range(S_f.n_blocks):
        G += S_f.read_block(k).T @ MS_f.read_block(k)
    MS_f.close()
    cn = np.sqrt(np.maximum(np.diag(G).copy(), 1e-300))
    ev, U = np.linalg.eigh(symmetric_part(G / np.outer(cn, cn)))
    keep = ev > rank_tol * ev.max()
    W = U[:, keep] / np.sqrt(ev[keep])[None, :] / cn[:, None]
    r_kept = W.shape[1]
    N = m + r_kept
    del G, U
    times["t_gram_s"] = time.perf_counter() - t1
    # 3. T' = [Phi, S W] (row blocks), then its sparse products (column chunks)
    say(f"basis ({N} columns)")
    t1 = time.perf_counter()
    T_f = BlockFile(n, N, row_block, directory)
    for k in range(T_f.n_blocks):
        r = T_f.rows(k)
        T_f.write_block(k, np.hstack([Phi[r], S_f.read_block(k) @ W]))
    S_f.close()
    MT_f, KT_f, KfT_f = (BlockFile(n, N, row_block, directory) for _ in range(3))
    for j0 in range(0, N, chunk):
        j1 = min(j0 + chunk, N)
        X = T_f.read_columns(j0, j1)
        MT_f.write_columns(j0, np.asarray(M @ X))
        KT_f.write_columns(j0, np.asarray(K0 @ X))
        KfT_f.write_columns(j0, np.asarray(Kfix @ X))
        del X
    times["t_basis_s"] = time.perf_counter() - t1
    # 4. Grams and rows of T' (row blocks)
    say("reduced forms")
    t1 = time.perf_counter()
    groups = np.asarray(model.dof_group)
    ng = int(groups.max()) + 1
    Kf_r, H_MM, H_MK, H_KK, H_TT = (np.zeros((N, N)) for _ in range(5))
    # the M-Gram per energy group; their sum is the whole M-Gram of T'
    Bg = np.zeros((ng, N, N))
    # rows of T', MT', K_0T' at P, the pairs and the observation DOFs, picked up block by block
    picks = {"T_P": (P, 0), "MT_P": (P, 1), "KT_P": (P, 2), "pad_z": (pairs.pad_dof, 0),
             "rotor_z": (pairs.rotor_dof, 0), "T_obs": (model.observation_dofs, 0)}
    picked = {k: np.empty((np.asarray(idx).size, N)) for k, (idx, _w) in picks.items()}
    for k in range(T_f.n_blocks):
        r = T_f.rows(k)
        t, mt, kt, kft = (F.read_block(k) for F in (T_f, MT_f, KT_f, KfT_f))
        for key, (idx, w) in picks.items():
            idx = np.asarray(idx, dtype=np.int64)
            inb = np.flatnonzero((idx >= r.start) & (idx < r.stop))
            picked[key][inb] = (t, mt, kt)[w][idx[inb] - r.start]
        Kf_r += t.T @ kft
        H_MM += mt.T @ mt
        H_MK += mt.T @ kt
        H_KK += kt.T @ kt
        H_TT += t.T @ t
        g = groups[r]
        for gi in range(ng):
            sel = np.flatnonzero(g == gi)
            if sel.size:
                Bg[gi] += t[sel].T @ mt[sel]
        del t, mt, kt, kft
    for F in (MT_f, KT_f, KfT_f):
        F.close()
    Gt = Bg.sum(axis=0)
    Bg = Bg[1:]
    times["t_forms_s"] = time.perf_counter() - t1
    # 5. M-orthonormalise: T = T' L^{-T}, every form mapped by L
    L = np.linalg.cholesky(0.5 * (Gt + Gt.T))

    def right(A):  # A L^{-T}
        return sla.solve_triangular(L, A.T, lower=True).T

    def both(A):  # L^{-1} A L^{-T}
        return right(right(A).T).T

    t1 = time.perf_counter()
    Tt = tall_map((N, n), directory)  # the returned T: one column per row, as full shapes read it
    for k in range(T_f.n_blocks):
        Tt[:, T_f.rows(k)] = sla.solve_triangular(L, T_f.read_block(k).T, lower=True)
    T_f.close()
    Tt.flush()
    T = Tt.T
    times["t_orthonormal_s"] = time.perf_counter() - t1
    T.setflags(write=False)
    # the picked rows in T's coordinates, one array at a time (each p x N: 0.8 GB apiece on the
    # fine mesh, so the old one is let go before the next is mapped)
    for key in list(picked):
        picked[key] = right(picked[key])
    T_P = picked["T_P"]
    return {
        "T": T, "P": P, "T_P": T_P, "K_fixed": symmetric_part(both(Kf_r)),
        "K_lining": np.stack([symmetric_part(T_P.T @ np.asarray(sp.csr_matrix(Kk)[P][:, P] @ T_P))
                              for Kk in model.K_lining]),
        "pad_z": picked["pad_z"], "rotor_z": picked["rotor_z"], "H_MM": symmetric_part(both(H_MM)),
        "H_MK": both(H_MK), "H_KK": symmetric_part(both(H_KK)), "MT_P": picked["MT_P"], "KT_P": picked["KT_P"],
        "H_TT": symmetric_part(both(H_TT)),
        "B_groups": np.stack([symmetric_part(both(B)) for B in Bg]).astype(np.float32), "T_obs": picked["T_obs"],
        "n_nominal": m, "K0_sparse": K0,
    }, {"n_corrections": int(ncol), "n_attachment": int(r_kept), **times}


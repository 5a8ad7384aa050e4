r"""Full-space residual norms of Ritz pairs from offline reduced forms: no size-``n`` work online.

For a Ritz pair :math:`(\lambda, x = Vq)` of a :class:`~oracle.rom.parametric.ParametricQEP` the
full-space residual is

.. math:: r = \sum_g w_g(\lambda)\,D_g V q + \Delta P(\lambda)\,V q,\qquad
          w_g(\lambda) = \sum_{t:\,A_t = D_g}\theta_t\,\lambda^{p_t},

with :math:`D_g` the *distinct* term matrices (terms with equal matrices are grouped: the Rayleigh
``C`` of the FE brake repeats ``M`` and the stiffness terms), :math:`p_t = 2, 1, 0` for targets
``M, C, K`` and :math:`\Delta P(\lambda) = \lambda\Delta C + \Delta K` the non-affine remainder, zero
outside the rows and columns ``S = problem.remainder_dofs`` (the FE brake's contact-pair DOFs).

**Why not Gram matrices.** :math:`\|r\|^2 = u^H (B^TB) u` with :math:`u = w\otimes q`,
:math:`B = [D_1V, \dots, D_gV]`, sums terms of the size of
:math:`((|\lambda|^2\|M\| + |\lambda|\|C\| + \|K\|)\|x\|)^2` that cancel down to :math:`\eta^2` times
that (:math:`\eta` the backward error): at :math:`\eta = 10^{-9}` the relative error of the sum is
:math:`\epsilon_{mach}/\eta^2 \gg 1`. Instead the offline stage computes the triangular factor
:math:`R` of :math:`B_c`, the rows of :math:`B` outside ``S`` (Householder QR by row blocks, backward
stable: :math:`\|R u\| = \|B_c u\|` with an absolute error of order
:math:`\epsilon_{mach}\|B\|\|u\|`, the error of forming :math:`B_c u` explicitly), and keeps the rows
``S`` of :math:`B` and of :math:`V` as they are. Online, per mode,

.. math:: \|r\|^2 = \|R u\|^2 + \|(B u)_S + \Delta P_{SS}(\lambda) V_S q\|^2 ,

costing :math:`O(g^2 r^2 + |S| g r)` instead of :math:`O(\mathrm{nnz})`. The vector norms
:math:`\|Vq\|` come from :math:`V^TV`, the Frobenius norms of ``M, C, K`` (scales of the backward
error) from the term Gram :math:`\langle D_a, D_b\rangle_F` plus the remainder's inner products on
``S x S``, and :math:`y^HP'(\lambda)x = w^H(2\lambda M_r + C_r)q` from the reduced matrices: the
backward error and first-order bound of :func:`oracle.rom.online.eigenpair_errors`, equal to it up
to round-off (``tests/test_rom.py``).

**Scaled residuals of both sides** (``weights``, the error measure of the online estimate,
:func:`oracle.rom.online.second_order_measure`): the same construction with every row ``i`` scaled
by :math:`d_i = 1/\sqrt{K_{ii}}` (:func:`jacobi_weights`) gives :math:`\|Dr\|`, and, with the
columns :math:`D_g^TV` added for the groups whose matrix is not symmetric (the friction term), the
scaled *left* residual :math:`\|Ds\|`, :math:`s = P(\lambda)^Hy`, from one more triangular factor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from oracle.linalg import real_times_complex
from oracle.rom.parametric import TARGETS, ParametricQEP

__all__ = ["ResidualForms", "residual_forms", "term_groups", "reduced_errors", "jacobi_weights"]

_POWER = {"M": 2, "C": 1, "K": 0}


def term_groups(problem: ParametricQEP) -> tuple:
    """Indices of the terms with equal matrices (same pattern and values), in first-occurrence order.

    Returns
    -------
    tuple of tuple of int
    """
    groups, keys = [], []
    for i, t in enumerate(problem.terms):
        A = t.matrix
        for g, j in enumerate(keys):
            B = problem.terms[j].matrix
            if (A.nnz == B.nnz and np.array_equal(A.indptr, B.indptr) and np.array_equal(A.indices, B.indices)
                    and np.array_equal(A.data, B.data)):
                groups[g].append(i)
                break
        else:
            keys.append(i)
            groups.append([i])
    return tuple(tuple(g) for g in groups)


@dataclass(frozen=True)
class ResidualForms:
    """Offline reduced forms of the full-space residual of one basis (module docstring).

    Attributes
    ----------
    groups : tuple of tuple of int
        Term indices per distinct matrix :math:`D_g` (:func:`term_groups`), ``g`` groups.
    R : ndarray, shape (m, g r)
        Triangular factor of :math:`[D_1V,\\dots,D_gV]` on the rows outside ``rows``.
    rows : ndarray of int, shape (s,)
        The rows ``S`` kept explicitly (the remainder's support; may be empty).
    BS : ndarray, shape (s, g r)
        Rows ``S`` of :math:`[D_1V,\\dots,D_gV]`.
    VS : ndarray, shape (s, r)
        Rows ``S`` of ``V``.
    gram : ndarray, shape (r, r)
        :math:`V^TV`.
    fro : ndarray, shape (g, g)
        :math:`\\langle D_a, D_b\\rangle_F`.
    DSS : tuple of csr_matrix, shape (s, s) each
        :math:`D_g` restricted to ``S x S`` (Frobenius products with the remainder).
    position : ndarray of int, shape (n,)
        Index of each DOF in ``rows``, -1 outside.
    weights : ndarray, shape (n,), or None
        Row scaling :math:`d` of the scaled residuals (``None``: not formed).
    transposed : tuple of int
        Groups whose matrix is not symmetric: their :math:`D_g^TV` follow the ``g`` blocks in the
        scaled forms (left residuals).
    Rw : ndarray, shape (m', (g + t) r), or None
        Triangular factor of :math:`\\mathrm{diag}(d)[D_1V,\\dots,D_gV,D_{t_1}^TV,\\dots]` outside ``rows``.
    BSw : ndarray, shape (s, (g + t) r), or None
        Its rows ``S`` (scaled).
    R_all, Rw_all : ndarray or None
        Triangular factors over *all* rows (``R`` with ``BS``, ``Rw`` with ``BSw``): a realisation
        without remainder needs one triangular product per residual instead of two products.
    """

    groups: tuple
    R: np.ndarray
    rows: np.ndarray
    BS: np.ndarray
    VS: np.ndarray
    gram: np.ndarray
    fro: np.ndarray
    DSS: tuple
    position: np.ndarray
    weights: np.ndarray | None = None
    transposed: tuple = ()
    Rw: np.ndarray | None = None
    BSw: np.ndarray | None = None
    R_all: np.ndarray | None = None
    Rw_all: np.ndarray | None = None

    @property
    def basis_size(self) -> int:
        return int(self.VS.shape[1])


def jacobi_weights(K) -> np.ndarray:
    r"""Row scaling :math:`d_i = 1/\sqrt{|K_{ii}|}` of the scaled residuals, shape (n,) [sqrt(m/N)].

    A residual in force units scaled so by the stiffness diagonal weighs every DOF by its local
    compliance: stiff components (contact springs, the lining's through-thickness terms) that barely
    move an eigenvalue count less than in the plain 2-norm (an inexpensive stand-in for the
    :math:`K^{-1}` norm: the two-sided measure with it was 0.58 to 1.04 times the one with
    :math:`K^{-1}` on the coarse FE brake, 0.33 to 0.57 times on the default mesh). DOFs with a zero
    diagonal get the median weight.

    Parameters
    ----------
    K : sparse matrix, shape (n, n) [N/m]
    """
    d = np.abs(np.asarray(sp.csr_matrix(K).diagonal(), float))
    if d.size == 0 or not np.any(d > 0):
        raise ValueError(f"stiffness diagonal must have a positive entry, got {d.size} entries, max {d.max(initial=0)}")
    w = np.zeros_like(d)
    w[d > 0] = 1.0 / np.sqrt(d[d > 0])
    w[d <= 0] = np.median(w[d > 0])
    return w


def _tsqr(outside: np.ndarray, block, ncol: int, block_rows: int) -> np.ndarray:
    """Triangular factor of the rows ``outside`` of a matrix given by ``block(rows) -> dense rows``."""
    R = np.zeros((0, ncol))
    for start in range(0, outside.size, int(block_rows)):
        B = block(outside[start:start + int(block_rows)])
        R = sla.qr(np.vstack([R, B]), mode="r", check_finite=False)[0]
        R = R[: min(R.shape)]
    return np.ascontiguousarray(R)


def _stack_qr(R: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Triangular factor of ``[R; B]`` (``R`` already triangular)."""
    if not B.shape[0]:
        return R
    Ra = sla.qr(np.vstack([R, B]), mode="r", check_finite=False)[0]
    return np.ascontiguousarray(Ra[: min(Ra.shape)])


def _trc(R: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Upper-triangular (square) real ``R`` times complex ``X`` by one BLAS ``trmm`` (else a product)."""
    if R.shape[0] != R.shape[1]:
        return real_times_complex(R, X)
    k = X.shape[1]
    # R.T is Fortran-ordered (no copy): R @ B as op(R.T) @ B with trans_a
    Y = sla.blas.dtrmm(1.0, R.T, np.hstack([X.real, X.imag]), lower=1, trans_a=1)
    return Y[:, :k] + 1j * Y[:, k:]


def residual_forms(problem: ParametricQEP, V: np.ndarray, *, block_rows: int = 8192,
                   weights: np.ndarray | None = None) -> ResidualForms:
    """The offline forms of basis ``V`` (module docstring).

    Parameters
    ----------
    problem : ParametricQEP
        Its ``remainder_dofs`` (may be ``None``: no rows kept explicitly) give ``S``.
    V : ndarray, shape (n, r)
    block_rows : int
        Rows per block of the blocked (TSQR) factorisation; memory ~ ``(block_rows + g r) g r`` floats.
    weights : ndarray, shape (n,), optional
        Row scaling of the scaled right and left residuals (:func:`jacobi_weights`); not formed when omitted.

    Returns
    -------
    ResidualForms
    """
    V = np.asarray(V, float)
    n, r = V.shape
    if n != problem.n:
        raise ValueError(f"basis must have {problem.n} rows, got {n}")
    groups = term_groups(problem)
    D = [problem.terms[g[0]].matrix for g in groups]
    rows = (np.zeros(0, np.int64) if problem.remainder_dofs is None
            else np.unique(np.asarray(problem.remainder_dofs, np.int64)))
    position = np.full(n, -1, np.int64)
    position[rows] = np.arange(rows.size)
    outside = np.flatnonzero(position < 0)
    R = _tsqr(outside, lambda blk: np.hstack([A[blk] @ V for A in D]), len(D) * r, block_rows)
    BS = np.hstack([A[rows] @ V for A in D]) if rows.size else np.zeros((0, len(D) * r))
    fro = np.array([[float(A.multiply(B).sum()) for B in D] for A in D])
    DSS = tuple(sp.csr_matrix(A[rows][:, rows]) for A in D)
    extra = {}
    if weights is not None:
        d = np.asarray(weights, float)
        if d.shape != (n,) or not np.all(np.isfinite(d)) or np.any(d <= 0):
            raise ValueError(f"weights must be {n} positive finite numbers, got shape {d.shape}")
        transposed = tuple(a for a, A in enumerate(D) if (abs(A - A.T) > 0).nnz)
        DT = [sp.csr_matrix(D[a].T) for a in transposed]
        ext = D + DT
        R_w = _tsqr(outside, lambda blk: d[blk, None] * np.hstack([A[blk] @ V for A in ext]), len(ext) * r,
                    block_rows)
        BS_w = (d[rows, None] * np.hstack([A[rows] @ V for A in ext])) if rows.size else np.zeros((0, len(ext) * r))
        extra = dict(weights=d.copy(), transposed=transposed, Rw=R_w, BSw=BS_w, Rw_all=_stack_qr(R_w, BS_w))
    extra["R_all"] = _stack_qr(R, BS)
    return ResidualForms(groups=groups, R=R, rows=rows, BS=BS, VS=V[rows].copy(),
                         gram=V.T @ V, fro=fro, DSS=DSS, position=position, **extra)


def _restrict(forms: ResidualForms, A) -> sp.csr_matrix:
    """A sparse remainder as an ``S x S`` matrix; raises if it has entries outside ``S``."""
    A = sp.coo_matrix(A)
    i, j = forms.position[A.row], forms.position[A.col]
    bad = (i < 0) | (j < 0)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"remainder entry ({A.row[k]}, {A.col[k]}) lies outside the declared remainder_dofs "
                         f"({forms.rows.size} DOFs); {int(bad.sum())} such entries")
    s = forms.rows.size
    return sp.csr_matrix((A.data, (i, j)), shape=(s, s))


def reduced_errors(forms: ResidualForms, problem: ParametricQEP, theta: Mapping[str, float],
                   remainder: Mapping | None, lam: np.ndarray, Q: np.ndarray, W: np.ndarray,
                   Mr: np.ndarray, Cr: np.ndarray):
    r"""Backward errors and first-order bounds of the Ritz triplets :math:`(\lambda, Vq, Vw)`.

    The same numbers as :func:`oracle.rom.online.eigenpair_errors` on the lifted vectors and the
    full matrices at the realisation, from the offline forms (module docstring).

    Parameters
    ----------
    forms : ResidualForms
        Of the basis ``V`` that ``Q, W`` refer to.
    theta : mapping
        Term coefficients at the realisation.
    remainder : mapping or None
        ``{"C": sparse, "K": sparse}`` (zero outside ``forms.rows``).
    lam : ndarray, shape (k,) ; Q, W : ndarray, shape (r, k)
        Ritz values, right and left reduced vectors (any scaling).
    Mr, Cr : ndarray, shape (r, r)
        Reduced mass and damping at the realisation (remainder included).

    Returns
    -------
    eta : ndarray (k,) [-]
    bound : ndarray (k,) [1/s]
    xnorm : ndarray (k,)
        :math:`\|Vq\|_2` per column.
    measure : ndarray (k,) [1/s]
        :math:`\|Dr\|\,\|Ds\|/|y^HP'x|` from the scaled forms (NaN when they were not formed), as
        :func:`oracle.rom.online.second_order_measure`.
    """
    k = lam.size
    if k == 0:
        z = np.zeros(0)
        return z, z, z, z
    g, r = len(forms.groups), forms.basis_size
    terms = problem.terms
    # group weights w_g(lambda), shape (g, k), and per-target coefficients per group
    w = np.zeros((g, k), complex)
    tcoef = {tgt: np.zeros(g) for tgt in TARGETS}
    for a, idx in enumerate(forms.groups):
        for i in idx:
            th = theta[terms[i].name]
            w[a] += th * lam ** _POWER[terms[i].target]
            tcoef[terms[i].target][a] += th
    U = (w[:, None, :] * Q[None, :, :]).reshape(g * r, k)
    rem = {key: _restrict(forms, A) for key, A in (remainder or {}).items()}
    rem = {key: A for key, A in rem.items() if A.nnz}
    extra = None
    if rem:
        VSQ = real_times_complex(forms.VS, Q)
        extra = sum((lam[None, :] ** _POWER[key]) * (A @ VSQ) for key, A in rem.items())
    rn2 = _norm2(forms.R, forms.R_all, forms.BS, U, extra)
    rn = np.sqrt(rn2)
    # Frobenius norms of M, C, K at the realisation
    nrm = {}
    for tgt in TARGETS:
        c = tcoef[tgt]
        f2 = float(c @ forms.fro @ c)
        A = rem.get(tgt)
        if A is not None and A.nnz:
            f2 += 2.0 * sum(c[a] * float(forms.DSS[a].multiply(A).sum()) for a in range(g) if c[a])
            f2 += float(np.sum(A.data**2))
        nrm[tgt] = np.sqrt(max(f2, 0.0))
    xn = np.sqrt(np.maximum(np.real(np.einsum("ij,ij->j", np.conj(Q), forms.gram @ Q)), 0.0))
    yn = np.sqrt(np.maximum(np.real(np.einsum("ij,ij->j", np.conj(W), forms.gram @ W)), 0.0))
    al = np.abs(lam)
    eta = rn / ((al**2 * nrm["M"] + al * nrm["C"] + nrm["K"]) * xn)
    den = np.abs(np.einsum("ij,ij->j", np.conj(W), 2 * lam[None, :] * (Mr @ Q) + Cr @ Q))
    den = np.where(den > 0, den, np.finfo(float).tiny)
    bound = rn * yn / (xn * den)
    measure = np.full(k, np.nan)
    if forms.Rw is not None:
        measure = _scaled_norm(forms, w, Q, lam, rem, left=False) * _scaled_norm(forms, w, W, lam, rem, left=True) / den
    return eta, bound, xn, measure


def _norm2(R: np.ndarray, R_all: np.ndarray | None, BS: np.ndarray, U: np.ndarray, extra) -> np.ndarray:
    """Squared column norms of ``[B_outside; B_S] u + [0; extra]`` from the factors: ``||R_all u||^2``
    when there is no ``extra`` (remainder rows), else ``||R u||^2 + ||BS u + extra||^2``."""
    def sq(X):
        return np.einsum("ij,ij->j", X.real, X.real) + np.einsum("ij,ij->j", X.imag, X.imag)

    if extra is None and (R_all is not None or not BS.shape[0]):
        return sq(_trc(R if R_all is None else R_all, U))
    rs = real_times_complex(BS, U)
    if extra is not None:
        rs = rs + extra
    return sq(_trc(R, U)) + sq(rs)


def _scaled_norm(forms: ResidualForms, w: np.ndarray, Z: np.ndarray, lam: np.ndarray, rem: dict,
                 left: bool) -> np.ndarray:
    r""":math:`\|D\,P(\lambda)Vz\|` (right) or :math:`\|D\,P(\lambda)^HVz\|` (left) per column."""
    g, r, k = len(forms.groups), forms.basis_size, lam.size
    t = forms.transposed
    c = np.conj(w) if left else w
    U = c[:, None, :] * Z[None, :, :]  # (g, r, k)
    UT = np.zeros((len(t), r, k), complex)
    if left and t:  # non-symmetric groups: D_g^T V z instead of D_g V z
        UT[:] = U[list(t)]
        U[list(t)] = 0.0
    Ue = np.concatenate([U, UT]).reshape((g + len(t)) * r, k)
    extra = None
    if rem:
        VSZ = real_times_complex(forms.VS, Z)
        lp = np.conj(lam) if left else lam
        extra = forms.weights[forms.rows][:, None] * sum(
            (lp[None, :] ** _POWER[key]) * ((A.T if left else A) @ VSZ) for key, A in rem.items())
    n2 = _norm2(forms.Rw, forms.Rw_all, forms.BSw, Ue, extra)
    return np.sqrt(n2)

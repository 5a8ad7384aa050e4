r"""Projection CEA of one realisation on the nominal modes plus static (block-Krylov) corrections.

A realisation of the brake differs from the nominal one (flat lining, nominal moduli) only in
the lining moduli and the contact springs, :math:`K = K_0 + \Delta K` with :math:`\Delta K`
supported on the DOFs ``P`` of the pads' linings and the contact pairs (a few % of all DOFs).
The nominal modes :math:`\Phi` (:math:`K_0\Phi = M\Phi\Omega^2`, :math:`\Phi^TM\Phi = I`) are
computed once per model; per realisation the Ritz space is

.. math::

    W = [\Phi,\ R_1, \dots, R_d],\qquad R_k = (I - \Phi\Phi^TM)\,A^{-1}\Delta K R_{k-1},\quad
    R_0 = \Phi_s,\quad A = K_0 - sM,

with :math:`\Phi_s` the nominal modes up to ``start_factor`` times the band's top (the first-order
correction of a mode :math:`\phi_i` is :math:`\Phi`-span plus :math:`A^{-1}\Delta K\phi_i`).
The nominal block needs no sparse product (:math:`K\Phi = M\Phi\Omega^2 + \Delta K\Phi`, and
:math:`\Delta K` touches only the rows ``P``); each correction block costs one sparse solve and one
product by :math:`M` and by :math:`K` of the orthogonalised block (products tracked through
Gram-Schmidt instead drift from the block where it cancels most of it, which broke the Ritz bound
in a narrow band), plus dense products of tall matrices (BLAS 3). The complex modes are those
of the QEP projected on the real Ritz modes below ``fcut`` (modal damping in those
coordinates, as commercial CEA does), lifted to the full space for full-space backward errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from oracle.cea.dense import dense_eigenpairs
from oracle.cea.qep import band_mask, normalize_shapes
from oracle.linalg import nonzero_rows, real_times_complex

__all__ = ["NominalModes", "RitzSpace", "ritz_space", "projected_cea", "ritz_qep"]


@dataclass(frozen=True)
class NominalModes:
    """The nominal realisation's real modes and the factor of its shifted stiffness.

    Attributes
    ----------
    K0 : sparse, shape (n, n) [N/m]
        Nominal stiffness (elastic + springs + flat-lining contact), symmetric.
    Phi : ndarray, shape (n, m)
        Mass-normalised real modes up to the cut-off.
    omega2 : ndarray, shape (m,) [rad^2/s^2]
    MPhi : ndarray, shape (n, m)
        ``M @ Phi``.
    factor : object with ``solve(B)``
        Factor of ``K0 - s M``.
    s : float [rad^2/s^2]
        Shift (``-(2 pi shift_hz)^2``; ``K0 - s M`` is positive definite).
    """

    K0: sp.spmatrix
    Phi: np.ndarray
    omega2: np.ndarray
    MPhi: np.ndarray
    factor: object
    s: float


@dataclass(frozen=True)
class RitzSpace:
    """Real Ritz modes ``V = W @ Z`` of one realisation's ``(K, M)``, kept in factored form.

    Attributes
    ----------
    W, MW, KW : ndarray, shape (n, r)
        Ritz space, ``M @ W`` and ``K @ W`` (the realisation's symmetric stiffness).
    Z : ndarray, shape (r, q)
        Ritz vectors below the cut-off, ``Z^T (W^T M W) Z = I``.
    omega2 : ndarray, shape (q,) [rad^2/s^2]
    n_start : int
        Columns of the Krylov start block.
    """

    W: np.ndarray
    MW: np.ndarray
    KW: np.ndarray
    Z: np.ndarray
    omega2: np.ndarray
    n_start: int

    @property
    def size(self) -> int:
        return int(self.W.shape[1])


def ritz_space(nom: NominalModes, K: sp.spmatrix, M: sp.spmatrix, *, fcut_hz: float, start_hz: float,
               depth: int = 3, drop_tol: float = 1e-10) -> RitzSpace:
    """Ritz modes of ``(K, M)`` in the nominal modes plus ``depth`` static-correction blocks.

    Parameters
    ----------
    nom : NominalModes
    K : sparse, shape (n, n) [N/m]
        This realisation's symmetric stiffness (elastic + springs + contact).
    M : sparse, shape (n, n) [kg]
    fcut_hz : float [Hz]
        Ritz modes above are dropped.
    start_hz : float [Hz]
        Nominal modes up to this frequency start the Krylov blocks.
    depth : int
        Number of correction blocks (``>= 0``).
    drop_tol : float
        Directions of a correction block whose Gram eigenvalue (after orthogonalisation against the
        space so far) is below ``drop_tol`` times the block's largest are dropped (dependent).

    Returns
    -------
    RitzSpace
    """
    if depth < 0:
        raise ValueError(f"depth must be >= 0, got {depth}")
    Phi, w2, MPhi = nom.Phi, nom.omega2, nom.MPhi
    n, m = Phi.shape
    dK = (K - nom.K0).tocsr()
    dK.eliminate_zeros()
    P = nonzero_rows(dK)
    dKP = dK[P][:, P].tocsr()
    SPhi = np.zeros((n, m))
    SPhi[P] = dKP @ Phi[P]  # dK Phi, rows P only
    KPhi = MPhi * w2[None, :] + SPhi
    start = np.flatnonzero(np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi) <= start_hz)
    blocks, mblocks, kblocks = [Phi], [MPhi], [KPhi]
    if P.size and start.size and depth:
        S_prev = SPhi[:, start]
        for _ in range(depth):
            R = np.asarray(nom.factor.solve(S_prev)).reshape(n, -1)
            for _pass in range(2):  # block Gram-Schmidt against the space so far, twice
                R -= Phi @ (MPhi.T @ R)
                for Rj, MRj in zip(blocks[1:], mblocks[1:], strict=True):
                    R -= Rj @ (MRj.T @ R)
            # the products by M and K of the orthogonalised block itself: consistent with it whatever
            # Gram-Schmidt cancelled, so the Rayleigh-Ritz values stay upper bounds
            MR = np.asarray(M @ R)
            G = R.T @ MR
            ev, U = np.linalg.eigh(0.5 * (G + G.T))
            keep = ev > drop_tol * max(ev.max(), 1e-300)
            if not keep.any():
                break
            T = U[:, keep] / np.sqrt(ev[keep])[None, :]
            R, MR = R @ T, MR @ T
            S = np.zeros_like(R)
            S[P] = dKP @ R[P]
            blocks.append(R)
            mblocks.append(MR)
            kblocks.append(np.asarray(K @ R))
            S_prev = S
    W = np.hstack(blocks)
    MW = np.hstack(mblocks)
    KW = np.hstack(kblocks)
    # Gram matrices by BLAS 3 (the blocks are M-orthonormal only to the round-off that Gram-Schmidt
    # amplifies in nearly dependent directions: W^T M W is formed, not assumed)
    r = W.shape[1]
    Mr = np.eye(r)
    Kr = np.zeros((r, r))
    Kr[:m, :m] = np.diag(w2) + Phi[P].T @ SPhi[P]
    if r > m:
        Wc = W[:, m:]
        PhiMWc = MPhi.T @ Wc
        Mr[:m, m:] = PhiMWc
        Mr[m:, :m] = PhiMWc.T
        Mr[m:, m:] = Wc.T @ MW[:, m:]
        Kr[m:, m:] = Wc.T @ KW[:, m:]
        Kr[:m, m:] = w2[:, None] * PhiMWc + SPhi[P].T @ Wc[P]  # (K Phi)^T W_c
        Kr[m:, :m] = Kr[:m, m:].T
    Mr = 0.5 * (Mr + Mr.T)
    Kr = 0.5 * (Kr + Kr.T)
    d = 1.0 / np.sqrt(np.clip(np.diag(Mr), 1e-300, None))
    ev, U = np.linalg.eigh(d[:, None] * Mr * d[None, :])
    keep = ev > 1e-12 * ev.max()
    T = d[:, None] * (U[:, keep] / np.sqrt(ev[keep])[None, :])
    om2, Zt = sla.eigh(T.T @ Kr @ T)
    Z = T @ Zt
    sel = np.sqrt(np.clip(om2, 0, None)) / (2 * np.pi) <= fcut_hz
    return RitzSpace(W=W, MW=MW, KW=KW, Z=Z[:, sel], omega2=om2[sel], n_start=int(start.size))


def ritz_qep(w2: np.ndarray, Kfq: np.ndarray, Cfq: np.ndarray, *, fmin: float, fmax: float,
             cm: np.ndarray | None = None, rayleigh: tuple[float, float] | None = None):
    r"""Complex modes in ``[fmin, fmax]`` of the QEP in M-orthonormal real Ritz coordinates.

    :math:`\lambda^2 I + \lambda(C_{fq} + \mathrm{diag}(c_m) + \alpha I + \beta\Omega^2) + \Omega^2 + K_{fq}`.

    Parameters
    ----------
    w2 : ndarray, shape (q,) [rad^2/s^2]
        Ritz values (:math:`\Omega^2`).
    Kfq, Cfq : ndarray, shape (q, q)
        Friction stiffness [N/m] and damping [N s/m] in Ritz coordinates.
    fmin, fmax : float [Hz]
    cm : ndarray, shape (q,), optional
        Modal damping :math:`2\zeta\omega` [1/s] of each Ritz mode.
    rayleigh : (float, float), optional
        ``(alpha [1/s], beta [s])``.

    Returns
    -------
    lam : ndarray of complex, shape (k,)
        In the band, by increasing frequency.
    Q : ndarray of complex, shape (q, k)
    """
    q = w2.size
    Kq = np.diag(w2) + Kfq
    Cq = np.array(Cfq, dtype=float, copy=True)
    if cm is not None:
        Cq += np.diag(cm)
    if rayleigh is not None:
        alpha, beta = rayleigh
        Cq += alpha * np.eye(q) + beta * np.diag(w2)
    lam, Q = dense_eigenpairs(np.eye(q), Cq, Kq)
    scale = max(1.0, float(np.max(np.abs(lam), initial=1.0)))
    keep = band_mask(lam, fmin, fmax, imag_tol=1e-10 * scale)
    lam, Q = lam[keep], Q[:, keep]
    order = np.argsort(lam.imag, kind="stable")
    return lam[order], Q[:, order]


def projected_cea(rs: RitzSpace, *, K_f: sp.spmatrix, C_f: sp.spmatrix, fmin: float, fmax: float,
                  modal_zeta: np.ndarray | None = None, rayleigh: tuple[float, float] | None = None,
                  norms: dict) -> dict:
    r"""Complex modes in ``[fmin, fmax]`` of the QEP projected on the Ritz modes, lifted.

    The full-space QEP is :math:`\lambda^2 M + \lambda(C + C_f + C_m) + K + K_f` with
    :math:`C_m = MV\,\mathrm{diag}(2\zeta\omega)\,V^TM` (modal damping, ``modal_zeta``) or
    :math:`C = \alpha M + \beta K` (``rayleigh = (alpha, beta)``), or neither.

    Parameters
    ----------
    rs : RitzSpace
    K_f, C_f : sparse, shape (n, n)
        Friction stiffness [N/m] and damping [N s/m] (supported on the contact DOFs).
    fmin, fmax : float [Hz]
    modal_zeta : ndarray, shape (q,), optional
        Modal damping ratio of each Ritz mode.
    rayleigh : (float, float), optional
        ``(alpha [1/s], beta [s])``.
    norms : dict
        ``"M"``, ``"K_tot"`` (Frobenius norms of ``M`` and ``K + K_f``) and ``"C_sparse"``
        (of the sparse damping ``C + C_f``) for the backward errors.

    Returns
    -------
    dict
        ``eigenvalues`` (k,), ``X`` (n, k) unit-norm shapes, ``residuals`` (k,) backward errors.
    """
    if modal_zeta is not None and rayleigh is not None:
        raise ValueError("give modal_zeta or rayleigh, not both")
    W, MW, KW, Z, w2 = rs.W, rs.MW, rs.KW, rs.Z, rs.omega2
    q = Z.shape[1]
    w = np.sqrt(np.clip(w2, 0, None))
    Kf = sp.csr_matrix(K_f)
    Cf = sp.csr_matrix(C_f)
    Pc = np.unique(np.concatenate([nonzero_rows(Kf), nonzero_rows(Kf.T), nonzero_rows(Cf), nonzero_rows(Cf.T)]))
    VP = W[Pc] @ Z
    cm = np.zeros(q) if modal_zeta is None else 2.0 * np.asarray(modal_zeta, float) * w
    alpha, beta = rayleigh if rayleigh is not None else (0.0, 0.0)
    lam, Q = ritz_qep(w2, VP.T @ (Kf[Pc][:, Pc] @ VP), VP.T @ (Cf[Pc][:, Pc] @ VP), fmin=fmin, fmax=fmax, cm=cm,
                      rayleigh=rayleigh)
    a = Z @ Q
    X = real_times_complex(W, a)
    Xn = normalize_shapes(X)
    if X.shape[1]:
        k = np.argmax(np.abs(Xn), axis=0)
        g = Xn[k, np.arange(X.shape[1])] / X[k, np.arange(X.shape[1])]
    else:
        g = np.ones(0)
    a, Q, X = a * g[None, :], Q * g[None, :], Xn
    # R = lam^2 MX + lam (C_m X + alpha MX + beta KX + C_f X) + KX + K_f X, with MX = MW a, KX = KW a,
    # C_m X = MW Z diag(cm) Q (V^T M X = Q)
    Bm = a * (lam**2 + lam * alpha)[None, :] + (Z @ (cm[:, None] * Q)) * lam[None, :]
    Bk = a * (1.0 + lam * beta)[None, :]
    R = real_times_complex(MW, Bm) + real_times_complex(KW, Bk)
    R[Pc] += Kf[Pc][:, Pc] @ X[Pc] + (Cf[Pc][:, Pc] @ X[Pc]) * lam[None, :]
    nC2 = norms["C_sparse"] ** 2
    if modal_zeta is not None and q:
        MV = MW @ Z
        MVP = MV[Pc]
        G = MV.T @ MV
        cross = np.sum((MVP.T @ (Cf[Pc][:, Pc] @ MVP)) * np.diag(cm))
        nC2 = nC2 + 2 * cross + np.trace((cm[:, None] * G) @ (cm[:, None] * G))
    nC = float(np.sqrt(max(nC2, 0.0)))
    res = np.linalg.norm(R, axis=0) / (np.abs(lam) ** 2 * norms["M"] + np.abs(lam) * nC + norms["K_tot"])
    return {"eigenvalues": lam, "X": X, "residuals": res}

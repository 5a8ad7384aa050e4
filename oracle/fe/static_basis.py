r"""Projection CEA on one fixed basis: the nominal modes plus attachment modes of the lining and contact DOFs.

A realisation of the brake differs from the nominal one only in the stiffness on the DOFs ``P`` of
the pads' linings and of the contact pairs (lining moduli, contact springs, :math:`K = K_0 +
\Delta K`) and in the friction terms :math:`K_f, C_f` on the pair DOFs. The lining stiffness is
linear in its Voigt coefficients, :math:`K_{lin} = \sum_k c_k K^{(k)}_{lin}`, and the contact
stiffness is :math:`\sum_i k_i b_ib_i^T` with :math:`b_i` the normal difference of pair ``i``. The
first-order static correction of the nominal modes :math:`\Phi` for *any* realisation,
:math:`(I - \Phi\Phi^TM)A^{-1}\Delta K\Phi` (:math:`A = K_0 - sM`, as in the block-Krylov space of
:mod:`oracle.fe.ritz`), therefore lies in the span of

* :math:`A^{-1}b_i`, the static responses to the pair loads (attachment modes), and
* :math:`A^{-1}K^{(k)}_{lin}\Phi`, the responses to the lining terms of the nominal modes,

both with :math:`\Phi` projected out. Optionally (``enrich``) second-order terms of the pair
responses are added: :math:`A^{-1}K_{lin,0}\hat S_B` and :math:`A^{-1}M\hat S_B` (only what is new
beyond the first-order space). The basis :math:`T = [\Phi, \ldots]` is M-orthonormalised once per
model (each column scaled to unit M-norm before a rank cut, so every load's response is kept), and
every matrix a realisation needs is formed in it offline: :math:`T^TK_{fixed}T`, the lining's
:math:`T^TK^{(k)}_{lin}T`, the pair rows of ``T``, Grams of :math:`[MT, K_0T]` and their ``P`` rows
(full-space residual norms), per-group energy Grams and the observation rows.

Per realisation the reduced stiffness is a sum of those pieces (no product of size ``n``), the real
Ritz modes below ``fcut`` come from one dense symmetric eigenproblem, the complex modes from the QEP
projected on them (modal damping in those coordinates, :func:`oracle.fe.ritz.ritz_qep`), the
backward errors from the Grams (a floor of about :math:`\sqrt{\epsilon}` times the terms' size
relative to the Frobenius normaliser: below ~1e-10 they are round-off), energy fractions from the
group Grams and shapes from the observation rows; full shapes (``n`` x modes) only on request. The
basis is fixed, so it represents a realisation less well than the Krylov space built for it: the
measured differences are in ``tests/test_fe_static_basis.py`` and
``benchmarks/results/static*_basis_accuracy_default.json``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from oracle.fe.ritz import ritz_qep
from oracle.fe.static_ooc import build_static_basis_ooc
from oracle.fe.static_rhs import correction_rhs, n_corrections
from oracle.linalg import nonzero_rows, real_times_complex, sparse_times_dense, symmetric_part

__all__ = ["StaticBasis", "build_static_basis", "static_dofs", "reduced_stiffness", "static_cea", "StaticCEA",
           "energy_shares"]

#: relative M-Gram eigenvalue below which a correction direction is dropped as dependent
RANK_TOL = 1e-12
#: second-order terms of the pair responses of the default basis: none (``basis="static"``); the
#: ``basis="static2"`` of :func:`oracle.fe.realisation.evaluate` adds :data:`ENRICH_SECOND` (coarse
#: mesh, rough lining: the unstable pair's growth rate 1.4 % off the per-realisation basis without
#: them, 0.5 % with them; on the default mesh 2617 instead of 1536 basis vectors, about 1.5 s more per
#: realisation; tests/test_fe_static_basis.py)
ENRICH = ()
ENRICH_SECOND = ("lining", "mass")
#: second-order directions new by less than sqrt(ENRICH_TOL) of their own norm are dropped
ENRICH_TOL = 1e-4
#: size [bytes] of the float64 corrections ``S`` (n x n_corrections) above which the basis is built
#: out of core (:mod:`oracle.fe.static_ooc`): the in-RAM build holds about five such arrays (coarse
#: 0.09 GB and default 0.9 GB stay in RAM; the fine mesh's 10.8 GB streams through disk)
IN_RAM_BYTES = 4 * 2**30


@dataclass(frozen=True)
class StaticBasis:
    r"""The fixed basis ``T = [Phi, attachment modes]`` of a model and everything a realisation needs in it.

    Attributes
    ----------
    T : ndarray or CombinedBasis, shape (n, N)
        M-orthonormal basis (``T^T M T = I`` to round-off; built out of core, to about 1e-6 in the
        directions near the rank cut, :mod:`oracle.fe.static_ooc`); the first ``n_nominal``
        columns are the nominal modes. Built out of core (``diagnostics["out_of_core"]``) it is a
        :class:`~oracle.fe.combined_basis.CombinedBasis` (nominal modes and corrections on disk
        times coefficients; ``T @ a``, ``T[rows]``, ``np.asarray(T)``); restored from a warm cache,
        a read-only ``numpy.memmap``. Only full shapes and design terms read it.
    P : ndarray of int, shape (p,)
        The lining and contact-pair DOFs (free-DOF indices, sorted).
    T_P : ndarray, shape (p, N)
        Rows ``P`` of ``T``.
    K_fixed : ndarray, shape (N, N) [N/m]
        :math:`T^T K_{fixed} T` (everything but lining and contact).
    K_lining : ndarray, shape (n_voigt, N, N) [m]
        :math:`T^T K^{(k)}_{lin} T` per Voigt coefficient.
    pad_z, rotor_z : ndarray, shape (n_pairs, N)
        Rows of the pairs' normal DOFs.
    H_MM, H_MK, H_KK : ndarray, shape (N, N)
        :math:`(MT)^T MT`, :math:`(MT)^T K_0T`, :math:`(K_0T)^T K_0T`.
    MT_P, KT_P : ndarray, shape (p, N)
        Rows ``P`` of :math:`MT` and :math:`K_0T`.
    H_TT : ndarray, shape (N, N)
        :math:`T^T T` (2-norms of lifted shapes).
    B_groups : ndarray of float32, shape (n_groups - 1, N, N) [kg]
        :math:`T^T\,\mathrm{sym}(E_g M)\,T` per energy group but the first (kinetic-energy shares;
        the first group's is the total :math:`a^Ha` minus the others).
    T_obs : ndarray, shape (n_obs, N)
        Rows of the observation DOFs.
    n_nominal : int
    K0_sparse : csr_matrix, shape (n, n) [N/m]
        The nominal realisation's stiffness (a realisation's change is ``K - K0_sparse``).
    diagnostics : dict
        ``p``, ``n_static_space`` (rank of S_hat kept), ``n_static`` (kept modes), cut-offs, timings.
    """

    T: np.ndarray
    P: np.ndarray
    T_P: np.ndarray
    K_fixed: np.ndarray
    K_lining: np.ndarray
    pad_z: np.ndarray
    rotor_z: np.ndarray
    H_MM: np.ndarray
    H_MK: np.ndarray
    H_KK: np.ndarray
    MT_P: np.ndarray
    KT_P: np.ndarray
    H_TT: np.ndarray
    B_groups: np.ndarray
    T_obs: np.ndarray
    n_nominal: int
    K0_sparse: sp.csr_matrix
    diagnostics: dict = field(default_factory=dict)

    @property
    def size(self) -> int:
        return int(self.T.shape[1])


def static_dofs(model) -> np.ndarray:
    """The DOFs ``P`` a realisation changes: rows of the lining matrices and every contact-pair DOF."""
    p = model.pairs
    parts = [nonzero_rows(sp.csr_matrix(K)) for K in model.K_lining]
    parts += [p.pad_dof, p.rotor_dof, p.pad_xy.ravel(), p.rotor_xy.ravel()]
    return np.unique(np.concatenate(parts).astype(np.int64))


def build_static_basis(model, nom, *, fcut_hz: float, rank_tol: float = RANK_TOL, enrich: tuple = ENRICH,
                       enrich_tol: float = ENRICH_TOL, chunk: int = 512, progress=None,
                       out_of_core: bool | None = None, ooc_chunk: int = 128,
                       workdir: str | None = None) -> StaticBasis:
    r"""Build the fixed basis of ``model`` from its nominal modes (once per model and cut-off).

    Parameters
    ----------
    model : BrakeModel
    nom : oracle.fe.ritz.NominalModes
        Nominal modes below ``fcut_hz`` and the factor of ``K0 - sM``.
    fcut_hz : float [Hz]
        Cut-off of the Ritz modes (diagnostics).
    rank_tol : float
        Directions of the corrections whose M-Gram eigenvalue is below ``rank_tol`` times the
        largest are dropped (dependent, or in the span of :math:`\Phi`).
    enrich : tuple of {"lining", "mass"}
        Second-order terms added for the pair loads: :math:`A^{-1}K_{lin,0}\hat S_B` (the nominal
        lining stiffness on the pair responses) and/or :math:`A^{-1}M\hat S_B` (their inertia).
    enrich_tol : float
        A second-order direction is kept when its part beyond the first-order space has an M-Gram
        eigenvalue above ``enrich_tol`` (each term scaled to unit M-norm first).
    chunk : int
        Right-hand sides per sparse solve.
    progress : callable, optional
        ``progress(stage: str)`` called at each stage (for a log or bar).
    out_of_core : bool, optional
        Stream the tall arrays through disk (:mod:`oracle.fe.static_ooc`; same algorithm, results
        equal to round-off, RAM ``O(n x ooc_chunk + N^2)``). Default: when the corrections would
        take more than :data:`IN_RAM_BYTES`. Refused with ``enrich``.
    ooc_chunk : int
        Columns per sparse solve and product of the out-of-core build.
    workdir : str, optional
        Directory of the out-of-core build's temporary maps (unlinked at once; default: the system
        temp dir).

    Returns
    -------
    StaticBasis
    """
    t0 = time.perf_counter()
    say = progress or (lambda _s: None)
    M = sp.csr_matrix(model.M)
    K0 = sp.csr_matrix(nom.K0)
    Phi = nom.Phi
    n, m = Phi.shape
    P = static_dofs(model)
    pairs = model.pairs
    npair = pairs.n
    # right-hand sides: the pairs' normal loads b_i and the lining's Voigt matrices times the nominal
    # modes, each scaled by its nominal coefficient (a unit relative change of that modulus term)
    c0 = model.lining_coefficients(model.spec["pads.lining.E_x"], model.spec["pads.lining.E_z"],
                                   model.spec["pads.lining.G_xz"])
    say(f"attachment modes ({npair} pair loads, {len(model.K_lining)} x {m} lining corrections)")
    n_corr_all = n_corrections(model, m)
    if out_of_core is None:
        out_of_core = n * n_corr_all * 8 > IN_RAM_BYTES
    if out_of_core:
        if enrich:
            raise ValueError(f"enrich={enrich!r}: the out-of-core build (n = {n}, {n_corr_all} corrections) makes "
                             "only the first-order basis; use enrich=() or out_of_core=False")
        f, d = build_static_basis_ooc(model, nom, P=P, c0=c0, rank_tol=rank_tol, chunk=ooc_chunk,
                                      directory=workdir, say=say)
        N = int(f["T"].shape[1])
        return StaticBasis(**f, diagnostics={
            "p": int(P.size), "n_pairs": int(npair), "n_corrections": d["n_corrections"],
            "n_attachment": d["n_attachment"], "n_second_order": 0, "basis_size": N, "fcut_hz": float(fcut_hz),
            "rank_tol": float(rank_tol), "enrich": [], **{k: v for k, v in d.items() if k.startswith("t_")},
            "t_total_s": time.perf_counter() - t0, "out_of_core": True})
    F = correction_rhs(model, Phi, c0, 0, n_corr_all)
    S = np.empty_like(F)
    for j in range(0, F.shape[1], chunk):
        S[:, j:j + chunk] = np.asarray(nom.factor.solve(F[:, j:j + chunk])).reshape(n, -1)
    del F
    MPhi = nom.MPhi
    for _pass in range(2):  # S <- (I - Phi Phi^T M) S, twice
        S -= Phi @ (MPhi.T @ S)
    extra = []
    for kind in enrich:
        # second-order terms of the pair responses: the nominal lining stiffness or the mass
        SB = S[:, :npair]
        if kind == "lining":
            Klin0 = model.lining_stiffness(model.spec["pads.lining.E_x"], model.spec["pads.lining.E_z"],
                                           model.spec["pads.lining.G_xz"])
            R = np.asarray(Klin0 @ SB)
        elif kind == "mass":
            R = sparse_times_dense(M, SB)
        else:
            raise ValueError(f"enrich: unknown kind {kind!r}; expected 'lining' or 'mass'")
        X = np.asarray(nom.factor.solve(R)).reshape(n, -1)
        for _pass in range(2):
            X -= Phi @ (MPhi.T @ X)
        extra.append(X)
    t_solve = time.perf_counter() - t0
    say("orthonormalise")
    n_corr = S.shape[1]
    Ts = _orthonormal(M, S, rank_tol)
    del S
    n_first = Ts.shape[1]
    if extra:
        # second-order terms: only what is new beyond the first-order space, by more than
        # sqrt(enrich_tol) of each term's own M-norm
        X = np.hstack(extra)
        del extra
        cx = np.sqrt(np.maximum(np.sum(X * sparse_times_dense(M, X), axis=0), 1e-300))
        X /= cx[None, :]
        MTs = sparse_times_dense(M, Ts)
        for _pass in range(2):
            X -= Ts @ (MTs.T @ X)
            X -= Phi @ (MPhi.T @ X)
        del MTs
        MX = sparse_times_dense(M, X)
        ev, U = np.linalg.eigh(symmetric_part(X.T @ MX))
        keep2 = ev > enrich_tol
        Ts = np.hstack([Ts, X @ (U[:, keep2] / np.sqrt(ev[keep2])[None, :])])
        del X, MX, U
    n_second = Ts.shape[1] - n_first
    T = np.hstack([Phi, Ts])
    del Ts
    # M-orthonormalise the whole basis (Cholesky of the formed Gram; the nominal block stays first)
    Gt = T.T @ sparse_times_dense(M, T)
    L = np.linalg.cholesky(0.5 * (Gt + Gt.T))
    T = np.ascontiguousarray(sla.solve_triangular(L, T.T, lower=True).T)
    MT = sparse_times_dense(M, T)
    K0T = sparse_times_dense(K0, T)
    t_basis = time.perf_counter() - t0 - t_solve
    say("reduced forms")
    Kr_fixed = T.T @ np.asarray(model.K_fixed @ T)
    T_P = T[P]
    Klin = np.stack([symmetric_part(T_P.T @ np.asarray(sp.csr_matrix(Kk)[P][:, P] @ T_P)) for Kk in model.K_lining])
    groups = np.asarray(model.dof_group)
    ng = int(groups.max()) + 1
    # groups 1.. in single precision (shares to ~1e-6); group 0 is the total a^H a minus the rest
    Bg = np.empty((ng - 1, T.shape[1], T.shape[1]), dtype=np.float32)
    for g in range(1, ng):
        rows = np.flatnonzero(groups == g)
        Bg[g - 1] = symmetric_part(T[rows].T @ MT[rows])
    return StaticBasis(
        T=T, P=P, T_P=T_P, K_fixed=symmetric_part(Kr_fixed), K_lining=Klin,
        pad_z=T[pairs.pad_dof], rotor_z=T[pairs.rotor_dof],
        H_MM=symmetric_part(MT.T @ MT), H_MK=MT.T @ K0T, H_KK=symmetric_part(K0T.T @ K0T), MT_P=MT[P], KT_P=K0T[P],
        H_TT=symmetric_part(T.T @ T), B_groups=Bg, T_obs=T[model.observation_dofs], n_nominal=m,
        K0_sparse=K0,
        diagnostics={"p": int(P.size), "n_pairs": int(npair), "n_corrections": int(n_corr),
                     "n_attachment": int(n_first), "n_second_order": int(n_second), "basis_size": int(T.shape[1]),
                     "fcut_hz": float(fcut_hz),
                     "rank_tol": float(rank_tol), "enrich": list(enrich), "t_solves_s": t_solve, "t_basis_s": t_basis,
                     "t_total_s": time.perf_counter() - t0, "out_of_core": False},
    )


def _qf(x: np.ndarray, A: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``Re(x_j^H A y_j)`` per column ``j`` for real ``A``."""
    return np.real(np.sum(np.conj(x) * real_times_complex(A, y), axis=0))


def _orthonormal(M, S: np.ndarray, rank_tol: float) -> np.ndarray:
    """M-orthonormal basis of the columns of ``S`` (each scaled to unit M-norm first, so the rank cut
    at ``rank_tol`` times the largest Gram eigenvalue keeps every column's response, however small)."""
    MS = sparse_times_dense(M, S)
    cn = np.sqrt(np.maximum(np.sum(S * MS, axis=0), 1e-300))
    S = S / cn[None, :]
    MS /= cn[None, :]
    ev, U = np.linalg.eigh(symmetric_part(S.T @ MS))
    keep = ev > rank_tol * ev.max()
    return S @ (U[:, keep] / np.sqrt(ev[keep])[None, :])


def reduced_stiffness(sb: StaticBasis, voigt: np.ndarray, pair_stiffness: np.ndarray) -> np.ndarray:
    """:math:`T^TKT` of a realisation from its lining Voigt coefficients and contact springs.

    Parameters
    ----------
    sb : StaticBasis
    voigt : ndarray, shape (n_voigt,) [Pa]
        Coefficients of the lining matrices (``BrakeModel.lining_coefficients``).
    pair_stiffness : ndarray, shape (n_pairs,) [N/m]
        Contact spring of each pair (0 where open).

    Returns
    -------
    ndarray, shape (N, N) [N/m]
    """
    voigt = np.asarray(voigt, float)
    if voigt.shape != (sb.K_lining.shape[0],):
        raise ValueError(f"voigt coefficients: expected shape ({sb.K_lining.shape[0]},), got {voigt.shape}")
    k = np.asarray(pair_stiffness, float)
    if k.shape != (sb.pad_z.shape[0],):
        raise ValueError(f"pair stiffness: expected shape ({sb.pad_z.shape[0]},), got {k.shape}")
    Kr = sb.K_fixed + np.tensordot(voigt, sb.K_lining, axes=1)
    a = np.flatnonzero(k)
    Db = sb.pad_z[a] - sb.rotor_z[a]
    Kr = Kr + Db.T @ (k[a][:, None] * Db)
    return symmetric_part(Kr)


@dataclass(frozen=True)
class StaticCEA:
    """Complex modes of one realisation on a :class:`StaticBasis`.

    Attributes
    ----------
    eigenvalues : ndarray of complex, shape (k,) [1/s]
    coefficients : ndarray of complex, shape (N, k)
        Shapes in the basis: ``x = T @ coefficients``, unit full-space 2-norm, phase fixed by the
        largest observed entry.
    residuals : ndarray, shape (k,)
        Full-space backward errors.
    energy : ndarray, shape (k, n_groups)
        Kinetic-energy share per group (rows sum to 1).
    Z : ndarray, shape (N, q)
        Real Ritz modes below the cut-off in the basis.
    omega2 : ndarray, shape (q,) [rad^2/s^2]
    """

    eigenvalues: np.ndarray
    coefficients: np.ndarray
    residuals: np.ndarray
    energy: np.ndarray
    Z: np.ndarray
    omega2: np.ndarray


def energy_shares(total: np.ndarray, rest: np.ndarray) -> np.ndarray:
    """Kinetic-energy shares per group from each mode's total and every group's but the first.

    The first group's energy is the total less the others. With the others from float32 Grams, a
    group a mode hardly moves can come out a few 1e-8 below zero (and another group above one), so
    the energies are clipped at zero before they are normalised: every share lies in [0, 1].

    Parameters
    ----------
    total : ndarray, shape (k,)
        Kinetic energy of each mode (any unit).
    rest : ndarray, shape (k, n_groups - 1)
        Energies of the groups after the first.

    Returns
    -------
    ndarray, shape (k, n_groups)
        Shares, rows summing to 1.
    """
    e = np.clip(np.column_stack([total - rest.sum(axis=1), rest]), 0.0, None)
    return e / e.sum(axis=1, keepdims=True)


def static_cea(sb: StaticBasis, Kr: np.ndarray, *, dK_PP: sp.spmatrix, K_f: sp.spmatrix, C_f: sp.spmatrix,
               fmin: float, fmax: float, fcut_hz: float, modal_zeta=None, rayleigh=None, norms: dict) -> StaticCEA:
    r"""Complex modes in ``[fmin, fmax]`` of a realisation projected on the fixed basis.

    Parameters
    ----------
    sb : StaticBasis
    Kr : ndarray, shape (N, N) [N/m]
        :math:`T^TKT` (:func:`reduced_stiffness`).
    dK_PP : sparse, shape (p, p) [N/m]
        :math:`K - K_0` on ``sb.P`` (for the residuals).
    K_f, C_f : sparse, shape (n, n)
        Friction stiffness [N/m] and damping [N s/m], supported on ``sb.P``.
    fmin, fmax, fcut_hz : float [Hz]
    modal_zeta : callable, optional
        ``modal_zeta(f_hz) -> zeta`` of the Ritz modes (modal damping table).
    rayleigh : (float, float), optional
        ``(alpha [1/s], beta [s])`` of :math:`C = \alpha M + \beta K`.
    norms : dict
        ``"M"``, ``"K_tot"`` (Frobenius norms of ``M`` and ``K + K_f``) and ``"C_sparse"`` (of
        ``C + C_f``) for the backward errors.

    Returns
    -------
    StaticCEA
    """
    if modal_zeta is not None and rayleigh is not None:
        raise ValueError("give modal_zeta or rayleigh, not both")
    P = sb.P
    N = sb.size
    om2, Z = sla.eigh(Kr, subset_by_value=(-np.inf, (2 * np.pi * fcut_hz) ** 2))
    q = Z.shape[1]
    w = np.sqrt(np.clip(om2, 0, None))
    Kf = sp.csr_matrix(K_f)[P][:, P]
    Cf = sp.csr_matrix(C_f)[P][:, P]
    # the friction terms in the Ritz modes, from the rows of P they touch (the pairs' DOFs: a third
    # of P on the fine mesh, whose lining DOFs they leave out)
    pattern = abs(Kf) + abs(Cf)
    fr = np.union1d(nonzero_rows(pattern), nonzero_rows(pattern.T))
    ZF = sb.T_P[fr] @ Z
    Kff, Cff = Kf[fr][:, fr], Cf[fr][:, fr]
    cm = np.zeros(q) if modal_zeta is None else 2.0 * np.asarray(modal_zeta(w / (2 * np.pi)), float) * w
    alpha, beta = rayleigh if rayleigh is not None else (0.0, 0.0)
    lam, Q = ritz_qep(om2, ZF.T @ (Kff @ ZF), ZF.T @ (Cff @ ZF) if Cf.nnz else np.zeros((q, q)), fmin=fmin,
                      fmax=fmax, cm=cm, rayleigh=rayleigh)
    k = lam.size
    a = real_times_complex(Z, Q)
    # unit full-space 2-norm, phase: the largest observed entry real and positive
    nrm = np.sqrt(np.maximum(_qf(a, sb.H_TT, a), 1e-300))
    a, Q = a / nrm[None, :], Q / nrm[None, :]
    if k:
        xo = real_times_complex(sb.T_obs, a)
        j = np.argmax(np.abs(xo), axis=0)
        ph = xo[j, np.arange(k)]
        g = np.abs(ph) / ph
        a, Q = a * g[None, :], Q * g[None, :]
    # residual R = MT u + K0T v + E_P w (T^T M T = I, so V^T M x = Q and C_m x = MT Z diag(cm) Q)
    u = a * (lam**2 + lam * alpha)[None, :] + real_times_complex(Z, cm[:, None] * Q) * lam[None, :]
    v = a * (1.0 + lam * beta)[None, :]
    xP = real_times_complex(sb.T_P, a)
    dK = sp.csr_matrix(dK_PP)
    wv = (dK @ xP) * (1.0 + lam * beta)[None, :] + Kf @ xP + (Cf @ xP) * lam[None, :]
    r2 = (_qf(u, sb.H_MM, u) + 2 * _qf(u, sb.H_MK, v) + _qf(v, sb.H_KK, v)
          + 2 * _qf(wv, sb.MT_P, u) + 2 * _qf(wv, sb.KT_P, v) + np.sum(np.abs(wv) ** 2, axis=0))
    nC2 = norms["C_sparse"] ** 2
    if modal_zeta is not None and q:
        # ||C_s + MV diag(cm) V^T M||_F^2 with MV = MT Z: the cross and low-rank terms from Grams
        G = Z.T @ sb.H_MM @ Z
        MVF = sb.MT_P[fr] @ Z  # C_f touches the rows fr of P only
        cross = np.sum((MVF.T @ (Cff @ MVF)) * np.diag(cm)) if Cf.nnz else 0.0
        nC2 = nC2 + 2 * cross + np.trace((cm[:, None] * G) @ (cm[:, None] * G))
    nC = float(np.sqrt(max(nC2, 0.0)))
    res = np.sqrt(np.maximum(r2, 0.0)) / (np.abs(lam) ** 2 * norms["M"] + np.abs(lam) * nC + norms["K_tot"])
    # kinetic-energy shares Re(x_g^H (M x)_g) = a^H B_g a, all groups in one real product
    ng = sb.B_groups.shape[0] + 1
    if k:
        a32 = np.hstack([a.real, a.imag]).astype(np.float32)
        Ba = (sb.B_groups.reshape((ng - 1) * N, N) @ a32).reshape(ng - 1, N, 2 * k).astype(np.float64)
        rest = (np.sum(a.real[None, :, :] * Ba[:, :, :k], axis=1) + np.sum(a.imag[None, :, :] * Ba[:, :, k:], axis=1)).T
        total = np.real(np.sum(np.conj(a) * a, axis=0))  # T^T M T = I
        e = energy_shares(total, rest)
    else:
        e = np.zeros((0, ng))
    return StaticCEA(eigenvalues=lam, coefficients=a, residuals=res, energy=e, Z=Z, omega2=om2)

"""Static pad-rotor contact under brake pressure: penalty springs, no tension, active set.

Each contact pair ``i`` (a lining face node facing a rotor face node, see
:class:`~oracle.fe.model.ContactPairs`) is a normal penalty spring of stiffness
:math:`k_i = k_A A_i` (stiffness per area times tributary area) that acts only in compression.
With :math:`s_i = \\pm 1` the pad's normal towards the rotor, the approach of the pair is
:math:`a_i = s_i (u^{pad}_{z,i} - u^{rot}_{z,i})` and its penetration
:math:`\\delta_i = a_i - g_i` with the initial gap :math:`g_i = r_i - \\min_j r_j` from the
roughness heights :math:`r_i` (the pad's own minimum, so that every pad touches first with its
highest asperity; flat lining: :math:`r = 0`). The normal force is
:math:`N_i = k_i \\max(\\delta_i, 0)`.

The static model is statically condensed onto the pair DOFs: the rotor block (clamped, fixed for
a spec, condensed once and cached) and the pad block (pads, abutment clips in the pad plane,
bracket; condensed per lining realisation by one factorisation whose trailing block is the
condensed stiffness, in an elimination order found once per model, :func:`pad_elimination`).
The calliper springs and the axial clip springs are left out of the preload (the hydraulic
pressure and its calliper reaction are the applied backplate pressure; the pads slide axially in
their clips), so every pad's total normal contact force equals pressure times its loaded area
exactly. The active set :math:`A` is iterated, :math:`A_{k+1} = \\{i: \\delta_i(u_k) > 0\\}`,
from all pairs active until it repeats; each iteration solves the pad side only, the rotor
eliminated through its compliance (the contact springs in series with it).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from oracle.factorize import cholmod_available, spd_factor

from oracle.fe.model import LUMPED_BODIES, BrakeModel

__all__ = ["ContactState", "ContactNotConverged", "solve_contact", "condensed_stiffness", "initial_gaps",
           "StaticBlocks", "static_blocks", "PadElimination", "pad_elimination"]


class ContactNotConverged(RuntimeError):
    """The active-set iteration did not settle within the allowed iterations."""


@dataclass(frozen=True)
class ContactState:
    """Converged static contact of one realisation.

    Attributes
    ----------
    active : ndarray of bool, shape (n_pairs,)
    normal_force : ndarray, shape (n_pairs,) [N]
        :math:`N_i \\ge 0`, zero off the active set.
    stiffness : ndarray, shape (n_pairs,) [N/m]
        Penalty stiffness :math:`k_i` of every pair (active or not).
    penetration : ndarray, shape (n_pairs,) [m]
        :math:`\\delta_i` (negative: open gap).
    gap : ndarray, shape (n_pairs,) [m]
        Initial gaps :math:`g_i`.
    iterations : int
    pressure : float [Pa]
    equilibrium_error : ndarray, shape (2,)
        Per pad :math:`|\\sum N_i - p A| / (p A)`.
    timings : dict [s]
    """

    active: np.ndarray
    normal_force: np.ndarray
    stiffness: np.ndarray
    penetration: np.ndarray
    gap: np.ndarray
    iterations: int
    pressure: float
    equilibrium_error: np.ndarray
    history: tuple = ()
    timings: dict = field(default_factory=dict)

    @property
    def contact_fraction(self) -> float:
        """Share of lining-face nodes in contact [-]."""
        return float(self.active.mean())

    @property
    def total_force(self) -> float:
        """Sum of the normal forces over both pads [N]."""
        return float(self.normal_force.sum())


def initial_gaps(roughness, pad: np.ndarray) -> np.ndarray:
    """Initial gaps :math:`g_i = r_i - \\min_{j \\in pad(i)} r_j` [m], shape (n_pairs,).

    Parameters
    ----------
    roughness : None or array_like, shape (n_pairs,) [m]
        Heights of the lining-surface nodes; ``None`` is a flat lining.
    pad : ndarray of int, shape (n_pairs,)
        Pad of each pair.
    """
    if roughness is None:
        return np.zeros(pad.size)
    r = np.asarray(roughness, float).reshape(-1)
    if r.size != pad.size:
        raise ValueError(f"roughness has {r.size} heights, expected {pad.size} (one per lining-surface node)")
    if not np.all(np.isfinite(r)):
        raise ValueError("roughness heights must be finite")
    g = np.empty_like(r)
    for p in np.unique(pad):
        sel = pad == p
        g[sel] = r[sel] - r[sel].min()
    return g


#: size [bytes] of the dense coupling block of one interior block above which :func:`_schur`
#: solves its kept columns in chunks (the fine mesh's rotor: 300k interior DOFs x 1950 pair DOFs
#: would be 4.7 GB twice over); coarse and default meshes stay below it
SCHUR_DENSE_BYTES = 2**30


def _schur(K: sp.spmatrix, c: np.ndarray, f: np.ndarray | None = None, via: np.ndarray | None = None):
    """Dense Schur complement of sparse SPD ``K`` onto DOFs ``c`` (and the condensed load).

    The interior is eliminated per connected block (each block solves only for the kept DOFs it
    touches). ``via`` are DOFs kept through the sparse elimination and condensed densely after it:
    the few DOFs of a body that couples otherwise separate parts (the bracket holding both pads),
    so the pads' interiors are eliminated one pad at a time. The result is exact either way.
    """
    from scipy.sparse.csgraph import connected_components

    n = K.shape[0]
    c = np.asarray(c, dtype=np.int64)
    via = np.zeros(0, dtype=np.int64) if via is None else np.setdiff1d(np.asarray(via, dtype=np.int64), c)
    keep = np.concatenate([c, via])
    mask = np.zeros(n, dtype=bool)
    mask[keep] = True
    i = np.nonzero(~mask)[0]
    K = K.tocsr()
    Kii = K[i][:, i].tocsr()
    Kic = K[i][:, keep].tocsc()
    S = K[keep][:, keep].toarray()
    fi = None if f is None else np.asarray(f, float)[i]
    fk = None if f is None else np.asarray(f, float)[keep].copy()
    nb, lab = connected_components(Kii, directed=False)
    for b in range(nb):
        rows = np.nonzero(lab == b)[0]
        Kb = Kii[rows][:, rows]
        Cb = Kic[rows]
        cols = np.flatnonzero(np.diff(Cb.tocsc().indptr))
        if cols.size == 0 and f is None:
            continue
        fac = spd_factor(Kb.tocsc())
        if cols.size and rows.size * cols.size * 8 <= SCHUR_DENSE_BYTES:
            Cbs = Cb[:, cols].tocsc()
            X = np.asarray(fac.solve(Cbs.toarray())).reshape(rows.size, -1)
            S[np.ix_(cols, cols)] -= np.asarray(Cbs.T @ X)  # the sparse coupling: nnz x cols, not rows x cols^2
        elif cols.size:  # large block (fine mesh rotor): the kept columns in chunks, sparse products
            Cbs = Cb[:, cols].tocsc()
            step = max(1, SCHUR_DENSE_BYTES // (8 * rows.size))
            for a in range(0, cols.size, step):
                X = np.asarray(fac.solve(Cbs[:, a:a + step].toarray())).reshape(rows.size, -1)
                S[np.ix_(cols, cols[a:a + step])] -= np.asarray(Cbs.T @ X)
                del X
        if f is not None:
            y = np.asarray(fac.solve(fi[rows])).ravel()
            fk -= Cb.T @ y
    S = 0.5 * (S + S.T)
    nc = c.size
    if via.size:  # condense the coupling DOFs densely
        Scc, Scv, Svv = S[:nc, :nc], S[:nc, nc:], S[nc:, nc:]
        Y = np.linalg.solve(Svv, np.column_stack([Scv.T] + ([] if f is None else [fk[nc:]])))
        S = Scc - Scv @ Y[:, :nc]
        S = 0.5 * (S + S.T)
        if f is not None:
            fk = fk[:nc] - Scv @ Y[:, nc]
    if f is None:
        return S, None
    return S, fk[:nc]


@dataclass(frozen=True)
class StaticBlocks:
    """What the condensation of every realisation shares (:func:`static_blocks`, once per model).

    Attributes
    ----------
    rotor, pad : ndarray of int
        Positions within ``model.static_dofs`` of the rotor's and of the rest's (pads, clips,
        bracket) static DOFs.
    pad_dofs : ndarray of int
        The latter as free-DOF indices (``static_dofs[pad]``).
    pad_fixed : csr_matrix [N/m]
        The pad block of ``model.K_static_fixed`` (everything but the lining).
    pad_pairs : ndarray of int
        Positions of the pairs' pad DOFs within ``pad``.
    rotor_pairs : ndarray of int
        Positions of the pairs' rotor DOFs within ``rotor``.
    bracket : ndarray of int
        Positions of the rigid bracket's DOFs within ``pad`` (kept through the sparse elimination;
        empty for the FE bracket).
    f_pad : ndarray [N/Pa]
        The unit-pressure load on ``pad``.
    """

    rotor: np.ndarray
    pad: np.ndarray
    pad_dofs: np.ndarray
    pad_fixed: sp.csr_matrix
    pad_pairs: np.ndarray
    rotor_pairs: np.ndarray
    bracket: np.ndarray
    f_pad: np.ndarray


def static_blocks(model: BrakeModel) -> StaticBlocks:
    """The model's :class:`StaticBlocks`, built on first use and kept in ``model.cache.static_blocks``."""
    if model.cache.static_blocks is not None:
        return model.cache.static_blocks
    pairs = model.pairs
    sd = model.static_dofs
    loc = np.full(model.n_dof, -1, dtype=np.int64)
    loc[sd] = np.arange(sd.size)
    comp = model.node_component[model.free[sd] // 3]
    rotor, pad = np.nonzero(comp == 0)[0], np.nonzero(comp != 0)[0]
    lr = np.full(sd.size, -1, dtype=np.int64)
    lr[rotor] = np.arange(rotor.size)
    lp = np.full(sd.size, -1, dtype=np.int64)
    lp[pad] = np.arange(pad.size)
    # the rigid bracket couples the two pads: kept through the sparse elimination so each pad's
    # interior is eliminated on its own, then condensed densely; an FE bracket (thousands of DOFs)
    # is eliminated with the pads' interiors instead
    if "bracket" in model.lumped:
        bracket = np.nonzero(np.isin(comp[pad], LUMPED_BODIES["bracket"]))[0]
    else:
        bracket = np.zeros(0, dtype=np.int64)
    pad_dofs = sd[pad]
    blocks = StaticBlocks(rotor=rotor, pad=pad, pad_dofs=pad_dofs,
                          pad_fixed=model.K_static_fixed.tocsr()[pad_dofs][:, pad_dofs].tocsr(),
                          pad_pairs=lp[loc[pairs.pad_dof]], rotor_pairs=lr[loc[pairs.rotor_dof]], bracket=bracket,
                          f_pad=np.asarray(model.f_pressure[pad_dofs], float))
    model.cache.static_blocks = blocks
    return blocks


@dataclass(frozen=True)
class PadElimination:
    """The order in which a realisation factorises the pad block (:func:`pad_elimination`, once per model).

    The pad block is factorised whole, its interior first in a fill-reducing order and the kept
    DOFs (pair DOFs, then the bracket's) last, so that the Schur complement on the kept DOFs is
    the trailing block of the factors, :math:`S = L_{kk} U_{kk}`: one factorisation and no
    solves with the kept columns (those solves were most of the contact time on the fine mesh).
    The order depends on the sparsity pattern only, the same for every lining realisation.

    Attributes
    ----------
    order : ndarray of int, shape (n_pad,)
        Positions within ``StaticBlocks.pad``: the interior in elimination order, then
        ``StaticBlocks.pad_pairs``, then ``StaticBlocks.bracket``.
    n_keep : int
        Number of kept DOFs (pairs and bracket) at the end of ``order``.
    fixed : csr_matrix [N/m]
        ``StaticBlocks.pad_fixed`` in ``order``.
    f : ndarray [N/Pa]
        ``StaticBlocks.f_pad`` in ``order``.
    """

    order: np.ndarray
    n_keep: int
    fixed: sp.csr_matrix
    f: np.ndarray


def pad_elimination(model: BrakeModel) -> PadElimination:
    """The model's :class:`PadElimination`, built on first use and kept in ``model.cache.pad_elimination``.

    The interior's order is found on the pattern of the fixed part plus every lining matrix
    (made diagonally dominant), once: CHOLMOD's approximate minimum degree where CHOLMOD is
    installed (the realisations then factorise with CHOLMOD, :func:`_pad_schur`), else SuperLU's
    minimum degree on :math:`A^T + A` (one symbolic-and-numeric factorisation of the interior).
    """
    import scipy.sparse.linalg as spla

    if model.cache.pad_elimination is not None:
        return model.cache.pad_elimination
    b = static_blocks(model)
    n = b.pad.size
    P = abs(b.pad_fixed).tocsr()
    for Kk in model.K_lining:
        P = P + abs(sp.csr_matrix(Kk)[b.pad_dofs][:, b.pad_dofs])
    keep = np.concatenate([b.pad_pairs, b.bracket])
    mask = np.zeros(n, dtype=bool)
    mask[keep] = True
    interior = np.flatnonzero(~mask)
    Pi = P[interior][:, interior].tocsc()
    Pi = Pi + sp.diags(np.asarray(abs(Pi).sum(axis=1)).ravel() + 1.0)  # diagonally dominant: no pivoting
    if cholmod_available():
        from sksparse.cholmod import analyze

        first = np.asarray(analyze(Pi.tocsc(), ordering_method="amd").P())
    else:
        lu = spla.splu(Pi.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
        first = np.argsort(lu.perm_c)
    order = np.concatenate([interior[first], keep])
    pe = PadElimination(order=order, n_keep=int(keep.size), fixed=b.pad_fixed[order][:, order].tocsr(),
                        f=np.asarray(b.f_pad[order], float))
    model.cache.pad_elimination = pe
    return pe


def _trailing_superlu(Kp: sp.spmatrix, m: int):
    """``(S, L_kk, y -> L^{-1} y)`` of SuperLU's LU of ``Kp`` in its given order, or ``None`` where it pivots."""
    import scipy.sparse.linalg as spla

    n = Kp.shape[0]
    lu = spla.splu(sp.csc_matrix(Kp), permc_spec="NATURAL", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    if not (np.array_equal(lu.perm_r, np.arange(n)) and np.array_equal(lu.perm_c, np.arange(n))):
        return None
    Lf = lu.L.tocsr()
    Lkk = Lf[n - m:, n - m:].toarray()
    S = Lkk @ lu.U.tocsc()[n - m:, n - m:].toarray()
    return 0.5 * (S + S.T), Lkk, lambda y: spla.spsolve_triangular(Lf, y, lower=True, unit_diagonal=True)


def _trailing_cholmod(Kp: sp.spmatrix, m: int):
    """``(S, L_kk, y -> L^{-1} y)`` of CHOLMOD's LL^T of ``Kp + D`` (``D``: the kept block's diagonal)
    in its given order, or ``None`` where CHOLMOD permutes it or finds it indefinite."""
    from sksparse.cholmod import CholmodError, cholesky

    n = Kp.shape[0]
    Kp = sp.csc_matrix(Kp)
    dk = np.abs(Kp.diagonal()[n - m:])
    try:
        fac = cholesky(Kp + sp.diags(np.concatenate([np.zeros(n - m), dk])).tocsc(), ordering_method="natural",
                       mode="supernodal")
    except CholmodError:
        return None
    if not np.array_equal(fac.P(), np.arange(n)):
        return None
    Lkk = fac.L().tocsc()[n - m:, n - m:].toarray()
    S = Lkk @ Lkk.T - np.diag(dk)
    return 0.5 * (S + S.T), Lkk, lambda y: np.asarray(fac.solve_L(y, use_LDLt_decomposition=False)).ravel()


def _rotor_schur(K: sp.spmatrix, c: np.ndarray) -> np.ndarray:
    """The rotor block condensed onto its pair DOFs ``c``: :func:`_schur` by one factorisation.

    With CHOLMOD the block is factorised once with its interior first, in CHOLMOD's default
    fill-reducing order of the interior's pattern (AMD, or METIS where that fills less), and ``c``
    last, and the Schur complement is read off the trailing block of the factor
    (:func:`_trailing_cholmod`): no solve per pair DOF (on the fine mesh the 1950 solves against the
    rotor's 300k interior DOFs took most of the 196 s contact set-up). Without CHOLMOD, or where the
    factorisation does not keep the order, the interior is eliminated by :func:`_schur`. The same
    complement either way, to round-off.

    Parameters
    ----------
    K : sparse, shape (n, n) [N/m]
        The rotor's static stiffness (symmetric positive definite: the rotor is supported).
    c : ndarray of int, shape (n_pairs,)
        Positions of the pairs' rotor DOFs in ``K``.

    Returns
    -------
    ndarray, shape (n_pairs, n_pairs) [N/m]
    """
    c = np.asarray(c, dtype=np.int64)
    if cholmod_available():
        from sksparse.cholmod import analyze

        K = sp.csr_matrix(K)
        mask = np.zeros(K.shape[0], dtype=bool)
        mask[c] = True
        interior = np.flatnonzero(~mask)
        first = np.asarray(analyze(sp.csc_matrix(K[interior][:, interior]), ordering_method="default").P())
        order = np.concatenate([interior[first], c])
        trailing = _trailing_cholmod(K[order][:, order], c.size)
        if trailing is not None:
            return trailing[0]
    return _schur(K, c)[0]


def _pad_schur(model: BrakeModel, lining: sp.spmatrix):
    """The pad block condensed onto the pair DOFs for a realisation's lining stiffness (:class:`PadElimination`).

    Returns the same ``(S, f)`` as the elimination pad by pad (``_schur`` with the bracket kept
    through it), to round-off. With CHOLMOD the block is factorised as :math:`LL^T` in the given
    order with the kept block's diagonal ``D`` added (``S`` itself may be singular: a pad free to
    slide axially is held by its contact springs only), so :math:`S = L_{kk}L_{kk}^T - D`; without
    it as SuperLU's :math:`LU` (unit lower ``L``), :math:`S = L_{kk}U_{kk}`. Either falls back to
    the pad-by-pad elimination where the factorisation does not keep the order (SuperLU pivoting
    off the diagonal, a CHOLMOD permutation, an indefinite block). On the fine mesh a realisation's
    contact took 3.7 s with CHOLMOD against 10.3 s with SuperLU
    (``benchmarks/results/oracle_speed_static_fine*.json``).
    """

    b = static_blocks(model)
    pe = pad_elimination(model)
    od = b.pad_dofs[pe.order]
    Kp = sp.csr_matrix(lining)[od][:, od] + pe.fixed
    n, m = Kp.shape[0], pe.n_keep
    trailing = _trailing_cholmod(Kp, m) if cholmod_available() else _trailing_superlu(Kp, m)
    if trailing is None:
        Kq = (b.pad_fixed + sp.csr_matrix(lining)[b.pad_dofs][:, b.pad_dofs]).tocsr()
        return _schur(Kq, b.pad_pairs, b.f_pad, via=b.bracket)
    S, Lkk, lower_solve = trailing
    # the condensed load f_k - A_ki A_ii^-1 f_i = L_kk y_k with L y = f
    f = Lkk @ lower_solve(pe.f)[n - m:]
    nc = b.pad_pairs.size
    if m > nc:  # condense the bracket densely
        Scc, Scv, Svv = S[:nc, :nc], S[:nc, nc:], S[nc:, nc:]
        Y = np.linalg.solve(Svv, np.column_stack([Scv.T, f[nc:]]))
        S = Scc - Scv @ Y[:, :nc]
        f = f[:nc] - Scv @ Y[:, nc]
    return 0.5 * (S + S.T), f


def condensed_stiffness(model: BrakeModel, K_static: sp.spmatrix | None = None, *, lining: sp.spmatrix | None = None):
    """Condensed static stiffness on the pair DOFs and the condensed unit-pressure load.

    Parameters
    ----------
    model : BrakeModel
    K_static : sparse, shape (n_free, n_free), optional
        Static stiffness (``model.K_static_fixed`` plus the lining stiffness).
    lining : sparse, shape (n_free, n_free), optional
        Instead of ``K_static``: the lining stiffness alone. The fixed part's pad block is then
        sliced once per model (:func:`static_blocks`) and the pad block condensed by one
        factorisation in the order of :func:`pad_elimination`: the same condensed stiffness to
        round-off, without a solve per pair DOF (most of the contact time on the fine mesh).

    Returns
    -------
    S : ndarray, shape (2 n_pairs, 2 n_pairs) [N/m]
        Unknowns ordered (pad z of every pair, rotor z of every pair).
    f : ndarray, shape (2 n_pairs,) [N/Pa]
    """
    Sp, fp, Sr = _condensed_parts(model, K_static, lining)
    nc = model.pairs.n
    S = np.zeros((2 * nc, 2 * nc))
    S[:nc, :nc] = Sp
    S[nc:, nc:] = Sr
    # the rotor carries no applied load (the pressure acts on the backplates only)
    return S, np.concatenate([fp, np.zeros(nc)])


def _condensed_parts(model: BrakeModel, K_static, lining):
    """Pad block condensed (``Sp``, ``fp``) and the rotor's (``Sr``, cached) on the pair DOFs."""
    if (K_static is None) == (lining is None):
        raise ValueError("give either K_static or lining")
    b = static_blocks(model)
    # rotor block: the same for every realisation of a spec (the lining is the pads'), cached
    if model.cache.rotor_schur is None:
        Ks = model.K_static_fixed if K_static is None else K_static
        rd = model.static_dofs[b.rotor]
        Sr = _rotor_schur(Ks.tocsr()[rd][:, rd], b.rotor_pairs)
        model.cache.rotor_schur = Sr
        model.cache.rotor_compliance = None  # of a previous rotor block, if any
    if lining is not None:
        Sp, fp = _pad_schur(model, lining)
    else:
        Sp, fp = _schur(K_static.tocsr()[b.pad_dofs][:, b.pad_dofs], b.pad_pairs, b.f_pad, via=b.bracket)
    return Sp, fp, model.cache.rotor_schur


def _rotor_compliance(model: BrakeModel) -> np.ndarray:
    """:math:`S_r^{-1}` [m/N], shape (n_pairs, n_pairs): the clamped rotor's compliance on the pair DOFs (cached)."""
    if model.cache.rotor_compliance is None:
        Sr = model.cache.rotor_schur
        F = sla.cho_solve(sla.cho_factor(Sr, check_finite=False), np.eye(Sr.shape[0]), check_finite=False)
        model.cache.rotor_compliance = 0.5 * (F + F.T)
    return model.cache.rotor_compliance


def _spd_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^{-1} b`` by Cholesky, by LU where ``A`` is not numerically positive definite."""
    try:
        return sla.cho_solve(sla.cho_factor(A, check_finite=False), b, check_finite=False)
    except np.linalg.LinAlgError:
        return np.linalg.solve(A, b)


def _active_set_solve(Sp, fp, Fr, k, g, s, act):
    """Pad and rotor pair displacements for the active set ``act`` (penalty springs ``k`` on it).

    The rotor is eliminated through its compliance ``Fr``: an active pair's spring in series with
    the rotor's compliance there is :math:`Q^{-1}`, :math:`Q = K_A^{-1} + F_{r,AA}`, so the pad
    side solves :math:`(S_p + E Q^{-1} E^T) u_p = f_p + E Q^{-1} (g s)_A` and the rotor follows
    as :math:`u_r = F_r E Q^{-1} (u_{p,A} - (g s)_A)`: the same solution as the coupled system
    of both sides, on half the unknowns.
    """
    A = np.flatnonzero(act)
    Q = Fr[np.ix_(A, A)] + np.diag(1.0 / k[A])
    Qinv = _spd_solve(Q, np.eye(A.size))
    Qinv = 0.5 * (Qinv + Qinv.T)
    gs = g[A] * s[A]
    H = Sp.copy()
    H[np.ix_(A, A)] += Qinv
    rhs = fp.copy()
    rhs[A] += Qinv @ gs
    up = _spd_solve(H, rhs)
    ur = Fr[:, A] @ (Qinv @ (up[A] - gs))
    return up, ur


def solve_contact(
    model: BrakeModel,
    K_static: sp.spmatrix | None = None,
    *,
    lining: sp.spmatrix | None = None,
    pressure: float,
    roughness=None,
    max_iterations: int | None = None,
) -> ContactState:
    """Static contact state under ``pressure`` with roughness heights.

    Parameters
    ----------
    model : BrakeModel
    K_static : sparse, shape (n_free, n_free) [N/m], optional
        Static stiffness of the realisation (``model.K_static_fixed`` + lining stiffness).
    lining : sparse, shape (n_free, n_free) [N/m], optional
        Instead of ``K_static``: the realisation's lining stiffness alone (see :func:`condensed_stiffness`).
    pressure : float [Pa]
        Brake pressure on the backplates (> 0).
    roughness : None or array_like, shape (n_pairs,) [m]
        Lining-surface heights, one per contact pair (``model.pairs`` order).
    max_iterations : int, optional
        Default ``contact.max_iterations`` of the spec.

    Returns
    -------
    ContactState

    Raises
    ------
    ContactNotConverged
        The active set still changed after ``max_iterations`` iterations.
    """
    if not pressure > 0:
        raise ValueError(f"pressure must be positive [Pa], got {pressure}")
    if model.spec.choice("rotor.mounting") == "free":
        raise ValueError("static contact needs a supported rotor: rotor.mounting = 'free' leaves it floating under "
                         "the brake load; use 'bolt_circle' or 'hub_spring'")
    t0 = time.perf_counter()
    pairs = model.pairs
    nc = pairs.n
    g = initial_gaps(roughness, pairs.pad)
    k = model.spec["contact.stiffness_per_area"] * pairs.area
    max_it = int(model.spec["contact.max_iterations"]) if max_iterations is None else int(max_iterations)
    Sp, fp1, _ = _condensed_parts(model, K_static, lining)
    Fr = _rotor_compliance(model)
    t_cond = time.perf_counter() - t0
    fp = pressure * fp1
    # b_i^T u = s_i (u_pad_i - u_rot_i)
    s = pairs.sign
    active = np.ones(nc, dtype=bool)
    history = []
    u = np.zeros(2 * nc)
    for it in range(1, max_it + 1):
        act = active.copy()
        for p in np.unique(pairs.pad):  # at least three points per pad keep the pad from tilting freely
            sel = np.nonzero(pairs.pad == p)[0]
            if act[sel].sum() < 3:
                approach = s[sel] * (u[sel] - u[nc + sel]) - g[sel]
                act[sel[np.argsort(-approach)[:3]]] = True
        up, ur = _active_set_solve(Sp, fp, Fr, k, g, s, act)
        u = np.concatenate([up, ur])
        pen = s * (u[:nc] - u[nc:]) - g
        new = pen > 0
        history.append(int(new.sum()))
        if np.array_equal(new, act):
            active, n_it = new, it
            break
        active = new
    else:
        raise ContactNotConverged(
            f"contact active set did not settle in {max_it} iterations (active counts of the last "
            f"iterations: {history[-6:]}); raise contact.max_iterations or check the penalty stiffness "
            f"and roughness scale"
        )
    N = np.where(active, k * pen, 0.0)
    err = np.zeros(2)
    for p in (0, 1):
        PA = pressure * model.loaded_area[p]
        err[p] = abs(N[pairs.pad == p].sum() - PA) / PA
    return ContactState(
        active=active, normal_force=N, stiffness=k, penetration=pen, gap=g, iterations=n_it,
        pressure=float(pressure), equilibrium_error=err, history=tuple(history),
        timings={"condense_s": t_cond, "total_s": time.perf_counter() - t0},
    )

"""Normal modes of assembled (M, K) matrices under linear changes, and their exact sensitivities.

A model of assembled matrices changes linearly in its parameters:
:math:`K(\\theta) = K_0 + \\sum_p \\theta_p B^K_p`, :math:`M(\\theta) = M_0 + \\sum_p \\theta_p B^M_p`.
For a mass-normalised mode :math:`\\varphi_i` of :math:`K\\varphi = \\omega^2 M\\varphi` the
derivative of its eigenvalue is (simple eigenvalue; Fox & Kapoor 1968)

.. math:: \\frac{\\partial \\omega_i^2}{\\partial\\theta_p} = \\varphi_i^T (B^K_p - \\omega_i^2 B^M_p) \\varphi_i,

and of its frequency :math:`f_i = \\omega_i / 2\\pi`:
:math:`\\partial f_i/\\partial\\theta_p = (\\partial\\omega_i^2/\\partial\\theta_p) / (8\\pi^2 f_i)`.

The change matrices for effects located by DOF sets are built here too: the stiffness or mass
block of a set of DOFs (a component's scale), a grounded spring or a point mass spread over a
set's translations, and a spring between the mean motions of two sets.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

__all__ = ["block_part", "frequency_sensitivities", "grounded_spring", "normal_modes", "point_mass",
           "reduced_modes", "ritz_basis", "set_link", "translation_mass"]

#: Above this many DOFs :func:`normal_modes` uses the sparse shift-invert solver.
DENSE_LIMIT = 1500


def normal_modes(K, M, n_modes: int, *, fmin_hz: float = 0.0):
    """The ``n_modes`` lowest normal modes above ``fmin_hz`` of the symmetric parts of ``K``, ``M``.

    Parameters
    ----------
    K, M : sparse or dense matrix, shape (n, n) [N/m], [kg]
    n_modes : int
    fmin_hz : float
        Modes at or below this frequency (rigid-body modes) are skipped [Hz].

    Returns
    -------
    freq_hz : ndarray, shape (k,) [Hz], ascending, ``k <= n_modes``
    phi : ndarray, shape (n, k)
        Mass-normalised: :math:`\\Phi^T M \\Phi = I`.
    omega2 : ndarray, shape (k,) [rad²/s²]
    """
    n = K.shape[0]
    Ks = 0.5 * (K + K.T)
    Ms = 0.5 * (M + M.T)
    if n <= DENSE_LIMIT:
        Kd = Ks.toarray() if sp.issparse(Ks) else np.asarray(Ks, float)
        Md = Ms.toarray() if sp.issparse(Ms) else np.asarray(Ms, float)
        w2, V = sla.eigh(Kd, Md)
        f = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    else:
        from oracle.cea.realmodes import real_modes

        k = n_modes + 12
        while True:  # the lowest k modes, k doubled until n_modes of them lie above fmin_hz
            basis = real_modes(sp.csr_matrix(Ks), sp.csr_matrix(Ms), min(k, n - 2))
            w2, V = basis.omega2, basis.vectors
            f = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
            if (f > fmin_hz).sum() >= n_modes or k >= n - 2:
                break
            k *= 2
    keep = np.flatnonzero(f > fmin_hz)[:n_modes]
    return f[keep], V[:, keep], w2[keep]


def ritz_basis(K, M, n_modes: int, *, fmin_hz: float = 0.0, changes=(), margin: float = 2.0,
               shift_hz: float = 50.0, rtol: float = 1e-10) -> np.ndarray:
    """An M-orthonormal Ritz basis for the lowest ``n_modes`` above ``fmin_hz`` under linear changes.

    The nominal normal modes up to ``margin`` times the highest target frequency, and, for every
    change matrix :math:`B`, the static responses :math:`(K_s - sM)^{-1} B \\Phi_t` to the target
    modes :math:`\\Phi_t` and those responses' own responses :math:`(K_s - sM)^{-1} B S` (shape
    corrections to second order in the change; :math:`s = -(2\\pi f_s)^2` keeps the shifted
    matrix positive definite for free-free models). Columns that the mass inner product cannot tell
    apart (relative eigenvalue of the Gram matrix below ``rtol``) are dropped.

    Parameters
    ----------
    K, M : sparse matrix, shape (n, n)
    n_modes : int
    fmin_hz : float [Hz]
    changes : sequence of sparse matrix
        The :math:`B^K_p` and :math:`B^M_p` of the model's parameters.
    margin : float
        Nominal modes up to ``margin * f_target_max`` are kept.
    shift_hz : float [Hz]
    rtol : float

    Returns
    -------
    ndarray, shape (n, r)
        :math:`V` with :math:`V^T M V = I`.
    """
    from oracle.cea.realmodes import shifted_factor

    f_t, phi_t, _ = normal_modes(K, M, n_modes, fmin_hz=fmin_hz)
    k = 2 * n_modes + 12
    while True:
        f, V, _ = normal_modes(K, M, k, fmin_hz=-1.0)
        if f[-1] >= margin * f_t[-1] or k >= K.shape[0] - 2:
            break
        k *= 2
    cols = [V[:, f <= margin * f_t[-1]]]
    if len(changes):
        F = shifted_factor(sp.csr_matrix(K), sp.csr_matrix(M), shift_hz)
        for B in changes:
            S1 = np.asarray(F.solve(np.asarray(B @ phi_t)))
            cols += [S1, np.asarray(F.solve(np.asarray(B @ S1)))]
    W = np.hstack(cols)
    Ms = sp.csr_matrix(0.5 * (M + M.T))
    norms = np.sqrt(np.einsum("ij,ij->j", W, Ms @ W))
    W = W[:, norms > 0] / norms[norms > 0]  # unit mass norm: rtol then compares directions, not scales
    G = W.T @ (Ms @ W)
    lam, Q = np.linalg.eigh(0.5 * (G + G.T))
    keep = lam > rtol * lam.max()
    return W @ (Q[:, keep] / np.sqrt(lam[keep]))


def reduced_modes(K, M, V: np.ndarray, n_modes: int, *, fmin_hz: float = 0.0):
    """:func:`normal_modes` of the Rayleigh-Ritz projection on ``V`` (n, r), lifted back to n DOFs.

    Returns ``(freq_hz, phi, omega2)`` as :func:`normal_modes`; ``phi = V Y`` is mass-normalised in
    the full ``M``, and Ritz frequencies bound the full model's from above.
    """
    Ks = 0.5 * (K + K.T)
    Ms = 0.5 * (M + M.T)
    Kr = V.T @ (Ks @ V)
    Mr = V.T @ (Ms @ V)
    w2, Y = sla.eigh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T))
    f = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
    keep = np.flatnonzero(f > fmin_hz)[:n_modes]
    return f[keep], V @ Y[:, keep], w2[keep]


def frequency_sensitivities(phi: np.ndarray, omega2: np.ndarray, dK, dM) -> np.ndarray:
    """:math:`\\partial f_i / \\partial\\theta_p` [Hz per unit of θ_p], shape (k, p).

    Parameters
    ----------
    phi : ndarray, shape (n, k)
        Mass-normalised modes.
    omega2 : ndarray, shape (k,) [rad²/s²]
    dK, dM : sequence of length p of sparse matrix or None
        :math:`B^K_p`, :math:`B^M_p` (``None``: no change).
    """
    phi = np.asarray(phi, float)
    w2 = np.asarray(omega2, float)
    f = np.sqrt(w2) / (2 * np.pi)
    cols = []
    for bk, bm in zip(dK, dM, strict=True):
        d = np.zeros(w2.size)
        if bk is not None:
            d += np.einsum("ij,ij->j", phi, bk @ phi)
        if bm is not None:
            d -= w2 * np.einsum("ij,ij->j", phi, bm @ phi)
        cols.append(d / (8 * np.pi**2 * f))
    return np.column_stack(cols) if cols else np.zeros((w2.size, 0))


def _indicator(n: int, rows) -> sp.csr_matrix:
    rows = np.unique(np.asarray(rows, np.int64))
    return sp.csr_matrix((np.ones(rows.size), (rows, rows)), shape=(n, n))


def block_part(A, rows) -> sp.csr_matrix:
    """:math:`P A P` with :math:`P` the diagonal selector of ``rows``: the block of ``A`` among those
    DOFs (couplings to other DOFs left out). Scaling it scales a component's own stiffness or mass."""
    P = _indicator(A.shape[0], rows)
    return (P @ sp.csr_matrix(A) @ P).tocsr()


def translation_mass(M, translation_rows) -> float:
    """Rigid-translation mass of a set [kg]: :math:`e^T M e` with :math:`e` = 1 on ``translation_rows``
    of one direction (pass the rows of one direction)."""
    e = np.zeros(M.shape[0])
    e[np.asarray(translation_rows, np.int64)] = 1.0
    return float(e @ (M @ e))


def grounded_spring(n: int, rows) -> sp.csr_matrix:
    """Unit spring to ground spread evenly over ``rows``: total stiffness 1 [N/m] per direction when
    ``rows`` are one set's translations in all three directions (each row gets ``3/len(rows)``)."""
    rows = np.asarray(rows, np.int64)
    return (_indicator(n, rows) * (3.0 / rows.size)).tocsr()


def point_mass(n: int, rows) -> sp.csr_matrix:
    """Unit mass (1 kg) spread over ``rows`` (a set's translations in all three directions): the
    set's rigid translation gains 1 kg in each direction."""
    return grounded_spring(n, rows)


def set_link(n: int, rows_a: dict, rows_b: dict) -> sp.csr_matrix:
    """Unit spring (1 N/m per direction) between the mean motions of two DOF sets.

    Parameters
    ----------
    n : int
    rows_a, rows_b : dict direction (1..3) -> ndarray of int
        Each set's rows of that translation.
    """
    out = sp.csr_matrix((n, n))
    for d in sorted(set(rows_a) & set(rows_b)):
        v = np.zeros(n)
        v[np.asarray(rows_a[d], np.int64)] += 1.0 / len(rows_a[d])
        v[np.asarray(rows_b[d], np.int64)] -= 1.0 / len(rows_b[d])
        nz = np.flatnonzero(v)
        out = out + sp.csr_matrix((np.outer(v[nz], v[nz]).ravel(), (np.repeat(nz, nz.size), np.tile(nz, nz.size))),
                                  shape=(n, n))
    return out.tocsr()

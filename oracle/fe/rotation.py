"""Rotor rotation as an enrichment of the FE brake: gyroscopic coupling and spin softening.

The rotor spins about the axle (the global ``z`` axis) at :math:`\\Omega` [rad/s]. Written in the
frame that turns with it, its equation of motion gains two terms (the pads, calliper and bracket do
not turn and get neither):

.. math::

    M\\ddot u + \\Omega\\, G_1 \\dot u + (K - \\Omega^2 M_{xy})\\, u = 0,

- :math:`G_1` the gyroscopic (Coriolis) matrix at unit spin, skew-symmetric,
  :math:`G_1[(a,x),(b,y)] = -2 m_{ab}`, :math:`G_1[(a,y),(b,x)] = +2 m_{ab}`, with :math:`m_{ab}` the
  consistent (scalar) mass between rotor nodes :math:`a, b`: the Coriolis force
  :math:`-2\\rho\\,\\Omega e_z \\times \\dot u` couples the in-plane DOFs, velocity-proportional;
- :math:`-\\Omega^2 M_{xy}` the spin softening: the perturbation of the centrifugal force
  :math:`\\rho\\Omega^2 (u_x, u_y, 0)`, i.e. the rotor mass restricted to the in-plane DOFs.

**Left out**: the stress stiffening by the centrifugal membrane prestress (a geometric stiffness
from a static solve under :math:`\\rho\\Omega^2 r`). It also scales with :math:`\\Omega^2` and, for the
out-of-plane bending modes, it outweighs the spin softening; it is not built here because it needs
element stresses that :mod:`oracle.fe` does not expose. The candidate therefore represents the
gyroscopic splitting and in-plane spin softening of a rotating rotor, which act mostly on the
in-plane and hat modes; it is not a complete rotating-disc model.

The study's spin is :math:`\\Omega_0 = \\pm V / R` (vehicle speed over rolling radius, signed by
``operating.rotation_sign``); at 10 km/h on a 375 mm tyre that is 7.4 rad/s, which moves kHz modes
by far less than any measurement resolves. The calibration candidate's magnitude is therefore the
*effective speed factor* :math:`s = \\Omega / \\Omega_0` [-].

The modes of a gyroscopic system solve :math:`(K - \\omega^2 M + i\\omega G) x = 0` with the
Hermitian matrix :math:`K - \\omega^2 M + i\\omega G` (``G`` real skew); its frequencies are found
through the linearisation

.. math::

    i A z = \\omega B z, \\qquad A = \\begin{pmatrix} G & K \\\\ -K & 0 \\end{pmatrix},\\;
    B = \\begin{pmatrix} M & 0 \\\\ 0 & K \\end{pmatrix},\\; z = \\begin{pmatrix} i\\omega x \\\\ x \\end{pmatrix},

a Hermitian definite pencil (``A`` skew, ``B`` positive definite when ``K`` is), so the
:math:`\\omega` are real and come in :math:`\\pm` pairs. The exact first-order change of one of them
under :math:`dK, dM, dG` is

.. math::

    d\\omega = \\omega\\,\\frac{x^H (dK - \\omega^2 dM + i\\omega\\, dG) x}{\\omega^2 x^H M x + x^H K x},

which reduces to :math:`d\\omega = x^T(dK - \\omega^2 dM)x / (2\\omega\\, x^T M x)` at :math:`G = 0`.

All functions are pure.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.sparse as sp

__all__ = [
    "study_spin_rate",
    "in_plane_mass",
    "gyroscopic_matrix",
    "gyroscopic_modes",
    "sparse_gyroscopic_modes",
    "frequency_derivative",
    "align_phase",
]


def study_spin_rate(spec) -> float:
    """Signed rotor spin :math:`\\Omega_0 = \\mathrm{sign}\\, V / R` [rad/s] of an FE brake spec."""
    V, R = float(spec["operating.vehicle_speed"]), float(spec["operating.rolling_radius"])
    if not R > 0:
        raise ValueError(f"operating.rolling_radius must be > 0 [m], got {R}")
    return float(spec["operating.rotation_sign"]) * V / R


def _component_of_free(model) -> np.ndarray:
    return np.asarray(model.free) % 3


def in_plane_mass(model, M_rotor: sp.spmatrix) -> sp.csr_matrix:
    """:math:`M_{xy}` [kg]: the entries of the rotor mass block (free DOFs) between ``x``/``y`` DOFs."""
    c = _component_of_free(model)
    d = sp.diags((c < 2).astype(float))
    return (d @ sp.csr_matrix(M_rotor) @ d).tocsr()


def gyroscopic_matrix(model, M_rotor: sp.spmatrix) -> sp.csr_matrix:
    """Gyroscopic matrix :math:`G_1` at unit spin [kg/s per rad/s] on the free DOFs (module docstring).

    Built from the ``x``-``x`` entries :math:`m_{ab}` of the rotor mass block; an entry whose
    partner ``y`` DOF is clamped is dropped (a clamped DOF has no velocity).
    """
    free = np.asarray(model.free)
    M = sp.coo_matrix(M_rotor)
    c = _component_of_free(model)
    sel = (c[M.row] == 0) & (c[M.col] == 0)
    i, j, m = M.row[sel], M.col[sel], M.data[sel]
    iy = model.free_index(free[i] + 1)
    jy = model.free_index(free[j] + 1)
    a = jy >= 0  # G[(a,x),(b,y)] = -2 m_ab
    b = iy >= 0  # G[(a,y),(b,x)] = +2 m_ab
    rows = np.concatenate([i[a], iy[b]])
    cols = np.concatenate([jy[a], j[b]])
    vals = np.concatenate([-2.0 * m[a], 2.0 * m[b]])
    n = free.size
    return sp.csr_matrix((vals, (rows, cols)), shape=(n, n))


def align_phase(X: np.ndarray) -> np.ndarray:
    """Each column turned by a unit phase so that its real part carries the most of it.

    The phase :math:`e^{-i\\varphi}`, :math:`\\varphi = \\arg(x^T x)/2`, maximises
    :math:`\\lVert\\mathrm{Re}\\,x\\rVert`; a real mode comes back real (to round-off).
    """
    X = np.asarray(X, complex)
    phi = 0.5 * np.angle(np.einsum("ij,ij->j", X, X))
    return X * np.exp(-1j * phi)[None, :]


def _mass_normalise(X, M):
    MX = M @ X
    nrm = np.sqrt(np.real(np.einsum("ij,ij->j", np.conj(X), MX)))
    return X / nrm[None, :]


def gyroscopic_modes(K: np.ndarray, M: np.ndarray, G: np.ndarray, n_modes: int):
    """Lowest ``n_modes`` frequencies of :math:`M\\ddot u + G\\dot u + Ku = 0` (dense, small).

    Parameters
    ----------
    K, M : ndarray, shape (n, n)
        Symmetric; ``K`` positive definite, ``M`` positive definite.
    G : ndarray, shape (n, n)
        Skew-symmetric.
    n_modes : int

    Returns
    -------
    omega : ndarray, shape (n_modes,) [rad/s]
        Ascending, positive.
    X : ndarray of complex, shape (n, n_modes)
        Displacement part of each mode, phase-aligned (:func:`align_phase`), :math:`x^H M x = 1`.
    """
    n = K.shape[0]
    Z = np.zeros((n, n))
    A = np.block([[G, K], [-K, Z]])
    B = np.block([[M, Z], [Z, K]])
    A = 0.5 * (A - A.T)
    B = 0.5 * (B + B.T)
    w, V = scipy.linalg.eigh(1j * A, B, subset_by_index=(n, n + n_modes - 1))
    if np.any(w <= 0):
        raise RuntimeError(f"gyroscopic pencil gave non-positive frequencies {w[w <= 0]} (K not definite?)")
    X = V[n:]
    return w, _mass_normalise(align_phase(X), M)


def sparse_gyroscopic_modes(K: sp.spmatrix, M: sp.spmatrix, G: sp.spmatrix, n_modes: int, *, tol: float = 0.0,
                            maxiter: int = 3000):
    """As :func:`gyroscopic_modes`, for sparse matrices: ARPACK on :math:`T = A^{-1} B`, whose
    eigenvalues :math:`i/\\omega` put the lowest frequencies first.

    With :math:`A^{-1} = \\begin{pmatrix} 0 & -K^{-1} \\\\ K^{-1} & K^{-1} G K^{-1}\\end{pmatrix}`,
    :math:`T (v_1, v_2) = (-v_2,\\; K^{-1}(M v_1 + G v_2))`: one solve with ``K`` per product.

    Meant for ``G != 0``: on the coarse FE brake at ``G = 0`` one call did not converge in an hour
    (not investigated); the adapter uses the real-mode solver there. ``maxiter`` bounds the
    Arnoldi restarts (``scipy.sparse.linalg.ArpackNoConvergence`` beyond).

    Returns ``(omega [rad/s] ascending, X complex (n, n_modes))``.
    """
    from scipy.sparse.linalg import LinearOperator, eigs, splu

    K, M, G = sp.csc_matrix(K), sp.csr_matrix(M), sp.csr_matrix(G)
    n = K.shape[0]
    lu = splu(K)

    def matvec(v):
        v1, v2 = v[:n], v[n:]
        return np.concatenate([-v2, lu.solve(np.asarray(M @ v1 + G @ v2))])

    op = LinearOperator((2 * n, 2 * n), matvec=matvec, dtype=float)
    k = min(2 * n_modes + 2, 2 * n - 2)
    mu, Z = eigs(op, k=k, which="LM", tol=tol, ncv=min(2 * n - 1, max(2 * k + 1, 40)), maxiter=maxiter)
    # (lambda B + A) z = 0  =>  A^{-1} B z = -z / lambda = (i / omega) z  with  lambda = i omega
    keep = mu.imag > 0
    omega = 1.0 / mu.imag[keep]
    order = np.argsort(omega)[:n_modes]
    X = Z[n:, keep][:, order]
    return omega[order], _mass_normalise(align_phase(X), M)


def frequency_derivative(omega: np.ndarray, X: np.ndarray, K, M, dK=None, dM=None, dG=None) -> np.ndarray:
    """Exact :math:`d\\omega` [rad/s per unit] of gyroscopic modes (module docstring), shape (k,).

    ``K, M`` (and ``dK, dM, dG``, any of them ``None`` for zero) act on the columns of ``X``.
    """
    X = np.asarray(X)
    om = np.asarray(omega, float)

    def quad(A):
        return np.einsum("ij,ij->j", np.conj(X), np.asarray(A @ X))

    num = np.zeros(om.size, complex)
    if dK is not None:
        num += quad(dK)
    if dM is not None:
        num -= om**2 * quad(dM)
    if dG is not None:
        num += 1j * om * quad(dG)
    den = om**2 * np.real(quad(M)) + np.real(quad(K))
    return om * np.real(num) / den

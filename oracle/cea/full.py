"""Full-space CEA: shift-invert Arnoldi on the companion pencil, band by band.

For a shift :math:`s = i\\omega_c` the operator :math:`(A - sB)^{-1}B` of the companion pencil
(:mod:`oracle.cea.qep`) is applied with one factorisation of the :math:`n\\times n` matrix
:math:`P(s) = s^2M + sC + K`:

.. math::

    (A - sB)\\begin{bmatrix}w_1\\\\w_2\\end{bmatrix} = B\\begin{bmatrix}v_1\\\\v_2\\end{bmatrix}
    \\iff w_1 = -P(s)^{-1}\\big(M v_2 + (C + sM) v_1\\big),\\quad w_2 = v_1 + s\\,w_1 .

ARPACK returns the ``k`` eigenvalues :math:`\\nu` of largest modulus, i.e. the ``k`` eigenvalues
:math:`\\lambda = s + 1/\\nu` nearest the shift. All eigenvalues inside the disc of radius
:math:`R = \\max_j |\\lambda_j - s|` are then known. A band :math:`[\\omega_{lo}, \\omega_{hi})` is
*covered* when that disc contains the rectangle
:math:`\\{\\omega_{lo} \\le \\Im\\lambda \\le \\omega_{hi},\\ |\\Re\\lambda| \\le \\rho\\}`, i.e.
:math:`R^2 \\ge h^2 + \\rho^2` with half-width :math:`h`; :math:`\\rho = \\zeta_{max}\\omega_{hi}`
bounds the real parts searched for. The band is thereby the region

.. math:: f_{min} \\le \\Im\\lambda/2\\pi \\le f_{max},\\qquad |\\zeta| = |\\Re\\lambda|/|\\lambda| \\le \\zeta_{max}

(``max_damping_ratio``, default 0.15, on the stable *and* the unstable side), whose sector part in
each sub-band lies within :math:`|\\Re\\lambda| \\le \\rho = \\omega_{hi}\\zeta_{max}/\\sqrt{1-\\zeta_{max}^2}`.
An uncovered band is retried with twice ``k`` and, past ``max_k``, split in two (while the
half-width exceeds :math:`\\rho`; below that splitting cannot help and ``k`` keeps doubling). Each eigenvalue is
kept by the one band whose half-open frequency interval holds it, and only inside the region, so every
eigenvalue of the region is returned exactly once. Heavily damped modes outside it (on the TU Berlin
brake: three modes between 7.7 and 8.6 kHz with damping ratios 0.53-0.98) are not squeal candidates;
raise ``max_damping_ratio`` (at the cost of more eigenvalues per shift) or use the dense solver to see them.
"""

from __future__ import annotations

import time

import numpy as np
import scipy.sparse.linalg as spla

from oracle.factorize import lu_factor
from oracle.cea.dense import finish_result
from oracle.cea.qep import QEP, as_qep
from oracle.cea.result import UNSTABLE_TOL, CEAResult

__all__ = ["solve_full", "make_bands", "SMALL_N"]

#: Systems with at most this many DOFs are solved densely by :func:`solve_full`.
SMALL_N = 16


def make_bands(fmin: float, fmax: float, width_hz: float | None = None) -> list[tuple[float, float]]:
    """Split ``[fmin, fmax]`` [Hz] into contiguous bands of at most ``width_hz`` (default one band)."""
    if not (np.isfinite(fmin) and np.isfinite(fmax)):
        raise ValueError(f"band limits must be finite, got fmin={fmin}, fmax={fmax}")
    if fmin < 0 or fmax <= fmin:
        raise ValueError(f"need 0 <= fmin < fmax, got fmin={fmin} Hz, fmax={fmax} Hz")
    if width_hz is None:
        return [(float(fmin), float(fmax))]
    if width_hz <= 0:
        raise ValueError(f"band width must be > 0 Hz, got {width_hz}")
    n = int(np.ceil((fmax - fmin) / width_hz))
    edges = np.linspace(fmin, fmax, n + 1)
    return [(float(a), float(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _shift_invert_operator(qep: QEP, s: complex):
    n = qep.n
    P = (s * s) * qep.M + s * qep.C + qep.K
    factor = lu_factor(P.astype(complex))
    M, CsM = qep.M, (qep.C + s * qep.M).tocsr()

    def matvec(v):
        v = np.asarray(v).reshape(-1)
        v1, v2 = v[:n], v[n:]
        w1 = -factor.solve(M @ v2 + CsM @ v1)
        return np.concatenate([w1, v1 + s * w1])

    return spla.LinearOperator((2 * n, 2 * n), matvec=matvec, dtype=complex)


def _band_eigs(qep, lo, hi, k, rng, max_damping_ratio, max_k, stats):
    """Eigenpairs with lo <= f < hi [Hz]; recursion splits uncovered bands."""
    w_lo, w_hi = 2 * np.pi * lo, 2 * np.pi * hi
    s = 0.5j * (w_lo + w_hi)
    h = 0.5 * (w_hi - w_lo)
    rho = w_hi * max_damping_ratio / np.sqrt(1.0 - max_damping_ratio**2)
    op = _shift_invert_operator(qep, s)
    stats["n_factorizations"] += 1
    n2 = 2 * qep.n
    while True:
        kk = min(k, n2 - 2)
        v0 = rng.standard_normal(n2) + 1j * rng.standard_normal(n2)
        nu, Z = spla.eigs(op, k=kk, which="LM", v0=v0, ncv=min(n2, max(2 * kk + 1, 20)), tol=0.0)
        stats["n_arnoldi"] += 1
        lam = s + 1.0 / nu
        R = np.max(np.abs(lam - s))
        covered = R * R >= h * h + rho * rho or kk >= n2 - 2
        if covered:
            break
        # splitting shrinks the half-width h but not rho: once h < rho only a larger k helps
        if 2 * k <= max_k or h <= rho:
            k *= 2
            continue
        mid = 0.5 * (lo + hi)
        stats["n_splits"] += 1
        a = _band_eigs(qep, lo, mid, k, rng, max_damping_ratio, max_k, stats)
        b = _band_eigs(qep, mid, hi, k, rng, max_damping_ratio, max_k, stats)
        return np.concatenate([a[0], b[0]]), np.hstack([a[1], b[1]])
    f = lam.imag / (2 * np.pi)
    keep = (f >= lo) & (f < hi) & (lam.imag > 0) & (np.abs(lam.real) <= max_damping_ratio * np.abs(lam))
    stats["radius_margin"].append(float(R / np.hypot(h, rho)))
    return lam[keep], Z[: qep.n, keep]


def solve_full(
    M,
    C,
    K,
    *,
    fmin: float = 0.0,
    fmax: float,
    band_width_hz: float | None = None,
    bands: list[tuple[float, float]] | None = None,
    k: int = 24,
    max_k: int = 192,
    max_damping_ratio: float = 0.15,
    seed: int | np.random.Generator | None = 0,
    observation_dofs=None,
    unstable_tol: float = UNSTABLE_TOL,
) -> CEAResult:
    """Every eigenvalue with frequency in ``[fmin, fmax]`` by sparse shift-invert Arnoldi.

    Parameters
    ----------
    M, C, K : sparse or array_like, shape (n, n)
        Mass, damping (``None``: undamped) and stiffness (may be non-symmetric).
    fmin, fmax : float [Hz]
        Frequency band; ``fmin`` may be 0 (real eigenvalues are never returned).
    band_width_hz : float, optional
        Split the band into sub-bands of this width before solving (default: start with one band
        and split only where ``max_k`` eigenvalues do not cover it).
    bands : list of (float, float) [Hz], optional
        Explicit band list, instead of ``fmin``/``fmax``/``band_width_hz``; must not overlap.
    k, max_k : int
        Eigenvalues requested per shift at first, and at most before a band is split.
    max_damping_ratio : float
        :math:`\\zeta_{max}` in (0, 1) of the searched region (module docstring): eigenvalues with
        :math:`|\\Re\\lambda| \\le \\zeta_{max}|\\lambda|` are all found, the others never returned.
    seed : int, Generator or None
        Start vectors of the Arnoldi iterations (same seed, same bits).
    observation_dofs : array_like of int, optional
        DOFs kept in the mode shapes (default all).

    Returns
    -------
    CEAResult
        ``diagnostics`` holds the bands, number of factorisations, Arnoldi runs, splits,
        coverage margins (>= 1 means covered) and timings [s].
    """
    t0 = time.perf_counter()
    qep = M if isinstance(M, QEP) else as_qep(M, C, K)
    if bands is None:
        bands = make_bands(fmin, fmax, band_width_hz)
    else:
        bands = sorted((float(a), float(b)) for a, b in bands)
        for a, b in bands:
            make_bands(a, b)
        for (a0, b0), (a1, b1) in zip(bands[:-1], bands[1:], strict=True):
            if a1 < b0:
                raise ValueError(f"bands overlap: ({a0}, {b0}) and ({a1}, {b1}) Hz")
        fmin, fmax = bands[0][0], bands[-1][1]
    if not 0.0 < max_damping_ratio < 1.0:
        raise ValueError(f"max_damping_ratio must lie in (0, 1), got {max_damping_ratio}")
    if k < 1 or max_k < k:
        raise ValueError(f"need 1 <= k <= max_k, got k={k}, max_k={max_k}")
    if qep.n <= SMALL_N:
        # ARPACK cannot certify coverage when k reaches 2n - 2: solve tiny systems densely (all
        # eigenvalues of the band, whatever their damping)
        from oracle.cea.dense import dense_eigenpairs

        lam, X = dense_eigenpairs(qep.M.toarray(), qep.C.toarray(), qep.K.toarray())
        diag = {"bands_hz": bands, "solver": f"dense QZ (n <= {SMALL_N}: too small for ARPACK)",
                "t_solve_s": time.perf_counter() - t0}
        return finish_result(qep, lam, X, fmin, fmax, "full", observation_dofs, unstable_tol, diag)
    rng = np.random.default_rng(seed)
    stats = {"n_factorizations": 0, "n_arnoldi": 0, "n_splits": 0, "radius_margin": []}
    lams, Xs = [], []
    for i, (lo, hi) in enumerate(bands):
        # the last band is closed on the right so that fmax itself is included
        hi_eff = np.nextafter(hi, np.inf) if i == len(bands) - 1 else hi
        lam, X = _band_eigs(qep, lo, hi_eff, k, rng, max_damping_ratio, max_k, stats)
        lams.append(lam)
        Xs.append(X)
    lam = np.concatenate(lams) if lams else np.zeros(0, complex)
    X = np.hstack(Xs) if Xs else np.zeros((qep.n, 0), complex)
    diag = {
        "bands_hz": bands,
        "solver": "shift-invert Arnoldi (ARPACK) on the companion pencil, SuperLU of P(s)",
        "n_factorizations": stats["n_factorizations"],
        "n_arnoldi": stats["n_arnoldi"],
        "n_splits": stats["n_splits"],
        "min_coverage_margin": min(stats["radius_margin"], default=float("nan")),
        "max_damping_ratio": max_damping_ratio,
        "t_solve_s": time.perf_counter() - t0,
    }
    return finish_result(qep, lam, X, fmin, fmax, "full", observation_dofs, unstable_tol, diag)

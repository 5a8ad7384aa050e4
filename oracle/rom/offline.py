"""Offline stage: full-space CEA at training points, POD of the band's eigenvectors.

Snapshots are the real and imaginary parts of the complex eigenvectors in the band at each
training point (optionally with real modes of the nominal symmetric problem, or left eigenvectors).
The basis is their M-orthonormal POD (:func:`oracle.rom.basis.pod_basis`); with two or more points
the effectivity of the online error estimate is calibrated by leave-one-out
(:func:`oracle.rom.effectivity.loo_effectivity`).
"""

from __future__ import annotations

import time
from typing import Callable, Mapping, Sequence

import numpy as np

from oracle.cea import CEAResult, solve_full
from oracle.rom.basis import ReducedBasis, full_oracle, pod_basis
from oracle.rom.effectivity import loo_effectivity
from oracle.rom.parametric import ParametricQEP

__all__ = ["train_basis"]


def train_basis(
    problem: ParametricQEP,
    training_points: Sequence[Mapping[str, float]],
    *,
    fmin: float,
    fmax: float,
    solver: Callable[[Mapping[str, float]], CEAResult] | None = None,
    extra_vectors: np.ndarray | None = None,
    energy: float = 1 - 1e-8,
    max_rank: int | None = None,
    seed: int = 0,
    left: bool = False,
    loo: bool = True,
    loo_band: tuple | None = None,
) -> ReducedBasis:
    """Full CEA at the training points, POD of the band's eigenvectors.

    Parameters
    ----------
    problem : ParametricQEP
    training_points : sequence of mapping
        Parameter sets of the training realisations (a design of the study's inputs).
    fmin, fmax : float [Hz]
        Band whose eigenvectors are collected. Take it a little wider than the online band (the
        benchmark uses 5 %): a mode just outside the training band that moves into the online
        band at another parameter point is otherwise represented badly and shows up as a Ritz
        value with a large residual (measured on the coarse FE brake: backward error 8e-5 against
        1e-8 for the others), which the error control then rejects.
    solver : callable, optional
        ``params -> CEAResult`` with mode shapes on all DOFs (default :func:`~oracle.rom.basis.full_oracle`, the
        full-space shift-invert solver).
    extra_vectors : ndarray (n, p), optional
        Added to the snapshots, e.g. real modes of the nominal symmetric problem.
    energy, max_rank
        POD truncation, see :func:`oracle.rom.basis.pod_basis`. Keep noise directions out: on the
        coarse FE brake (8 points, right + left vectors, 640 snapshots) energy 1 - 1e-8 gave rank 145
        and no spurious Ritz value, 1 - 1e-10 rank 239 with one spurious Ritz value in the band at
        half the held-out points (no exact eigenvalue near it; backward error 8e-5, so the control
        rejects it), and 1 - 1e-12 rank 329 with two.
    seed : int
        Start vectors of the default full solver.
    left : bool
        Also collect *left* eigenvectors (right eigenvectors of :math:`P^T`, one more full-space
        solve per point): with both in the basis the Ritz values are accurate to second order in
        the right *and* left vector errors, which helps the real parts of the non-symmetric
        friction problem.
    loo : bool
        With at least 2 points, calibrate the effectivity of the online error estimate by
        leave-one-out (:func:`oracle.rom.effectivity.loo_effectivity`, no extra full solve): stored in
        ``diagnostics["loo_effectivity"]`` and ``["loo_effectivity_scaled"]`` per estimator (``None``
        when no mode could be paired).
    loo_band : (fmin, fmax) [Hz], optional
        Band of the modes the leave-one-out compares (default ``(fmin, fmax)``; give the online band).

    Returns
    -------
    ReducedBasis
    """
    if not training_points:
        raise ValueError("train_basis needs at least one training point")
    t0 = time.perf_counter()
    solver = solver or full_oracle(problem, fmin=fmin, fmax=fmax, seed=seed)
    results, snaps = [], []
    M = problem.matrices(dict(training_points[0]), remainder=None)[0]
    for p in training_points:
        res = solver(dict(p))
        if res.mode_shapes.shape[0] != problem.n:
            raise ValueError(f"the training solver must return shapes on all {problem.n} DOFs, "
                             f"got {res.mode_shapes.shape[0]} rows")
        results.append(res)
        point = [res.mode_shapes]
        if left:
            Mp, Cp, Kp = problem.matrices(dict(p))
            point.append(solve_full(Mp.T, Cp.T, Kp.T, fmin=fmin, fmax=fmax, seed=seed).mode_shapes)
        snaps.append(np.hstack(point))
    t_full = time.perf_counter() - t0
    W = np.hstack(snaps)
    W = np.hstack([W.real, W.imag])
    if extra_vectors is not None:
        W = np.hstack([W, np.asarray(extra_vectors, float)])
    V, sigma = pod_basis(W, M, energy=energy, max_rank=max_rank)
    diag = {"energy": energy, "max_rank": max_rank, "n_snapshots": int(W.shape[1]), "rank": int(V.shape[1]),
            "left": bool(left), "n_modes_per_point": [r.n_modes for r in results], "t_full_s": t_full}
    if loo and len(training_points) >= 2:
        t1 = time.perf_counter()
        lb = (fmin, fmax) if loo_band is None else tuple(loo_band)
        out = loo_effectivity(problem, snaps, training_points, results, fmin=lb[0], fmax=lb[1], energy=energy,
                              max_rank=max_rank, extra_vectors=extra_vectors)
        for key in ("loo_effectivity", "loo_effectivity_scaled"):
            if not np.isfinite(out[key]):
                out[key] = None
        diag.update(out, t_loo_s=time.perf_counter() - t1)
    diag["t_total_s"] = time.perf_counter() - t0
    return ReducedBasis(
        V=V, singular_values=sigma, training_points=tuple(dict(p) for p in training_points),
        training_results=tuple(results), diagnostics=diag,
    )

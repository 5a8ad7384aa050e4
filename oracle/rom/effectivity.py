r"""Leave-one-out calibration of the effectivity of the ROM's error estimate.

The online control (:mod:`oracle.rom.online`) divides an error measure by an effectivity
:math:`\kappa`; :func:`loo_effectivity` measures it on the training points themselves: each
point's ROM is built without that point, and :math:`\kappa` is the smallest ratio of the measure to
the true error over the paired modes in the band (no extra full solve). Why pairs closer than
:data:`LOO_NOISE_FLOOR` are left out is told in :mod:`oracle.rom.online`.
"""

from __future__ import annotations

import numpy as np

from oracle.cea import match_eigenvalues
from oracle.rom.basis import pod_basis
from oracle.rom.online import RomOracle
from oracle.rom.parametric import ParametricQEP
from oracle.rom.settings import RomSettings

__all__ = ["loo_effectivity", "LOO_NOISE_FLOOR"]

#: relative difference below which a leave-one-out pair is the reference's round-off, not the ROM's
#: error: the full-space solver's eigenvalues were within 2.3e-12 relative of Rayleigh-quotient-refined
#: ones on the coarse FE brake (1-3 kHz), and on the default mesh a mode the basis holds exactly
#: (7695 Hz, backward error 1e-14) differed from them by 1e-14 relative, its measure by 1e-19: such a
#: pair made the minimum ratio, hence the effectivity, 1e4-1e5 times too small (:mod:`oracle.rom.online`)
LOO_NOISE_FLOOR = 1e-11


def loo_effectivity(problem: ParametricQEP, snapshots, training_points, training_results, *, fmin: float,
                    fmax: float, energy: float, max_rank: int | None = None, match_tol: float = 0.02,
                    extra_vectors: np.ndarray | None = None, weights: np.ndarray | None = None,
                    noise_floor: float = LOO_NOISE_FLOOR) -> dict:
    r"""Effectivity :math:`\kappa` of the error estimate by leave-one-out over the training points.

    For each training point ``k``: the POD basis of the other points' snapshots (same truncation),
    the ROM at point ``k`` and its true errors against the full solution there; :math:`\kappa_k` is
    the smallest ratio of an estimator's measure to :math:`|\tilde\lambda-\lambda|` over the paired
    modes in ``[fmin, fmax]`` (pairs farther apart than ``match_tol`` :math:`|\lambda|` are left out:
    a mode the reduced basis misses is ``min_modes``' business; so are pairs closer than
    ``noise_floor`` :math:`|\lambda|`, whose difference is the reference solver's own round-off, not
    the ROM's error), for both estimators
    (:data:`~oracle.rom.settings.ESTIMATORS`): :math:`\epsilon\eta` and the scaled measure (``weights`` as in
    :class:`~oracle.rom.online.RomOracle`). No full solve: it reuses the training ones.

    Parameters
    ----------
    snapshots : sequence of ndarray (n, s_k)
        Complex snapshots of each training point (right, and left, vectors).
    training_points, training_results : sequences of the same length >= 2
    extra_vectors : ndarray (n, p), optional
        Real vectors the online basis holds besides the snapshots (:func:`oracle.rom.basis.modes_below`):
        added to every leave-one-out basis, so the calibration sees the basis it is applied to.
    weights : ndarray (n,), optional
        Row scaling of the scaled measure (default as :class:`~oracle.rom.online.RomOracle`).
    noise_floor : float
        Relative eigenvalue difference below which a pair is left out (:data:`LOO_NOISE_FLOOR`).

    Returns
    -------
    dict
        ``loo_effectivity`` (:math:`\epsilon\eta`, min over points), ``loo_effectivity_per_point``,
        ``loo_effectivity_scaled`` and ``loo_effectivity_scaled_per_point`` (the scaled measure),
        ``loo_max_error`` (largest paired error per point) [1/s].
    """
    if len(snapshots) < 2:
        raise ValueError(f"leave-one-out needs at least 2 training points, got {len(snapshots)}")
    M = problem.matrices(dict(training_points[0]), remainder=None)[0]
    per, per_s, worst = [], [], []
    for k in range(len(snapshots)):
        W = np.hstack([w for i, w in enumerate(snapshots) if i != k])
        W = np.hstack([W.real, W.imag] + ([] if extra_vectors is None else [np.asarray(extra_vectors, float)]))
        V, _ = pod_basis(W, M, energy=energy, max_rank=max_rank)
        settings = RomSettings(fmin=fmin, fmax=fmax, indicator_tol=1.0, min_modes=0, fallback=False, effectivity=1.0,
                               safety=1.0, residual="explicit")  # one solve: no forms
        rom = RomOracle(problem, V, settings, weights=weights)
        rs = rom.rom_solve(dict(training_points[k]))
        ref = training_results[k].eigenvalues
        ref = ref[(ref.imag >= 2 * np.pi * fmin) & (ref.imag <= 2 * np.pi * fmax)]
        i, j = match_eigenvalues(ref, rs.eigenvalues)
        err = np.abs(rs.eigenvalues[j] - ref[i])
        ok = (err <= match_tol * np.abs(ref[i])) & (err > noise_floor * np.abs(ref[i]))
        e = np.maximum(err[ok], np.finfo(float).tiny)
        per.append(float(np.min(rs.bound[j[ok]] * rs.backward_error[j[ok]] / e, initial=np.inf)))
        per_s.append(float(np.min(rs.measure[j[ok]] / e, initial=np.inf)))
        worst.append(float(np.max(err[ok], initial=0.0)))
    return {"loo_effectivity": float(min(per)), "loo_effectivity_per_point": per,
            "loo_effectivity_scaled": float(min(per_s)), "loo_effectivity_scaled_per_point": per_s,
            "loo_max_error": worst}

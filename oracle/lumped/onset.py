"""Critical friction coefficient of any lumped model, by bisection on ``mu`` with the dense CEA.

Accuracy
--------
The test at each ``mu`` is "some kept mode has :math:`\\sigma > \\tau|\\lambda|`" (the
:class:`~oracle.cea.CEAResult` instability test with tolerance ``unstable_tol`` = :math:`\\tau`).
Bisection converges to the ``mu`` where the largest real part crosses :math:`\\tau|\\lambda|`, not 0;
the bias depends on how the real part leaves zero:

* *mode coupling without damping*: :math:`\\sigma \\approx \\alpha\\sqrt{\\mu - \\mu_c}`, so the bias is
  :math:`(\\tau|\\lambda|/\\alpha)^2`, negligible (below 1e-20 for :math:`\\tau = 10^{-11}` and the
  Hoffmann defaults, :math:`\\alpha \\approx 0.15`). Below the onset the exact real parts are 0 and
  the computed ones are round-off amplified by the near-defective pair, about
  :math:`\\varepsilon/\\text{gap}` with gap :math:`\\sim 2\\alpha\\sqrt{\\mu_c - \\mu}`. On the Hoffmann
  defaults the largest spurious :math:`|\\sigma|` at :math:`\\delta = \\mu_c - \\mu` was about
  :math:`2.5\\times10^{-17}/\\sqrt{\\delta}` (7e-11 near 1e-13, 2.4e-12 near 1e-10, 6e-13 near 1e-9),
  so :math:`\\tau = 10^{-11}` gives a false "unstable" only within about 1e-11 of the onset, while
  1e-12 would allow it within about 6e-10.
* *with damping* the crossing is simple, :math:`\\sigma \\approx \\beta(\\mu - \\mu^*)`, and the bias is
  :math:`\\tau|\\lambda|/\\beta`: for Hoffmann with ``c1 = 0.01, c2 = 0`` (:math:`\\beta \\approx 0.01`)
  it was 8.8e-6 relative with :math:`\\tau = 10^{-8}` (:data:`oracle.cea.UNSTABLE_TOL`), 8.8e-8 with
  1e-10, hence the default 1e-11 (about 9e-9).

Only flutter (complex pairs, :math:`\\omega > 0`) is detected: real eigenvalues (divergence, LuGre
bristle relaxation) are outside the positive-frequency half that :class:`CEAResult` keeps.
"""

from __future__ import annotations

import math
from typing import Callable

from oracle.cea import solve_dense

__all__ = ["critical_friction_by_cea", "is_unstable", "ONSET_UNSTABLE_TOL"]

#: Default relative tolerance :math:`\tau` of the instability test used by the bisection (see the
#: module docstring for why 1e-11 and not :data:`oracle.cea.UNSTABLE_TOL` = 1e-8).
ONSET_UNSTABLE_TOL = 1e-11


def is_unstable(build: Callable, mu: float, *, unstable_tol: float = ONSET_UNSTABLE_TOL,
                fmin: float = 0.0, fmax: float | None = None) -> bool:
    """Whether the model ``build(mu) -> (M, C, K)`` has a mode with :math:`\\sigma > \\tau|\\lambda|`."""
    M, C, K = build(mu)
    return bool(solve_dense(M, C, K, fmin=fmin, fmax=fmax, unstable_tol=unstable_tol).unstable.any())


def critical_friction_by_cea(
    build: Callable,
    mu_lo: float = 0.0,
    mu_hi: float = 1.0,
    *,
    unstable_tol: float = ONSET_UNSTABLE_TOL,
    rtol: float = 1e-13,
    max_iter: int = 200,
    fmin: float = 0.0,
    fmax: float | None = None,
) -> float:
    """Smallest friction coefficient in ``[mu_lo, mu_hi]`` at which the CEA finds a flutter mode.

    Parameters
    ----------
    build : callable
        ``build(mu) -> (M, C, K)`` for a friction coefficient ``mu`` [-], e.g.
        ``lambda mu: hoffmann_qep(mu, c1=0.01)``.
    mu_lo, mu_hi : float [-]
        Bracket: the model must be stable at ``mu_lo`` and unstable at ``mu_hi``.
    unstable_tol : float
        Relative tolerance :math:`\\tau` of the instability test (see the module docstring).
    rtol : float
        Stop when the bracket is narrower than ``rtol * max(|mu_hi|, 1e-300)``.
    max_iter : int
        Safety bound on the number of bisection steps.
    fmin, fmax : float [Hz]
        Band of modes considered (as in :func:`oracle.cea.solve_dense`).

    Returns
    -------
    float [-]
        Midpoint of the final bracket; assumes one stable-to-unstable transition inside it.

    Raises
    ------
    ValueError
        If the bracket is empty or not stable at ``mu_lo`` / unstable at ``mu_hi``.
    """
    mu_lo, mu_hi = float(mu_lo), float(mu_hi)
    if not (math.isfinite(mu_lo) and math.isfinite(mu_hi) and mu_lo < mu_hi):
        raise ValueError(f"need finite mu_lo < mu_hi, got mu_lo = {mu_lo}, mu_hi = {mu_hi}")
    opts = dict(unstable_tol=unstable_tol, fmin=fmin, fmax=fmax)
    if is_unstable(build, mu_lo, **opts):
        raise ValueError(f"model is already unstable at mu_lo = {mu_lo}; lower the bracket")
    if not is_unstable(build, mu_hi, **opts):
        raise ValueError(f"model is still stable at mu_hi = {mu_hi}; raise the bracket")
    for _ in range(max_iter):
        if mu_hi - mu_lo <= rtol * max(abs(mu_hi), 1e-300):
            break
        mid = 0.5 * (mu_lo + mu_hi)
        if mid in (mu_lo, mu_hi):  # bracket at floating-point resolution
            break
        if is_unstable(build, mid, **opts):
            mu_hi = mid
        else:
            mu_lo = mid
    return 0.5 * (mu_lo + mu_hi)

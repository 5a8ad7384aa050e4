"""Joint draws from a multivariate normal posterior, robust to a nearly singular covariance.

Shared by the Gaussian-process regressors (:mod:`.gp`, :mod:`.gp_torch`) and the latent function of
the classifier in :mod:`.classified`.
"""

from __future__ import annotations

import numpy as np
from scipy import linalg

__all__ = ["gaussian_draws", "DRAW_JITTERS"]

#: relative diagonal jitters tried in turn (times the largest variance) before the eigen fallback
DRAW_JITTERS = (1e-12, 1e-10)


def gaussian_draws(mean, cov, n_draws: int, rng: np.random.Generator) -> np.ndarray:
    """``n_draws`` samples of :math:`N(\\mu, \\Sigma)`, shape (n_draws, n).

    Cholesky with a diagonal jitter of 1e-12, then 1e-10 times the largest posterior variance;
    if both fail (round-off makes a nearly singular posterior indefinite), the symmetric
    eigendecomposition with negative eigenvalues set to zero, which adds no variance.

    Parameters
    ----------
    mean : ndarray, shape (n,)
        :math:`\\mu`, in the units of the output.
    cov : ndarray, shape (n, n)
        :math:`\\Sigma`, in those units squared.
    n_draws : int
    rng : numpy.random.Generator
        Consumed: ``n_draws * n`` standard normals.

    Returns
    -------
    ndarray, shape (n_draws, n)
    """
    n = mean.shape[0]
    scale = max(float(np.max(np.diag(cov), initial=0.0)), 0.0)
    for jitter in DRAW_JITTERS:
        try:
            L = linalg.cholesky(cov + jitter * scale * np.eye(n), lower=True)
            break
        except linalg.LinAlgError:
            continue
    else:
        w, V = np.linalg.eigh(0.5 * (cov + cov.T))
        L = V * np.sqrt(np.maximum(w, 0.0))
    return mean[None, :] + rng.standard_normal((n_draws, n)) @ L.T

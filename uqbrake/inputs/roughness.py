"""Lining surface roughness: heights per lining-surface node.

Two models:

* **i.i.d.** (the paper): every node's height is an independent draw of the declared marginal
  (Beta(35.79, 15.39) on 0-360 um), from the realisation's own seed — many random numbers that no
  surrogate can take as inputs; to a surrogate they act as noise.
* **Karhunen-Loeve field** (beyond the paper): a zero-mean, unit-variance Gaussian field with
  correlation :math:`\\rho(r)` over the node coordinates, truncated to its ``k`` leading terms,

  .. math::

      g_i = \\frac{1}{s_i} \\sum_{j=1}^{k} \\sqrt{\\lambda_j}\\,\\phi_{ij}\\,\\xi_j, \\qquad
      s_i^2 = \\sum_{j=1}^{k} \\lambda_j \\phi_{ij}^2, \\qquad \\xi_j \\sim N(0, 1)\\ \\text{i.i.d.},

  (``lambda_j, phi_j``: leading eigenpairs of the correlation matrix
  :math:`R_{il} = \\rho(|x_i - x_l|)`, the discrete KL with equal node weights), and translated to
  the declared marginal, :math:`h_i = F^{-1}(\\Phi(g_i))`. Dividing by :math:`s_i` makes each
  :math:`g_i` exactly standard normal for any ``k``, so every node's height has exactly the
  declared marginal; truncation only smooths the correlation. The latents ``xi_j`` are the
  ordinary standard-normal study inputs ``rough_1 .. rough_k`` (one Sobol group).

Kernels: ``squared_exponential`` :math:`\\rho(r) = \\exp(-r^2 / (2\\ell^2))`,
``exponential`` :math:`\\rho(r) = \\exp(-r/\\ell)`, with correlation length :math:`\\ell` in the
units of the node coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np
import scipy.linalg as sla
from scipy.spatial.distance import cdist
from scipy.special import ndtr

from uqbrake.inputs.distributions import Marginal

__all__ = [
    "KERNELS",
    "KLBasis",
    "correlation_matrix",
    "kl_basis",
    "kl_gaussian_field",
    "kl_heights",
    "iid_heights",
    "initial_gaps",
    "latent_values",
]

#: Correlation kernels :math:`\rho(r; \ell)`.
KERNELS = {
    "squared_exponential": lambda r, ell: np.exp(-0.5 * (r / ell) ** 2),
    "exponential": lambda r, ell: np.exp(-r / ell),
}


def correlation_matrix(coords, corr_length: float, kernel: str = "squared_exponential") -> np.ndarray:
    """:math:`R_{il} = \\rho(|x_i - x_l|)`.

    Parameters
    ----------
    coords : array_like of float, shape (n_nodes, dim) [length]
    corr_length : float [same length unit], > 0
    kernel : str, a key of :data:`KERNELS`

    Returns
    -------
    ndarray of float, shape (n_nodes, n_nodes)
    """
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {sorted(KERNELS)}, got {kernel!r}")
    if not corr_length > 0:
        raise ValueError(f"corr_length must be > 0, got {corr_length!r}")
    X = np.asarray(coords, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    return KERNELS[kernel](cdist(X, X), float(corr_length))


@dataclass(frozen=True)
class KLBasis:
    """Truncated KL expansion of a unit-variance Gaussian field on nodes.

    Attributes
    ----------
    modes : ndarray, shape (n_nodes, k)
        :math:`\\sqrt{\\lambda_j}\\,\\phi_{ij}`, leading term first.
    eigenvalues : ndarray, shape (k,)
        :math:`\\lambda_j`, decreasing.
    node_std : ndarray, shape (n_nodes,)
        :math:`s_i`, the truncated field's standard deviation at each node (<= 1).
    energy_fraction : float
        :math:`\\sum_{j \\le k}\\lambda_j / \\operatorname{tr} R`: share of the field's variance kept.
    """

    modes: np.ndarray
    eigenvalues: np.ndarray
    node_std: np.ndarray
    energy_fraction: float
    corr_length: float
    kernel: str

    def __post_init__(self):
        if self.modes.ndim != 2 or self.modes.shape[1] != self.eigenvalues.size:
            raise ValueError(f"modes must have shape (n_nodes, {self.eigenvalues.size}), got {self.modes.shape}")
        for name in ("modes", "eigenvalues", "node_std"):
            getattr(self, name).setflags(write=False)

    @property
    def n_terms(self) -> int:
        return int(self.eigenvalues.size)


def kl_basis(coords, corr_length: float, n_terms: int, kernel: str = "squared_exponential") -> KLBasis:
    """Leading ``n_terms`` KL terms of the field on ``coords`` (dense symmetric eigensolver).

    Parameters
    ----------
    coords : array_like, shape (n_nodes, dim) [length]
    corr_length : float [length]
    n_terms : int, 1 <= n_terms <= n_nodes
    kernel : str

    Returns
    -------
    KLBasis
    """
    R = correlation_matrix(coords, corr_length, kernel)
    n = R.shape[0]
    k = int(n_terms)
    if not 1 <= k <= n:
        raise ValueError(f"n_terms must lie in [1, {n}] (number of nodes), got {n_terms}")
    lam, phi = sla.eigh(R, subset_by_index=[n - k, n - 1])
    lam, phi = lam[::-1], phi[:, ::-1]
    lam = np.clip(lam, 0.0, None)  # round-off can make tiny eigenvalues slightly negative
    # fix each eigenvector's sign (largest-magnitude entry positive) so bases are reproducible
    sign = np.sign(phi[np.argmax(np.abs(phi), axis=0), np.arange(k)])
    phi = phi * np.where(sign == 0, 1.0, sign)
    modes = phi * np.sqrt(lam)
    node_std = np.sqrt(np.sum(modes**2, axis=1))
    if np.any(node_std <= 0):
        raise ValueError("a node has zero variance in the truncated field; increase n_terms")
    return KLBasis(modes=modes, eigenvalues=lam, node_std=node_std,
                   energy_fraction=float(lam.sum() / np.trace(R)), corr_length=float(corr_length), kernel=kernel)


def kl_gaussian_field(basis: KLBasis, xi) -> np.ndarray:
    """Standard-normal field values :math:`g_i` for latents ``xi``.

    Parameters
    ----------
    xi : array_like, shape (k,) or (n_samples, k)

    Returns
    -------
    ndarray, shape (n_nodes,) or (n_samples, n_nodes)
    """
    xi = np.asarray(xi, dtype=float)
    if xi.shape[-1] != basis.n_terms:
        raise ValueError(f"xi must have {basis.n_terms} latent values (last axis), got shape {xi.shape}")
    return (xi @ basis.modes.T) / basis.node_std


def kl_heights(basis: KLBasis, xi, marginal: Marginal) -> np.ndarray:
    """Heights :math:`F^{-1}(\\Phi(g_i))` of the translated field, shape as :func:`kl_gaussian_field`
    [unit of the marginal]."""
    g = kl_gaussian_field(basis, xi)
    return marginal.ppf(ndtr(g).reshape(-1)).reshape(g.shape)


def iid_heights(n_nodes: int, marginal: Marginal, seed=None) -> np.ndarray:
    """Independent heights, one per node, by inverse CDF of ``default_rng(seed)`` uniforms.

    Returns
    -------
    ndarray of float, shape (n_nodes,) [unit of the marginal]
    """
    return marginal.ppf(np.random.default_rng(seed).random(int(n_nodes)))


def initial_gaps(heights) -> np.ndarray:
    """Initial gap of each node, :math:`r_i - \\min r` (the highest asperity touches first;
    ``../shared/DESIGN.md``), same shape and unit as ``heights``."""
    h = np.asarray(heights, dtype=float)
    return h - h.min(axis=-1, keepdims=True)


def latent_values(params: Mapping[str, float], n_terms: int) -> np.ndarray:
    """The latents ``rough_1 .. rough_k`` of a realisation's parameters, shape (k,)."""
    names = [f"rough_{j + 1}" for j in range(int(n_terms))]
    missing = [n for n in names if n not in params]
    if missing:
        raise KeyError(f"parameters lack roughness latents {missing}")
    return np.array([params[n] for n in names], dtype=float)

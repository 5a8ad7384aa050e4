"""Polynomials orthonormal to an input's own distribution, by three-term recurrence.

For an input :math:`x` with density :math:`f`, standardised as :math:`z = (x - a)/b`, the monic
orthogonal polynomials obey :math:`\\pi_{k+1}(z) = (z - \\alpha_k)\\pi_k(z) - \\beta_k \\pi_{k-1}(z)`
and the orthonormal ones :math:`\\psi_k = \\pi_k / \\sqrt{\\beta_0 \\cdots \\beta_k}` (with
:math:`\\beta_0 = 1`, the total mass) satisfy

.. math:: \\sqrt{\\beta_{k+1}}\\,\\psi_{k+1}(z) = (z - \\alpha_k)\\psi_k(z) - \\sqrt{\\beta_k}\\,\\psi_{k-1}(z),

:math:`E[\\psi_k \\psi_l] = \\delta_{kl}` under the input's distribution itself: no iso-probabilistic
map to a uniform or normal germ, whose nonlinearity (a CDF) a PCE must otherwise approximate too.
The coefficients are chaospy's analytic ones (:func:`chaospy.stieltjes`) where the marginal has
a faithful chaospy equivalent (uniform, normal, lognormal, Beta), and otherwise those of the
discretised Stieltjes procedure on the marginal's own quantile function (truncated normal,
truncated Cauchy: chaospy's ``Trunc`` gets the latter wrong, ``../shared/notes/``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Recurrence", "recurrence_of"]

#: Gauss-Hermite nodes of the discretised Stieltjes procedure
QUADRATURE_NODES = 200


@dataclass(frozen=True)
class Recurrence:
    """Recurrence coefficients of the polynomials orthonormal to one input's distribution.

    Attributes
    ----------
    alpha, beta : ndarray, shape (K + 1,)
        :math:`\\alpha_k, \\beta_k` of the standardised variable, ``beta[0] = 1``.
    shift, scale : float
        :math:`z = (x - \\text{shift}) / \\text{scale}` (the input's mean and standard deviation).
    name : str
        The marginal it was built for (for reports).
    """

    alpha: np.ndarray
    beta: np.ndarray
    shift: float
    scale: float
    name: str = ""

    @property
    def max_degree(self) -> int:
        """Highest degree the coefficients reach."""
        return int(self.alpha.size) - 1

    def to_germ(self, x) -> np.ndarray:
        """:math:`z = (x - \\text{shift})/\\text{scale}`."""
        return (np.asarray(x, float) - self.shift) / self.scale

    def from_germ(self, z) -> np.ndarray:
        """The inverse of :meth:`to_germ`."""
        return self.shift + self.scale * np.asarray(z, float)

    def table(self, z, degree: int) -> np.ndarray:
        """Orthonormal polynomials of degrees ``0..degree`` at ``z`` (shape (n,)), shape (n, degree + 1)."""
        degree = int(degree)
        if not 0 <= degree <= self.max_degree:
            raise ValueError(f"degree {degree} is outside the recurrence's 0..{self.max_degree} ({self.name})")
        z = np.asarray(z, float).ravel()
        T = np.empty((z.size, degree + 1))
        T[:, 0] = 1.0
        if degree >= 1:
            T[:, 1] = (z - self.alpha[0]) / np.sqrt(self.beta[1])
        for k in range(1, degree):
            T[:, k + 1] = ((z - self.alpha[k]) * T[:, k] - np.sqrt(self.beta[k]) * T[:, k - 1]) / np.sqrt(
                self.beta[k + 1])
        return T


def _stieltjes(x: np.ndarray, w: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Recurrence coefficients of the discrete measure ``sum_i w_i delta(x_i)`` (Stieltjes)."""
    alpha, beta = np.empty(degree + 1), np.ones(degree + 1)
    p_prev, p = np.zeros_like(x), np.ones_like(x)
    norm_prev = 1.0
    for k in range(degree + 1):
        norm = float(np.sum(w * p * p))
        alpha[k] = float(np.sum(w * x * p * p)) / norm
        if k > 0:
            beta[k] = norm / norm_prev
        p_prev, p = p, (x - alpha[k]) * p - (beta[k] if k > 0 else 0.0) * p_prev
        norm_prev = norm
    return alpha, beta


def recurrence_of(marginal, degree: int, n_nodes: int = QUADRATURE_NODES) -> Recurrence:
    """:class:`Recurrence` up to ``degree`` for ``marginal``.

    Where the marginal names an equivalent chaospy distribution (``marginal.chaospy()``, or the
    marginal *is* one), chaospy's analytic three-term recurrence (:func:`chaospy.stieltjes`) is
    taken; otherwise (truncated marginals, any frozen scipy distribution) the discretised
    Stieltjes procedure on ``n_nodes`` Gauss-Legendre nodes of a bounded support weighted by the
    density, or on Gauss-Hermite nodes carried through the normal quantile,
    :math:`x_i = F^{-1}(\\Phi(t_i))`, for an unbounded one (exact for a lognormal's moments).

    Parameters
    ----------
    marginal : object
        With vectorised ``ppf`` (and ``chaospy()`` when it has a chaospy equivalent), or a chaospy
        distribution.
    degree : int
        Highest polynomial degree needed (>= 1).
    n_nodes : int

    Returns
    -------
    Recurrence
    """
    import chaospy
    from scipy.special import ndtr

    degree = int(degree)
    if degree < 1:
        raise ValueError(f"degree must be >= 1, got {degree}")
    name = getattr(marginal, "kind", type(marginal).__name__)
    dist = marginal if isinstance(marginal, chaospy.Distribution) else (
        marginal.chaospy() if callable(getattr(marginal, "chaospy", None)) else None)
    if dist is not None:
        (a, b), _, _ = chaospy.stieltjes(degree, dist)
        a, b = np.asarray(a, float).ravel(), np.asarray(b, float).ravel()
        mean, std = float(a[0]), float(np.sqrt(b[1]))
        alpha, beta = (a - mean) / std, b / std**2
    else:
        sup = getattr(marginal, "support", None)
        sup = sup() if callable(sup) else sup
        bounded = sup is not None and np.all(np.isfinite(sup)) and callable(getattr(marginal, "pdf", None))
        t, w = np.polynomial.hermite_e.hermegauss(int(n_nodes))
        w = w / w.sum()
        if bounded:  # Gauss-Legendre on the support, weighted by the density
            u, wl = np.polynomial.legendre.leggauss(int(n_nodes))
            lo, hi = float(sup[0]), float(sup[1])
            t = lo + 0.5 * (hi - lo) * (u + 1.0)
            w = wl * 0.5 * (hi - lo) * np.asarray(marginal.pdf(t), float)
            w = w / w.sum()
            x = t
        elif callable(getattr(marginal, "isf", None)):  # upper tail by the survival function (scipy)
            x = np.where(t <= 0, marginal.ppf(ndtr(np.minimum(t, 0.0))), marginal.isf(ndtr(-np.maximum(t, 0.0))))
        else:
            x = np.asarray(marginal.ppf(np.clip(ndtr(t), 0.0, 1.0)), float)
        keep = np.isfinite(x)  # an unbounded tail beyond float resolution: its nodes carry < 1e-15
        x, w = np.asarray(x, float)[keep], w[keep] / w[keep].sum()
        mean = float(np.sum(w * x))
        std = float(np.sqrt(np.sum(w * (x - mean) ** 2)))
        if not std > 0:
            raise ValueError(f"marginal {marginal!r} has no spread (std {std}): no polynomials to build")
        alpha, beta = _stieltjes((x - mean) / std, w, degree)
    beta = beta.copy()
    beta[0] = 1.0
    if not (np.all(np.isfinite(alpha)) and np.all(beta[1:] > 0)):
        raise ValueError(f"the recurrence of {marginal!r} is not valid (alpha {alpha}, beta {beta})")
    return Recurrence(alpha=alpha, beta=beta, shift=mean, scale=std, name=name)

"""Iso-probabilistic map from physical inputs to the germ of a polynomial chaos expansion.

Each input :math:`x_j` with CDF :math:`F_j` is mapped to an independent germ variable,

.. math::

    \\xi_j = 2F_j(x_j) - 1 \\sim U(-1, 1) \\quad\\text{(Legendre)}, \\qquad
    \\xi_j = \\Phi^{-1}(F_j(x_j)) \\sim N(0, 1) \\quad\\text{(Hermite)}.

Normal marginals get the Hermite germ (the map is then affine), every other marginal (uniform,
truncated normal or Cauchy, Beta, lognormal, ...) the Legendre germ through its CDF; for a
uniform marginal that map is affine too. A marginal is any object with vectorised ``cdf`` and
``ppf`` (a frozen :mod:`scipy.stats` distribution, or a :mod:`uqbrake.inputs.distributions` marginal).
Inputs are assumed independent.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import special

from surrogates.basis import FAMILIES

__all__ = ["germ_family", "InputMap", "as_input_map", "native_input_map"]

# Probabilities are clipped into [_EPS, 1 - _EPS] before Phi^{-1}, so no germ value is infinite.
_EPS = 1e-15


def germ_family(marginal) -> str:
    """``"hermite"`` for a normal marginal, ``"legendre"`` otherwise.

    A marginal counts as normal when it is a frozen ``scipy.stats.norm`` or has ``kind == "normal"``
    (:class:`uqbrake.inputs.distributions.Normal`).
    """
    dist = getattr(marginal, "dist", None)
    if getattr(dist, "name", None) == "norm" or getattr(marginal, "kind", None) == "normal":
        return "hermite"
    return "legendre"


@dataclass(frozen=True)
class InputMap:
    """Map between physical inputs and the germ, one marginal per column.

    Parameters
    ----------
    marginals : sequence, length d
        Objects with vectorised ``cdf(x)`` and ``ppf(u)``.
    families : sequence of str or Recurrence, length d, optional
        Germ family per input; defaults to :func:`germ_family` of each marginal. A
        :class:`~surrogates.recurrence.Recurrence` makes the germ the standardised input itself
        (:func:`native_input_map`).
    """

    marginals: tuple
    families: tuple[str, ...] = ()

    def __post_init__(self):
        marginals = tuple(self.marginals)
        if not marginals:
            raise ValueError("need at least one marginal, got none")
        for j, m in enumerate(marginals):
            if not (callable(getattr(m, "cdf", None)) and callable(getattr(m, "ppf", None))):
                raise TypeError(f"marginal {j} ({m!r}) needs callable .cdf and .ppf")
        families = tuple(self.families) or tuple(germ_family(m) for m in marginals)
        if len(families) != len(marginals):
            raise ValueError(f"{len(families)} families given for {len(marginals)} marginals")
        for f in families:
            if not (_is_recurrence(f) or f in FAMILIES):
                raise ValueError(f"unknown germ family {f!r}; expected one of {FAMILIES} or a Recurrence")
        object.__setattr__(self, "marginals", marginals)
        object.__setattr__(self, "families", families)

    @property
    def d(self) -> int:
        """Number of inputs."""
        return len(self.marginals)

    def _check(self, X) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        if X.ndim == 1:
            X = X.reshape(-1, 1) if self.d == 1 else X.reshape(1, -1)
        if X.ndim != 2 or X.shape[1] != self.d:
            raise ValueError(f"inputs must have shape (n, {self.d}), got {X.shape}")
        return X

    def to_germ(self, X) -> np.ndarray:
        """Germ values :math:`\\xi` of inputs ``X`` (shape (n, d)); same shape."""
        X = self._check(X)
        Z = np.empty_like(X)
        for j, (m, f) in enumerate(zip(self.marginals, self.families, strict=True)):
            if _is_recurrence(f):  # the input's own polynomials: an affine germ
                Z[:, j] = f.to_germ(X[:, j])
                continue
            u = np.asarray(m.cdf(X[:, j]), dtype=float)
            if f == "legendre":
                Z[:, j] = 2.0 * u - 1.0
            else:
                Z[:, j] = special.ndtri(np.clip(u, _EPS, 1.0 - _EPS))
        return Z

    def from_germ(self, Z) -> np.ndarray:
        """Inputs whose germ values are ``Z`` (shape (n, d)); the inverse of :meth:`to_germ`."""
        Z = self._check(Z)
        X = np.empty_like(Z)
        for j, (m, f) in enumerate(zip(self.marginals, self.families, strict=True)):
            if _is_recurrence(f):
                X[:, j] = f.from_germ(Z[:, j])
                continue
            u = (Z[:, j] + 1.0) / 2.0 if f == "legendre" else special.ndtr(Z[:, j])
            X[:, j] = m.ppf(np.clip(u, 0.0, 1.0))
        return X

    def from_unit(self, U) -> np.ndarray:
        """Inputs ``X[:, j] = F_j^{-1}(U[:, j])`` of uniforms ``U`` in [0, 1]^d."""
        U = self._check(U)
        return np.column_stack([m.ppf(U[:, j]) for j, m in enumerate(self.marginals)])

    def sample(self, n: int, seed=None) -> np.ndarray:
        """``n`` i.i.d. input vectors (shape (n, d)) by inverse CDF of ``default_rng(seed)`` uniforms."""
        rng = np.random.default_rng(seed)
        return self.from_unit(rng.random((int(n), self.d)))


def _is_recurrence(f) -> bool:
    return callable(getattr(f, "table", None)) and callable(getattr(f, "to_germ", None))


def native_input_map(marginals: Sequence, degree: int) -> InputMap:
    """The inputs on polynomials orthonormal to their own distributions, up to ``degree``
    (:func:`surrogates.recurrence.recurrence_of`): the germ of each input is the input itself,
    standardised, instead of its iso-probabilistic image."""
    from surrogates.recurrence import recurrence_of

    marginals = tuple(marginals.marginals if isinstance(marginals, InputMap) else marginals)
    return InputMap(marginals, tuple(recurrence_of(m, degree) for m in marginals))


def as_input_map(marginals: "InputMap | Sequence") -> InputMap:
    """``marginals`` itself when it is an :class:`InputMap`, else ``InputMap(tuple(marginals))``."""
    return marginals if isinstance(marginals, InputMap) else InputMap(tuple(marginals))

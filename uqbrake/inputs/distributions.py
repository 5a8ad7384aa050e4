"""Marginal distributions of uncertain inputs, sampled by inverse CDF of a design's uniforms.

Every marginal is a frozen dataclass validated in ``__post_init__`` with the same small interface:
``ppf(u)`` (inverse CDF, the map from a design's uniforms to input values), ``cdf(x)``, ``median()``
and ``support``. They wrap :mod:`scipy.stats`; truncation is done here, by rescaling the parent's
CDF to the kept interval,

.. math::

    F_T(x) = \\frac{F(x) - F(a)}{F(b) - F(a)}, \\qquad
    F_T^{-1}(u) = F^{-1}\\bigl(F(a) + u\\,(F(b) - F(a))\\bigr),

evaluated through the survival function when the interval lies in the parent's upper tail (so the
difference does not cancel). chaospy's ``Trunc(Cauchy)`` was seen to pile over half its samples on
the upper bound (``../shared/DESIGN.md``), which is why nothing here samples through chaospy.

Distribution names as used in study specs: see :data:`DISTRIBUTIONS`.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import MISSING, dataclass, fields
from typing import Any, ClassVar

import numpy as np
from scipy import stats

__all__ = [
    "Marginal",
    "Uniform",
    "Normal",
    "TruncatedNormal",
    "TruncatedCauchy",
    "Beta",
    "LogNormal",
    "DISTRIBUTIONS",
    "make_distribution",
    "distribution_fields",
    "MIN_TRUNCATED_MASS",
]

#: A truncation interval holding less parent probability than this is refused: the inverse CDF
#: would be dominated by round-off in :math:`F(b) - F(a)`.
MIN_TRUNCATED_MASS = 1e-12

#: Arrays per function (ppf, cdf) a marginal remembers, and the smallest array remembered
#: (:meth:`Marginal._memo`).
MEMO_ENTRIES = 8
MEMO_MIN_SIZE = 1024


def _finite(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise TypeError(f"{name} must be a number, got {value!r} ({type(value).__name__})")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {v!r}")
    return v


def _positive(name: str, value: float) -> float:
    v = _finite(name, value)
    if v <= 0:
        raise ValueError(f"{name} must be > 0, got {v!r}")
    return v


def _bounds(low: float, high: float, low_name: str = "low", high_name: str = "high") -> tuple[float, float]:
    lo, hi = _finite(low_name, low), _finite(high_name, high)
    if not lo < hi:
        raise ValueError(f"bounds inverted or empty: {low_name}={lo!r} must be < {high_name}={hi!r}")
    return lo, hi


class Marginal:
    """Interface shared by all marginals (a mixin for the frozen dataclasses below)."""

    #: Name used in study specs (``dist = "..."``).
    kind: ClassVar[str] = ""

    def _frozen(self):  # pragma: no cover - every subclass defines it
        raise TypeError(f"{type(self).__name__} must define _frozen() (the scipy distribution)")

    def _scipy(self, which: str = "_frozen"):
        """The scipy distribution of ``_frozen`` (or ``_parent``), built once per marginal: freezing
        a scipy distribution costs about a millisecond (it formats its docstring), and surrogate
        fits map the same marginals tens of thousands of times. Kept on the instance (a frozen
        dataclass: ``object.__setattr__``), outside its fields, so equality and hashing ignore it."""
        slot = f"_scipy{which}"
        d = self.__dict__.get(slot)
        if d is None:
            d = getattr(self, which)()
            object.__setattr__(self, slot, d)
        return d

    @property
    def support(self) -> tuple[float, float]:
        """Closed interval ``(low, high)`` holding all the probability (may be infinite)."""
        lo, hi = self._scipy().support()
        return float(lo), float(hi)

    def ppf(self, u) -> np.ndarray:
        """Inverse CDF.

        Parameters
        ----------
        u : array_like of float, values in [0, 1]

        Returns
        -------
        ndarray of float, same shape as ``u``
        """
        return self._memo("ppf", _check_unit(u), self._ppf)

    def cdf(self, x) -> np.ndarray:
        """Cumulative distribution function at ``x`` (array_like), same shape."""
        return self._memo("cdf", np.asarray(x, dtype=float), self._cdf)

    def chaospy(self):
        """The same distribution as a chaospy distribution, or ``None`` where chaospy has no
        faithful one (truncations: chaospy's ``Trunc`` mishandles the Cauchy, ``../shared/notes/``).
        :func:`surrogates.recurrence.recurrence_of` then takes its analytic recurrence."""
        return None

    def pdf(self, x) -> np.ndarray:
        """Probability density at ``x`` (array_like), same shape [1/unit]."""
        return np.asarray(self._scipy().pdf(np.asarray(x, dtype=float)), dtype=float)

    def _ppf(self, u: np.ndarray) -> np.ndarray:
        return np.asarray(self._scipy().ppf(u), dtype=float)

    def _cdf(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self._scipy().cdf(x), dtype=float)

    def _memo(self, which: str, a: np.ndarray, f) -> np.ndarray:
        """``f(a)``, remembered for the last :data:`MEMO_ENTRIES` arrays of at least
        :data:`MEMO_MIN_SIZE` values per function (keyed by their exact bytes; a copy is returned).

        Every family of a study maps the *same* fresh inputs and SALib samples through the same
        marginals (the surrogates' probabilities, Sobol indices and germ maps use one seed), and an
        inverse beta CDF of 2e4 points costs milliseconds; the memo makes that once per study."""
        if a.size < MEMO_MIN_SIZE:
            return f(a)
        memo = self.__dict__.get("_memo_" + which)
        if memo is None:
            memo = OrderedDict()
            object.__setattr__(self, "_memo_" + which, memo)
        key = (a.shape, a.dtype.str, np.ascontiguousarray(a).tobytes())
        hit = memo.get(key)
        if hit is None:
            hit = f(a)
            memo[key] = hit
            while len(memo) > MEMO_ENTRIES:
                memo.popitem(last=False)
        else:
            memo.move_to_end(key)
        return hit.copy()

    def median(self) -> float:
        """The median, ``ppf(0.5)``."""
        return float(self.ppf(0.5))

    def sample(self, n: int, seed=None) -> np.ndarray:
        """``n`` i.i.d. samples by inverse CDF of uniforms from ``numpy.random.default_rng(seed)``."""
        return self.ppf(np.random.default_rng(seed).random(int(n)))

    def to_dict(self) -> dict[str, Any]:
        """Spec form: ``{"dist": kind, <parameter>: value, ...}`` (round-trips through
        :func:`make_distribution`)."""
        out: dict[str, Any] = {"dist": self.kind}
        for f in fields(self):  # type: ignore[arg-type]
            out[f.name] = getattr(self, f.name)
        return out


def _check_unit(u) -> np.ndarray:
    u = np.asarray(u, dtype=float)
    if u.size and (np.any(~np.isfinite(u)) or u.min() < 0.0 or u.max() > 1.0):
        raise ValueError(
            f"inverse CDF needs probabilities in [0, 1], got range [{np.nanmin(u)!r}, {np.nanmax(u)!r}]"
        )
    return u


class _Truncated(Marginal):
    """Truncation of a scipy parent to ``[low, high]`` by CDF rescaling (see module docstring)."""

    low: float
    high: float

    def _parent(self):  # pragma: no cover - every subclass defines it
        raise TypeError(f"{type(self).__name__} must define _parent() (the untruncated scipy distribution)")

    def _check_mass(self, what: str) -> None:
        mass = self.mass
        if not mass > MIN_TRUNCATED_MASS:
            raise ValueError(
                f"truncation range [{self.low!r}, {self.high!r}] holds probability {mass:.3g} of "
                f"{what}; expected > {MIN_TRUNCATED_MASS:g} (the range misses the distribution)"
            )

    @property
    def mass(self) -> float:
        """Parent probability of ``[low, high]``."""
        p = self._scipy("_parent")
        ca, cb = p.cdf(self.low), p.cdf(self.high)
        if ca > 0.5:
            return float(p.sf(self.low) - p.sf(self.high))
        return float(cb - ca)

    @property
    def support(self) -> tuple[float, float]:
        return self.low, self.high

    def pdf(self, x) -> np.ndarray:
        """The parent's density over the truncated mass inside ``[low, high]``, 0 outside."""
        x = np.asarray(x, dtype=float)
        inside = (x >= self.low) & (x <= self.high)
        return np.where(inside, self._scipy("_parent").pdf(x) / self.mass, 0.0)

    def _ppf(self, u: np.ndarray) -> np.ndarray:
        p = self._scipy("_parent")
        ca = p.cdf(self.low)
        if ca > 0.5:  # upper tail: work with survival functions to avoid cancellation
            sa, sb = p.sf(self.low), p.sf(self.high)
            x = p.isf(sa - u * (sa - sb))
        else:
            cb = p.cdf(self.high)
            x = p.ppf(ca + u * (cb - ca))
        return np.clip(np.asarray(x, dtype=float), self.low, self.high)

    def _cdf(self, x: np.ndarray) -> np.ndarray:
        p = self._scipy("_parent")
        ca = p.cdf(self.low)
        if ca > 0.5:
            sa, sb = p.sf(self.low), p.sf(self.high)
            f = (sa - p.sf(x)) / (sa - sb)
        else:
            cb = p.cdf(self.high)
            f = (p.cdf(x) - ca) / (cb - ca)
        return np.clip(np.asarray(f, dtype=float), 0.0, 1.0)


@dataclass(frozen=True)
class Uniform(Marginal):
    """Uniform on ``[low, high]``."""

    low: float
    high: float
    kind: ClassVar[str] = "uniform"

    def __post_init__(self):
        lo, hi = _bounds(self.low, self.high)
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)

    def _frozen(self):
        return stats.uniform(loc=self.low, scale=self.high - self.low)

    def chaospy(self):
        import chaospy

        return chaospy.Uniform(self.low, self.high)


@dataclass(frozen=True)
class Normal(Marginal):
    """Normal with mean ``mean`` and standard deviation ``std`` (> 0)."""

    mean: float
    std: float
    kind: ClassVar[str] = "normal"

    def __post_init__(self):
        object.__setattr__(self, "mean", _finite("mean", self.mean))
        object.__setattr__(self, "std", _positive("std", self.std))

    def _frozen(self):
        return stats.norm(loc=self.mean, scale=self.std)

    def chaospy(self):
        import chaospy

        return chaospy.Normal(self.mean, self.std)


@dataclass(frozen=True)
class TruncatedNormal(_Truncated):
    """Normal(``mean``, ``std``) truncated to ``[low, high]``."""

    mean: float
    std: float
    low: float
    high: float
    kind: ClassVar[str] = "truncated_normal"

    def __post_init__(self):
        object.__setattr__(self, "mean", _finite("mean", self.mean))
        object.__setattr__(self, "std", _positive("std", self.std))
        lo, hi = _bounds(self.low, self.high)
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)
        self._check_mass(f"Normal(mean={self.mean!r}, std={self.std!r})")

    def _parent(self):
        return stats.norm(loc=self.mean, scale=self.std)

    def _frozen(self):
        return self._parent()


@dataclass(frozen=True)
class TruncatedCauchy(_Truncated):
    """Cauchy(location ``loc``, scale ``scale``) truncated to ``[low, high]``.

    The CDF is :math:`F(x) = 1/2 + \\arctan((x - x_0)/\\gamma)/\\pi`.
    """

    loc: float
    scale: float
    low: float
    high: float
    kind: ClassVar[str] = "truncated_cauchy"

    def __post_init__(self):
        object.__setattr__(self, "loc", _finite("loc", self.loc))
        object.__setattr__(self, "scale", _positive("scale", self.scale))
        lo, hi = _bounds(self.low, self.high)
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)
        self._check_mass(f"Cauchy(loc={self.loc!r}, scale={self.scale!r})")

    def _parent(self):
        return stats.cauchy(loc=self.loc, scale=self.scale)

    def _frozen(self):
        return self._parent()


@dataclass(frozen=True)
class Beta(_Truncated):
    """Four-parameter Beta(``alpha``, ``beta``) on ``[loc, loc + scale]``, optionally truncated.

    Parameters
    ----------
    alpha, beta : float
        Shape parameters (> 0).
    loc, scale : float
        The untruncated Beta lives on ``[loc, loc + scale]`` (default [0, 1]); ``scale > 0``.
    low, high : float, optional
        Truncation interval (default: the whole ``[loc, loc + scale]``); must lie inside it.
    """

    alpha: float
    beta: float
    loc: float = 0.0
    scale: float = 1.0
    low: float | None = None
    high: float | None = None
    kind: ClassVar[str] = "beta"

    def __post_init__(self):
        object.__setattr__(self, "alpha", _positive("alpha", self.alpha))
        object.__setattr__(self, "beta", _positive("beta", self.beta))
        object.__setattr__(self, "loc", _finite("loc", self.loc))
        object.__setattr__(self, "scale", _positive("scale", self.scale))
        top = self.loc + self.scale
        lo = self.loc if self.low is None else _finite("low", self.low)
        hi = top if self.high is None else _finite("high", self.high)
        lo, hi = _bounds(lo, hi)
        if lo < self.loc or hi > top:
            raise ValueError(
                f"truncation range [{lo!r}, {hi!r}] must lie inside the Beta's support "
                f"[loc, loc + scale] = [{self.loc!r}, {top!r}]"
            )
        object.__setattr__(self, "low", lo)
        object.__setattr__(self, "high", hi)
        self._check_mass(f"Beta(alpha={self.alpha!r}, beta={self.beta!r}) on [{self.loc!r}, {top!r}]")

    def _parent(self):
        return stats.beta(self.alpha, self.beta, loc=self.loc, scale=self.scale)

    def _frozen(self):
        return self._parent()

    def chaospy(self):
        if self.low > self.loc or self.high < self.loc + self.scale:
            return None  # truncated: the recurrence is built from this object's own density
        import chaospy

        return chaospy.Beta(self.alpha, self.beta, lower=self.loc, upper=self.loc + self.scale)


@dataclass(frozen=True)
class LogNormal(Marginal):
    """Lognormal given by its mean and coefficient of variation (std / mean).

    With :math:`s^2 = \\ln(1 + c_v^2)` and :math:`m = \\ln(\\text{mean}) - s^2/2`,
    :math:`\\ln X \\sim N(m, s^2)`, so :math:`E[X] = \\text{mean}` and
    :math:`\\mathrm{std}[X] = c_v\\,\\text{mean}`.
    """

    mean: float
    cv: float
    kind: ClassVar[str] = "lognormal"

    def __post_init__(self):
        object.__setattr__(self, "mean", _positive("mean", self.mean))
        object.__setattr__(self, "cv", _positive("cv", self.cv))

    @property
    def log_std(self) -> float:
        """:math:`s`, the standard deviation of :math:`\\ln X`."""
        return math.sqrt(math.log1p(self.cv**2))

    @property
    def log_mean(self) -> float:
        """:math:`m`, the mean of :math:`\\ln X`."""
        return math.log(self.mean) - 0.5 * self.log_std**2

    def _frozen(self):
        return stats.lognorm(s=self.log_std, scale=math.exp(self.log_mean))

    def chaospy(self):
        import chaospy

        return chaospy.LogNormal(self.log_mean, self.log_std)


#: Spec name -> marginal class.
DISTRIBUTIONS: dict[str, type[Marginal]] = {
    cls.kind: cls for cls in (Uniform, Normal, TruncatedNormal, TruncatedCauchy, Beta, LogNormal)
}


def distribution_fields(kind: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Required and optional parameter names of distribution ``kind``."""
    cls = DISTRIBUTIONS[kind]
    required, optional = [], []
    for f in fields(cls):  # type: ignore[arg-type]
        (required if f.default is MISSING else optional).append(f.name)
    return tuple(required), tuple(optional)


def make_distribution(kind: str, **params) -> Marginal:
    """Build a marginal from its spec name and parameters.

    Raises
    ------
    ValueError
        Unknown ``kind``, unknown or missing parameters, or invalid values (the message names
        the parameter, its value and what is expected).
    """
    if kind not in DISTRIBUTIONS:
        raise ValueError(f"unknown distribution {kind!r}; expected one of {sorted(DISTRIBUTIONS)}")
    required, optional = distribution_fields(kind)
    unknown = sorted(set(params) - set(required) - set(optional))
    if unknown:
        raise ValueError(
            f"unknown parameter(s) {unknown} for distribution {kind!r}; "
            f"expected {list(required)} and optionally {list(optional)}"
        )
    missing = [k for k in required if k not in params]
    if missing:
        raise ValueError(f"distribution {kind!r} is missing parameter(s) {missing}; expected {list(required)}")
    return DISTRIBUTIONS[kind](**params)

"""Experimental designs on the unit hypercube, mapped to inputs through inverse CDFs.

A design is first a table of uniforms ``U`` of shape (n, d) in (0, 1) — Latin hypercube (optimised
with scipy's ``random-cd``), scrambled Sobol, plain Monte Carlo, or a full tensor grid of cell
midpoints — and then ``X[:, j] = F_j^{-1}(U[:, j])`` for the declared marginals. All randomness
comes from an explicit seed or :class:`numpy.random.Generator`.

Designs grow (:func:`grown_unit_design`): a store's design of ``n`` rows extended to ``N`` keeps
its ``n`` rows. Scrambled Sobol and Monte Carlo designs are nested by construction (the first rows
of the longer design are the shorter one); a Latin hypercube is augmented (:func:`augment_lhs`:
the new points go into the strata the old ones leave empty), so a grown LHS depends on the sizes it
grew through, which the run store records.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from scipy.stats import qmc

from uqbrake.inputs.distributions import Marginal

__all__ = ["DESIGN_METHODS", "GROWABLE", "unit_design", "augment_lhs", "grown_unit_design",
           "map_to_inputs", "grid_size"]

#: Design names accepted in study specs.
DESIGN_METHODS = ("lhs", "sobol", "mc", "grid")

#: Designs that can grow keeping their rows (a grid's size is fixed by its levels).
GROWABLE = ("lhs", "sobol", "mc")

# Uniforms are clipped into [_EPS, 1 - _EPS] so unbounded marginals never map to +-inf.
_EPS = 2.0**-53


def grid_size(levels: Sequence[int]) -> int:
    """Number of points of a tensor grid with ``levels[j]`` points along axis ``j``."""
    return int(np.prod([int(k) for k in levels], dtype=np.int64))


def unit_design(
    method: str,
    n: int,
    d: int,
    seed=None,
    *,
    optimization: str | None = "random-cd",
    levels: Sequence[int] | None = None,
) -> np.ndarray:
    """Design points in the unit hypercube.

    Parameters
    ----------
    method : {"lhs", "sobol", "mc", "grid"}
        ``lhs``: Latin hypercube (``scipy.stats.qmc.LatinHypercube``, optimised with
        ``optimization``); ``sobol``: scrambled Sobol sequence (first ``n`` points; balance
        properties hold when ``n`` is a power of 2); ``mc``: i.i.d. uniforms, row by row, so the
        first rows of a larger design equal a smaller one with the same seed; ``grid``: full
        tensor grid of cell midpoints ``(i + 1/2) / levels[j]``, last axis fastest (no randomness).
    n : int
        Number of points (for ``grid`` it must equal ``prod(levels)``).
    d : int
        Number of inputs.
    seed : int, Generator or None
        Normalised once with ``numpy.random.default_rng``.
    optimization : {"random-cd", "lloyd", None}
        LHS optimisation (scipy's names).
    levels : sequence of int, length d
        Grid points per input (``grid`` only).

    Returns
    -------
    U : ndarray of float, shape (n, d), values in (0, 1)
    """
    n, d = int(n), int(d)
    if n < 1:
        raise ValueError(f"design size n must be >= 1, got {n}")
    if d < 1:
        raise ValueError(f"number of inputs d must be >= 1, got {d}")
    rng = np.random.default_rng(seed)
    if method == "lhs":
        U = qmc.LatinHypercube(d, optimization=optimization, rng=rng).random(n)
    elif method == "sobol":
        U = qmc.Sobol(d, scramble=True, rng=rng).random(n) if n & (n - 1) else \
            qmc.Sobol(d, scramble=True, rng=rng).random_base2(int(np.log2(n)))
    elif method == "mc":
        U = rng.random((n, d))
    elif method == "grid":
        if levels is None or len(levels) != d:
            raise ValueError(f"grid design needs levels, one per input ({d}), got {levels!r}")
        if any(int(k) < 1 for k in levels):
            raise ValueError(f"grid levels must be >= 1, got {list(levels)}")
        if grid_size(levels) != n:
            raise ValueError(f"grid with levels {list(levels)} has {grid_size(levels)} points, but n = {n}")
        axes = [(np.arange(int(k)) + 0.5) / int(k) for k in levels]
        U = np.stack([a.reshape(-1) for a in np.meshgrid(*axes, indexing="ij")], axis=1)
    else:
        raise ValueError(f"unknown design method {method!r}; expected one of {list(DESIGN_METHODS)}")
    return np.clip(np.asarray(U, dtype=float), _EPS, 1.0 - _EPS)


def augment_lhs(U: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Add ``k`` points to a design ``U`` of ``n`` points, keeping them (LHS augmentation).

    Each axis is cut into ``N = n + k`` equal strata; the new points take, axis by axis, ``k`` of the
    strata that no old point occupies (chosen at random, at least ``k`` are empty), a uniform
    position inside each, and a random pairing across axes. When the old points occupy ``n``
    distinct strata of every axis (an LHS of ``n`` points does unless two of its points sit on
    either side of a shared boundary) the result is a Latin hypercube of ``N`` points; otherwise no
    stratum holds more than two points.

    Parameters
    ----------
    U : ndarray of float, shape (n, d), values in (0, 1)
    k : int
        Points to add, ``>= 0``.
    rng : numpy.random.Generator

    Returns
    -------
    ndarray of float, shape (n + k, d)
        ``U`` first, then the new rows.
    """
    U = np.atleast_2d(np.asarray(U, dtype=float))
    n, d = U.shape
    k = int(k)
    if k < 0:
        raise ValueError(f"points to add must be >= 0, got {k}")
    if k == 0:
        return U.copy()
    N = n + k
    new = np.empty((k, d))
    for j in range(d):
        occupied = np.unique(np.minimum((U[:, j] * N).astype(np.int64), N - 1))
        empty = np.setdiff1d(np.arange(N), occupied)
        strata = rng.choice(empty, size=k, replace=False)
        new[:, j] = rng.permutation((strata + rng.random(k)) / N)
    return np.vstack([U, np.clip(new, _EPS, 1.0 - _EPS)])


def grown_unit_design(method: str, sizes, d: int, seed=None, *, optimization: str | None = "random-cd",
                      levels: Sequence[int] | None = None) -> np.ndarray:
    """The design a store holds after growing through ``sizes`` (first size: :func:`unit_design`).

    Parameters
    ----------
    method : {"lhs", "sobol", "mc", "grid"}
        ``sobol`` and ``mc``: the first ``sizes[-1]`` points of the sequence (nested, whatever the
        history); ``lhs``: an LHS of ``sizes[0]`` points augmented to each later size in turn
        (:func:`augment_lhs`, its generator seeded by ``(seed, size)``); ``grid``: one size only.
    sizes : sequence of int
        Strictly increasing design sizes, the last one the design's.
    d : int
    seed : int or None
        An int (or ``None``: not reproducible) so each augmentation has its own seed.
    optimization, levels
        As :func:`unit_design` (the optimisation applies to the first LHS only: augmentation keeps
        every point it has).

    Returns
    -------
    U : ndarray of float, shape (sizes[-1], d)
    """
    sizes = [int(s) for s in sizes]
    if not sizes or any(b <= a for a, b in zip(sizes[:-1], sizes[1:], strict=True)) or sizes[0] < 1:
        raise ValueError(f"design sizes must be a strictly increasing sequence of ints >= 1, got {sizes}")
    if len(sizes) == 1 or method in ("sobol", "mc"):
        return unit_design(method, sizes[-1], d, seed, optimization=optimization, levels=levels)
    if method not in GROWABLE:
        raise ValueError(f"a {method!r} design cannot grow (sizes {sizes}); expected one of {list(GROWABLE)}")
    if seed is not None and not isinstance(seed, (int, np.integer)):
        raise ValueError(f"a growing LHS needs an int seed (one per augmentation), got {type(seed).__name__}")
    U = unit_design("lhs", sizes[0], d, seed, optimization=optimization)
    for s in sizes[1:]:
        rng = np.random.default_rng(None if seed is None else [int(seed), s])
        U = augment_lhs(U, s - U.shape[0], rng)
    return U


def map_to_inputs(U: np.ndarray, marginals: Mapping[str, Marginal] | Sequence[Marginal]) -> np.ndarray:
    """Inverse-CDF map of unit-hypercube points to input values.

    Parameters
    ----------
    U : ndarray of float, shape (n, d)
    marginals : sequence or mapping (in column order) of d :class:`Marginal`

    Returns
    -------
    X : ndarray of float, shape (n, d)
    """
    ms = list(marginals.values()) if isinstance(marginals, Mapping) else list(marginals)
    U = np.atleast_2d(np.asarray(U, dtype=float))
    if U.shape[1] != len(ms):
        raise ValueError(f"U has {U.shape[1]} columns but {len(ms)} marginals were given")
    X = np.empty_like(U)
    for j, m in enumerate(ms):
        X[:, j] = m.ppf(U[:, j])
    return X

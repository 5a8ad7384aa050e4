"""Sobol sensitivity indices of growth rates and of their instability indicator.

Two routes, one record (:class:`SobolResult`):

* :func:`pce_sobol` — analytic, from the coefficients of a fitted
  :class:`surrogates.PCERegressor` (:mod:`surrogates.sobol`), with bootstrap intervals from its
  bootstrap coefficient sets;
* :func:`salib_sobol` — SALib's Saltelli/Jansen estimators (``SALib.sample.sobol.sample`` +
  ``SALib.analyze.sobol.analyze``, with bootstrap intervals) evaluated on any surrogate's
  ``predict``. Samples are drawn on the unit hypercube and mapped by each marginal's ``ppf``, so
  every marginal SALib does not know (truncated Cauchy, 4-parameter Beta) works. With
  ``indicator_threshold`` the indices are those of :math:`1[\\hat y > \\text{threshold}]`.

Groups (e.g. all ``rough_*`` latent variables) are a mapping ``name -> members``, members being
input names, shell patterns (``"rough_*"``) or column indices; groups may not overlap, and for
SALib every variable outside the named groups forms its own group.

The bar charts of a :class:`SobolResult` are :func:`uqbrake.report.sobol_plot.plot_sobol_bars`'s.
"""

from __future__ import annotations

import fnmatch
import functools
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

__all__ = ["SobolResult", "pce_sobol", "salib_sobol", "salib_inputs", "SALIB_SAMPLES_KEPT"]

#: SALib samples (with their inputs) remembered per process by :func:`salib_inputs`.
SALIB_SAMPLES_KEPT = 4


@dataclass(frozen=True)
class SobolResult:
    """First-order and total Sobol indices of ``m`` outputs over ``k`` factors (variables or groups).

    Attributes
    ----------
    names : tuple of str, length k
    S1, ST : ndarray, shape (k, m)
    S1_conf, ST_conf : ndarray, shape (k, m)
        Half-widths of the confidence intervals (``nan`` when not estimated).
    outputs : tuple of str, length m
    method : str
        ``"pce"`` or ``"salib"``.
    S2 : ndarray, shape (k, k, m) or None
        Second-order interaction indices.
    groups : dict
        Group name to ``(first, total)`` arrays of shape (m,) (PCE route).
    """

    names: tuple
    S1: np.ndarray
    ST: np.ndarray
    S1_conf: np.ndarray
    ST_conf: np.ndarray
    outputs: tuple
    method: str
    S2: np.ndarray | None = None
    groups: dict = field(default_factory=dict)

    def __post_init__(self):
        k, m = len(self.names), len(self.outputs)
        for name in ("S1", "ST", "S1_conf", "ST_conf"):
            a = np.asarray(getattr(self, name), dtype=float)
            if a.shape != (k, m):
                raise ValueError(f"{name} must have shape ({k}, {m}) (factors, outputs), got {a.shape}")
            object.__setattr__(self, name, a)
        object.__setattr__(self, "names", tuple(self.names))
        object.__setattr__(self, "outputs", tuple(self.outputs))

    def to_dict(self) -> dict:
        """JSON-ready: per output ``{"S1": {name: v}, "ST": ..., "S1_conf", "ST_conf", "groups"}``."""
        out = {}
        for j, o in enumerate(self.outputs):
            entry = {key: dict(zip(self.names, getattr(self, key)[:, j].tolist(), strict=True))
                     for key in ("S1", "ST", "S1_conf", "ST_conf")}
            entry["groups"] = {g: {"S1": float(v[0][j]), "ST": float(v[1][j])} for g, v in self.groups.items()}
            out[o] = entry
        return {"method": self.method, "outputs": out}


def _names(d, names):
    names = tuple(names) if names is not None else tuple(f"x{j}" for j in range(d))
    if len(names) != d:
        raise ValueError(f"{len(names)} names given for {d} inputs")
    return names


def _group_indices(groups, names) -> dict:
    """Column indices of each group; members are indices, names or shell patterns (``"rough_*"``)."""
    out = {}
    for g, members in (groups or {}).items():
        if isinstance(members, str):
            members = [members]
        idx = []
        for mbr in members:
            if isinstance(mbr, (int, np.integer)):
                idx.append(int(mbr))
                continue
            hits = [i for i, nm in enumerate(names) if fnmatch.fnmatchcase(nm, mbr)]
            if not hits:
                raise ValueError(f"group {g!r} member {mbr!r} matches no input; inputs are {list(names)}")
            idx.extend(hits)
        out[g] = sorted(set(idx))
    taken = [i for idx in out.values() for i in idx]
    if len(taken) != len(set(taken)):
        raise ValueError(f"groups overlap: {dict(out)} (each input may belong to one group)")
    return out


def pce_sobol(pce, *, names=None, outputs=None, groups: Mapping[str, Sequence] | None = None,
              confidence: float = 0.95) -> SobolResult:
    """Analytic Sobol indices of a fitted :class:`surrogates.PCERegressor`.

    Intervals are half the ``confidence`` central range of the indices over the bootstrap
    coefficient sets (``nan`` without bootstrap).
    """
    from surrogates.sobol import (group_sobol_from_coefficients, second_order_from_coefficients,
                                  sobol_from_coefficients)

    A, C = pce.multi_indices_, pce.coef_
    d, m = A.shape[1], C.shape[1]
    names = _names(d, names)
    outputs = tuple(outputs) if outputs is not None else tuple(f"y{j}" for j in range(m))
    S1, ST = sobol_from_coefficients(C, A)
    S2 = second_order_from_coefficients(C, A)
    B = pce.bootstrap_coef_
    a = 1.0 - confidence
    if B.shape[0] >= 2:
        boot = np.array([sobol_from_coefficients(B[b], A) for b in range(B.shape[0])])  # (B, 2, d, m)
        q = np.quantile(boot, [a / 2, 1 - a / 2], axis=0)
        S1c, STc = (q[1, 0] - q[0, 0]) / 2, (q[1, 1] - q[0, 1]) / 2
    else:
        S1c = STc = np.full((d, m), np.nan)
    gi = group_sobol_from_coefficients(C, A, _group_indices(groups, names)) if groups else {}
    return SobolResult(names, S1, ST, S1c, STc, outputs, "pce", S2=S2, groups=gi)


@functools.lru_cache(maxsize=SALIB_SAMPLES_KEPT)
def salib_inputs(marginals: tuple, groups: tuple, n_base: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """SALib's Saltelli sample ``U`` (shape (n_base (k + 2), d)) and its inputs ``X`` through the
    marginals' inverse CDFs, read-only, remembered for the last :data:`SALIB_SAMPLES_KEPT` settings:
    every family of a study asks for the same sample (one seed), and mapping it costs more than
    the surrogate's predictions on it.

    Parameters
    ----------
    marginals : tuple of marginals (hashable)
    groups : tuple of str
        SALib's group label per input (``()``: no groups).
    n_base, seed : int
    """
    U, X = _salib_sample(marginals, groups, n_base, seed)
    U.setflags(write=False)
    X.setflags(write=False)
    return U, X


def _salib_sample(marginals, groups, n_base: int, seed: int | None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`salib_inputs` without the memo (``seed=None``: a fresh sample each call)."""
    from SALib.sample import sobol as sobol_sample

    d = len(marginals)
    problem = {"num_vars": d, "names": [f"x{j}" for j in range(d)], "bounds": [[0.0, 1.0]] * d}
    if groups:
        problem["groups"] = list(groups)
    U = sobol_sample.sample(problem, int(n_base), calc_second_order=False, seed=None if seed is None else int(seed))
    X = np.column_stack([np.asarray(mg.ppf(U[:, j]), dtype=float) for j, mg in enumerate(marginals)])
    return U, X


def salib_sobol(predict, marginals: Sequence, *, n_base: int = 2**12, names=None, outputs=None,
                groups: Mapping[str, Sequence] | None = None, indicator_threshold: float | None = None,
                n_resamples: int = 200, confidence: float = 0.95, seed=None) -> SobolResult:
    """Sobol indices by SALib on a surrogate.

    Parameters
    ----------
    predict : callable
        ``predict(X)`` with X of shape (N, d), returning shape (N,) or (N, m).
    marginals : sequence of marginals with ``ppf`` (length d), or a :class:`surrogates.InputMap`
    n_base : int
        SALib's base sample size ``N`` (a power of 2); ``N (k + 2)`` model evaluations for ``k``
        factors.
    names, outputs : sequence of str, optional
    groups : mapping of name to member names or indices, optional
    indicator_threshold : float, optional
        Analyse :math:`1[\\hat y > \\text{threshold}]` instead of :math:`\\hat y`.
    n_resamples : int
        Bootstrap resamples of SALib's intervals.
    confidence : float
    seed : int or None
        Seeds SALib's scrambled Sobol sample and its bootstrap.
    """
    from SALib.analyze import sobol as sobol_analyze

    marginals = tuple(getattr(marginals, "marginals", marginals))  # an InputMap or a sequence
    d = len(marginals)
    names = _names(d, names)
    problem = {"num_vars": d, "names": list(names), "bounds": [[0.0, 1.0]] * d}
    factor_names = names
    if groups:
        gi = _group_indices(groups, names)
        label = list(names)
        for g, idx in gi.items():
            for i in idx:
                label[i] = g
        problem["groups"] = label
        factor_names = tuple(dict.fromkeys(label))
    seed_int = None if seed is None else int(np.random.default_rng(seed).integers(0, 2**31 - 1))
    sample = _salib_sample if seed_int is None else salib_inputs
    U, X = sample(marginals, tuple(problem.get("groups") or ()), int(n_base), seed_int)
    Y = np.asarray(predict(X), dtype=float).reshape(len(U), -1)
    if indicator_threshold is not None:
        Y = (Y > indicator_threshold).astype(float)
    m = Y.shape[1]
    outputs = tuple(outputs) if outputs is not None else tuple(f"y{j}" for j in range(m))
    k = len(factor_names)
    S1, ST, S1c, STc = (np.full((k, m), np.nan) for _ in range(4))
    for j in range(m):
        if np.var(Y[:, j]) == 0:
            continue  # constant output: indices undefined
        res = sobol_analyze.analyze(problem, Y[:, j], calc_second_order=False, num_resamples=int(n_resamples),
                                    conf_level=confidence, print_to_console=False, seed=seed_int)
        S1[:, j], ST[:, j] = res["S1"], res["ST"]
        S1c[:, j], STc[:, j] = res["S1_conf"], res["ST_conf"]
    return SobolResult(factor_names, S1, ST, S1c, STc, outputs, "salib")

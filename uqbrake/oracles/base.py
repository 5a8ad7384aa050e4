"""What the oracle kinds share: observation DOFs, the dense CEA, SI units, the parser's view of
the ``[oracle]`` table, the error of an unusable oracle and the bounded per-process cache.

An oracle is a picklable callable ``oracle(params, seed=None) -> CEAResult``: ``params`` maps
parameter names to floats (fixed and uncertain together); ``seed`` is the realisation's
:class:`numpy.random.SeedSequence` (from ``SeedSequence(study_seed).spawn(n)``), used by oracles
with randomness of their own (Arnoldi start vectors, stiffness scatter, i.i.d. roughness), so a
realisation gives the same bits on any worker. An oracle whose class sets ``takes_realisation =
True`` is also called with the keywords ``index`` (design row) and ``key`` (record key) by the
runner (the ``external`` oracle names its folders and fills its template with them). Oracles are
frozen dataclasses holding only plain data (paths, expressions, options), so they pickle cheaply
to process pools and Dask workers.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Hashable, Mapping

import numpy as np

from uqbrake.inputs.tables import TableReader

__all__ = ["OracleUnavailable", "OracleTable", "LRUCache", "resolve_observation_dofs", "dense_cea",
           "si_factor", "DIMENSIONLESS"]

#: Units that mean "dimensionless" (factor 1 to SI).
DIMENSIONLESS = ("", "-", "1")


class OracleUnavailable(RuntimeError):
    """The spec names an oracle whose implementation cannot be used here (not importable)."""


@dataclass(frozen=True)
class OracleTable:
    """The ``[oracle]`` table of a study spec as an oracle kind's parser sees it.

    Attributes
    ----------
    reader : TableReader
        Reads keys with messages naming the spec file.
    table : dict
        The ``[oracle]`` table as read from TOML (``name`` included).
    base_dir : Path
        Folder of the spec file: relative paths in the table refer to it.
    names : frozenset of str
        Declared parameter names, fixed and uncertain.
    fixed : frozenset of str
        The fixed ones among them.
    """

    reader: TableReader
    table: Mapping[str, Any]
    base_dir: Path
    names: frozenset = frozenset()
    fixed: frozenset = frozenset()


class LRUCache:
    """A bounded per-process cache: at most ``maxsize`` entries, the least recently used dropped first.

    What an oracle computes once per worker process (matrices read from files, KL bases, trained
    reduced bases) lives in one of these, so a long-lived process running many studies holds a
    bounded amount. Values are shared, not copied: callers must not modify them. Each operation
    holds a lock, so threads may share a cache.

    Parameters
    ----------
    maxsize : int
        Most entries kept, ``>= 1``.
    """

    def __init__(self, maxsize: int):
        if not isinstance(maxsize, int) or maxsize < 1:
            raise ValueError(f"maxsize must be an int >= 1, got {maxsize!r}")
        self.maxsize = maxsize
        self._data: OrderedDict = OrderedDict()
        self._lock = threading.Lock()

    def get(self, key: Hashable, default=None):
        """The value cached under ``key`` (now the most recently used), or ``default``."""
        with self._lock:
            if key not in self._data:
                return default
            self._data.move_to_end(key)
            return self._data[key]

    def __setitem__(self, key: Hashable, value) -> None:
        with self._lock:
            self._data[key] = value
            self._data.move_to_end(key)
            while len(self._data) > self.maxsize:
                self._data.popitem(last=False)

    def __contains__(self, key: Hashable) -> bool:
        with self._lock:
            return key in self._data

    def __len__(self) -> int:
        with self._lock:
            return len(self._data)

    def values(self) -> list:
        """The cached values, least recently used first."""
        with self._lock:
            return list(self._data.values())

    def clear(self) -> None:
        """Drop every entry."""
        with self._lock:
            self._data.clear()

    def __repr__(self) -> str:
        return f"LRUCache(maxsize={self.maxsize}, {len(self)} entries)"


def resolve_observation_dofs(spec_value, n_dof: int) -> np.ndarray | None:
    """Observation DOFs of an ``[output] observation_dofs`` value for a model with ``n_dof`` DOFs.

    Parameters
    ----------
    spec_value : "all", ("step", k) or sequence of int
        ``"all"`` gives ``None`` (all DOFs); ``("step", k)`` every k-th DOF from 0; indices are
        checked against ``n_dof``.
    n_dof : int

    Returns
    -------
    ndarray of int64, shape (n_obs,), or None
    """
    if spec_value == "all":
        return None
    if isinstance(spec_value, tuple) and len(spec_value) == 2 and spec_value[0] == "step":
        return np.arange(0, n_dof, int(spec_value[1]), dtype=np.int64)
    dofs = np.asarray(spec_value, dtype=np.int64)
    if dofs.size and (dofs.min() < 0 or dofs.max() >= n_dof):
        raise ValueError(f"observation_dofs must lie in [0, {n_dof}); got range [{dofs.min()}, {dofs.max()}]")
    return dofs


def dense_cea(M, C, K, band: tuple, observation):
    """Dense CEA (:func:`oracle.cea.solve_dense`) of ``(M, C, K)`` in ``band`` [Hz], mode shapes
    kept at the observation DOFs of ``observation`` (:func:`resolve_observation_dofs`)."""
    from oracle.cea import solve_dense

    M = np.asarray(M)
    obs = resolve_observation_dofs(observation, M.shape[0])
    return solve_dense(M, C, K, fmin=band[0], fmax=band[1], observation_dofs=obs)


def si_factor(unit: str) -> float:
    """Factor from ``unit`` to SI (``oracle.fe.units.UNITS``); 1 for :data:`DIMENSIONLESS` units.

    Raises
    ------
    ValueError
        An unknown unit (the message lists the known ones).
    """
    if unit in DIMENSIONLESS:
        return 1.0
    from oracle.fe.units import UNITS

    if unit not in UNITS:
        raise ValueError(f"unknown unit {unit!r}; expected one of {sorted(UNITS)} or '-' (dimensionless)")
    return float(UNITS[unit][0])

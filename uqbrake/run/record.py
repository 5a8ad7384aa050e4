"""One realisation of a study as the run store keeps it: :class:`RealisationRecord`, its content
key (:func:`record_key`) and its file format (an uncompressed ``.npz``: arrays plus one JSON
``meta`` entry; every array member carries a CRC-32).
"""

from __future__ import annotations

import hashlib
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

__all__ = ["RECORD_STATUSES", "RECORD_FORMAT", "RealisationRecord", "json_default", "jsonable", "record_key"]

#: Allowed values of :attr:`RealisationRecord.status`.
RECORD_STATUSES = ("done", "failed")

#: Version of the record file format.
RECORD_FORMAT = 1


def json_default(o):
    """The JSON form of NumPy scalars and arrays, sets, tuples and complex numbers (``json.dumps(default=...)``);
    ``str`` of anything else."""
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (set, frozenset, tuple)):
        return list(o)
    if isinstance(o, complex):
        return [o.real, o.imag]
    return str(o)


def jsonable(obj):
    """``obj`` with NumPy scalars and arrays, tuples, sets and complex numbers turned into JSON types,
    as the store writes them (anything else unknown becomes its ``str``).

    Parameters
    ----------
    obj : JSON-like
        E.g. an oracle's diagnostics dictionary.

    Returns
    -------
    dict, list, str, int, float, bool or None
        The value read back from its JSON text.
    """
    return json.loads(json.dumps(obj, default=json_default))


def _canon_json(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=json_default, allow_nan=True)


def record_key(oracle_dict: Mapping, params: Mapping[str, float], seed: tuple | None = None) -> str:
    """Content key of one realisation: SHA-256 (first 32 hex digits) of the oracle spec, the
    parameters (exact, as ``float.hex``) and, for oracles that draw random numbers, the seed
    ``(entropy, spawn_key)``."""
    payload = {
        "oracle": oracle_dict,
        "params": {k: float(v).hex() for k, v in sorted(params.items())},
        "seed": None if seed is None else [int(seed[0]), [int(s) for s in seed[1]]],
    }
    return hashlib.sha256(_canon_json(payload).encode()).hexdigest()[:32]


def _frozen(a, dtype) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class RealisationRecord:
    """One realisation of a study: its inputs, outcome and provenance.

    Parameters
    ----------
    key : str
        Content key (:func:`record_key`), also the file name.
    index : int
        Row of the design that asked for it.
    params : dict[str, float]
        All parameters passed to the oracle (fixed and uncertain).
    seed_entropy : int
    spawn_key : tuple of int
        ``numpy.random.SeedSequence(seed_entropy, spawn_key=spawn_key)`` is the realisation's seed.
    status : {"done", "failed"}
    error : str or None
        ``"ExceptionType: message"`` of the last attempt when failed.
    attempts : int
        Oracle calls made (1 + retries used).
    eigenvalues : ndarray of complex, shape (n_modes,) [1/s + i rad/s]
    residuals : ndarray of float, shape (n_modes,)
    mode_shapes : ndarray of complex, shape (n_obs, n_modes)
        ``n_obs = 0`` when the study keeps no mode shapes.
    observation_dofs : ndarray of int, shape (n_obs,), or None (all DOFs)
    method : str or None
        CEA method of the result.
    unstable_tol : float
        Instability tolerance of the result (``sigma > tol |lambda|``).
    diagnostics : dict
        Deterministic solver facts (JSON-able).
    timings : dict
        Wall-clock figures [s]; the only fields that differ between identical runs, so they are
        left out of :meth:`fingerprint`.
    oracle_version : str
    """

    key: str
    index: int
    params: dict
    seed_entropy: int
    spawn_key: tuple
    status: str
    error: str | None = None
    attempts: int = 1
    eigenvalues: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    residuals: np.ndarray = field(default_factory=lambda: np.zeros(0))
    mode_shapes: np.ndarray = field(default_factory=lambda: np.zeros((0, 0), complex))
    observation_dofs: np.ndarray | None = None
    method: str | None = None
    unstable_tol: float = 0.0
    diagnostics: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    oracle_version: str = ""

    def __post_init__(self):
        if not (isinstance(self.key, str) and len(self.key) == 32 and all(c in "0123456789abcdef" for c in self.key)):
            raise ValueError(f"key must be 32 lower-case hex digits, got {self.key!r}")
        if self.status not in RECORD_STATUSES:
            raise ValueError(f"status must be one of {RECORD_STATUSES}, got {self.status!r}")
        if self.status == "failed" and not self.error:
            raise ValueError("a failed record needs its error message")
        if self.attempts < 1:
            raise ValueError(f"attempts must be >= 1, got {self.attempts}")
        lam = _frozen(self.eigenvalues, complex).reshape(-1)
        res = _frozen(self.residuals, float).reshape(-1)
        shapes = _frozen(self.mode_shapes, complex)
        if shapes.ndim != 2 or shapes.shape[1] != lam.size:
            shapes = shapes.reshape(0, lam.size) if shapes.size == 0 else shapes
        if shapes.ndim != 2 or shapes.shape[1] != lam.size:
            raise ValueError(f"mode_shapes must have shape (n_obs, {lam.size}), got {shapes.shape}")
        if res.size != lam.size:
            raise ValueError(f"residuals has {res.size} entries for {lam.size} eigenvalues")
        obs = self.observation_dofs
        if obs is not None:
            obs = _frozen(obs, np.int64).reshape(-1)
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "seed_entropy", int(self.seed_entropy))
        object.__setattr__(self, "spawn_key", tuple(int(s) for s in self.spawn_key))
        object.__setattr__(self, "params", {k: float(v) for k, v in self.params.items()})
        object.__setattr__(self, "eigenvalues", lam)
        object.__setattr__(self, "residuals", res)
        object.__setattr__(self, "mode_shapes", shapes)
        object.__setattr__(self, "observation_dofs", obs)

    @property
    def n_modes(self) -> int:
        return int(self.eigenvalues.size)

    @property
    def unstable(self) -> np.ndarray:
        """Boolean mask :math:`\\sigma > \\tau|\\lambda|`, shape (n_modes,)."""
        return self.eigenvalues.real > self.unstable_tol * np.abs(self.eigenvalues)

    def _meta(self, with_timings: bool = True) -> dict:
        meta = {
            "format": RECORD_FORMAT, "key": self.key, "index": self.index, "params": self.params,
            "seed_entropy": self.seed_entropy, "spawn_key": list(self.spawn_key), "status": self.status,
            "error": self.error, "attempts": self.attempts, "method": self.method,
            "unstable_tol": self.unstable_tol, "diagnostics": self.diagnostics,
            "oracle_version": self.oracle_version,
        }
        if with_timings:
            meta["timings"] = self.timings
        return meta

    def fingerprint(self) -> str:
        """SHA-256 of everything but :attr:`timings` (bitwise for arrays): equal fingerprints
        mean bit-identical records."""
        h = hashlib.sha256(_canon_json(self._meta(with_timings=False)).encode())
        for a in (self.eigenvalues, self.residuals, self.mode_shapes):
            h.update(str(a.shape).encode())
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(b"none" if self.observation_dofs is None else self.observation_dofs.tobytes())
        return h.hexdigest()

    def to_bytes(self) -> bytes:
        """The record as an uncompressed ``.npz`` archive (arrays + one JSON ``meta`` entry)."""
        buf = io.BytesIO()
        arrays = {"eigenvalues": self.eigenvalues, "residuals": self.residuals, "mode_shapes": self.mode_shapes,
                  "meta": np.array(_canon_json(self._meta()))}
        if self.observation_dofs is not None:
            arrays["observation_dofs"] = self.observation_dofs
        np.savez(buf, **arrays)
        return buf.getvalue()

    @classmethod
    def from_file(cls, path) -> "RealisationRecord":
        """The record in the ``.npz`` file at ``path`` (any error of a damaged file propagates)."""
        return cls.from_bytes(Path(path).read_bytes())

    @classmethod
    def from_bytes(cls, data: bytes) -> "RealisationRecord":
        """The record from the bytes of its file (:meth:`to_bytes`); raises what :func:`numpy.load`
        or the validation raises for damaged bytes (``BadZipFile``, ``EOFError``, ``KeyError``,
        ``ValueError``, ...)."""
        with np.load(io.BytesIO(data), allow_pickle=False) as z:
            meta = json.loads(str(z["meta"][()]))
            obs = z["observation_dofs"] if "observation_dofs" in z.files else None
            return cls(
                key=meta["key"], index=meta["index"], params=meta["params"], seed_entropy=meta["seed_entropy"],
                spawn_key=tuple(meta["spawn_key"]), status=meta["status"], error=meta["error"],
                attempts=meta["attempts"], eigenvalues=z["eigenvalues"], residuals=z["residuals"],
                mode_shapes=z["mode_shapes"], observation_dofs=obs, method=meta["method"],
                unstable_tol=meta["unstable_tol"], diagnostics=meta["diagnostics"],
                timings=meta.get("timings", {}), oracle_version=meta["oracle_version"],
            )

"""The run store: one directory per study, append-only, resumable.

Layout::

    DIR/spec.toml            the spec as given (its text), for the record
    DIR/manifest.json        study name, spec hash, study hash (spec without n), n_design, times
    DIR/design.parquet       the inputs: index, key, seed spawn key, one column per parameter
    DIR/records/KEY.npz      one finished realisation (RealisationRecord), or
    DIR/records/KEY.failed.npz   one failed realisation, with its error message
    DIR/results.parquet      one row per finished realisation per mode, built from the records

``KEY`` is a hash of (oracle spec, parameters, and the realisation's seed when the oracle draws
random numbers), see :func:`record_key`. Every file is written to a temporary name in the same
folder and moved into place with :func:`os.replace`, which is atomic on POSIX file systems: a run
killed at any instant leaves each record either complete or absent (stray temporaries are removed
when the store is next opened). Files are not fsync'ed: a power cut, unlike a killed process, may
lose the last records written.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Mapping

import numpy as np

from uqbrake.errors import UqbrakeError

__all__ = [
    "RealisationRecord",
    "RunStore",
    "StoreError",
    "record_key",
    "jsonable",
    "RECORD_STATUSES",
]

#: Allowed values of :attr:`RealisationRecord.status`.
RECORD_STATUSES = ("done", "failed")

_FORMAT = 1


class StoreError(UqbrakeError):
    """A run store that does not belong to the given study, or is damaged."""


def _json_default(o):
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
    return json.loads(json.dumps(obj, default=_json_default))


def _canon_json(obj) -> str:
    return json.dumps(obj, sort_keys=True, default=_json_default, allow_nan=True)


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
            "format": _FORMAT, "key": self.key, "index": self.index, "params": self.params,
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
        with np.load(path, allow_pickle=False) as z:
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


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary in the same folder and :func:`os.replace`.
    (The temporary's name holds the process id: one writer per store is assumed.)"""
    tmp = path.parent / f".tmp-{os.getpid()}-{path.name}"
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _utc() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


class RunStore:
    """A study's run store at ``root`` (see the module docstring).

    Use :meth:`open` to create one for a spec or check an existing one belongs to it, and
    :meth:`read` to inspect a store without its spec.
    """

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        self.records_dir = self.root / "records"

    # --- opening ------------------------------------------------------------------------------
    @classmethod
    def open(cls, root, spec) -> "RunStore":
        """Create the store for ``spec`` or open the existing one.

        An existing store must hold the same study: the same spec apart from its sample size
        ``n`` (changing ``n`` extends or shrinks the design; records are kept by key).

        Raises
        ------
        StoreError
            The store holds another study.
        """
        store = cls(root)
        study_hash = _study_hash(spec)
        if (store.root / "manifest.json").exists():
            man = store.manifest()
            if man.get("study_hash") != study_hash:
                raise StoreError(
                    f"{store.root} holds study {man.get('study')!r} with study hash {man.get('study_hash')}; "
                    f"the spec {spec.source_path or spec.name!r} has study hash {study_hash}. "
                    f"Use another --out folder (or remove this one) for a different study."
                )
        store.records_dir.mkdir(parents=True, exist_ok=True)
        store.clean()
        _atomic_write(store.root / "spec.toml", spec.source_text.encode())
        man = store.manifest() if (store.root / "manifest.json").exists() else {"created_utc": _utc()}
        from uqbrake.version import __version__

        man.update({
            "format": _FORMAT, "study": spec.name, "spec_hash": spec.hash, "study_hash": study_hash,
            "n_design": spec.n, "seed": spec.seed, "oracle": spec.oracle.name,
            "design_method": spec.design.method, "parameters": list(spec.parameters),
            "spec_source": _absolute_if_file(spec.source_path), "uqbrake_version": __version__,
        })
        store.write_manifest(man)
        return store

    @classmethod
    def read(cls, root) -> "RunStore":
        """Open an existing store for reading; ``StoreError`` if ``root`` is not one."""
        store = cls(root)
        if not (store.root / "manifest.json").is_file():
            raise StoreError(f"{store.root} is not a run store (no manifest.json)")
        return store

    def clean(self) -> int:
        """Remove temporaries of interrupted writes and failed records superseded by finished
        ones; returns how many files were removed."""
        removed = 0
        for folder in (self.root, self.records_dir):
            if folder.is_dir():
                for p in folder.glob(".tmp-*"):
                    p.unlink(missing_ok=True)
                    removed += 1
        done, failed = self.record_keys()
        for k in done & failed:
            (self.records_dir / f"{k}.failed.npz").unlink(missing_ok=True)
            removed += 1
        return removed

    # --- manifest and design ------------------------------------------------------------------
    def manifest(self) -> dict:
        return json.loads((self.root / "manifest.json").read_text())

    def write_manifest(self, man: Mapping) -> None:
        man = dict(man, updated_utc=_utc())
        _atomic_write(self.root / "manifest.json", (json.dumps(man, indent=2, default=_json_default) + "\n").encode())

    def write_design(self, design) -> None:
        """Write the design table (a pandas DataFrame) atomically as ``design.parquet``."""
        buf = io.BytesIO()
        design.to_parquet(buf, index=False)
        _atomic_write(self.root / "design.parquet", buf.getvalue())

    def read_design(self):
        """The design table (pandas DataFrame) or ``StoreError`` if none was written."""
        import pandas as pd

        path = self.root / "design.parquet"
        if not path.is_file():
            raise StoreError(f"{self.root} has no design.parquet yet")
        return pd.read_parquet(path)

    # --- records ------------------------------------------------------------------------------
    def record_path(self, key: str, status: str = "done") -> Path:
        return self.records_dir / (f"{key}.npz" if status == "done" else f"{key}.failed.npz")

    def record_keys(self) -> tuple[set, set]:
        """Keys of finished and of failed records, from the file names alone."""
        done, failed = set(), set()
        if not self.records_dir.is_dir():
            return done, failed
        for name in os.listdir(self.records_dir):
            if name.startswith(".") or not name.endswith(".npz"):
                continue
            if name.endswith(".failed.npz"):
                failed.add(name[: -len(".failed.npz")])
            else:
                done.add(name[: -len(".npz")])
        return done, failed

    def write_record(self, rec: RealisationRecord, *, had_failed: bool = True) -> Path:
        """Write ``rec`` atomically; a finished record replaces an earlier failure of the same key
        (pass ``had_failed=False`` when the caller knows there is none, to save a system call)."""
        path = self.record_path(rec.key, rec.status)
        _atomic_write(path, rec.to_bytes())
        if rec.status == "done" and had_failed:
            self.record_path(rec.key, "failed").unlink(missing_ok=True)
        return path

    def read_record(self, key: str) -> RealisationRecord:
        """The record of ``key`` (finished if there is one, else failed); ``KeyError`` if none."""
        for status in ("done", "failed"):
            p = self.record_path(key, status)
            if p.is_file():
                return RealisationRecord.from_file(p)
        raise KeyError(f"no record {key} in {self.records_dir}")

    def iter_records(self, keys: Iterable[str] | None = None):
        """Records of ``keys`` (default: all finished and failed), in sorted key order."""
        if keys is None:
            done, failed = self.record_keys()
            keys = done | failed
        for k in sorted(keys):
            yield self.read_record(k)

    def design_records(self):
        """``(index, record or None)`` for every design row, in design order (``None``: not run)."""
        done, failed = self.record_keys()
        design = self.read_design()
        for index, key in zip(design["index"], design["key"], strict=True):
            yield int(index), (self.read_record(key) if key in done or key in failed else None)

    # --- tables -------------------------------------------------------------------------------
    def build_results(self, cache: Mapping[str, RealisationRecord] | None = None):
        """Write ``results.parquet``: one row per finished realisation (design row) per mode.

        Columns: ``index, key, mode`` (0-based, by frequency), the parameters, ``eig_real`` [1/s],
        ``eig_imag`` [rad/s], ``freq_hz``, ``damping_ratio``, ``unstable``, ``residual``.
        ``cache`` holds records already in memory (so a run does not re-read what it wrote).
        Returns the DataFrame.
        """
        import pandas as pd

        design = self.read_design()
        done, _ = self.record_keys()
        pnames = [c for c in design.columns if c not in ("index", "key", "seed_entropy", "spawn_key")]
        cols: dict[str, list] = {k: [] for k in ("index", "key", "mode", "eig_real", "eig_imag", "freq_hz",
                                                  "damping_ratio", "unstable", "residual")}
        pcols: dict[str, list] = {p: [] for p in pnames}
        cache = cache or {}
        for idx, key, *pvals in design[["index", "key", *pnames]].itertuples(index=False):
            if key not in done:
                continue
            rec = cache.get(key)
            if rec is None or rec.status != "done":
                rec = RealisationRecord.from_file(self.record_path(key))
            lam = rec.eigenvalues
            m = lam.size
            cols["index"].extend([idx] * m)
            cols["key"].extend([key] * m)
            cols["mode"].extend(range(m))
            cols["eig_real"].extend(lam.real)
            cols["eig_imag"].extend(lam.imag)
            cols["freq_hz"].extend(lam.imag / (2 * np.pi))
            with np.errstate(invalid="ignore", divide="ignore"):
                cols["damping_ratio"].extend(-lam.real / np.abs(lam))
            cols["unstable"].extend(rec.unstable)
            cols["residual"].extend(rec.residuals)
            for p, v in zip(pnames, pvals, strict=True):
                pcols[p].extend([v] * m)
        df = pd.DataFrame({**{k: cols[k] for k in ("index", "key", "mode")}, **pcols,
                           **{k: cols[k] for k in list(cols)[3:]}})
        df = df.astype({"index": "int64", "mode": "int64", "unstable": "bool"})
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        _atomic_write(self.root / "results.parquet", buf.getvalue())
        return df

    def status(self, *, max_failures: int | None = None) -> dict:
        """Progress of the study: ``n_design``, ``n_done``, ``n_failed``, ``n_pending`` (design rows),
        ``n_records`` (record files, including ones no longer in the design), and ``failures``:
        ``[{index, key, error, attempts, params}]`` sorted by index."""
        man = self.manifest()
        done, failed = self.record_keys()
        try:
            design = self.read_design()
            keys = list(design["key"])
            index = list(design["index"])
        except StoreError:
            keys, index = [], []
        n_done = sum(k in done for k in keys)
        failed_rows = [(i, k) for i, k in zip(index, keys, strict=True) if k in failed and k not in done]
        failures = []
        for i, k in failed_rows[: max_failures if max_failures is not None else len(failed_rows)]:
            rec = RealisationRecord.from_file(self.record_path(k, "failed"))
            failures.append({"index": int(i), "key": k, "error": rec.error, "attempts": rec.attempts,
                             "params": rec.params})
        return {
            "store": str(self.root),
            "study": man.get("study"),
            "spec_hash": man.get("spec_hash"),
            "n_design": len(keys) if keys else int(man.get("n_design", 0)),
            "n_done": int(n_done),
            "n_failed": len(failed_rows),
            "n_pending": len(keys) - int(n_done) - len(failed_rows),
            "n_records": len(done | failed),
            "failures": failures,
            "last_run": man.get("last_run"),
        }


def _absolute_if_file(path: str | None) -> str | None:
    """``path`` made absolute when it names an existing file (so the manifest works from any folder)."""
    if path and Path(path).is_file():
        return str(Path(path).resolve())
    return path


def _study_hash(spec) -> str:
    d = spec.to_dict()
    d.pop("n", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()

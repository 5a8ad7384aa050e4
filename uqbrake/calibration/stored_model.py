"""A calibration model whose evaluations are kept on disk, so an interrupted calibration resumes.

A calibration of the FE brake makes a few hundred eigensolves (hours on the coarse mesh with one
thread) and writes its report only at the end. :class:`StoredModel` wraps any
:class:`~uqbrake.calibration.model.CalibrationModel` and writes every prediction (frequencies,
labels, shapes at the observation points, components) and every sensitivity matrix to a folder as
it is computed, one ``.npz`` file each, written to a temporary name and renamed (a run killed
mid-write leaves no half file). The calibration is deterministic, so a rerun into the same folder
asks for the same parameter vectors in the same order and takes them from disk until it reaches
the point where the first run stopped.

Keys are the exact bits of the completed parameter vector (``float.hex`` of every value, names
sorted), never a rounded value. The folder's ``fingerprint.json`` names the model (kind, options,
parameters, candidates, free DOFs where the model has them); a rerun with another model raises
``ValueError`` instead of mixing evaluations. Code changes inside the model are not in the
fingerprint: after changing the oracle, use a fresh folder.
"""

from __future__ import annotations

import hashlib
import io
import json
import sys
import time
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from uqbrake.calibration.model import ModalPrediction, full_theta
from uqbrake.files import atomic_write

__all__ = ["StoredModel", "model_fingerprint"]


def model_fingerprint(model, *, kind: str = "", options: Mapping | None = None) -> dict:
    """What identifies ``model`` for its stored evaluations (JSON-serialisable).

    Parameters
    ----------
    model : CalibrationModel
    kind : str
        The spec's model kind (``"fe_brake"``...).
    options : mapping, optional
        The spec's ``[model.options]``.
    """
    def spec_row(p):
        return [p.name, repr(float(getattr(p, "nominal", getattr(p, "off", 0.0)))), repr(float(p.lower)),
                repr(float(p.upper))]

    fp = {
        "kind": str(kind),
        "options": json.loads(json.dumps(dict(options or {}), sort_keys=True, default=str)),
        "parameters": [spec_row(p) for p in model.parameters],
        "candidates": [spec_row(c) for c in model.candidates],
        "class": f"{type(model).__module__}.{type(model).__qualname__}",
    }
    inner = getattr(model, "model", None)
    if inner is not None and hasattr(inner, "n_dof"):
        fp["n_dof"] = int(inner.n_dof)
    return fp


def _key(theta: Mapping[str, float], names: Sequence[str] = ()) -> str:
    text = ";".join(f"{k}={float(v).hex()}" for k, v in sorted(theta.items()))
    if names:
        text += "|" + ",".join(names)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _save_npz(path: Path, **arrays) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    atomic_write(path, buf.getvalue())


class StoredModel:
    """``model`` with its predictions and sensitivities stored in ``directory`` (module docstring).

    Parameters
    ----------
    model : CalibrationModel
        The wrapped model; attributes other than those below are passed through
        (``observation_points``...).
    directory : path
        Folder of the stored evaluations (created if missing; it gets a ``.gitignore`` of ``*``).
    fingerprint : dict, optional
        What identifies the model (default :func:`model_fingerprint` of ``model``); a folder that
        holds another fingerprint raises ``ValueError``.
    progress : bool, optional
        Count evaluations on stderr (tqdm); default: when stderr is a terminal. A line per
        ``log_every`` evaluations is written instead when stderr is not a terminal and
        ``progress`` is ``None``.
    log_every : int
        See ``progress``; 0 turns those lines off.

    Attributes
    ----------
    n_computed, n_loaded : int
        Evaluations (predictions and sensitivity matrices) computed by the model, and read from disk.
    seconds_computing : float [s]
        Wall time spent in the wrapped model.
    """

    def __init__(self, model, directory, *, fingerprint: dict | None = None, progress: bool | None = None,
                 log_every: int = 10):
        self.inner = model
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        (self.directory / ".gitignore").write_text(
            "# model evaluations of uqbrake calibrate (resume data, not results)\n*\n")
        fp = fingerprint if fingerprint is not None else model_fingerprint(model)
        fp = json.loads(json.dumps(fp, sort_keys=True))
        path = self.directory / "fingerprint.json"
        if path.exists():
            stored = json.loads(path.read_text())
            if stored != fp:
                diff = sorted(k for k in set(stored) | set(fp) if stored.get(k) != fp.get(k))
                raise ValueError(
                    f"{self.directory} holds evaluations of another model (differs in {diff}: stored "
                    f"{ {k: stored.get(k) for k in diff} }, now { {k: fp.get(k) for k in diff} }); "
                    "give another folder or delete this one")
        else:
            path.write_text(json.dumps(fp, indent=2, sort_keys=True) + "\n")
        self.n_computed = 0
        self.n_loaded = 0
        self.seconds_computing = 0.0
        self._log_every = int(log_every)
        self._bar = None
        if progress is None:
            progress = sys.stderr.isatty()
            self._lines = not progress and self._log_every > 0
        else:
            self._lines = False
        if progress:
            from tqdm import tqdm

            self._bar = tqdm(desc="model evaluations", unit="eval", file=sys.stderr, dynamic_ncols=True)
        if hasattr(model, "frequency_sensitivities"):
            self.frequency_sensitivities = self._frequency_sensitivities

    @property
    def parameters(self) -> tuple:
        return self.inner.parameters

    @property
    def candidates(self) -> tuple:
        return self.inner.candidates

    def __getattr__(self, name):
        if name == "inner":  # not set yet (unpickling): avoid recursion
            raise AttributeError(name)
        return getattr(self.inner, name)

    def _tick(self, computed: bool, seconds: float = 0.0) -> None:
        if computed:
            self.n_computed += 1
            self.seconds_computing += seconds
        else:
            self.n_loaded += 1
        if self._bar is not None:
            self._bar.update(1)
            self._bar.set_postfix(computed=self.n_computed, stored=self.n_loaded, refresh=False)
        elif self._lines and computed and self.n_computed % self._log_every == 0:
            print(f"calibrate: {self.n_computed} model evaluations computed ({self.n_loaded} read from "
                  f"{self.directory}), {self.seconds_computing / self.n_computed:.1f} s each",
                  file=sys.stderr, flush=True)

    def close(self) -> None:
        """Close the progress bar."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def _stored(self, path: Path, compute, to_arrays, from_arrays):
        """``from_arrays(npz)`` of ``path`` if it exists, else ``compute()`` stored by ``to_arrays``."""
        if path.exists():
            with np.load(path, allow_pickle=False) as z:
                out = from_arrays(z)
            self._tick(False)
            return out
        t0 = time.perf_counter()
        out = compute()
        _save_npz(path, **to_arrays(out))
        self._tick(True, time.perf_counter() - t0)
        return out

    def __call__(self, theta: Mapping[str, float] | None = None) -> ModalPrediction:
        t = full_theta(self.inner, theta)

        def to_arrays(pred):
            arrays = {"freq_hz": pred.freq_hz, "labels": np.array(pred.labels, dtype=str)}
            if pred.shapes is not None:
                arrays["shapes"] = pred.shapes
            if pred.components is not None:
                arrays["components"] = np.array(pred.components, dtype=str)
            return arrays

        def from_arrays(z):
            return ModalPrediction(
                z["freq_hz"], tuple(z["labels"].tolist()), z["shapes"] if "shapes" in z.files else None,
                tuple(z["components"].tolist()) if "components" in z.files else None)

        return self._stored(self.directory / f"pred-{_key(t)}.npz", lambda: self.inner(t), to_arrays, from_arrays)

    def _frequency_sensitivities(self, theta: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
        """The wrapped model's ``frequency_sensitivities``, stored."""
        t = full_theta(self.inner, theta)
        names = tuple(names)
        return self._stored(
            self.directory / f"sens-{_key(t, names)}.npz",
            lambda: np.asarray(self.inner.frequency_sensitivities(t, names), dtype=float),
            lambda S: {"S": S}, lambda z: z["S"])

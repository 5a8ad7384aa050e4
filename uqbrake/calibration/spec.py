"""Calibration specs (TOML) and the end-to-end run behind ``uqbrake calibrate``.

A spec names a model and the calibration settings::

    [model]
    kind = "annular_rotor"        # a key of MODEL_KINDS
    [model.options]               # keyword arguments of that model
    thickness = 0.013

    [calibration]
    declared = ["E", "rho"]       # default: all declared parameters of the model
    noise_rel = 0.005             # stated noise where the measured file gives no sigma_hz [-]
    noise_abs_hz = 0.0            # [Hz]
    pairing = "auto"              # "auto" (MAC when both sides have shapes), "mac", "label"
    point_tol = 1e-3              # [m] measured point -> model observation point
    min_mac = 0.5
    max_rel_gap = 0.3             # optional: pairs further apart (relative) at nominal stay unpaired
    mac_weight = 0.0              # weight w of the w * sum(1 - MAC) terms (needs measured shapes; 0: off)
    shape_noise = 0.05            # or: the shapes' stated noise eps per point [-], giving w = 1 / eps^2
    method = "trf"                # or "gauss-newton"
    alpha = 0.01
    top_k = 3
    max_effects = 2               # largest set of effects searched (smallest sets first)
    min_probability = 0.9         # a set is named only with this posterior probability among its peers
    level = 0.95
    seed = 0
"""

from __future__ import annotations

import json
import os
import sys
import tomllib
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Callable, Sequence

from uqbrake.calibration.annular_rotor import AnnularRotorModel
from uqbrake.calibration.diagnosis import diagnose
from uqbrake.calibration.fit import CalibrationProblem
from uqbrake.calibration.measured import read_measured
from uqbrake.calibration.pairing import shape_map
from uqbrake.calibration.report import write_report

__all__ = ["CalibrationSpec", "MODEL_KINDS", "load_calibration_spec", "build_model", "run_calibration"]

def _fe_brake(base_dir: str = ".", **options):
    """The FE brake's calibration model; a relative ``spec`` (brake spec TOML) is read from the
    calibration spec's folder."""
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    if isinstance(options.get("spec"), str) and not Path(options["spec"]).is_absolute():
        options["spec"] = str(Path(base_dir) / options["spec"])
    return FEBrakeCalibrationModel(**options)


def _matrices(**options):
    from uqbrake.calibration.matrix_spec import matrix_calibration_model

    return matrix_calibration_model(**options)


#: Model factories by spec ``kind``; each takes the ``[model.options]`` table as keyword arguments:
#: ``annular_rotor`` (:class:`AnnularRotorModel`, the cheap test model), ``fe_brake``
#: (:class:`~uqbrake.calibration.fe_adapter.FEBrakeCalibrationModel`: ``spec``, ``level``, ``n_modes``...)
#: and ``matrices`` (a user's assembled model: :mod:`uqbrake.calibration.matrix_spec`; it also gets
#: ``base_dir``, the spec's folder).
MODEL_KINDS: dict[str, Callable] = {"annular_rotor": AnnularRotorModel, "fe_brake": _fe_brake, "matrices": _matrices}

#: Kinds whose factory takes ``base_dir`` (the calibration spec's folder) for relative file paths.
_KINDS_WITH_FILES = ("matrices", "fe_brake")


@dataclass(frozen=True)
class CalibrationSpec:
    """A parsed calibration spec (see the module docstring for the keys and units)."""

    kind: str
    options: dict = field(default_factory=dict)
    declared: tuple | None = None
    noise_rel: float | None = None
    noise_abs_hz: float = 0.0
    pairing: str = "auto"
    point_tol: float = 1e-3
    min_mac: float = 0.5
    max_rel_gap: float | None = None
    mac_weight: float = 0.0
    shape_noise: float | None = None
    method: str = "trf"
    alpha: float = 0.01
    top_k: int = 3
    max_effects: int = 2
    min_probability: float = 0.9
    level: float = 0.95
    seed: int = 0
    source: str = ""

    def __post_init__(self):
        if self.kind not in MODEL_KINDS:
            raise ValueError(f"model kind {self.kind!r} unknown; known: {sorted(MODEL_KINDS)}")
        if self.pairing not in ("auto", "mac", "label"):
            raise ValueError(f"pairing must be 'auto', 'mac' or 'label', got {self.pairing!r}")
        if self.method not in ("trf", "gauss-newton"):
            raise ValueError(f"method must be 'trf' or 'gauss-newton', got {self.method!r}")
        if self.noise_rel is not None and self.noise_rel <= 0:
            raise ValueError(f"noise_rel must be > 0, got {self.noise_rel}")
        if self.declared is not None:
            object.__setattr__(self, "declared", tuple(self.declared))
        if self.shape_noise is not None:
            if self.mac_weight:
                raise ValueError(f"give mac_weight ({self.mac_weight}) or shape_noise ({self.shape_noise}), not both")
            if not 0.0 < self.shape_noise < 1.0:
                raise ValueError(f"shape_noise must be in (0, 1), got {self.shape_noise}")
            object.__setattr__(self, "mac_weight", 1.0 / self.shape_noise**2)
        if not 0.0 < self.min_probability <= 1.0:
            raise ValueError(f"min_probability must be in (0, 1], got {self.min_probability}")


def load_calibration_spec(path: str | os.PathLike) -> CalibrationSpec:
    """Read a TOML calibration spec; unknown keys raise ``ValueError`` naming them."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ValueError(f"{path}: {exc}") from None
    model = data.get("model")
    if not isinstance(model, dict) or "kind" not in model:
        raise ValueError(f"{path}: needs a [model] table with a 'kind' (one of {sorted(MODEL_KINDS)})")
    extra = set(model) - {"kind", "options"}
    cal = dict(data.get("calibration", {}))
    allowed = {f.name for f in fields(CalibrationSpec)} - {"kind", "options", "source"}
    bad = sorted(extra | {f"calibration.{k}" for k in set(cal) - allowed} | (set(data) - {"model", "calibration"}))
    if bad:
        raise ValueError(f"{path}: unknown keys {bad}; [calibration] takes {sorted(allowed)}")
    return CalibrationSpec(kind=model["kind"], options=dict(model.get("options", {})), source=str(path), **cal)


def build_model(spec: CalibrationSpec):
    """The model the spec names."""
    options = dict(spec.options)
    if spec.kind in _KINDS_WITH_FILES:
        options["base_dir"] = str(Path(spec.source).parent) if spec.source else "."
    try:
        return MODEL_KINDS[spec.kind](**options)
    except TypeError as exc:
        raise ValueError(f"[model.options] of kind {spec.kind!r}: {exc}") from None


def run_calibration(spec: CalibrationSpec, measured_path: str | os.PathLike, *,
                    candidates: Sequence[str] | None = None, holdout: int = 3,
                    noise_rel: float | None = None, json_out: str | os.PathLike | None = None,
                    report_dir: str | os.PathLike | None = None, store: str | os.PathLike | None | bool = None,
                    progress: bool | None = None) -> dict:
    """Read measured modes, calibrate, diagnose, and write the report; returns the report dict.

    ``noise_rel`` (if given) overrides the spec's; either one is required when the measured file
    states no ``sigma_hz``.

    ``store`` is the folder where every model evaluation is kept as it is computed
    (:class:`~uqbrake.calibration.stored_model.StoredModel`): rerunning the same calibration into
    it resumes where an interrupted run stopped. Default (``None``): ``report_dir/evaluations``
    when ``report_dir`` is given (that folder ignores itself for git), else none; ``False``: none.
    ``progress`` counts the evaluations on stderr (default: when stderr is a terminal; lines every
    ten computed evaluations otherwise, and only when there is a store).
    """
    measured = read_measured(measured_path)  # before the model is built or any folder is made
    if measured.sigma_hz is None and noise_rel is None and spec.noise_rel is None and spec.noise_abs_hz <= 0:
        raise ValueError(f"{measured_path} states no sigma_hz: give noise_rel in the spec or --noise-rel")
    model = build_model(spec)
    if store is None and report_dir is not None:
        store = Path(report_dir) / "evaluations"
    stored = None
    if store:
        from uqbrake.calibration.stored_model import StoredModel, model_fingerprint

        fp = model_fingerprint(model, kind=spec.kind, options=spec.options)
        model = stored = StoredModel(model, store, fingerprint=fp, progress=progress)
    try:
        rep, noise_source = _calibrate(spec, model, measured, measured_path, candidates, holdout, noise_rel,
                                       report_dir)
    finally:
        if stored is not None:
            stored.close()
    if stored is not None:
        print(f"calibrate: {stored.n_computed} model evaluations computed "
              f"({stored.seconds_computing:.0f} s), {stored.n_loaded} read from {stored.directory}",
              file=sys.stderr, flush=True)
    rep = {"spec": spec.source, "model": spec.kind, "measured": str(measured_path), "noise": noise_source,
           "holdout": holdout, **rep}
    if json_out is not None:
        Path(json_out).write_text(json.dumps(rep, indent=2) + "\n")
    if report_dir is not None:
        (Path(report_dir) / "report.json").write_text(json.dumps(rep, indent=2) + "\n")
    return rep


def _calibrate(spec, model, measured, measured_path, candidates, holdout, noise_rel,
               report_dir) -> tuple[dict, str]:
    """Pair, calibrate, diagnose and report (the body of :func:`run_calibration`) of the modes
    ``measured`` read from ``measured_path``: the report dict and where the noise came from."""
    rel = noise_rel if noise_rel is not None else spec.noise_rel
    noise_source = "measured file"
    if measured.sigma_hz is None or noise_rel is not None:
        if rel is None and spec.noise_abs_hz <= 0:
            raise ValueError(f"{measured_path} states no sigma_hz: give noise_rel in the spec or --noise-rel")
        measured = measured.with_sigma(rel=rel, abs_hz=spec.noise_abs_hz)
        noise_source = f"stated: noise_rel={rel}, noise_abs_hz={spec.noise_abs_hz}"
    smap = None
    if spec.pairing in ("auto", "mac") and measured.shapes is not None and hasattr(model, "observation_points"):
        smap = shape_map(measured, model.observation_points, getattr(model, "observation_directions", None),
                         tol=spec.point_tol)
    elif spec.pairing == "mac":
        raise ValueError("pairing = 'mac' needs measured shapes and a model with observation_points")
    problem = CalibrationProblem(model, measured, smap=smap, min_mac=spec.min_mac, max_rel_gap=spec.max_rel_gap,
                                 mac_weight=spec.mac_weight)
    d = diagnose(problem, declared=spec.declared, candidates=candidates, alpha=spec.alpha, holdout=holdout,
                 top_k=spec.top_k, method=spec.method, seed=spec.seed, level=spec.level,
                 max_effects=spec.max_effects, min_probability=spec.min_probability)
    if report_dir is not None:
        rep = write_report(d, problem, report_dir,
                           title=f"Calibration of {spec.kind} against {Path(measured_path).name}")
    else:
        from uqbrake.calibration.report import report_dict
        rep = report_dict(d, problem)
    return rep, noise_source

"""The seam between calibration and a model: declared parameters, candidate effects, predictions.

The calibration machinery never owns the model. A *model* is any object with

- ``parameters`` : tuple of :class:`Parameter` -- what calibration may adjust (declared);
- ``candidates`` : tuple of :class:`CandidateEffect` -- enrichments the model can switch on,
  each off by default, each with its own magnitude parameter;
- ``__call__(theta) -> ModalPrediction`` with ``theta`` a ``dict[str, float]`` holding any subset of
  the parameter and candidate names (missing names take their nominal / off values);
- optionally ``frequency_sensitivities(theta, names) -> ndarray (n_modes, len(names))`` [Hz per
  unit of each parameter]; without it the fit uses finite differences
  (:func:`finite_difference_sensitivities`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Protocol, Sequence, runtime_checkable

import numpy as np

__all__ = [
    "Parameter",
    "CandidateEffect",
    "ModalPrediction",
    "CalibrationModel",
    "full_theta",
    "parameter_specs",
    "finite_difference_sensitivities",
    "to_unit",
    "from_unit",
    "dtheta_du",
]


@dataclass(frozen=True)
class Parameter:
    """A declared calibration parameter.

    Parameters
    ----------
    name : str
    nominal : float
        Starting (and, for regularised Gauss-Newton, prior) value, in ``unit``.
    lower, upper : float
        Bounds, ``lower < nominal < upper`` (``lower > 0`` when ``scale == "log"``).
    scale : {"log", "linear"}
        Coordinates the optimiser works in: ``log(theta / nominal)`` or
        ``(theta - nominal) / (upper - lower)``.
    unit : str
    description : str
    """

    name: str
    nominal: float
    lower: float
    upper: float
    scale: str = "log"
    unit: str = ""
    description: str = ""

    def __post_init__(self):
        if not self.name:
            raise ValueError("Parameter needs a non-empty name")
        if self.scale not in ("log", "linear"):
            raise ValueError(f"Parameter {self.name!r}: scale must be 'log' or 'linear', got {self.scale!r}")
        if not (self.lower <= self.nominal <= self.upper) or not self.lower < self.upper:
            raise ValueError(
                f"Parameter {self.name!r}: need lower <= nominal <= upper and lower < upper, got "
                f"{self.lower} <= {self.nominal} <= {self.upper}"
            )
        if self.scale == "log" and self.lower <= 0.0:
            raise ValueError(f"Parameter {self.name!r}: log scale needs lower > 0, got {self.lower}")


@dataclass(frozen=True)
class CandidateEffect:
    """An enrichment the model lacks by default, with its own magnitude parameter.

    Parameters
    ----------
    name : str
        Also the key of its magnitude in ``theta``.
    off : float
        Magnitude at which the effect is absent (the model's default).
    lower, upper : float
        Bounds of the magnitude, ``lower <= off <= upper``.
    probe : float
        A representative magnitude (``!= off``) at which the effect's signature is linearised by a
        secant for ranking; effects whose derivative vanishes at ``off`` (centrifugal stiffening
        ``∝ Ω²``) need it.
    unit, description : str
    """

    name: str
    off: float
    lower: float
    upper: float
    probe: float
    unit: str = ""
    description: str = ""

    def __post_init__(self):
        if not self.name:
            raise ValueError("CandidateEffect needs a non-empty name")
        if not (self.lower <= self.off <= self.upper) or not self.lower < self.upper:
            raise ValueError(
                f"CandidateEffect {self.name!r}: need lower <= off <= upper, lower < upper, got "
                f"{self.lower} <= {self.off} <= {self.upper}"
            )
        if not (self.lower <= self.probe <= self.upper) or self.probe == self.off:
            raise ValueError(
                f"CandidateEffect {self.name!r}: probe must lie in [{self.lower}, {self.upper}] and "
                f"differ from off={self.off}, got {self.probe}"
            )

    def as_parameter(self) -> Parameter:
        """The magnitude as a linear-scale :class:`Parameter` starting at ``off``."""
        return Parameter(self.name, self.off, self.lower, self.upper, "linear", self.unit, self.description)


@dataclass(frozen=True)
class ModalPrediction:
    """Modal frequencies (and shapes at observation points) predicted by a model.

    Parameters
    ----------
    freq_hz : ndarray of float, shape (n,) [Hz]
        Ascending.
    labels : tuple of str, length n
        Mode labels such as ``"(2,0)"`` (m nodal diameters, n nodal circles).
    shapes : ndarray, shape (n_obs, n), optional
        Mode shapes at the model's observation points (any scale).
    components : tuple of str, length n, optional
        Dominant component or family of each mode (``"rotor"``, ``"cos"``...).
    """

    freq_hz: np.ndarray
    labels: tuple
    shapes: np.ndarray | None = None
    components: tuple | None = None

    def __post_init__(self):
        f = np.asarray(self.freq_hz, dtype=float)
        if f.ndim != 1 or not np.all(np.isfinite(f)):
            raise ValueError(f"freq_hz must be a finite 1-d array, got shape {f.shape}")
        object.__setattr__(self, "freq_hz", f)
        object.__setattr__(self, "labels", tuple(str(s) for s in self.labels))
        if len(self.labels) != f.size:
            raise ValueError(f"{len(self.labels)} labels for {f.size} frequencies")
        if self.shapes is not None:
            s = np.asarray(self.shapes)
            if s.ndim != 2 or s.shape[1] != f.size:
                raise ValueError(f"shapes must be (n_obs, {f.size}), got {s.shape}")
            object.__setattr__(self, "shapes", s)
        if self.components is not None:
            object.__setattr__(self, "components", tuple(str(c) for c in self.components))
            if len(self.components) != f.size:
                raise ValueError(f"{len(self.components)} components for {f.size} frequencies")


@runtime_checkable
class CalibrationModel(Protocol):
    """What :mod:`uqbrake.calibration` needs from a model (see the module docstring)."""

    parameters: tuple
    candidates: tuple

    def __call__(self, theta: Mapping[str, float]) -> ModalPrediction: ...


def parameter_specs(model) -> dict:
    """Every parameter of ``model`` (declared, then candidates as linear parameters) by name."""
    specs = {p.name: p for p in model.parameters}
    for c in model.candidates:
        specs[c.name] = c.as_parameter()
    return specs


def full_theta(model, theta: Mapping[str, float] | None = None) -> dict:
    """``theta`` completed with nominal / off values; unknown names raise ``KeyError``."""
    specs = parameter_specs(model)
    out = {name: float(spec.nominal) for name, spec in specs.items()}
    for name, value in (theta or {}).items():
        if name not in specs:
            raise KeyError(f"unknown parameter {name!r}; known: {sorted(specs)}")
        out[name] = float(value)
    return out


def to_unit(spec: Parameter, value: float) -> float:
    """Optimiser coordinate of ``value`` (see :class:`Parameter`)."""
    if spec.scale == "log":
        return math.log(value / spec.nominal)
    return (value - spec.nominal) / (spec.upper - spec.lower)


def from_unit(spec: Parameter, u: float) -> float:
    """Inverse of :func:`to_unit`."""
    if spec.scale == "log":
        return spec.nominal * math.exp(u)
    return spec.nominal + u * (spec.upper - spec.lower)


def dtheta_du(spec: Parameter, value: float) -> float:
    """``d theta / d u`` at ``value``."""
    return value if spec.scale == "log" else spec.upper - spec.lower


def finite_difference_sensitivities(
    model: Callable, theta: Mapping[str, float], names: Sequence[str], *, rel_step: float = 1e-6
) -> np.ndarray:
    """Central-difference ``d f / d theta`` [Hz per unit of each parameter], shape (n_modes, len(names)).

    Rows are in the frequency order of each evaluation, so the step must be small enough that no
    two modes cross within it. ``theta`` must be complete (see :func:`full_theta`).
    """
    base = {k: float(v) for k, v in theta.items()}
    n = model(base).freq_hz.size
    cols = []
    for name in names:
        h = rel_step * max(abs(base[name]), 1.0)
        up, dn = dict(base), dict(base)
        up[name] += h
        dn[name] -= h
        cols.append((model(up).freq_hz - model(dn).freq_hz) / (2.0 * h))
    return np.column_stack(cols) if cols else np.zeros((n, 0))

"""Pairing model modes with measured modes: by MAC where shapes exist, else by label and order.

Every measured mode ends either paired or listed as unpaired with the reason; nothing is dropped
silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from uqbrake.calibration.measured import MeasuredModes, map_points
from uqbrake.calibration.model import ModalPrediction
from uqbrake.modes.mac import mac_matrix

__all__ = ["Pairing", "pair_by_label", "pair_by_mac", "pair_modes", "ShapeMap", "shape_map"]


@dataclass(frozen=True)
class Pairing:
    """Model <-> measured mode pairs.

    Parameters
    ----------
    measured : ndarray of int, shape (n_pairs,)
        Indices of paired measured modes (ascending).
    model : ndarray of int, shape (n_pairs,)
        Index of the model mode paired with each.
    mac : ndarray of float, shape (n_pairs,), optional
        MAC of each pair where shapes exist.
    unpaired_measured : tuple of (int, str)
        Measured modes left unpaired and why.
    method : str
        ``"mac"`` or ``"label"``.
    """

    measured: np.ndarray
    model: np.ndarray
    mac: np.ndarray | None
    unpaired_measured: tuple
    method: str

    def __post_init__(self):
        a, b = np.asarray(self.measured, int), np.asarray(self.model, int)
        if a.shape != b.shape:
            raise ValueError(f"measured {a.shape} and model {b.shape} index arrays differ in shape")
        order = np.argsort(a)
        object.__setattr__(self, "measured", a[order])
        object.__setattr__(self, "model", b[order])
        if self.mac is not None:
            object.__setattr__(self, "mac", np.asarray(self.mac, float)[order])

    @property
    def n_pairs(self) -> int:
        return self.measured.size


def _key(label: str, component: str | None, use_component: bool):
    return (label.replace(" ", ""), component if use_component else None)


def _gate(pairing: Pairing, prediction: ModalPrediction, measured: MeasuredModes, max_rel_gap):
    """Move pairs whose relative frequency gap exceeds ``max_rel_gap`` to the unpaired list."""
    if max_rel_gap is None or pairing.n_pairs == 0:
        return pairing
    fm = measured.freq_hz[pairing.measured]
    gap = np.abs(prediction.freq_hz[pairing.model] - fm) / fm
    ok = gap <= max_rel_gap
    why = [(int(i), f"paired model mode {prediction.labels[j]} at {prediction.freq_hz[j]:.1f} Hz is "
                    f"{100 * g:.0f} % away (gate {100 * max_rel_gap:.0f} %)")
           for i, j, g in zip(pairing.measured[~ok], pairing.model[~ok], gap[~ok], strict=True)]
    return Pairing(pairing.measured[ok], pairing.model[ok], None if pairing.mac is None else pairing.mac[ok],
                   tuple(sorted(pairing.unpaired_measured + tuple(why))), pairing.method)


def pair_by_label(prediction: ModalPrediction, measured: MeasuredModes, *, max_rel_gap: float | None = None) -> Pairing:
    """Pair modes with the same label (and component, when both sides give one) in frequency order.

    Within one label the k-th measured mode (by frequency) takes the k-th model mode; measured modes
    beyond the model's count for their label are unpaired, and so are pairs further apart in
    frequency than ``max_rel_gap`` (relative to the measured frequency), when given.
    """
    use_comp = measured.components is not None and prediction.components is not None
    model_groups: dict = {}
    for j in np.argsort(prediction.freq_hz, kind="stable"):
        comp = prediction.components[j] if use_comp else None
        model_groups.setdefault(_key(prediction.labels[j], comp, use_comp), []).append(int(j))
    meas_groups: dict = {}
    for i in np.argsort(measured.freq_hz, kind="stable"):
        comp = measured.components[i] if use_comp else None
        meas_groups.setdefault(_key(measured.labels[i], comp, use_comp), []).append(int(i))
    a, b, unpaired = [], [], []
    for key, idx in meas_groups.items():
        cand = model_groups.get(key, [])
        for k, i in enumerate(idx):
            if k < len(cand):
                a.append(i), b.append(cand[k])
            else:
                what = key[0] + (f" [{key[1]}]" if key[1] else "")
                unpaired.append((i, f"model has {len(cand)} mode(s) labelled {what}, measured has {len(idx)}"))
    out = Pairing(np.array(a, int), np.array(b, int), None, tuple(sorted(unpaired)), "label")
    return _gate(out, prediction, measured, max_rel_gap)


@dataclass(frozen=True)
class ShapeMap:
    """Measured shapes restricted to the points matched to model observation points."""

    measured_rows: np.ndarray
    model_rows: np.ndarray
    unmatched_points: tuple


def shape_map(measured: MeasuredModes, model_points, model_directions=None, *, tol: float) -> ShapeMap:
    """Match measured points to model observation points (nearest within ``tol`` [m]).

    A matched pair also needs parallel directions (``|cos| > 0.9``); others count as unmatched.
    """
    if measured.points is None:
        raise ValueError("measured modes have no points; pair by label instead")
    pm = map_points(measured.points, model_points, tol=tol)
    keep = np.ones(pm.measured_index.size, bool)
    if model_directions is not None:
        md = np.asarray(model_directions, float)[pm.model_index]
        cos = np.abs(np.einsum("ij,ij->i", md, measured.directions[pm.measured_index]))
        keep = cos > 0.9
    unmatched = tuple(sorted(set(pm.unmatched) | set(pm.measured_index[~keep].tolist())))
    return ShapeMap(pm.measured_index[keep], pm.model_index[keep], unmatched)


def pair_by_mac(prediction: ModalPrediction, measured: MeasuredModes, smap: ShapeMap, *,
                min_mac: float = 0.5, freq_weight: float = 0.0, max_rel_gap: float | None = None) -> Pairing:
    """Pair by the Hungarian assignment on ``1 - MAC`` (+ ``freq_weight * |relative frequency gap|``).

    Pairs with MAC below ``min_mac``, or further apart than ``max_rel_gap`` in relative frequency,
    are rejected and reported as unpaired.
    """
    if prediction.shapes is None or measured.shapes is None:
        raise ValueError("pair_by_mac needs shapes on both sides")
    if smap.model_rows.size < 2:
        raise ValueError(f"only {smap.model_rows.size} measured points match model points; cannot compute MAC")
    mac = mac_matrix(measured.shapes[smap.measured_rows], prediction.shapes[smap.model_rows])
    cost = 1.0 - mac
    if freq_weight:
        gap = np.abs(prediction.freq_hz[None, :] - measured.freq_hz[:, None]) / measured.freq_hz[:, None]
        cost = cost + freq_weight * gap
    rows, cols = linear_sum_assignment(cost)
    good = mac[rows, cols] >= min_mac
    unpaired = [(int(i), f"best MAC {mac[i, j]:.3f} < min_mac {min_mac}")
                for i, j in zip(rows[~good], cols[~good], strict=True)]
    unpaired += [(int(i), "more measured than model modes")
                 for i in sorted(set(range(measured.n_modes)) - set(rows.tolist()))]
    out = Pairing(rows[good], cols[good], mac[rows[good], cols[good]], tuple(sorted(unpaired)), "mac")
    return _gate(out, prediction, measured, max_rel_gap)


def pair_modes(prediction: ModalPrediction, measured: MeasuredModes, *, smap: ShapeMap | None = None,
               min_mac: float = 0.5, max_rel_gap: float | None = None) -> Pairing:
    """MAC pairing when both sides have shapes and ``smap`` is given, else label pairing."""
    if smap is not None and prediction.shapes is not None and measured.shapes is not None:
        return pair_by_mac(prediction, measured, smap, min_mac=min_mac, max_rel_gap=max_rel_gap)
    return pair_by_label(prediction, measured, max_rel_gap=max_rel_gap)

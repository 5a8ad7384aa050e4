"""Synthetic "measured" modes: run a model with effects switched on, add seeded noise.

The model may also be a modified copy (``AnnularRotorModel.modified(extra_k=...)``) to carry a change
outside the candidate library. The calibrating model is then given the data without being told.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from uqbrake.calibration.measured import MeasuredModes
from uqbrake.calibration.model import full_theta

__all__ = ["synthesize"]


def synthesize(model, theta: Mapping[str, float] | None = None, *, noise_rel: float = 1e-3,
               noise_abs_hz: float = 0.0, shape_noise: float = 0.0, modes: Sequence[int] | None = None,
               with_shapes: bool = True, seed: int | np.random.Generator | None = 0,
               source: str = "synthetic") -> MeasuredModes:
    """Measured-like modes of ``model`` at ``theta``, with Gaussian noise.

    Parameters
    ----------
    model : CalibrationModel
        Should expose ``observation_points`` (n_obs, 3) when ``with_shapes``.
    theta : dict, optional
        Parameters and effect magnitudes of the "truth".
    noise_rel : float [-]
        Relative standard deviation of each frequency; ``sigma_i = sqrt((noise_rel f_i)^2 +
        noise_abs_hz^2)`` is drawn and also stated in ``sigma_hz``.
    noise_abs_hz : float [Hz]
    shape_noise : float [-]
        Standard deviation of noise added to each shape, relative to that shape's RMS.
    modes : sequence of int, optional
        Model modes to keep (frequency order), default all.
    with_shapes : bool
    seed : int, Generator or None

    Returns
    -------
    MeasuredModes
        Labels and components of the truth model; frequencies in ascending order.
    """
    if noise_rel < 0 or noise_abs_hz < 0 or shape_noise < 0:
        raise ValueError(f"noise levels must be >= 0, got {noise_rel}, {noise_abs_hz}, {shape_noise}")
    rng = np.random.default_rng(seed)
    pred = model(full_theta(model, theta))
    idx = np.arange(pred.freq_hz.size) if modes is None else np.asarray(modes, int)
    f = pred.freq_hz[idx]
    sig = np.sqrt((noise_rel * f) ** 2 + noise_abs_hz**2)
    if np.any(sig <= 0):
        raise ValueError("stated noise must be > 0 for calibration; set noise_rel or noise_abs_hz")
    f_noisy = f + sig * rng.standard_normal(f.size)
    shapes = points = None
    if with_shapes and pred.shapes is not None:
        s = np.real(pred.shapes[:, idx]).copy()
        rms = np.sqrt(np.mean(s**2, axis=0))
        s += shape_noise * rms[None, :] * rng.standard_normal(s.shape)
        shapes, points = s, np.asarray(model.observation_points, float)
    order = np.argsort(f_noisy, kind="stable")
    return MeasuredModes(
        labels=tuple(pred.labels[i] for i in idx[order]), freq_hz=f_noisy[order], sigma_hz=sig[order],
        damping_ratio=None,
        components=None if pred.components is None else tuple(pred.components[i] for i in idx[order]),
        shapes=None if shapes is None else shapes[:, order], points=points,
        directions=None if points is None else getattr(model, "observation_directions", None), source=source,
    )

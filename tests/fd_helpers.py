"""Central finite differences of a calibration model's frequencies, shared by the sensitivity tests."""

import numpy as np


def central_difference(model, theta: dict, name: str, rel: float = 1e-5) -> np.ndarray:
    """``d freq_hz / d theta[name]`` by a central difference of step ``rel * max(|theta[name]|, 1)``.

    Returns
    -------
    ndarray, shape (n_modes,) [Hz per unit of the parameter]
    """
    h = rel * max(abs(theta[name]), 1.0)
    up, dn = dict(theta), dict(theta)
    up[name] += h
    dn[name] -= h
    return (model(up).freq_hz - model(dn).freq_hz) / (2 * h)

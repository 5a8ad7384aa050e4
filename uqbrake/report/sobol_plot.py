"""Sobol bar chart: first-order and total indices of each output, with interval whiskers.

Drawn on a :class:`matplotlib.figure.Figure` (no pyplot), so the caller's backend is untouched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_sobol_bars"]


def plot_sobol_bars(result, directory, *, prefix: str = "sobol") -> list[Path]:
    """One grouped bar chart (S1 and ST with interval whiskers) per output, as PNG and SVG.

    Parameters
    ----------
    result : :class:`uqbrake.stats.sensitivity.SobolResult`
        ``k`` factors and ``m`` outputs; whiskers are ``S1_conf`` and ``ST_conf`` (none where all ``nan``).
    directory : path
        Created if missing.
    prefix : str

    Returns
    -------
    list of Path
        ``<directory>/<prefix>_<output>.png`` and ``.svg`` per output (characters other than
        letters, digits and ``-_.`` of the output name replaced by ``_``).
    """
    from matplotlib.figure import Figure

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    x = np.arange(len(result.names))
    for j, out in enumerate(result.outputs):
        fig = Figure(figsize=(max(4.0, 0.6 * len(x) + 2), 3.2))
        ax = fig.subplots()
        for off, key, label in ((-0.2, "S1", "first order"), (0.2, "ST", "total")):
            err = getattr(result, key + "_conf")[:, j]
            ax.bar(x + off, getattr(result, key)[:, j], width=0.4, label=label,
                   yerr=None if np.all(np.isnan(err)) else np.nan_to_num(err))
        ax.set_xticks(x, result.names, rotation=30, ha="right")
        ax.set_ylabel("Sobol index")
        ax.set_title(f"{out} ({result.method})")
        ax.set_ylim(0, 1.05)
        ax.legend(frameon=False)
        fig.tight_layout()
        safe = "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in str(out))
        for ext in ("png", "svg"):
            p = directory / f"{prefix}_{safe}.{ext}"
            fig.savefig(p)
            paths.append(p)
    return paths

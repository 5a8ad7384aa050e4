"""The report's figures: occurrence chart (Figure 5 style), Sobol bars, surrogate validation.

Each function writes PNG (and SVG where the underlying plot does) into a folder and returns the
paths; the HTML embeds the PNGs, the Markdown links them. Every figure is a
:class:`matplotlib.figure.Figure` saved with ``savefig`` (no pyplot, no backend switch).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

__all__ = ["mode_shape_figure", "occurrence_figure", "ring_profile", "sobol_figures", "validation_figure"]


def occurrence_figure(analysis, folder, *, threshold: float | None = None) -> Path:
    """:func:`uqbrake.report.occurrence_plot.plot_occurrence` of a :class:`~uqbrake.analysis.study.StudyAnalysis`
    (one panel per law, deterministic-baseline markers, measured squeal lines); returns the PNG."""
    from uqbrake.report.occurrence_plot import plot_occurrence

    summary = analysis.summary
    marks: dict = {}
    for rid, b in summary["baselines"].items():
        name, _, law = rid.partition("|")
        marks.setdefault(name, {})[law] = b["unstable_freq_hz"]
    if threshold is None and summary["thresholds"]:
        threshold = min(summary["thresholds"])
    _, written = plot_occurrence(analysis.stats, laws=summary["laws"],
                                 labels={f: lb.text for f, lb in analysis.labels.items()}, baselines=marks,
                                 measured_hz=analysis.measured_hz, threshold=threshold,
                                 path=Path(folder) / "occurrence", title=" vs ".join(summary["laws"]))
    return next(p for p in written if p.suffix == ".png")


def sobol_figures(surrogates: Sequence, folder) -> dict:
    """One Sobol bar chart per fitted surrogate; ``{(family, law): png_path}``."""
    from uqbrake.report.sobol_plot import plot_sobol_bars

    out = {}
    for s in surrogates:
        paths = plot_sobol_bars(s.sobol, folder, prefix="sobol")
        out[(s.family, s.law)] = next(p for p in paths if p.suffix == ".png")
    return out


def validation_figure(surrogates: Sequence, folder) -> Path | None:
    """Observed vs PCE-predicted growth rate at the training points, one panel per surrogate;
    ``None`` without surrogates."""
    if not surrogates:
        return None
    from matplotlib.figure import Figure

    k = len(surrogates)
    ncol = min(k, 4)
    nrow = -(-k // ncol)
    fig = Figure(figsize=(3.0 * ncol, 2.9 * nrow), constrained_layout=True)
    axes = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    for ax, s in zip(axes, surrogates, strict=False):  # the grid may have more axes than surrogates
        lo = float(min(s.observed.min(), s.fitted.min()))
        hi = float(max(s.observed.max(), s.fitted.max()))
        pad = 0.05 * max(hi - lo, 1e-12)
        ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], color="0.6", linewidth=0.8)
        ax.axhline(0.0, color="tab:red", linewidth=0.6, linestyle=":")
        ax.axvline(0.0, color="tab:red", linewidth=0.6, linestyle=":")
        ax.plot(s.observed, s.fitted, "o", markersize=3)
        ax.set_title(f"family {s.family} ({s.law}), Q²={s.q2_loo:.2f}", fontsize=8)
        ax.set_xlabel("CEA growth rate [1/s]", fontsize=7)
        ax.set_ylabel("PCE [1/s]", fontsize=7)
        ax.tick_params(labelsize=6)
    for ax in axes[k:]:
        ax.set_visible(False)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "surrogate_validation.png"
    fig.savefig(path, dpi=130)
    return path


def ring_profile(surface, shape):
    """Normal displacement of a shape around the outermost observed rotor ring.

    Parameters
    ----------
    surface : :class:`uqbrake.modes.labels.RotorSurface`
    shape : array_like of complex, shape (n_obs,)
        A mode shape at the observation DOFs.

    Returns
    -------
    theta : ndarray, shape (k,) [rad]
        Angles of the ring's nodes, increasing.
    w : ndarray, shape (k,)
        Real part of the shape turned so that its largest entry is real and positive, scaled to
        ``max |w| = 1`` (zeros for a zero shape).
    """
    idx = np.asarray(surface.obs_index)
    r = np.asarray(surface.radius)
    ring = np.abs(r - r.max()) <= 1e-6 * r.max()
    th = np.asarray(surface.theta)[ring]
    order = np.argsort(th)
    x = np.asarray(shape, complex)[idx[ring][order]]
    if np.abs(x).max() > 0:
        x = x * np.exp(-1j * np.angle(x[np.argmax(np.abs(x))]))
    w = x.real
    return th[order], w / (np.abs(w).max() or 1.0)


def mode_shape_figure(analysis, families: Sequence[int], folder) -> Path | None:
    """Rotor-face normal displacement of each family's representative shape around the observed ring.

    Polar picture per family: radius ``1 + 0.35 w / max|w|`` over the node angle, ``w`` the real
    part of the phase-aligned shape (largest entry real), against the undeformed unit circle; the
    number of sign changes shows the nodal diameters. Only for studies with a
    :attr:`~uqbrake.analysis.study.StudyAnalysis.rotor_surface` (``fe_brake``); ``None`` otherwise.
    """
    surf = analysis.rotor_surface
    families = [int(f) for f in families]
    if surf is None or not families:
        return None
    from matplotlib.figure import Figure

    shapes = analysis.tracking.family_shapes()
    k = len(families)
    ncol = min(k, 4)
    nrow = -(-k // ncol)
    fig = Figure(figsize=(2.9 * ncol, 3.1 * nrow), constrained_layout=True)
    tt = np.linspace(0, 2 * np.pi, 361)
    for j, fam in enumerate(families):
        ax = fig.add_subplot(nrow, ncol, j + 1, projection="polar")
        th, w = ring_profile(surf, shapes[:, fam])
        ax.plot(tt, np.ones_like(tt), color="0.7", linewidth=0.8)
        ax.plot(np.append(th, th[0] + 2 * np.pi), 1 + 0.35 * np.append(w, w[0]), color="tab:blue", linewidth=1.4)
        ax.set_ylim(0, 1.45)
        ax.set_yticks([])
        ax.set_xticks([])
        lab = analysis.labels.get(fam)
        entry = next((f for f in analysis.summary["families"] if f["family"] == fam), {})
        fq = entry.get("freq_hz_median")
        ax.set_title(f"family {fam}" + (f", {lab.text}" if lab is not None and lab.text else "")
                     + (f"\n{fq:.0f} Hz" if fq is not None else ""), fontsize=8)
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "mode_shapes.png"
    fig.savefig(path, dpi=130)
    return path

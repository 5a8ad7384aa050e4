"""Figure-5 style chart: occurrence of instability per tracked family against frequency.

One panel per friction law; for each family unstable in at least one realisation, a stem at its
frequency (median over its unstable realisations) with height the occurrence [%] and the binomial
interval as an error bar; markers at 100 % for the unstable modes of deterministic baselines
(a deterministic model is unstable or not); dashed vertical lines at measured squeal frequencies;
a dotted line at the robustness threshold. Drawn on a :class:`matplotlib.figure.Figure` (no pyplot),
so the caller's backend is untouched.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

__all__ = ["plot_occurrence", "spread_labels"]

_BASELINE_MARKERS = ("v", "s", "D", "^", "o")


def _x_of(stats):
    x = stats["freq_hz_unstable_median"].to_numpy(float) if "freq_hz_unstable_median" in stats else None
    q50 = stats["freq_hz_q50"].to_numpy(float) if "freq_hz_q50" in stats else stats["freq_hz_mean"].to_numpy(float)
    return q50 if x is None else np.where(np.isfinite(x), x, q50)


def spread_labels(x, gap: float) -> np.ndarray:
    """Label positions near ``x`` with neighbours at least ``gap`` apart (same units).

    Positions are pushed right where labels would overlap, then each pushed run is moved back
    by its mean displacement (so a crowd stays centred on its stems) and pushed apart again.

    Parameters
    ----------
    x : array_like, shape (n,)
    gap : float
        At least 0.

    Returns
    -------
    ndarray, shape (n,)
        In the order of ``x``; ``p[j] - p[i] >= gap`` for neighbours in increasing ``x``.
    """
    x = np.asarray(x, float)
    order = np.argsort(x, kind="stable")
    xs = x[order]
    p = xs.copy()
    for _ in range(3):
        for i in range(1, p.size):
            p[i] = max(p[i], p[i - 1] + gap)
        start = 0
        for i in range(1, p.size + 1):  # runs of labels that touch: centre each on its stems
            if i == p.size or p[i] - p[i - 1] > gap * (1 + 1e-9):
                run = slice(start, i)
                p[run] -= np.mean(p[run] - xs[run])
                start = i
    for i in range(1, p.size):
        p[i] = max(p[i], p[i - 1] + gap)
    out = np.empty_like(p)
    out[order] = p
    return out


def plot_occurrence(
    stats,
    *,
    laws: Sequence[str] | None = None,
    labels: Mapping[int, str] | None = None,
    baselines: Mapping[str, Mapping[str, Sequence[float]]] | None = None,
    measured_hz: Sequence[float] | None = None,
    threshold: float | None = 0.5,
    path=None,
    formats: Sequence[str] = ("png", "svg"),
    title: str | None = None,
):
    """Draw (and optionally save) the occurrence chart.

    Parameters
    ----------
    stats : pandas.DataFrame
        :func:`uqbrake.stats.mc.family_statistics` output (``law, family, p_unstable, p_lo, p_hi``
        and a frequency column [Hz]).
    laws : sequence of str, optional
        Panels, top to bottom (default: the laws in ``stats``, sorted).
    labels : mapping family -> str, optional
        Text written above each stem (e.g. ``FamilyLabel.text``).
    baselines : mapping name -> (mapping law -> frequencies [Hz]), optional
        Unstable frequencies of deterministic models, e.g.
        ``{"deterministic smooth": {"coulomb": [...]}, "deterministic rough": {...}}``.
    measured_hz : sequence of float, optional
        Measured squeal frequencies [Hz].
    threshold : float or None
        Robustness threshold drawn as a horizontal line (occurrence fraction, e.g. 0.5).
    path : str or Path, optional
        Output stem: one file per entry of ``formats`` (``path.with_suffix("." + fmt)``).
    formats : sequence of str
    title : str, optional

    Returns
    -------
    fig : matplotlib.figure.Figure
    written : list of Path
    """
    from matplotlib.figure import Figure

    laws = sorted(stats["law"].unique()) if laws is None else list(laws)
    if not laws:
        raise ValueError("no friction law to plot: the statistics table is empty")
    fig = Figure(figsize=(9.0, 2.8 * len(laws) + 0.6), constrained_layout=True)
    axes = fig.subplots(len(laws), 1, sharex=True, squeeze=False)[:, 0]
    xs_all = [_x_of(stats)] if len(stats) else []
    for b in (baselines or {}).values():
        xs_all += [np.asarray(v, float) for v in b.values()]
    if measured_hz is not None:
        xs_all.append(np.asarray(measured_hz, float))
    xs_all = np.concatenate(xs_all) if xs_all else np.zeros(0)
    xlim = None
    if xs_all.size:
        lo, hi = float(np.nanmin(xs_all)), float(np.nanmax(xs_all))
        pad = 0.04 * max(hi - lo, 1.0)
        xlim = (lo - pad, hi + pad)
    # one rotated label's height (6 pt text, line spacing 1.3) in frequency units of a ~0.9-wide axis
    gap = 0.0 if xlim is None else (1.3 * 6 / 72) / (0.88 * fig.get_figwidth()) * (xlim[1] - xlim[0])
    for ax, law in zip(axes, laws, strict=True):
        sub = stats[(stats["law"] == law) & (stats["p_unstable"] > 0)]
        x = _x_of(sub)
        p = 100 * sub["p_unstable"].to_numpy(float)
        err = 100 * np.vstack([sub["p_unstable"] - sub["p_lo"], sub["p_hi"] - sub["p_unstable"]])
        ax.vlines(x, 0, p, colors="tab:blue", linewidth=2.5, label="uncertainty analysis (MC)", gid="stems")
        ax.errorbar(x, p, yerr=err, fmt="none", ecolor="k", elinewidth=0.8, capsize=2)
        if labels:  # above the interval's upper end, spread apart; a leader line where moved
            keep = [bool(labels.get(int(f))) for f in sub["family"]]
            xl, tops = x[keep], np.minimum(100 * sub["p_hi"].to_numpy(float)[keep], 100.0)
            texts = [labels[int(f)] for f, k in zip(sub["family"], keep, strict=True) if k]
            top = float(tops.max()) if tops.size else 0.0
            for xi, xt, hi, text in zip(xl, spread_labels(xl, gap), tops, texts, strict=True):
                moved = abs(xt - xi) > 0.05 * gap
                ax.annotate(text, (xi, hi), xytext=(xt, top + 4.0 if moved else hi + 1.5), textcoords="data",
                            ha="center", fontsize=6, rotation=90, va="bottom", gid="family-label",
                            arrowprops={"arrowstyle": "-", "linewidth": 0.4, "color": "0.5"} if moved else None)
        for (name, per_law), mk in zip((baselines or {}).items(), _BASELINE_MARKERS, strict=False):  # markers to spare
            f = np.asarray(per_law.get(law, []), float)
            ax.plot(f, np.full(f.size, 100.0), linestyle="none", marker=mk, markersize=6,
                    markerfacecolor="none", label=name)
        for k, fm in enumerate(measured_hz if measured_hz is not None else []):
            ax.axvline(fm, color="tab:red", linestyle="--", linewidth=1,
                       label="measured squeal (dyno)" if k == 0 else None)
        if threshold is not None:
            ax.axhline(100 * threshold, color="0.4", linestyle=":", linewidth=1,
                       label=f"robustness threshold {100 * threshold:g} %")
        ax.set_ylim(0, 150 if labels else 112)
        ax.set_ylabel("occurrence of instability [%]")
        ax.set_title(str(law), fontsize=10, loc="left")
        ax.grid(True, axis="y", alpha=0.3)
    if xlim is not None:
        axes[-1].set_xlim(*xlim)
    axes[-1].set_xlabel("frequency [Hz]")
    axes[0].legend(fontsize=7, loc="upper left", ncol=2, numpoints=1)
    if title:
        fig.suptitle(title, fontsize=11)
    written = []
    if path is not None:
        stem = Path(path)
        stem.parent.mkdir(parents=True, exist_ok=True)
        for fmt in formats:
            out = stem.with_suffix("." + fmt)
            fig.savefig(out, dpi=150)
            written.append(out)
    return fig, written

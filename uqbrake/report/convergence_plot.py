"""Convergence chart of surrogate validation: :math:`|\\hat P_\\text{sur}(n) - \\hat P_\\text{MC}|`
against the training size ``n`` (:class:`uqbrake.analysis.validation.ValidationResult`).

Drawn on a :class:`matplotlib.figure.Figure` (no pyplot), so the caller's backend is untouched.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

__all__ = ["plot_convergence"]


def plot_convergence(results: Sequence, prefix, *, max_families: int = 6) -> list[Path]:
    """:math:`|\\hat P_\\text{sur}(n) - \\hat P_\\text{MC}|` [%] against the training size ``n``, one panel per result.

    Up to ``max_families`` families per panel (largest MC occurrence first), whiskers the
    surrogate interval's half-width, a dotted line per family at the MC interval's half-width.

    Parameters
    ----------
    results : sequence of :class:`uqbrake.analysis.validation.ValidationResult`
    prefix : path
        Writes ``prefix.png`` and ``prefix.svg`` (a ``.png`` or ``.svg`` suffix of ``prefix`` is dropped).
    max_families : int

    Returns
    -------
    list of Path
        The PNG and the SVG.
    """
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    results = list(results)
    prefix = Path(prefix)
    prefix = prefix.with_suffix("") if prefix.suffix in (".png", ".svg") else prefix
    prefix.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(4.6 * len(results), 3.6))
    axes = fig.subplots(1, len(results), squeeze=False)
    for ax, r in zip(axes[0], results, strict=True):
        for i, f in enumerate(r.families[:max_families]):
            pts = [(n, e, 0.5 * (c[1] - c[0])) for n, e, c in zip(f.sizes, f.error_by_size, f.ci_by_size, strict=True)
                   if e is not None]
            if not pts:
                continue
            n, e, h = map(np.array, zip(*pts, strict=True))
            color = f"C{i}"
            ax.errorbar(n, 100 * e, yerr=100 * h, marker="o", capsize=3, color=color,
                        label=f"family {f.family} ({f.freq_hz_median:.4g} Hz), P_MC {100 * f.p_mc:.1f} %")
            ax.axhline(50 * (f.p_mc_ci[1] - f.p_mc_ci[0]), color=color, ls=":", lw=1)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ticks = sorted({n for f in r.families for n in f.sizes})
        ax.set_xticks(ticks, [str(t) for t in ticks])
        ax.set_xlabel("training runs n")
        ax.set_ylabel("|P_surrogate - P_MC| [%]")
        ax.set_ylim(bottom=0)
        ax.set_title(f"{r.law}: {r.surrogate} vs direct MC ({r.n_mc} runs)", fontsize=9)
        ax.plot([], [], color="0.4", ls=":", lw=1, label="MC interval half-width")
        ax.legend(fontsize=7, frameon=False, title="whiskers: surrogate interval half-width", title_fontsize=7)
    fig.tight_layout()
    paths = []
    for ext in ("png", "svg"):
        p = prefix.parent / f"{prefix.name}.{ext}"
        fig.savefig(p, dpi=120)
        paths.append(p)
    return paths

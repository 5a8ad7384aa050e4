"""The mode-coupling diagram of a sweep: frequency and growth rate of every branch against the parameter."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["plot_sweep"]


def plot_sweep(branches, found, prefix, *, name: str = "mu", unit: str = "", title: str | None = None,
               sigma_tol: float = 0.0, rel_tol: float = 0.0) -> list:
    """Draw ``PREFIX.png`` and ``PREFIX.svg``: frequency (top) and growth rate (bottom) per branch.

    Unstable stretches (sigma > ``sigma_tol``) are drawn bold in red, each onset as a dotted vertical line with its
    critical value, and its coupling partner's branch dashed.

    Parameters
    ----------
    branches : uqbrake.analysis.sweep.Branches
    found : list of uqbrake.analysis.sweep.Onset
    prefix : str or Path
    name, unit : str
        The swept parameter, for the axis label.
    title : str, optional
    sigma_tol : float [1/s]
        Growth rates up to this are drawn as stable (round-off of undamped coupled pairs).
    rel_tol : float
        ... and so are growth rates up to ``rel_tol * |lambda|``.

    The growth-rate axis ends at three times the largest growth rate below zero (strongly damped
    modes beyond are clipped), so the unstable branches stay readable.

    Returns
    -------
    list of Path
        The files written.
    """
    from matplotlib.figure import Figure

    v = branches.values
    f, s = branches.freq_hz, branches.sigma
    tol = np.maximum(sigma_tol, rel_tol * np.abs(branches.lam))
    partners = {o.partner for o in found if o.partner is not None}
    unstable = {o.branch for o in found}
    fig = Figure(figsize=(7.0, 6.0), constrained_layout=True)
    ax_f, ax_s = fig.subplots(2, 1, sharex=True)
    for b in range(branches.n_branches):
        style = {"color": "0.55", "lw": 0.8}
        if b in unstable:
            style = {"color": "tab:blue", "lw": 1.2}
        elif b in partners:
            style = {"color": "tab:blue", "lw": 1.0, "ls": "--"}
        ax_f.plot(v, f[:, b], **style)
        ax_s.plot(v, s[:, b], **style)
        hot = np.where(s[:, b] > tol[:, b], s[:, b], np.nan)
        ax_f.plot(v, np.where(np.isfinite(hot), f[:, b], np.nan), color="tab:red", lw=2.2, marker="o", ms=2.5)
        ax_s.plot(v, hot, color="tab:red", lw=2.2, marker="o", ms=2.5)
    for o in found:
        for ax in (ax_f, ax_s):
            ax.axvline(o.value, color="tab:red", ls=":", lw=0.9)
        ax_f.annotate(f"{o.value:.3g}", (o.value, o.freq_hz), textcoords="offset points", xytext=(3, 4),
                      fontsize=7, color="tab:red")
    ax_s.axhline(0.0, color="k", lw=0.6)
    top = float(np.nanmax(s)) if np.isfinite(s).any() else 0.0
    if top > 0 and np.nanmin(s) < -3.0 * top:
        ax_s.set_ylim(-3.0 * top, 1.15 * top)
    ax_f.set_ylabel("frequency [Hz]")
    ax_s.set_ylabel("growth rate sigma [1/s]")
    ax_s.set_xlabel(f"{name}" + (f" [{unit}]" if unit else ""))
    ax_f.set_title(title or f"mode-coupling diagram: {len(found)} onset(s); red: unstable, dashed: partner",
                   fontsize=9)
    prefix = Path(prefix)
    prefix.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in ("png", "svg"):
        path = prefix.with_name(prefix.name + f".{ext}")
        fig.savefig(path, dpi=130)
        out.append(path)
    return out

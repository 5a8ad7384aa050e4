"""The report's figures on why a family squeals: growth rates, energy shares, indicator Sobol bars,
surrogate checks and the whole brake's mode shapes.

Each function draws on a :class:`matplotlib.figure.Figure` (no pyplot, the caller's backend
untouched), writes a PNG (and an SVG where a vector copy is useful) into a folder and returns the
PNG's path, or ``None`` where there is nothing to draw.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["energy_share_figure", "growth_rate_figure", "indicator_sobol_bars", "surrogate_check_figure",
           "whole_shape_figure", "NOT_AN_INPUT"]

#: Bar name of the indicator variance the declared inputs do not explain.
NOT_AN_INPUT = "not an input"

_LAW_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")


def _save(fig, folder, name: str, svg: bool = False) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.png"
    fig.savefig(path, dpi=130)
    if svg:
        fig.savefig(folder / f"{name}.svg")
    return path


def growth_rate_figure(sigma: Mapping, laws: Sequence[str], folder, *, titles: Mapping | None = None) -> Path | None:
    """Growth rate of every realisation of each family, one row per family, one colour per law.

    Parameters
    ----------
    sigma : dict family -> {law: (sigma (n_present,) [1/s], unstable (n_present,) bool)}
    laws : sequence of str
    folder : path
    titles : dict family -> str, optional
        Row labels (default ``"family F"``).

    Filled markers: realisations the CEA counts unstable; open: stable. The dotted line is zero.
    """
    fams = list(sigma)
    if not fams:
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 0.9 + 0.55 * len(fams) * max(1, len(laws)) ** 0.5), constrained_layout=True)
    ax = fig.subplots()
    rng = np.random.default_rng(0)  # jitter of the markers only
    step = 0.8 / max(1, len(laws))
    for i, fam in enumerate(fams):
        for j, law in enumerate(laws):
            if law not in sigma[fam]:
                continue
            s, u = (np.asarray(a) for a in sigma[fam][law])
            y = i - 0.4 + step * (j + 0.5) + 0.25 * step * rng.uniform(-1, 1, s.size)
            col = _LAW_COLOURS[j % len(_LAW_COLOURS)]
            ax.scatter(s[~u], y[~u], s=9, facecolors="none", edgecolors=col, linewidths=0.6)
            ax.scatter(s[u], y[u], s=9, color=col, label=law if i == 0 else None)
    ax.axvline(0.0, color="0.3", linestyle=":", linewidth=0.8)
    ax.set_yticks(range(len(fams)), [(titles or {}).get(f, f"family {f}") for f in fams], fontsize=7)
    ax.invert_yaxis()
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("growth rate Re λ [1/s] (symmetric log; filled: unstable)")
    ax.legend(frameon=False, fontsize=7, loc="lower right")
    return _save(fig, folder, "growth_rates", svg=True)


def energy_share_figure(shares: Mapping, codes: Sequence[str], legend: Mapping, folder, *,
                        titles: Mapping | None = None) -> Path | None:
    """Stacked bars of each family's unstable-mode energy shares, with the component codes' legend.

    Parameters
    ----------
    shares : dict family -> {code: share}
    codes : sequence of str
        Order of the stack.
    legend : dict code -> what it tags (e.g. :data:`uqbrake.modes.labels.COMPONENTS`)
    folder : path
    titles : dict family -> str, optional
    """
    fams = [f for f, v in shares.items() if v]
    if not fams:
        return None
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    cmap = colormaps["tab10"]
    fig = Figure(figsize=(7.5, 1.2 + 0.32 * len(fams)), constrained_layout=True)
    ax = fig.subplots()
    left = np.zeros(len(fams))
    for k, c in enumerate(codes):
        w = np.array([shares[f].get(c, 0.0) for f in fams])
        ax.barh(range(len(fams)), w, left=left, color=cmap(k % 10), label=f"{c}: {legend.get(c, c)}", height=0.7)
        for i, (x0, wi) in enumerate(zip(left, w, strict=True)):
            if wi >= 0.08:
                ax.text(x0 + wi / 2, i, c, ha="center", va="center", fontsize=6, color="white")
        left += w
    ax.set_yticks(range(len(fams)), [(titles or {}).get(f, f"family {f}") for f in fams], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1)
    ax.set_xlabel("share of the unstable mode's kinetic energy (mean over its unstable realisations)")
    ax.legend(frameon=False, fontsize=6, loc="upper center", bbox_to_anchor=(0.5, -0.25), ncol=2)
    return _save(fig, folder, "energy_shares", svg=True)


def indicator_sobol_bars(indices: Mapping, title: str, folder, name: str) -> Path:
    """First-order and total Sobol indices of the instability indicator with their intervals.

    Parameters
    ----------
    indices : dict with ``names`` (list of str), ``S1``, ``ST``, ``S1_conf``, ``ST_conf`` (lists, same
        order; ``nan`` confidence: no whisker) and ``unexplained`` (share of the indicator's variance
        no declared input explains, or ``None``: drawn as the :data:`NOT_AN_INPUT` bar)
    title, name : str
        Chart title; file name without suffix.
    """
    from matplotlib.figure import Figure

    names = list(indices["names"])
    s1, st = np.asarray(indices["S1"], float), np.asarray(indices["ST"], float)
    c1, ct = np.asarray(indices["S1_conf"], float), np.asarray(indices["ST_conf"], float)
    x = np.arange(len(names))
    fig = Figure(figsize=(max(4.0, 0.7 * (len(names) + 1) + 2), 3.2), constrained_layout=True)
    ax = fig.subplots()
    for off, v, err, label in ((-0.2, s1, c1, "first order"), (0.2, st, ct, "total")):
        ax.bar(x + off, v, width=0.4, label=label, yerr=None if np.all(np.isnan(err)) else np.nan_to_num(err),
               capsize=2)
    ticks = names
    un = indices.get("unexplained")
    if un is not None and np.isfinite(un):
        ax.bar([len(names)], [un], width=0.6, color="0.6", label="no declared input")
        ticks = [*names, NOT_AN_INPUT]
    ax.set_xticks(range(len(ticks)), ticks, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel("share of Var[1(unstable)]")
    ax.set_ylim(0, 1.05)
    ax.set_title(title, fontsize=8)
    ax.legend(frameon=False, fontsize=7)
    return _save(fig, folder, name, svg=True)


def surrogate_check_figure(rows: Sequence[Mapping], folder) -> Path | None:
    """Direct MC occurrence against each report surrogate's probability, with both intervals.

    Parameters
    ----------
    rows : sequence of dict
        ``label`` (e.g. ``"48 coulomb (classified)"``), ``p_direct``, ``p_direct_ci``,
        ``p_surrogate``, ``p_surrogate_ci`` (fractions), ``passes`` (bool).
    """
    rows = list(rows)
    if not rows:
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 1.0 + 0.3 * len(rows)), constrained_layout=True)
    ax = fig.subplots()
    y = np.arange(len(rows))
    for i, r in enumerate(rows):
        lo, hi = r["p_direct_ci"]
        pd_ = r["p_direct"]
        ax.errorbar([100 * pd_], [i - 0.12], xerr=[[100 * (pd_ - lo)], [100 * (hi - pd_)]],
                    fmt="s", color="0.2", markersize=4, capsize=2, label="direct MC" if i == 0 else None)
        lo, hi = r["p_surrogate_ci"]
        col = "tab:green" if r["passes"] else "tab:red"
        ax.errorbar([100 * r["p_surrogate"]], [i + 0.12],
                    xerr=[[100 * max(r["p_surrogate"] - lo, 0)], [100 * max(hi - r["p_surrogate"], 0)]],
                    fmt="o", color=col, markersize=4, capsize=2,
                    label=("surrogate, check passes" if r["passes"] else "surrogate, check fails"))
    handles, labels = ax.get_legend_handles_labels()
    seen = dict(zip(labels, handles, strict=True))
    ax.legend(seen.values(), seen.keys(), frameon=False, fontsize=7)
    ax.set_yticks(y, [r["label"] for r in rows], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("P[unstable] [%]")
    return _save(fig, folder, "surrogate_check")


def whole_shape_figure(shapes: Sequence[Mapping], folder) -> Path | None:
    """The whole brake's mode shape at its observed nodes, one 3-D panel per family.

    Parameters
    ----------
    shapes : sequence of dict
        ``title`` (str), ``xyz`` (ndarray (n_nodes, 3) [m]), ``u`` (complex ndarray (n_nodes, 3):
        translations at the nodes), ``component`` (sequence of str per node, for the colours).

    Each node is drawn at ``xyz + a Re(u e^{i phi})`` with the phase ``phi`` that makes the largest
    translation real and ``a`` a tenth of the model's size per unit of the largest amplitude; the
    marker size grows with the node's amplitude, the colour is its component.
    """
    shapes = list(shapes)
    if not shapes:
        return None
    from matplotlib import colormaps
    from matplotlib.figure import Figure

    cmap = colormaps["tab10"]
    k = len(shapes)
    ncol = min(k, 3)
    nrow = -(-k // ncol)
    fig = Figure(figsize=(3.6 * ncol, 3.4 * nrow), constrained_layout=True)
    comps = sorted({c for s in shapes for c in s["component"]})
    for j, s in enumerate(shapes):
        ax = fig.add_subplot(nrow, ncol, j + 1, projection="3d")
        xyz = np.asarray(s["xyz"], float)
        u = np.asarray(s["u"], complex)
        amp = np.linalg.norm(np.abs(u), axis=1)
        i0 = int(np.argmax(amp))
        comp0 = u[i0][np.argmax(np.abs(u[i0]))]
        u = u * np.exp(-1j * np.angle(comp0)) if abs(comp0) > 0 else u
        size = float(np.ptp(xyz, axis=0).max()) or 1.0
        scale = 0.1 * size / (amp.max() or 1.0)
        p = xyz + scale * u.real
        comp = np.asarray(s["component"])
        for c in comps:
            m = comp == c
            if m.any():
                ax.scatter(p[m, 0], p[m, 1], p[m, 2], s=2 + 18 * amp[m] / (amp.max() or 1.0),
                           color=cmap(comps.index(c) % 10), label=c if j == 0 else None, depthshade=False)
        ax.set_title(s["title"], fontsize=8)
        ax.set_axis_off()
        ax.set_box_aspect(tuple(np.maximum(np.ptp(p, axis=0), 1e-3 * size)))
        ax.view_init(elev=25, azim=-60)
    fig.legend(frameon=False, fontsize=7, loc="lower center", ncol=min(len(comps), 6))
    return _save(fig, folder, "whole_shapes")

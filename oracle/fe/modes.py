"""Rotor mode labels ``(m, n)``: nodal diameters and nodal circles of the out-of-plane motion.

On the outboard friction-ring face the normal displacement :math:`w(r, \\theta)` of a mode is
expanded in circumferential harmonics :math:`c_m(r) = \\sum_\\theta w(r,\\theta) e^{-im\\theta}`;
``m`` is the harmonic with the largest energy :math:`\\sum_r |c_m(r)|^2` and ``n`` the number of
sign changes of the (phase-aligned) radial profile :math:`c_m(r)` across the ring, ignoring
values below 5 % of its peak.
"""

from __future__ import annotations

import numpy as np

from oracle.fe.model import BrakeModel

__all__ = ["rotor_mode_labels", "plot_rotor_mode"]


def rotor_mode_labels(model: BrakeModel, X: np.ndarray, max_diameters: int = 16) -> list[tuple[int, int]]:
    """``(m, n)`` of each mode from full complex shapes.

    Parameters
    ----------
    model : BrakeModel
    X : ndarray of complex, shape (n_free, k)
        Mode shapes on all free DOFs.
    max_diameters : int
        Largest nodal-diameter count considered.

    Returns
    -------
    list of (int, int), length k
    """
    s = model.spec
    rot = model.geometry.rotor
    pol = rot.polar
    face = np.nonzero((np.abs(pol[:, 2] - s["rotor.ring_thickness"]) < 1e-9)
                      & (pol[:, 0] >= s["rotor.ring_inner_radius"] - 1e-9))[0]
    zdof = model.free_index(3 * face + 2)
    if np.any(zdof < 0):
        raise RuntimeError("ring face DOFs must be free")
    radii = np.unique(np.round(pol[face, 0], 12))
    ridx = np.searchsorted(radii, np.round(pol[face, 0], 12))
    th = pol[face, 1]
    m_range = np.arange(max_diameters + 1)
    E = np.exp(-1j * np.outer(m_range, th))  # (m, nodes)
    labels = []
    for j in range(X.shape[1]):
        w = X[zdof, j]
        c = np.zeros((m_range.size, radii.size), complex)
        for k in range(radii.size):
            sel = ridx == k
            c[:, k] = E[:, sel] @ w[sel] / sel.sum()
        energy = np.sum(np.abs(c) ** 2, axis=1)
        m = int(np.argmax(energy))
        prof = c[m]
        prof = prof * np.exp(-1j * np.angle(prof[np.argmax(np.abs(prof))]))
        re = prof.real
        big = np.abs(re) > 0.05 * np.abs(re).max()
        sgn = np.sign(re[big])
        labels.append((m, int(np.sum(sgn[1:] != sgn[:-1]))))
    return labels


def plot_rotor_mode(model: BrakeModel, x: np.ndarray, ax=None, *, title: str | None = None):
    """Picture of a mode's normal displacement on the outboard rotor face (real part, phase-aligned).

    Parameters
    ----------
    model : BrakeModel
    x : ndarray of complex, shape (n_free,)
        One full mode shape.
    ax : matplotlib Axes, optional
        Created on a new :class:`matplotlib.figure.Figure` (no pyplot; ``ax.figure.savefig`` saves it)
        when missing.

    Returns
    -------
    matplotlib Axes
    """
    import matplotlib.tri as mtri
    from matplotlib.figure import Figure

    s = model.spec
    pol = model.geometry.rotor.polar
    face = np.nonzero(np.abs(pol[:, 2] - s["rotor.ring_thickness"]) < 1e-9)[0]
    w = x[model.free_index(3 * face + 2)]
    w = (w * np.exp(-1j * np.angle(w[np.argmax(np.abs(w))]))).real
    xy = model.geometry.rotor.coords[face, :2]
    tri = mtri.Triangulation(xy[:, 0], xy[:, 1])
    c = xy[tri.triangles].mean(axis=1)
    rc = np.hypot(c[:, 0], c[:, 1])
    tri.set_mask((rc < s["rotor.ring_inner_radius"] - s["rotor.hat_wall_thickness"]) | (rc > s["rotor.outer_radius"]))
    if ax is None:
        ax = Figure(figsize=(4.5, 4.5)).subplots()
    lim = np.abs(w).max() or 1.0
    ax.tripcolor(tri, w, shading="gouraud", cmap="RdBu_r", vmin=-lim, vmax=lim)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    return ax

"""Mode labels: dominant component from modal energy fractions, and rotor nodal diameters/circles.

Dominant component. Each observation DOF carries a component code (:data:`COMPONENTS`, the
paper's Figure-5 codes). With a mass matrix :math:`M` on the observation DOFs (or its diagonal, or
unit weights), the share of component :math:`c` in the kinetic energy of shape :math:`x` is

.. math:: e_c = \\frac{\\sum_{i \\in c} \\operatorname{Re}\\bigl(\\bar x_i\\,(Mx)_i\\bigr)}{x^H M x},

which sums to 1 over the components; the dominant component is the largest :math:`e_c`.

Rotor ``(m, n)``. The normal (out-of-plane) displacement :math:`w(r, \\theta)` of the rotor's
friction surface is sampled on rings of nodes (equal radius). On each ring a least-squares
Fourier series :math:`w \\approx \\sum_{|k| \\le K} c_k(r) e^{ik\\theta}` is fitted; the number of
nodal diameters ``m`` is the harmonic :math:`|k|` with the largest energy
:math:`\\sum_r |c_k|^2 + |c_{-k}|^2`. The number of nodal circles ``n`` is the number of sign changes
along the radius of that harmonic's radial profile (the principal direction of
:math:`(c_m(r), c_{-m}(r))` over the rings, turned real by its best phase), ignoring values below
``zero_tol`` of its largest magnitude.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Sequence

import numpy as np

__all__ = [
    "COMPONENTS",
    "ENERGY_GROUP_CODES",
    "RotorSurface",
    "FamilyLabel",
    "energy_fractions",
    "dominant_component",
    "polar_coordinates",
    "ring_harmonics",
    "nodal_counts",
    "label_shapes",
    "label_families",
]

#: Code of each energy group of the FE brake (``oracle.fe.model.ENERGY_GROUPS``).
ENERGY_GROUP_CODES = MappingProxyType({
    "rotor_out_of_plane": "R",
    "rotor_in_plane": "IN",
    "top_hat": "TH",
    "inner_pad": "IP",
    "outer_pad": "OP",
    "calliper": "C",
    "bracket": "B",
})

#: Component codes of the paper's Figure 5 and what each tags.
COMPONENTS = MappingProxyType({
    "R": "rotor, out-of-plane (normal) DOFs",
    "IN": "rotor, in-plane DOFs",
    "TH": "top hat",
    "IP": "inner pad",
    "OP": "outer pad",
    "C": "calliper",
    "B": "bracket",
})


def _shapes(x) -> np.ndarray:
    x = np.asarray(x, complex)
    return x[:, None] if x.ndim == 1 else x


def energy_fractions(shapes, components: Sequence[str], *, mass=None, codes: Sequence[str] | None = None):
    """Share of each component in each mode's kinetic energy.

    Parameters
    ----------
    shapes : array_like of complex, shape (n_obs, n_modes) or (n_obs,)
    components : sequence of str, length n_obs
        Component code of each observation DOF (e.g. :data:`COMPONENTS` keys).
    mass : None, array_like of float shape (n_obs,), or matrix shape (n_obs, n_obs), optional
        Mass on the observation DOFs: ``None`` (unit weights), its diagonal (lumped), or a dense or
        scipy.sparse matrix.
    codes : sequence of str, optional
        Column order of the result (default: the codes in ``components``, sorted).

    Returns
    -------
    fractions : ndarray of float, shape (n_modes, n_codes) [-]
        Rows sum to 1.
    codes : list of str
    """
    X = _shapes(shapes)
    comp = np.asarray(list(components), dtype=object)
    if comp.size != X.shape[0]:
        raise ValueError(f"components has {comp.size} entries, shapes have {X.shape[0]} DOFs")
    if mass is None:
        MX = X
    elif np.ndim(mass) == 1:
        w = np.asarray(mass, float)
        if w.size != X.shape[0] or np.any(w < 0):
            raise ValueError(f"a diagonal mass needs {X.shape[0]} entries >= 0, got {w.size} (min {w.min():.3g})")
        MX = w[:, None] * X
    else:
        if mass.shape != (X.shape[0], X.shape[0]):
            raise ValueError(f"mass must have shape ({X.shape[0]}, {X.shape[0]}), got {mass.shape}")
        MX = np.asarray(mass @ X)
    e = (X.conj() * MX).real  # (n_obs, n_modes), sums to x^H M x per column
    total = e.sum(axis=0)
    if np.any(total <= 0):
        bad = np.flatnonzero(total <= 0).tolist()
        raise ValueError(f"modes {bad} have no positive energy on the observation DOFs")
    codes = sorted(set(comp.tolist())) if codes is None else list(codes)
    unknown = sorted(set(comp.tolist()) - set(codes))
    if unknown:
        raise ValueError(f"components {unknown} are not among codes {codes}")
    frac = np.column_stack([e[comp == c].sum(axis=0) for c in codes]) / total[:, None]
    return frac, codes


def dominant_component(fractions, codes: Sequence[str]) -> list[str]:
    """Code of the largest energy fraction of each mode (rows of ``fractions``)."""
    f = np.atleast_2d(np.asarray(fractions, float))
    if f.shape[1] != len(codes):
        raise ValueError(f"fractions has {f.shape[1]} columns for {len(codes)} codes")
    return [codes[j] for j in np.argmax(f, axis=1)]


def polar_coordinates(xyz, *, axis: int = 2, centre=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Angle [rad] and radius [length of ``xyz``] of points about a rotor axis (0, 1 or 2 = x, y, z)."""
    p = np.asarray(xyz, float) - np.asarray(centre, float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"xyz must have shape (n, 3), got {p.shape}")
    if axis not in (0, 1, 2):
        raise ValueError(f"axis must be 0, 1 or 2, got {axis}")
    u, v = [(1, 2), (2, 0), (0, 1)][axis]
    return np.arctan2(p[:, v], p[:, u]), np.hypot(p[:, u], p[:, v])


@dataclass(frozen=True)
class RotorSurface:
    """Where the rotor's friction-surface normal displacement sits among the observation DOFs.

    Parameters
    ----------
    obs_index : ndarray of int, shape (n_nodes,)
        Row of each surface node's *normal* DOF in the mode shapes.
    theta : ndarray of float, shape (n_nodes,) [rad]
    radius : ndarray of float, shape (n_nodes,) [m]
    ring_rtol : float
        Nodes whose radii differ by less than ``ring_rtol * max(radius)`` form one ring.
    """

    obs_index: np.ndarray
    theta: np.ndarray
    radius: np.ndarray
    ring_rtol: float = 1e-6

    def __post_init__(self):
        idx = np.asarray(self.obs_index, np.int64).reshape(-1)
        th = np.asarray(self.theta, float).reshape(-1)
        r = np.asarray(self.radius, float).reshape(-1)
        if not (idx.size == th.size == r.size):
            raise ValueError(f"obs_index, theta, radius must have equal lengths, got {idx.size}, {th.size}, {r.size}")
        if idx.size == 0 or np.any(r <= 0) or not np.all(np.isfinite(th)):
            raise ValueError("a rotor surface needs nodes with finite angles and positive radii")
        if not (0 < self.ring_rtol < 1):
            raise ValueError(f"ring_rtol must lie in (0, 1), got {self.ring_rtol}")
        for name, a in (("obs_index", idx), ("theta", th), ("radius", r)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def rings(self) -> np.ndarray:
        """Ring number of each node, 0 for the innermost, shape (n_nodes,)."""
        order = np.argsort(self.radius, kind="stable")
        r = self.radius[order]
        jump = np.r_[False, np.diff(r) > self.ring_rtol * r.max()]
        ring = np.empty(r.size, np.int64)
        ring[order] = np.cumsum(jump)
        return ring


def ring_harmonics(w, theta, ring, *, k_max: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares circumferential Fourier coefficients on each ring.

    Parameters
    ----------
    w : array_like of complex, shape (n_nodes, n_modes) or (n_nodes,)
        Normal displacement of each node.
    theta : array_like of float, shape (n_nodes,) [rad]
    ring : array_like of int, shape (n_nodes,)
        Ring number 0..n_rings-1 of each node.
    k_max : int, optional
        Highest harmonic fitted (default and upper bound: ``(nodes on the smallest ring - 1) // 2``).

    Returns
    -------
    coeffs : ndarray of complex, shape (n_rings, 2 k_max + 1, n_modes)
        ``coeffs[r, k_max + k]`` is :math:`c_k` of ring ``r``.
    ks : ndarray of int, shape (2 k_max + 1,)
    """
    W = _shapes(w)
    th = np.asarray(theta, float).reshape(-1)
    ring = np.asarray(ring, np.int64).reshape(-1)
    if not (W.shape[0] == th.size == ring.size):
        raise ValueError(f"w, theta, ring must have equal lengths, got {W.shape[0]}, {th.size}, {ring.size}")
    n_rings = int(ring.max()) + 1
    counts = np.bincount(ring, minlength=n_rings)
    kmax_ok = int((counts.min() - 1) // 2)
    if kmax_ok < 1:
        raise ValueError(f"every ring needs at least 3 nodes; the smallest has {counts.min()}")
    K = kmax_ok if k_max is None else int(k_max)
    if not (1 <= K <= kmax_ok):
        raise ValueError(f"k_max must lie in [1, {kmax_ok}] for rings of {counts.min()} nodes, got {k_max}")
    ks = np.arange(-K, K + 1)
    coeffs = np.empty((n_rings, ks.size, W.shape[1]), complex)
    for r in range(n_rings):
        sel = ring == r
        A = np.exp(1j * np.outer(th[sel], ks))
        coeffs[r], *_ = np.linalg.lstsq(A, W[sel], rcond=None)
    return coeffs, ks


def nodal_counts(w, surface: RotorSurface, *, k_max: int | None = None, zero_tol: float = 0.1):
    """Nodal diameters ``m`` and nodal circles ``n`` of rotor-surface shapes.

    Parameters
    ----------
    w : array_like of complex, shape (n_nodes, n_modes) or (n_nodes,)
        Normal displacement at the surface nodes (rows as ``surface``).
    surface : RotorSurface
    k_max : int, optional
        See :func:`ring_harmonics`.
    zero_tol : float in [0, 1)
        Radial-profile values below this fraction of its largest magnitude count as zero
        (no sign there), so noise near a node does not add circles.

    Returns
    -------
    m, n : ndarray of int, shape (n_modes,)
        ``n = -1`` (unknown) when the surface nodes lie on a single ring.
    """
    if not (0 <= zero_tol < 1):
        raise ValueError(f"zero_tol must lie in [0, 1), got {zero_tol}")
    W = _shapes(w)
    coeffs, ks = ring_harmonics(W, surface.theta, surface.rings(), k_max=k_max)
    K = (ks.size - 1) // 2
    power = np.abs(coeffs) ** 2  # (n_rings, n_k, n_modes)
    per_k = power.sum(axis=0)
    energy = per_k[K:].copy()  # |k| = 0..K
    energy[1:] += per_k[:K][::-1]
    m = np.argmax(energy, axis=0)
    n = np.zeros(W.shape[1], np.int64)
    if coeffs.shape[0] < 2:  # one ring: no radial information
        return m.astype(np.int64), np.full(W.shape[1], -1, np.int64)
    for j in range(W.shape[1]):
        cols = [K + m[j]] if m[j] == 0 else [K + m[j], K - m[j]]
        A = coeffs[:, cols, j]  # (n_rings, 1 or 2)
        _, _, vh = np.linalg.svd(A, full_matrices=False)
        p = A @ vh[0].conj()
        phase = 0.5 * np.angle(np.sum(p * p))
        q = (p * np.exp(-1j * phase)).real
        big = np.abs(q) > zero_tol * np.abs(q).max()
        signs = np.sign(q[big])
        n[j] = int(np.sum(signs[1:] != signs[:-1]))
    return m.astype(np.int64), n


@dataclass(frozen=True)
class FamilyLabel:
    """Label of one tracked family.

    Parameters
    ----------
    family : int
    component : str
        Dominant component code (:data:`COMPONENTS`), or "" when no component tags were given.
    fraction : float [-]
        Its energy fraction.
    m, n : int
        Rotor nodal diameters and circles (-1: no rotor surface given, or for ``n`` a surface of
        one ring).
    names : tuple of str
        Component names allowed besides :data:`COMPONENTS` (a DOF map's component sets).
    """

    family: int
    component: str
    fraction: float
    m: int = -1
    n: int = -1
    names: tuple = ()

    def __post_init__(self):
        if self.component and self.component not in COMPONENTS and self.component not in self.names:
            raise ValueError(f"component must be one of {[*COMPONENTS, *self.names]} or '', got {self.component!r}")
        if not (np.isnan(self.fraction) or -1e-9 <= self.fraction <= 1 + 1e-9):
            raise ValueError(f"fraction must lie in [0, 1], got {self.fraction}")

    @property
    def mn(self) -> str | None:
        """``"(m,n)"`` (``"(m,?)"`` with circles unknown) or ``None`` without a rotor surface."""
        if self.m < 0:
            return None
        return f"({self.m},{self.n if self.n >= 0 else '?'})"

    @property
    def text(self) -> str:
        """E.g. ``"R (3,0)"``, ``"IP (2,0)"``, ``"OP"``."""
        parts = [p for p in (self.component, self.mn) if p]
        return " ".join(parts)

    def to_dict(self) -> dict:
        return {"family": self.family, "component": self.component, "fraction": self.fraction,
                "m": self.m, "n": self.n, "mn": self.mn, "label": self.text}


def label_shapes(shapes, *, components: Sequence[str] | None = None, mass=None,
                 surface: RotorSurface | None = None, zero_tol: float = 0.1,
                 families: Sequence[int] | None = None, codes: Sequence[str] | None = None) -> list[FamilyLabel]:
    """Labels of shapes (one per column of ``shapes``, (n_obs, n_modes)); see :class:`FamilyLabel`.

    ``codes`` are the component names ``components`` may hold (default :data:`COMPONENTS`'s codes;
    a DOF map's labels pass theirs)."""
    X = _shapes(shapes)
    fams = list(range(X.shape[1])) if families is None else [int(f) for f in families]
    if len(fams) != X.shape[1]:
        raise ValueError(f"{len(fams)} family ids for {X.shape[1]} shapes")
    vocab = tuple(COMPONENTS) if codes is None else tuple(codes)
    extra = tuple(c for c in vocab if c not in COMPONENTS)
    if components is not None:
        frac, codes = energy_fractions(X, components, mass=mass, codes=list(vocab))
        dom = np.argmax(frac, axis=1)
        comp = [codes[d] for d in dom]
        share = frac[np.arange(X.shape[1]), dom]
    else:
        comp, share = [""] * X.shape[1], np.full(X.shape[1], np.nan)
    if surface is not None:
        m, n = nodal_counts(X[surface.obs_index], surface, zero_tol=zero_tol)
    else:
        m = n = np.full(X.shape[1], -1)
    return [FamilyLabel(f, c, float(s), int(a), int(b), extra)
            for f, c, s, a, b in zip(fams, comp, share, m, n, strict=True)]


def label_families(tracking, **options) -> list[FamilyLabel]:
    """Labels of every family of a :class:`uqbrake.modes.tracking.TrackingResult` from its
    representative shape (the first shape of its lowest member); ``options`` as :func:`label_shapes`."""
    return label_shapes(tracking.family_shapes(), families=range(tracking.n_families), **options)

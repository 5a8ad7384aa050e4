"""A grid of friction oscillators on a sliding plate (after Zhang, Oberst & Lai 2016).

Zhang et al. (J. Sound Vib. 377, 2016, doi:10.1016/j.jsv.2016.05.017) studied a 3x3 array of
friction oscillators on a moving rigid plate under three friction laws. This module builds a model
of that kind; the layout and the default numbers are ours, chosen so that the closed forms of
:mod:`oracle.lumped.hoffmann` describe it exactly (see *Analytic structure*).

Model
-----
Oscillator ``(r, c)`` (``r < n_rows``, ``c < n_cols``, index ``i = r * n_cols + c``) is a point mass
``m`` [kg] with a tangential DOF ``x`` (along the sliding direction) and a normal DOF ``y``
(positive towards the plate, i.e. compressing the contact). It carries

* ground springs ``k_x`` (on ``x``) and ``k_y`` (on ``y``) [N/m] to a rigid support;
* an inclined spring ``k_d`` [N/m] at angle ``alpha`` [rad] from ``+x`` towards ``+y``, stiffness
  :math:`k_d\\,[\\cos^2\\alpha, \\cos\\alpha\\sin\\alpha; \\cos\\alpha\\sin\\alpha, \\sin^2\\alpha]`
  (the cross-coupling :math:`k_{12} = k_{21}` of Hoffmann's model);
* a contact spring ``k_c`` [N/m] against the plate, so the normal force is
  :math:`N = N_0 + k_c\\,y` with preload ``N0`` [N];
* viscous dampers ``c_x``, ``c_y`` [N s/m] to ground;
* neighbour springs ``k_nx`` (between the ``x`` DOFs) and ``k_ny`` (between the ``y`` DOFs) [N/m]
  to each of its 4-neighbours in the grid (rows and columns).

The plate slides in ``+x`` at ``v0`` [m/s]; the friction force on the mass is
:math:`F = \\mu(v_r)\\,N` in ``+x`` with relative speed :math:`v_r = v_0 - \\dot x`.

Linearisation about steady sliding (the static offsets from :math:`\\mu_0 N_0` and ``N0`` drop out):

.. math::

    \\delta F = \\mu_0 k_c\\,y + N_0\\,\\delta\\mu, \\qquad \\delta v_r = -\\dot x,

* slope laws (Coulomb, velocity-dependent): :math:`\\delta\\mu = \\mu'(v_0)\\,\\delta v_r`, giving the
  friction stiffness :math:`K_{xy} \\mathrel{-}= \\mu_0 k_c` and the friction damping
  :math:`C_{xx} \\mathrel{+}= N_0\\mu'(v_0)` (negative for falling friction);
* LuGre: one bristle state :math:`z_i` [m] per oscillator (see :mod:`oracle.friction`),
  :math:`\\delta\\dot z = -a\\dot x - b z`, :math:`\\delta\\mu = (\\sigma_0 - \\sigma_1 b)z - (\\sigma_1 a +
  \\sigma_2)\\dot x`. The ``z`` rows have no mass: :math:`C_{zz} = 1`, :math:`C_{zx} = a`,
  :math:`K_{zz} = b`, and the ``x`` row gets :math:`C_{xx} \\mathrel{+}= N_0(\\sigma_1 a + \\sigma_2)`,
  :math:`K_{xz} = -N_0(\\sigma_0 - \\sigma_1 b)`. The augmented ``(M, C, K)`` goes through the same
  :func:`oracle.cea.solve_dense`; the bristle states add real eigenvalues near :math:`-b`, outside
  the positive-frequency half a CEA keeps. Eliminating ``z`` gives :math:`C_{xx} \\mathrel{+}=
  N_0 H(\\lambda)` with the LuGre transfer function ``H``; for fast bristles (:math:`b \\gg |\\lambda|`)
  this tends to the slope law :math:`N_0\\mu_{ss}'(v_0)`.

DOF order: ``x_i = 2 i``, ``y_i = 2 i + 1`` for the ``n = n_rows * n_cols`` oscillators, then (LuGre
only) ``z_i = 2 n + i``.

Analytic structure
------------------
Without scatter all oscillators are equal, so with the grid Laplacian :math:`L` (eigenvalues
:math:`\\ell`), :math:`K = I \\otimes K_1 + L \\otimes \\mathrm{diag}(k_{nx}, k_{ny})` (and ``C`` alike)
decouples into one Hoffmann model per :math:`\\ell` with :math:`k_{11} = k_x + k_d\\cos^2\\alpha +
\\ell k_{nx}`, :math:`k_{22} = k_y + k_c + k_d\\sin^2\\alpha + \\ell k_{ny}`, :math:`k_{12} = k_{21} =
k_d\\cos\\alpha\\sin\\alpha`, :math:`k_3 = k_c` (:func:`grid_hoffmann_blocks`). The Coulomb onset of
the grid is the smallest Hoffmann onset over the blocks.

Defaults: ``m = 0.01`` kg and stiffnesses of 1e5-2e6 N/m put the modes at 2-3 kHz. ``k_x`` is
chosen so that :math:`k_{11} - k_{22} = (3 - \\ell)\\cdot 10^5` N/m; the 3x3 grid has
:math:`\\ell \\in \\{0,1,1,2,3,3,4,4,6\\}`, so the undamped Coulomb onsets of the blocks are
:math:`((3-\\ell)^2 10^{10} + k_d^2)/(2 k_d k_c)`: from :math:`k_d/(2k_c) = 0.4` (:math:`\\ell = 3`) to
0.45625 (:math:`\\ell = 0, 6`), inside the paper's friction range [0.30, 0.55]. At ``v0 = 1`` m/s
the velocity-dependent law with ``mu_s = 0.45``, ``mu_k = 0.35``, ``v_s = 1`` m/s has
:math:`\\mu = 0.35 + 0.1/e \\approx 0.387` (below the Coulomb onset) and
:math:`\\mu' = -0.2/e \\approx -0.074` s/m, a friction damping :math:`N_0\\mu' \\approx -7.4` N s/m per
oscillator; without structural damping every mode then has a negative damping ratio (between
about -0.1 % for normal-dominated and -2.4 % for tangential-dominated modes).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from oracle.friction import LuGreFriction

__all__ = [
    "OscillatorGrid",
    "oscillator_grid_qep",
    "grid_laplacian",
    "grid_hoffmann_blocks",
    "grid_dofs",
]


@dataclass(frozen=True)
class OscillatorGrid:
    """Parameters of the friction-oscillator grid (see the module docstring for the model).

    Parameters
    ----------
    n_rows, n_cols : int
        Grid size (default 3 x 3).
    m : float [kg]
        Mass of each oscillator.
    k_x, k_y : float [N/m]
        Tangential and normal ground springs.
    k_d : float [N/m]
        Inclined coupling spring, at angle ``alpha`` [rad] from the sliding direction.
    k_c : float [N/m]
        Contact stiffness (normal force :math:`N = N_0 + k_c y`); 0 keeps ``N`` constant.
    k_nx, k_ny : float [N/m]
        Neighbour springs between tangential and between normal DOFs of adjacent oscillators.
    c_x, c_y : float [N s/m]
        Viscous damping to ground of the tangential and normal DOFs.
    N0 : float [N]
        Normal preload per oscillator.
    v0 : float [m/s]
        Plate speed (steady sliding speed).
    stiffness_scatter : float [-]
        Relative half-width ``s`` of uniform scatter: each oscillator's ``k_x, k_y, k_d`` are
        multiplied by ``1 + s u`` with ``u ~ U(-1, 1)``; needs ``0 <= s < 1``.
    """

    n_rows: int = 3
    n_cols: int = 3
    m: float = 0.01
    k_x: float = 1.8e6
    k_y: float = 0.5e6
    k_d: float = 0.8e6
    alpha: float = math.pi / 4
    k_c: float = 1.0e6
    k_nx: float = 1.0e5
    k_ny: float = 2.0e5
    c_x: float = 0.0
    c_y: float = 0.0
    N0: float = 100.0
    v0: float = 1.0
    stiffness_scatter: float = 0.0

    def __post_init__(self):
        for name in ("n_rows", "n_cols"):
            val = getattr(self, name)
            if not isinstance(val, (int, np.integer)) or isinstance(val, bool) or val < 1:
                raise ValueError(f"{name} must be an integer >= 1, got {val!r}")
        for name in ("m", "k_x", "k_y", "k_d", "alpha", "k_c", "k_nx", "k_ny", "c_x", "c_y", "N0", "v0",
                     "stiffness_scatter"):
            val = float(getattr(self, name))
            if not math.isfinite(val):
                raise ValueError(f"{name} must be finite, got {val}")
            object.__setattr__(self, name, val)
        if self.m <= 0:
            raise ValueError(f"mass m must be > 0, got {self.m}")
        for name in ("k_x", "k_y", "k_d", "k_c", "k_nx", "k_ny", "c_x", "c_y", "N0"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")
        if self.v0 <= 0:
            raise ValueError(f"plate speed v0 must be > 0 (steady sliding), got {self.v0}")
        if not 0 <= self.stiffness_scatter < 1:
            raise ValueError(f"stiffness_scatter must lie in [0, 1), got {self.stiffness_scatter}")

    @property
    def n_oscillators(self) -> int:
        """Number of oscillators ``n_rows * n_cols``."""
        return self.n_rows * self.n_cols


def grid_dofs(grid: OscillatorGrid, lugre: bool = False) -> dict[str, np.ndarray]:
    """Indices of the ``x``, ``y`` (and, for LuGre, ``z``) DOFs, each shape (n_oscillators,)."""
    n = grid.n_oscillators
    out = {"x": 2 * np.arange(n), "y": 2 * np.arange(n) + 1}
    if lugre:
        out["z"] = 2 * n + np.arange(n)
    return out


def grid_laplacian(n_rows: int, n_cols: int) -> np.ndarray:
    """Graph Laplacian of the 4-neighbour grid, shape (n_rows * n_cols,) * 2, index ``r * n_cols + c``."""
    n = n_rows * n_cols
    L = np.zeros((n, n))
    for r in range(n_rows):
        for c in range(n_cols):
            i = r * n_cols + c
            for j in ([i + 1] if c + 1 < n_cols else []) + ([i + n_cols] if r + 1 < n_rows else []):
                L[i, i] += 1
                L[j, j] += 1
                L[i, j] -= 1
                L[j, i] -= 1
    return L


def grid_hoffmann_blocks(grid: OscillatorGrid) -> list[dict[str, float]]:
    """Hoffmann parameters of the decoupled blocks of a grid without scatter, one per Laplacian eigenvalue.

    Returns
    -------
    list of dict
        Keyword arguments for :func:`oracle.lumped.hoffmann.hoffmann_qep` and the onset functions
        (``m, k11, k12, k21, k22, k3, c1, c2``), plus ``"ell"``, the Laplacian eigenvalue; sorted by ``ell``.
    """
    if grid.stiffness_scatter:
        raise ValueError(f"the grid decouples only without scatter, got stiffness_scatter = {grid.stiffness_scatter}")
    ca, sa = math.cos(grid.alpha), math.sin(grid.alpha)
    ells = np.linalg.eigvalsh(grid_laplacian(grid.n_rows, grid.n_cols))
    ells = np.where(np.abs(ells) < 1e-12, 0.0, ells)
    return [
        dict(
            ell=float(ell),
            m=grid.m,
            k11=grid.k_x + grid.k_d * ca * ca + ell * grid.k_nx,
            k12=grid.k_d * ca * sa,
            k21=grid.k_d * ca * sa,
            k22=grid.k_y + grid.k_c + grid.k_d * sa * sa + ell * grid.k_ny,
            k3=grid.k_c,
            c1=grid.c_x,
            c2=grid.c_y,
        )
        for ell in ells
    ]


def _structure(grid: OscillatorGrid, rng: np.random.Generator | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frictionless M, C, K of the grid, shape (2n, 2n)."""
    n = grid.n_oscillators
    factors = np.ones((n, 3))
    if grid.stiffness_scatter:
        factors += grid.stiffness_scatter * rng.uniform(-1.0, 1.0, size=(n, 3))
    kx, ky, kd = (factors * [grid.k_x, grid.k_y, grid.k_d]).T
    ca, sa = math.cos(grid.alpha), math.sin(grid.alpha)
    K = np.zeros((2 * n, 2 * n))
    x, y = 2 * np.arange(n), 2 * np.arange(n) + 1
    K[x, x] = kx + kd * ca * ca
    K[y, y] = ky + grid.k_c + kd * sa * sa
    K[x, y] = K[y, x] = kd * ca * sa
    L = grid_laplacian(grid.n_rows, grid.n_cols)
    K[np.ix_(x, x)] += grid.k_nx * L
    K[np.ix_(y, y)] += grid.k_ny * L
    M = grid.m * np.eye(2 * n)
    C = np.diag(np.tile([grid.c_x, grid.c_y], n))
    return M, C, K


def oscillator_grid_qep(
    law,
    grid: OscillatorGrid | None = None,
    *,
    seed: int | np.random.Generator | None = None,
    lugre_states: bool = True,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linearised ``(M, C, K)`` of the friction-oscillator grid under a friction law.

    Parameters
    ----------
    law : CoulombFriction, VelocityDependentFriction, LuGreFriction or any object with ``mu(v)`` and ``dmu_dv(v)``
        Friction law, evaluated at the plate speed ``grid.v0``.
    grid : OscillatorGrid, optional
        Model parameters (default ``OscillatorGrid()``, 3 x 3).
    seed : int or numpy.random.Generator or None
        Source of the stiffness scatter (used only when ``grid.stiffness_scatter > 0``).
    lugre_states : bool
        For a :class:`~oracle.friction.LuGreFriction`: ``True`` adds the bristle states (the
        linearised dynamic law); ``False`` uses its steady-state characteristic as a slope law.

    Returns
    -------
    M, C, K : ndarray of float, shape (2n, 2n), or (3n, 3n) with LuGre states
        ``n = grid.n_oscillators``; DOF order as in :func:`grid_dofs`. ``M`` is singular on the
        bristle rows.
    """
    grid = OscillatorGrid() if grid is None else grid
    rng = np.random.default_rng(seed) if grid.stiffness_scatter else None
    M, C, K = _structure(grid, rng)
    n = grid.n_oscillators
    x, y = 2 * np.arange(n), 2 * np.arange(n) + 1
    v0 = grid.v0
    mu0 = float(law.mu(v0))
    K[x, y] -= mu0 * grid.k_c
    if isinstance(law, LuGreFriction) and lugre_states:
        lin = law.linearize(v0)
        _, a, c_out, d_out = lin.state_space()  # dz' = -b z + a dv ; dmu = c_out z + d_out dv
        z = 2 * n + np.arange(n)
        Ma, Ca, Ka = (np.zeros((3 * n, 3 * n)) for _ in range(3))
        for big, small in ((Ma, M), (Ca, C), (Ka, K)):
            big[: 2 * n, : 2 * n] = small
        Ca[x, x] += grid.N0 * d_out
        Ka[x, z] = -grid.N0 * c_out
        Ca[z, z] = 1.0
        Ca[z, x] = a
        Ka[z, z] = lin.b
        return Ma, Ca, Ka
    C[x, x] += grid.N0 * float(law.dmu_dv(v0))
    return M, C, K

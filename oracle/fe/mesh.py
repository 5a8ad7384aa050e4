"""Structured swept hexahedral meshes on polar grids (27-node quadratic hexahedra).

A component is described by its cross-section on a tensor grid of radii and heights and by the
angles it is swept over: cells of the ``r x theta x z`` tensor grid are kept or dropped by a
*tag function* of the cell centre, so blocks that share grid lines (friction ring, hat wall,
flange; lining and backplate) are conforming by construction. The mesh is built in the parameter
space ``(r, theta, z)`` with scikit-fem, raised to 27-node ``MeshHex2`` and every node (vertices,
edge, face and centre nodes) is mapped to Cartesian coordinates, so arcs are resolved by the
quadratic geometry. A full circle is closed by merging the nodes of the ``theta = 2 pi`` seam
into those of ``theta = 0``.

Two components built on the *same* radii and angles have coincident nodes on a shared plane;
that is how pad-lining surface nodes are made to face rotor surface nodes one to one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np
from scipy.spatial import cKDTree
from skfem import Basis, ElementHex2, MeshHex1, MeshHex2

__all__ = ["SweptMesh", "swept_hex_mesh", "subdivide", "INTORDER"]

#: Quadrature order for 27-node hexahedra: 3 x 3 x 3 Gauss points, exact for the stiffness of an
#: affine element and for the mass up to the quadratic geometry terms.
INTORDER = 4


def subdivide(breaks, h: float) -> np.ndarray:
    """Grid lines through every break point, each interval cut into ``ceil(length / h)`` cells.

    Parameters
    ----------
    breaks : array_like, shape (k,) [m or rad]
        Increasing break points (component boundaries that must be grid lines).
    h : float [m or rad]
        Target cell size.

    Returns
    -------
    ndarray, shape (n,)
        Increasing grid lines, containing every break point exactly.
    """
    b = np.asarray(breaks, float)
    if b.ndim != 1 or b.size < 2 or np.any(np.diff(b) <= 0):
        raise ValueError(f"breaks must be at least two strictly increasing values, got {b}")
    if not h > 0:
        raise ValueError(f"cell size h must be positive, got {h}")
    pieces = [b[:1]]
    for lo, hi in zip(b[:-1], b[1:], strict=True):
        n = max(1, int(np.ceil((hi - lo) / h - 1e-9)))
        pieces.append(np.linspace(lo, hi, n + 1)[1:])
    out = np.concatenate(pieces)
    out[np.searchsorted(out, b)] = b  # break points exactly, not up to linspace round-off
    return out


@dataclass(frozen=True)
class SweptMesh:
    """A swept 27-node hexahedral mesh with seam-merged node numbering.

    Attributes
    ----------
    mesh : skfem.MeshHex2
        Cartesian mesh (quadratic geometry) [m].
    basis : skfem.CellBasis
        Scalar ``ElementHex2`` basis on ``mesh`` with :data:`INTORDER` quadrature.
    node_of_dof : ndarray of int, shape (basis.N,)
        Merged node index of each scalar basis DOF (seam DOFs share a node).
    coords : ndarray, shape (n_nodes, 3) [m]
        Cartesian coordinates of the merged nodes.
    polar : ndarray, shape (n_nodes, 3) [m, rad, m]
        ``(r, theta, z)`` of the merged nodes, theta in ``[0, 2 pi)`` for full circles.
    element_tags : ndarray of int, shape (n_elements,)
        Tag of each element (returned by the tag function; never negative).
    """

    mesh: MeshHex2
    basis: object
    node_of_dof: np.ndarray
    coords: np.ndarray
    polar: np.ndarray
    element_tags: np.ndarray

    @property
    def n_nodes(self) -> int:
        return int(self.coords.shape[0])

    @property
    def n_elements(self) -> int:
        return int(self.element_tags.size)

    def element_nodes(self) -> np.ndarray:
        """Merged node indices of each element, shape (27, n_elements)."""
        return self.node_of_dof[self.basis.element_dofs]


def swept_hex_mesh(
    r_grid,
    theta_grid,
    z_grid,
    tag_of: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
    *,
    full_circle: bool,
) -> SweptMesh:
    """Mesh the cells of a polar tensor grid that ``tag_of`` keeps.

    Parameters
    ----------
    r_grid, theta_grid, z_grid : array_like [m, rad, m]
        Increasing grid lines. For ``full_circle`` the angles must run from 0 to 2 pi.
    tag_of : callable
        ``tag_of(r_c, theta_c, z_c)`` -> int array: tag of each cell from its centre, negative to
        drop the cell.
    full_circle : bool
        Merge the ``theta = 2 pi`` seam into ``theta = 0``.

    Returns
    -------
    SweptMesh
    """
    r_grid, theta_grid, z_grid = (np.asarray(a, float) for a in (r_grid, theta_grid, z_grid))
    if r_grid.min() <= 0:
        raise ValueError(f"radii must be positive (no axis nodes), got min {r_grid.min()}")
    if full_circle and not (abs(theta_grid[0]) < 1e-12 and abs(theta_grid[-1] - 2 * np.pi) < 1e-12):
        raise ValueError(f"full circle needs theta from 0 to 2 pi, got [{theta_grid[0]}, {theta_grid[-1]}]")
    m1 = MeshHex1.init_tensor(r_grid, theta_grid, z_grid)
    centres = m1.p[:, m1.t].mean(axis=1)
    tags = np.asarray(tag_of(centres[0], centres[1], centres[2]), dtype=np.int64)
    if tags.shape != (m1.t.shape[1],):
        raise ValueError(f"tag_of returned shape {tags.shape}, expected ({m1.t.shape[1]},)")
    keep = tags >= 0
    if not keep.any():
        raise ValueError("tag_of dropped every cell")
    m1 = m1.remove_elements(np.nonzero(~keep)[0])
    tags = tags[keep]
    # remove_elements keeps the element order of the survivors; check by the centres
    c2 = m1.p[:, m1.t].mean(axis=1)
    if not np.allclose(c2, centres[:, keep]):
        raise RuntimeError("scikit-fem reordered elements in remove_elements; tags would not match")
    mp = MeshHex2.from_mesh(m1)
    rq, tq, zq = mp.doflocs
    cart = replace(mp, doflocs=np.vstack([rq * np.cos(tq), rq * np.sin(tq), zq]))
    basis = Basis(cart, ElementHex2(), intorder=INTORDER)
    pbasis = Basis(mp, ElementHex2(), intorder=INTORDER)
    pol = pbasis.doflocs.T.copy()  # same topology, same DOF numbering
    n = pol.shape[0]
    node = np.arange(n)
    if full_circle:
        span = max(np.ptp(r_grid), np.ptp(z_grid), 1.0e-3)
        tol = 1e-9 * span
        lo = np.nonzero(np.abs(pol[:, 1]) < 1e-9)[0]
        hi = np.nonzero(np.abs(pol[:, 1] - 2 * np.pi) < 1e-9)[0]
        tree = cKDTree(pol[lo][:, [0, 2]])
        d, j = tree.query(pol[hi][:, [0, 2]])
        if hi.size != lo.size or np.any(d > tol):
            raise RuntimeError(f"seam nodes do not pair up: {hi.size} vs {lo.size}, max distance {d.max():.3g}")
        node[hi] = lo[j]
    uniq, node_of_dof = np.unique(node, return_inverse=True)
    polar = pol[uniq].copy()
    if full_circle:
        polar[:, 1] = np.mod(polar[:, 1], 2 * np.pi)
    coords = basis.doflocs.T[uniq].copy()
    return SweptMesh(
        mesh=cart,
        basis=basis,
        node_of_dof=node_of_dof.astype(np.int64),
        coords=coords,
        polar=polar,
        element_tags=tags,
    )

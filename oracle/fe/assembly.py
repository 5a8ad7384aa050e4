"""Vectorised assembly of elastic stiffness and consistent mass on swept 27-node hexahedra.

scikit-fem supplies the scalar shape-function gradients and quadrature weights; the kernel builds
the strain-displacement matrix :math:`B` (6 x 81, Voigt order of :mod:`oracle.fe.materials`) at
every quadrature point and forms

.. math:: K_e = \\sum_q B_q^T D B_q\\,w_q |J_q|, \\qquad M_e = \\rho \\sum_q N_q N_q^T w_q |J_q|

with batched matrix products over element chunks, for *any* 6x6 ``D`` (constant, or turning with the
polar angle for materials orthotropic in (r, theta, z): :func:`cylindrical_stiffness`). This is 2-7x faster than
scikit-fem's generic forms (``../shared/notes/fe-solver-stack-measured.md``). Node DOFs are
interleaved, ``dof = 3 * node + component``, in the merged node numbering of the mesh.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from oracle.fe.cylindrical import HARMONICS, harmonic_values, z_rotation_harmonics
from oracle.fe.materials import voigt_tensor
from oracle.fe.mesh import SweptMesh

__all__ = ["stiffness_matrices", "cylindrical_stiffness", "mass_matrix", "element_volumes", "facet_weights"]

_CHUNK = 256  # elements per batch: B of 256 x 27 x 6 x 81 doubles is 27 MB


def _element_selection(mesh: SweptMesh, elements) -> np.ndarray:
    if elements is None:
        return np.arange(mesh.n_elements)
    idx = np.asarray(elements)
    if idx.dtype == bool:
        idx = np.nonzero(idx)[0]
    return idx.astype(np.int64)


def _gradients(mesh: SweptMesh, idx: np.ndarray):
    """Scalar gradients (e, q, 27, 3) and weights (e, q) of the chosen elements."""
    b = mesh.basis
    G = np.stack([b.basis[a][0].grad[:, idx, :] for a in range(len(b.basis))], axis=0)  # (27,3,e,q)
    return np.transpose(G, (2, 3, 0, 1)), b.dx[idx]


def _vector_dofs(mesh: SweptMesh, idx: np.ndarray) -> np.ndarray:
    nodes = mesh.node_of_dof[mesh.basis.element_dofs[:, idx]]  # (27, e)
    return (3 * nodes.T[:, :, None] + np.arange(3)[None, None, :]).reshape(idx.size, -1)  # (e, 81)


def _stiffness(mesh: SweptMesh, idx: np.ndarray, terms) -> list[sp.csr_matrix]:
    """Stiffness matrices, one per entry of ``terms``; each entry is a list of (D, w) pairs.

    Output k is :math:`\\sum_{(D, w)} \\sum_e \\sum_q B_q^T D B_q\\, w(x_q)\\, w_q |J_q|`, with
    ``w`` a function of the quadrature-point coordinates (3, e, q) -> (e, q), or ``None`` for 1.
    """
    n = 3 * mesh.n_nodes
    if idx.size == 0:
        return [sp.csr_matrix((n, n)) for _ in terms]
    # K_e[(a,i),(b,j)] = sum_q sum_kl G[q,a,k] C[i,k,j,l] G[q,b,l] w_q: form the gradient
    # products H once per element and weight function, and contract with each C (one small GEMM)
    Cs = [[(voigt_tensor(D).transpose(1, 3, 0, 2).reshape(9, 9), w) for D, w in term] for term in terms]
    weights = {id(w): w for term in terms for _, w in term}
    xq = np.asarray(mesh.basis.global_coordinates()) if any(w is not None for w in weights.values()) else None
    rows, cols = [], []
    vals = [[] for _ in terms]
    for s in range(0, idx.size, _CHUNK):
        sel = idx[s : s + _CHUNK]
        G, dx = _gradients(mesh, sel)  # (e, q, 27, 3), (e, q)
        e, q, nb, _ = G.shape
        Gr = G.reshape(e, q, nb * 3)
        H = {}
        for key, w in weights.items():
            wq = dx if w is None else dx * w(xq[:, sel, :])
            Hw = np.matmul(np.transpose(Gr * wq[:, :, None], (0, 2, 1)), Gr)  # (e, (a,k), (b,l))
            H[key] = Hw.reshape(e, nb, 3, nb, 3).transpose(0, 1, 3, 2, 4).reshape(-1, 9)  # (e a b, (k,l))
        dofs = _vector_dofs(mesh, sel)
        rows.append(np.repeat(dofs, dofs.shape[1], axis=1).ravel())
        cols.append(np.tile(dofs, (1, dofs.shape[1])).ravel())
        for k, term in enumerate(Cs):
            Ke = sum(H[id(w)] @ C for C, w in term)
            vals[k].append(Ke.reshape(e, nb, nb, 3, 3).transpose(0, 1, 3, 2, 4).ravel())  # (e, a, i, b, j)
    r, c = np.concatenate(rows), np.concatenate(cols)
    out = []
    for v in vals:
        A = sp.coo_matrix((np.concatenate(v), (r, c)), shape=(n, n)).tocsr()
        A.sum_duplicates()
        out.append(A)
    return out


def stiffness_matrices(mesh: SweptMesh, Ds, elements=None) -> list[sp.csr_matrix]:
    """Stiffness matrices of the chosen elements for each Voigt matrix in ``Ds``.

    Parameters
    ----------
    mesh : SweptMesh
    Ds : sequence of ndarray, each shape (6, 6) [Pa]
        Elasticity matrices; one stiffness matrix is returned per entry (the gradients and B are
        computed once and shared, so a linear split of D costs little more than one D).
    elements : array_like of int or bool, optional
        Element subset (default: all).

    Returns
    -------
    list of scipy.sparse.csr_matrix, each shape (3 n_nodes, 3 n_nodes) [N/m]
    """
    Ds = [np.asarray(D, float) for D in Ds]
    for D in Ds:
        if D.shape != (6, 6):
            raise ValueError(f"each D must have shape (6, 6), got {D.shape}")
    return _stiffness(mesh, _element_selection(mesh, elements), [[(D, None)] for D in Ds])


def cylindrical_stiffness(mesh: SweptMesh, D_local: np.ndarray, elements=None) -> sp.csr_matrix:
    """Stiffness [N/m] of the chosen elements of a material orthotropic in (r, theta, z).

    The material axes turn with the polar angle of each quadrature point: D is expanded in the
    harmonics of :func:`oracle.fe.cylindrical.z_rotation_harmonics`, and each constant part is
    assembled with its harmonic as a quadrature weight, which is exact at every quadrature point.

    Parameters
    ----------
    mesh : SweptMesh
    D_local : ndarray, shape (6, 6) [Pa]
        Voigt D in the local frame (rr, tt, zz, tz, rz, rt), e.g.
        :func:`oracle.fe.cylindrical.cylindrically_orthotropic_D`.
    elements : array_like of int or bool, optional
        Element subset (default: all).

    Returns
    -------
    scipy.sparse.csr_matrix, shape (3 n_nodes, 3 n_nodes)
    """
    D_local = np.asarray(D_local, float)
    if D_local.shape != (6, 6):
        raise ValueError(f"D_local must have shape (6, 6), got {D_local.shape}")
    A = z_rotation_harmonics(D_local)

    def harmonic_weight(k):  # harmonic k at the quadrature points' polar angle
        return lambda x: harmonic_values(np.arctan2(x[1], x[0]))[k]

    # the constant harmonic needs no weight; the others are weighted by their value at the
    # quadrature points' polar angle
    term = [(A[k], None if order == 0 else harmonic_weight(k)) for k, (order, _) in enumerate(HARMONICS)]
    (K,) = _stiffness(mesh, _element_selection(mesh, elements), [term])
    return K


def mass_matrix(mesh: SweptMesh, density: float, elements=None) -> sp.csr_matrix:
    """Consistent mass matrix of the chosen elements, shape (3 n_nodes, 3 n_nodes) [kg].

    Parameters
    ----------
    density : float [kg/m^3]
    """
    if not density > 0:
        raise ValueError(f"density must be positive [kg/m^3], got {density}")
    idx = _element_selection(mesh, elements)
    b = mesh.basis
    N = np.stack([np.asarray(b.basis[a][0])[idx, :] for a in range(len(b.basis))], axis=0)  # (27, e, q)
    Me = density * np.einsum("aeq,beq,eq->eab", N, N, b.dx[idx], optimize=True)
    nodes = mesh.node_of_dof[b.element_dofs[:, idx]].T  # (e, 27)
    r = np.repeat(nodes, 27, axis=1).ravel()
    c = np.tile(nodes, (1, 27)).ravel()
    Ms = sp.coo_matrix((Me.ravel(), (r, c)), shape=(mesh.n_nodes,) * 2).tocsr()
    return sp.kron(Ms, sp.identity(3), format="csr")


def element_volumes(mesh: SweptMesh) -> np.ndarray:
    """Volume of every element, shape (n_elements,) [m^3] (the quadrature of 1)."""
    return mesh.basis.dx.sum(axis=1)


def facet_weights(mesh: SweptMesh, plane_z: float, theta_range=None, r_range=None) -> np.ndarray:
    """Consistent nodal weights :math:`\\int N_i\\,dA` over the mesh faces on the plane ``z = plane_z``.

    Parameters
    ----------
    plane_z : float [m]
        Height of the plane (a grid plane of the mesh).
    theta_range : (float, float), optional [rad]
        Keep only faces whose centre angle lies in this range.
    r_range : (float, float), optional [m]
        Keep only faces whose centre radius lies in this range.

    Returns
    -------
    ndarray, shape (n_nodes,) [m^2]
        Zero off the plane; sums to the face area. For 27-node elements all weights are positive.
    """
    from skfem import ElementHex2, FacetBasis

    m = mesh.mesh
    fp = m.p[:, m.facets].mean(axis=1)
    tol = 1e-9 * max(1.0, np.abs(m.p).max())
    on = np.abs(fp[2] - plane_z) < tol
    on &= np.all(np.abs(m.p[2, m.facets] - plane_z) < tol, axis=0)
    on &= m.f2t[1] < 0  # boundary faces only
    if theta_range is not None:
        th = np.arctan2(fp[1], fp[0])
        lo, hi = theta_range
        th = np.where(th < lo - 1e-9, th + 2 * np.pi, th)
        on &= (th >= lo - 1e-9) & (th <= hi + 1e-9)
    if r_range is not None:
        rf = np.hypot(fp[0], fp[1])
        on &= (rf >= r_range[0] - 1e-9) & (rf <= r_range[1] + 1e-9)
    facets = np.nonzero(on)[0]
    if facets.size == 0:
        raise ValueError(f"no boundary faces on the plane z = {plane_z}")
    fb = FacetBasis(m, ElementHex2(), facets=facets, intorder=4)
    w = np.zeros(mesh.n_nodes)
    vals = np.stack([np.asarray(fb.basis[a][0]) for a in range(len(fb.basis))], axis=0)  # (27, f, q)
    contrib = np.einsum("afq,fq->af", vals, fb.dx)
    nodes = mesh.node_of_dof[fb.element_dofs]  # (27, f)
    np.add.at(w, nodes.ravel(), contrib.ravel())
    w[np.abs(w) < 1e-12 * np.abs(w).max()] = 0.0  # off-face nodes of the 27: zero up to round-off
    return w

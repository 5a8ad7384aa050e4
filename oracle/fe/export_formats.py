"""The FE brake's matrices and mesh written as Matrix Market, ABAQUS, NASTRAN or ANSYS files.

One realisation's matrices (:func:`oracle.fe.realisation.realisation_matrices`, free DOFs, SI:
kg, N/m, N s/m, m) go out under these names (``jobname`` default ``"brake"``):

============  ===================  ==============================  ==========================
matrix        ``mtx``              ``abaqus`` (MATRIX INPUT)        ``nastran`` DMIG name
============  ===================  ==============================  ==========================
``M``         ``M.mtx``            ``brake_MASS1.mtx``             ``MASS``
``K``         ``K.mtx``            ``brake_STIF1.mtx``             ``STIF``
``K_f``       ``Kf.mtx``           ``brake_STIF_FRICTION.mtx``     ``STIFFRIC``
``C_f``       ``Cf.mtx``           ``brake_DMPV_FRICTION.mtx``     ``DMPVFRIC``
``C``         ``C.mtx``            ``brake_DMPV1.mtx``             ``DMPV``
============  ===================  ==============================  ==========================

``ansys`` (Harwell-Boeing as ``HBMAT`` writes it, :mod:`oracle.formats.ansys_mapping`):
``brake_MASS.matrix``, ``brake_STIFF.matrix``, ``brake_STIFF_FRICTION.matrix``,
``brake_DAMP_FRICTION.matrix``, ``brake_DAMP.matrix``, each with its mapping file beside it
(``brake_STIFF.mapping``: equation, node, ``UX`` ... ``ROTZ``), as ``HBMAT, ..., Mapping = YES``
writes it; the equations are our free DOFs in order.

``MASS1``, ``STIF1`` and ``DMPV1`` are the names ABAQUS's ``*MATRIX GENERATE`` gives the mass,
stiffness and viscous damping, ``STIFF``, ``MASS`` and ``DAMP`` the ``Matrx`` labels of ANSYS's
``HBMAT``; neither has a name for the friction terms, so ``_FRICTION`` is ours. ``K`` is elastic +
springs + contact; ``K_f`` already holds the friction coefficient of the realisation (``K + K_f``
is its stiffness, ``C + C_f`` its damping).

**DOF labels** (ABAQUS ``(node, dof)``, NASTRAN ``(grid, component)``, ANSYS ``(node, UX ...)``):
node label = our node index + 1 (``nodes.csv``), dof = direction + 1 (translations x, y, z: 1, 2,
3; ANSYS ``UX``, ``UY``, ``UZ``). The lumped bodies' rotation nodes (components
``calliper_rotation``, ``bracket_rotation``) carry rotations about x, y, z as dofs 4, 5, 6
(``ROTX`` ... ``ROTZ``) of their own node label. :func:`dof_labels` gives the label of each free DOF.

**Symmetry.** A matrix symmetric to assembly round-off (``|A - A^T| <= 1e-12 max |A|``: ``M``,
``K``, ``C``) is written as the lower triangle of its symmetric part ``(A + A^T) / 2``, which
differs from ``A`` by that round-off (about 1e-16 relative); any other (``K_f``) in full, with
an explicit zero at each structurally absent mirror entry (``K_f`` couples tangential rows to
normal columns only, and a file of such entries alone reads as one triangle). A matrix
without non-zero entries (``C`` without Rayleigh damping, ``C_f`` under Coulomb friction) is
written as one explicit zero on the first DOF's diagonal, so that the file exists and reads.

**Nodes, sets, elements.** ``brake.inp``: ``*NODE`` (coordinates in m), ``*NSET`` per component
of :data:`oracle.fe.model.COMPONENTS` named in upper case (``ROTOR``, ``INNER_PAD``, ...), and
``*ELEMENT, TYPE=C3D8`` per solid (``ELSET`` ``ROTOR``, ``INNER_PAD``, ``OUTER_PAD``): our
elements are 27-node quadratic hexahedra whose node order is scikit-fem's, so only their eight
corner nodes are written, in ABAQUS's C3D8 order; the mid-side, face and centre nodes are in
``*NODE`` and the sets but in no element. ``brake_grids.bdf``: ``GRID`` cards (m) and one ``SET1``
per component, set id = component index + 1 (listed in ``$`` comment lines at the top).
``brake_dmig.bdf``: every matrix as free-field DMIG (exact values). ``brake_nodes.csv`` (ANSYS):
``node,x,y,z,component`` per node (labels as in the mapping files, coordinates in m, the
component's set name in lower case), the node table ``uqbrake model dofmap --nodes`` reads; ANSYS itself would give the
nodes in an ``NBLOCK`` of a ``.cdb`` file, which is not read.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.io
import scipy.sparse as sp

from oracle.fe.model import COMPONENTS, BrakeModel
from oracle.formats.abaqus_inp import write_abaqus_inp
from oracle.formats.abaqus_matrix import write_abaqus_matrix
from oracle.formats.ansys_mapping import write_ansys_matrix
from oracle.formats.nastran_bdf import write_nastran_grids
from oracle.formats.nastran_dmig import write_dmig
from oracle.formats.nodes import NodeTable

__all__ = ["EXPORT_FORMATS", "MATRIX_KEYS", "MTX_NAMES", "ABAQUS_NAMES", "DMIG_NAMES", "ANSYS_NAMES", "SYMMETRY_RTOL",
           "dof_labels", "node_table", "hexahedron_corners", "corner_elements", "file_ready",
           "write_mtx_matrices", "write_abaqus_export", "write_nastran_export", "write_ansys_export"]

#: ``--format`` values of ``uqbrake model export``.
EXPORT_FORMATS = ("mtx", "abaqus", "nastran", "ansys")

#: The keys of :func:`oracle.fe.realisation.realisation_matrices` that are exported, in order.
MATRIX_KEYS = ("M", "K", "K_f", "C_f", "C")

#: Matrix Market file stems.
MTX_NAMES = {"M": "M", "K": "K", "K_f": "Kf", "C_f": "Cf", "C": "C"}

#: ABAQUS file suffixes (``{jobname}_{suffix}.mtx``), after ``*MATRIX GENERATE`` where it has a name.
ABAQUS_NAMES = {"M": "MASS1", "K": "STIF1", "K_f": "STIF_FRICTION", "C_f": "DMPV_FRICTION", "C": "DMPV1"}

#: DMIG matrix names in ``{jobname}_dmig.bdf``.
DMIG_NAMES = {"M": "MASS", "K": "STIF", "K_f": "STIFFRIC", "C_f": "DMPVFRIC", "C": "DMPV"}

#: ANSYS file stems (``{jobname}_{stem}.matrix`` and ``.mapping``), after ``HBMAT``'s ``Matrx`` labels.
ANSYS_NAMES = {"M": "MASS", "K": "STIFF", "K_f": "STIFF_FRICTION", "C_f": "DAMP_FRICTION", "C": "DAMP"}

#: Relative asymmetry ``max |A - A^T| / max |A|`` below which a matrix is written as one triangle.
SYMMETRY_RTOL = 1e-12


def dof_labels(model: BrakeModel) -> np.ndarray:
    """ABAQUS ``(node, dof)`` / NASTRAN ``(grid, component)`` label of each free DOF.

    Parameters
    ----------
    model : BrakeModel

    Returns
    -------
    numpy.ndarray of int64, shape (n_dof, 2)
        ``(node index + 1, direction + 1)``, the direction plus 3 on the lumped bodies' rotation
        nodes (rotations about x, y, z: dofs 4, 5, 6). Ascending by node then dof, in the free-DOF
        order of ``model.free``.
    """
    free = np.asarray(model.free, dtype=np.int64)
    node = free // 3
    rotation = np.array([COMPONENTS[c].endswith("_rotation") for c in model.node_component[node]], dtype=bool)
    return np.column_stack([node + 1, free % 3 + 1 + 3 * rotation]).astype(np.int64)


def node_table(model: BrakeModel) -> NodeTable:
    """All nodes (labels = index + 1, coordinates [m]) with one node set per non-empty component,
    named as :data:`~oracle.fe.model.COMPONENTS` in upper case."""
    ids = np.arange(1, model.n_nodes + 1, dtype=np.int64)
    comp = np.asarray(model.node_component)
    sets = {name.upper(): ids[comp == k] for k, name in enumerate(COMPONENTS) if np.any(comp == k)}
    return NodeTable(ids, np.asarray(model.coords, dtype=float), sets, {})


def hexahedron_corners(model: BrakeModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Corner nodes of the solids' hexahedra, in VTK_HEXAHEDRON (= ABAQUS C3D8) order.

    Returns
    -------
    cells : numpy.ndarray of int, shape (n_elements, 8)
        0-based node indices; rotor, inner pad, outer pad elements in turn, then the FE calliper's
        and bracket's (``calliper.model = "fe"``).
    component : numpy.ndarray of int, shape (n_elements,)
        Index into :data:`~oracle.fe.model.COMPONENTS` (0, 1, 2; 3, 4 for the FE parts).
    material : numpy.ndarray of int, shape (n_elements,)
        The mesh's element tag + 10 * component.
    """
    g = model.geometry
    offs = np.cumsum([0, g.rotor.n_nodes, g.inner_pad.n_nodes, g.outer_pad.n_nodes])
    parts = [(g.rotor, offs[0]), (g.inner_pad, offs[1]), (g.outer_pad, offs[2])]
    housing = getattr(model, "housing", None)
    if housing is not None:
        parts += [(housing.calliper, offs[3]), (housing.bracket, offs[3] + housing.calliper.n_nodes)]
    cells, comp, mat = [], [], []
    for ci, (mesh, o) in enumerate(parts):
        en = mesh.element_nodes()[:8].T + o  # vertex nodes in scikit-fem's hex order
        cells.append(en[:, [0, 2, 4, 1, 3, 6, 7, 5]])  # scikit-fem -> VTK_HEXAHEDRON order
        comp.append(np.full(en.shape[0], ci))
        mat.append(mesh.element_tags + 10 * ci)
    return np.concatenate(cells), np.concatenate(comp), np.concatenate(mat)


def corner_elements(model: BrakeModel) -> dict:
    """Element set name -> ``("C3D8", element ids (m,), node labels (m, 8))`` per solid.

    Element ids run 1, 2, ... over the rotor, inner pad and outer pad (and the FE calliper and
    bracket); node labels are node
    index + 1. Only the corner nodes of our 27-node hexahedra are given (module docstring).
    """
    cells, comp, _ = hexahedron_corners(model)
    ids = np.arange(1, len(cells) + 1, dtype=np.int64)
    return {COMPONENTS[k].upper(): ("C3D8", ids[comp == k], cells[comp == k] + 1) for k in np.unique(comp)}


def file_ready(A) -> tuple[sp.csr_matrix, bool]:
    """A matrix as written to ABAQUS and DMIG files, and whether it is written as one triangle.

    Parameters
    ----------
    A : sparse or array_like, shape (n, n)

    Returns
    -------
    matrix : scipy.sparse.csr_matrix, shape (n, n)
        ``(A + A^T) / 2`` (exactly symmetric) when ``A`` is symmetric to :data:`SYMMETRY_RTOL`;
        a matrix without non-zero entries becomes one explicit zero at ``(0, 0)``; any other is
        ``A`` with an explicit zero at ``(j, i)`` wherever ``(i, j)`` is stored and ``(j, i)``
        is not, so that its file holds the square matrix and no reader takes it for a triangle.
    symmetric : bool
    """
    A = sp.csr_matrix(A, dtype=float)
    A.eliminate_zeros()
    if A.nnz == 0:
        return sp.csr_matrix((np.zeros(1), (np.zeros(1, int), np.zeros(1, int))), shape=A.shape), True
    if abs(A - A.T).max() <= SYMMETRY_RTOL * abs(A).max():
        S = sp.csr_matrix((A + A.T) * 0.5)
        S.sort_indices()
        return S, True
    coo = A.tocoo()
    pattern = sp.csr_matrix((np.ones(coo.nnz), (coo.row, coo.col)), shape=A.shape)
    lonely = (pattern.T - pattern.T.multiply(pattern)).tocoo()  # (j, i) of entries without a mirror
    full = sp.csr_matrix((np.concatenate([coo.data, np.zeros(lonely.nnz)]),
                          (np.concatenate([coo.row, lonely.row]), np.concatenate([coo.col, lonely.col]))),
                         shape=A.shape)
    full.sort_indices()
    return full, False


def write_mtx_matrices(out: Path, model: BrakeModel, mats: dict) -> dict:
    """``M.mtx``, ``K.mtx``, ``Kf.mtx``, ``Cf.mtx``, ``C.mtx`` in ``out`` (Matrix Market, as is).

    Returns
    -------
    dict
        ``MTX_NAMES`` stem -> path written.
    """
    files = {}
    for key in MATRIX_KEYS:
        name = MTX_NAMES[key]
        p = out / f"{name}.mtx"
        scipy.io.mmwrite(str(p), sp.csr_matrix(mats[key]),
                         comment=f"uqbrake FE brake {name}, {model.n_dof} free DOFs, SI units")
        files[name] = str(p)
    return files


def write_abaqus_export(out: Path, model: BrakeModel, mats: dict, jobname: str = "brake") -> dict:
    """ABAQUS MATRIX INPUT files of the five matrices and ``{jobname}.inp`` (module docstring).

    Parameters
    ----------
    out : pathlib.Path
        Existing folder.
    model : BrakeModel
    mats : dict
        :func:`~oracle.fe.realisation.realisation_matrices` of ``model``.
    jobname : str, optional

    Returns
    -------
    dict
        ``ABAQUS_NAMES`` suffix (and ``"inp"``) -> path written.
    """
    labels = dof_labels(model)
    files = {}
    for key in MATRIX_KEYS:
        A, symmetric = file_ready(mats[key])
        p = out / f"{jobname}_{ABAQUS_NAMES[key]}.mtx"
        write_abaqus_matrix(p, A, labels, symmetric_triangle=symmetric)
        files[ABAQUS_NAMES[key]] = str(p)
    files["inp"] = str(write_abaqus_inp(out / f"{jobname}.inp", node_table(model), elements=corner_elements(model)))
    return files


def write_nastran_export(out: Path, model: BrakeModel, mats: dict, jobname: str = "brake") -> dict:
    """``{jobname}_dmig.bdf`` (free-field DMIG of the five matrices) and ``{jobname}_grids.bdf``
    (GRID and SET1 cards; module docstring).

    Returns
    -------
    dict
        ``"dmig"`` and ``"grids"`` -> path written.
    """
    labels = dof_labels(model)
    dmig = write_dmig(out / f"{jobname}_dmig.bdf", {DMIG_NAMES[k]: file_ready(mats[k])[0] for k in MATRIX_KEYS},
                      labels, style="free")
    nodes = node_table(model)
    sets = {str(COMPONENTS.index(name.lower()) + 1): ids for name, ids in nodes.node_sets.items()}
    grids = write_nastran_grids(out / f"{jobname}_grids.bdf", nodes, sets, style="free")
    legend = "".join(f"$ SET1 {sid} = {COMPONENTS[int(sid) - 1]}\n" for sid in sets)
    grids.write_text(f"$ uqbrake FE brake: GRID ids = node index + 1, coordinates in m\n{legend}"
                     + grids.read_text(encoding="ascii"), encoding="ascii")
    return {"dmig": str(dmig), "grids": str(grids)}


def write_ansys_export(out: Path, model: BrakeModel, mats: dict, jobname: str = "brake") -> dict:
    """ANSYS ``HBMAT``-style files of the five matrices and ``{jobname}_nodes.csv`` (module
    docstring): ``{jobname}_{ANSYS_NAMES}.matrix`` (Harwell-Boeing, ``RSA`` lower triangle for the
    symmetric ones, ``RUA`` for ``K_f``, 17 significant digits) with ``.mapping`` beside each.

    Returns
    -------
    dict
        ``ANSYS_NAMES`` stem -> matrix path, ``"{stem}_mapping"`` -> its mapping file, and
        ``"nodes_table"`` -> the node CSV.
    """
    labels = dof_labels(model)
    files = {}
    for key in MATRIX_KEYS:
        name = ANSYS_NAMES[key]
        A, _ = file_ready(mats[key])
        matrix, mapping = write_ansys_matrix(out / f"{jobname}_{name}.matrix", A, labels,
                                             title=f"uqbrake FE brake {name}, {model.n_dof} free DOFs, SI units",
                                             key=name[:8])
        files[name] = str(matrix)
        files[f"{name}_mapping"] = str(mapping)
    nodes = node_table(model)
    component = {int(i): name.lower() for name, ids in nodes.node_sets.items() for i in ids}
    rows = "".join(f"{i},{x!r},{y!r},{z!r},{component.get(int(i), '')}\n"
                   for i, (x, y, z) in zip(nodes.ids, nodes.xyz.tolist(), strict=True))
    table = out / f"{jobname}_nodes.csv"
    table.write_text("node,x,y,z,component\n" + rows, encoding="ascii")
    files["nodes_table"] = str(table)
    return files

"""A small FE brake for tests whose claim does not depend on the mesh size (identities to
round-off, bounds, structural checks): the coarse level with 30 deg cells around the rotor (each
pad two cells wide, 15 contact pairs) and 60 mm / 40 mm cells across radii / thicknesses, 6726
DOFs instead of the coarse mesh's 15834 (same geometry, materials, lining, contact and bodies)."""

import re
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from oracle.fe.spec import load_spec

SMALL_MESH = {"mesh.coarse.n_theta": 12, "mesh.coarse.h_radial": 0.06, "mesh.coarse.h_axial": 0.04}
#: the same mesh as ``--set`` options of the CLI
SMALL_MESH_SET = ["--set", "mesh.level=coarse", "--set", "mesh.coarse.n_theta=12",
                  "--set", "mesh.coarse.h_radial=60 mm", "--set", "mesh.coarse.h_axial=40 mm"]


def small_spec(choices=None):
    """The small brake's spec, with ``choices`` (e.g. ``{"damping.model": "none"}``) replaced."""
    return load_spec(level="coarse").replace(values=SMALL_MESH, choices=choices)


def write_small_brake(folder) -> Path:
    """The default brake with :data:`SMALL_MESH` as its coarse level, written to ``folder/brake.toml``
    (for tests of oracles, which read their model from a file); returns the path."""
    src = (Path(__file__).resolve().parents[1] / "oracle" / "fe" / "default_brake.toml").read_text()
    small = '[mesh.coarse]\nn_theta = 12\nh_radial = "60 mm"\nh_axial = "40 mm"\n\n'  # SMALL_MESH in spec units
    text, k = re.subn(r"\[mesh\.coarse\][^\[]*", small, src, count=1)
    if k != 1:
        raise AssertionError("oracle/fe/default_brake.toml has no [mesh.coarse] table")
    path = Path(folder) / "brake.toml"
    path.write_text(text)
    return path


def tied_contact(model) -> sp.csr_matrix:
    """Penalty springs ``k_i = stiffness_per_area * area_i`` between every pad node and its rotor node,
    along x, y and z [N/m], free DOFs: every contact pair tied (the parts form one body, as a
    free-free assembly check wants)."""
    p = model.pairs
    k = model.spec["contact.stiffness_per_area"] * p.area
    rows, cols, vals = [], [], []
    for P, R in ((p.pad_dof, p.rotor_dof), (p.pad_xy[:, 0], p.rotor_xy[:, 0]), (p.pad_xy[:, 1], p.rotor_xy[:, 1])):
        rows += [P, P, R, R]
        cols += [P, R, P, R]
        vals += [k, -k, -k, k]
    n = model.n_dof
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()

"""Labels, MAC rows and rotor surfaces from a run store's DOF map (``matrices`` studies).

A ``matrices`` study with ``[oracle] dof_map`` keeps ``DIR/dofmap.csv`` and ``DIR/dofmap.json``
(:mod:`uqbrake.oracles.dof_map_spec`). From them, at the rows of the records' shapes (the study's
``observation_dofs``), this module gives what our FE brake gets from its model:

* per-row component tags: the component set's name, shown by its Figure-5 code when it is one of
  the FE brake's energy groups (``top_hat`` -> ``TH``, ``inner_pad`` -> ``IP``, ...); the rotor set's
  DOFs (when ``rotor`` is given) split into ``R`` (translation along the axis, rotations about
  in-plane axes) and ``IN`` (the others), as the FE brake's rotor groups;
* the mass on those rows: the spec's ``M`` terms at the parameter medians (read through the
  store's spec: a consistent mass matrix gives the same shares as the FE brake's own; a lumped
  diagonal would not), else unit weights with a note;
* the rotor surface for ``(m, n)``: the rotor set's axial DOFs on its face of lowest axial
  coordinate, angle and radius about the axis;
* MAC rows of named sets.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uqbrake.errors import UqbrakeError
from uqbrake.modes.labels import ENERGY_GROUP_CODES, RotorSurface

__all__ = ["store_dof_map", "store_dof_map_settings", "observed_map", "component_tags", "map_rotor_surface",
           "map_mac_rows", "LabelInputs", "store_label_inputs", "NO_MAP_NOTE", "ROTOR_CODES"]

#: The one note of a matrices store without a DOF map.
NO_MAP_NOTE = ("note: no DOF map: families are not labelled by component nor rotor (m, n), and --mac-dofs takes "
               "only auto/all; give [oracle] dof_map")

#: Codes of the rotor set's out-of-plane and in-plane DOFs.
ROTOR_CODES = ("R", "IN")


def store_dof_map(root):
    """The :class:`oracle.dofmap.DofMap` kept in the run store ``root`` (``None`` when it has none)."""
    from uqbrake.inputs.dof_map_csv import read_dof_map_csv
    from uqbrake.oracles.dof_map_spec import STORE_DOF_MAP

    path = Path(root) / STORE_DOF_MAP
    return read_dof_map_csv(path) if path.is_file() else None


def store_dof_map_settings(root):
    """The :class:`uqbrake.oracles.dof_map_spec.DofMapSettings` kept in ``root`` (``None`` without)."""
    from uqbrake.oracles.dof_map_spec import STORE_DOF_MAP, STORE_DOF_MAP_SETTINGS, DofMapSettings

    path = Path(root) / STORE_DOF_MAP_SETTINGS
    if not path.is_file():
        return None
    return DofMapSettings.from_dict(json.loads(path.read_text()), str(Path(root) / STORE_DOF_MAP))


def observed_map(dofmap, observation_dofs):
    """The map of the shapes' rows: ``dofmap`` at ``observation_dofs`` (``None``: all rows).

    Raises
    ------
    UqbrakeError
        Observation DOFs beyond the map's rows.
    """
    if observation_dofs is None:
        return dofmap
    obs = np.asarray(observation_dofs, np.int64)
    if obs.size and obs.max() >= dofmap.n_dof:
        raise UqbrakeError(f"the records keep shapes at DOF {int(obs.max())}; the DOF map has {dofmap.n_dof} "
                           "rows (a store of another model?)")
    return dofmap.subset(obs)


def _out_of_plane(dof: np.ndarray, axis_index: int) -> np.ndarray:
    """Whether each dof (1..6) moves the rotor out of its plane (normal to coordinate axis ``axis_index``)."""
    d = np.asarray(dof, np.int64) - 1
    return np.where(d < 3, d == axis_index, d - 3 != axis_index)


def component_tags(dm, settings) -> tuple[np.ndarray, tuple]:
    """Component tag of each row of ``dm`` (module docstring) and the tags in use, in order.

    Returns
    -------
    tags : ndarray of str (object), shape (n_dof,)
    codes : tuple of str
        Every tag that may appear: the shown names of ``settings.components``, the rotor codes,
        and :data:`oracle.dofmap.UNASSIGNED`.
    """
    from oracle.dofmap import UNASSIGNED

    names = dm.component_names(list(settings.components))
    tags = np.array([ENERGY_GROUP_CODES.get(n, n) for n in names], dtype=object)
    codes = [ENERGY_GROUP_CODES.get(n, n) for n in settings.components]
    rot = settings.rotor
    if rot is not None and rot.set in settings.components:
        sel = names == rot.set
        tags[sel] = np.where(_out_of_plane(dm.dof[sel], rot.axis_index), ROTOR_CODES[0], ROTOR_CODES[1])
        codes = [c for c in codes if c != ENERGY_GROUP_CODES.get(rot.set, rot.set)] + list(ROTOR_CODES)
    codes = list(dict.fromkeys([*codes, UNASSIGNED]))
    return tags, tuple(codes)


def map_rotor_surface(dm, rotor, *, rtol: float = 1e-6) -> RotorSurface:
    """Rotor-face axial DOFs among the rows of ``dm`` (generalising ``fe_rotor_surface`` to any
    coordinate axis and centre).

    The rotor set's rows of the axial translation DOF are kept when their axial coordinate
    ``(x - center) . axis`` is within ``rtol`` times the rotor's largest radius of the lowest one;
    angle and radius are those of the node in the plane normal to the axis.

    Raises
    ------
    ValueError
        Fewer than 3 such rows.
    """
    from uqbrake.modes.labels import polar_coordinates

    k = rotor.axis_index
    rows = dm.rows_of(rotor.set, dofs=[k + 1])
    xyz = dm.dof_xyz()[rows] - np.asarray(rotor.center, float)
    s = xyz @ np.asarray(rotor.axis, float)
    theta, radius = polar_coordinates(xyz, axis=k)
    if rows.size:
        keep = np.abs(s - s.min()) <= rtol * max(float(radius.max()), 1e-300)
        rows, theta, radius = rows[keep], theta[keep], radius[keep]
    if rows.size < 3:
        raise ValueError(f"only {rows.size} rotor-face axial DOFs of set {rotor.set!r} are observed; need at "
                         "least 3 on a ring")
    return RotorSurface(rows, theta, radius)


def map_mac_rows(dm, sets) -> tuple:
    """Rows of ``dm`` whose node is in any of the node ``sets``.

    Raises
    ------
    UqbrakeError
        An unknown set name (the map's listed), or no row observed in them.
    """
    from oracle.dofmap import DofMapError

    try:
        rows = dm.rows_of(list(sets))
    except DofMapError as exc:
        raise UqbrakeError(f"--mac-dofs {','.join(sets)}: {exc}") from None
    if rows.size == 0:
        raise UqbrakeError(f"--mac-dofs {','.join(sets)}: no observed DOF lies in these sets; expected sets with "
                           "observed DOFs ([output] observation_dofs)")
    return tuple(int(r) for r in rows)


def _store_spec(root):
    from uqbrake.run.store import RunStore
    from uqbrake.study.spec import SpecError, load_spec

    src = RunStore.read(root).manifest().get("spec_source")
    if not src or not Path(src).is_file():
        return None
    try:
        return load_spec(src)
    except (SpecError, FileNotFoundError, ValueError):
        return None


def _median_mass(spec, observation_dofs):
    """The spec's ``M`` terms at the parameter medians, at the observation rows (scipy sparse)."""
    from uqbrake.inputs.expressions import evaluate_expression, parse_expression
    from uqbrake.oracles import build_oracle
    from uqbrake.oracles.matrices import load_matrix

    orc = build_oracle(spec)
    params = spec.medians()
    M = sum(evaluate_expression(parse_expression(scale), params) * load_matrix(path)
            for path, scale in orc.terms["M"])
    M = M.tocsr()
    if observation_dofs is None:
        return M
    obs = np.asarray(observation_dofs, np.int64)
    return M[obs][:, obs]


@dataclass(frozen=True)
class LabelInputs:
    """What :func:`uqbrake.analysis.occurrence.family_labels` needs from a store's DOF map.

    Attributes
    ----------
    components : ndarray of str or None
        Tag of each shape row (``None``: no map).
    codes : tuple of str
    mass : scipy.sparse matrix or None
        Mass on the shape rows (``None``: unit weights).
    surface : RotorSurface or None
    notes : tuple of str
        One line per thing not available.
    """

    components: object = None
    codes: tuple = ()
    mass: object = None
    surface: RotorSurface | None = None
    notes: tuple = ()


def store_label_inputs(root, observation_dofs, *, spec=None, rotor_mn: bool = True) -> LabelInputs:
    """:class:`LabelInputs` of the run store ``root`` whose records keep shapes at ``observation_dofs``.

    Without ``DIR/dofmap.csv``: no tags and the note :data:`NO_MAP_NOTE`. ``spec`` (default: the
    store's spec source, when readable) gives the mass; without it the shares use unit weights
    and a note says so.
    """
    dm = store_dof_map(root)
    settings = store_dof_map_settings(root)
    if dm is None or settings is None:
        return LabelInputs(notes=(NO_MAP_NOTE,))
    dm = observed_map(dm, observation_dofs)
    tags, codes = component_tags(dm, settings)
    notes = []
    spec = spec if spec is not None else _store_spec(root)
    mass = None
    if spec is not None and spec.oracle.name == "matrices":
        mass = _median_mass(spec, observation_dofs)
    else:
        notes.append(f"note: {root}: the study spec is not readable: component energy shares use unit weights, "
                     "not the mass matrix")
    surface = None
    if rotor_mn and settings.rotor is not None:
        surface = map_rotor_surface(dm, settings.rotor)
    elif rotor_mn:
        notes.append("note: no [oracle] rotor in the spec: families get no rotor (m, n)")
    return LabelInputs(tags, codes, mass, surface, tuple(notes))

"""Mode shapes of the unstable tracked families as VTU files (``uqbrake track DIR --vtu FOLDER``).

For each family unstable in some realisation, the shape written is that of its *median
realisation*: among the realisations in which it is unstable, the one whose frequency is nearest
the median of their frequencies (ties: the first in tracking order), with its growth rate. The
nodes are those of the store's DOF map (``matrices`` studies with ``dof_map``) or of the FE
brake's (``fe_brake`` studies, :func:`oracle.dofmap.from_brake_model`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np

__all__ = ["median_family_rows", "store_shape_map", "write_family_vtus"]


def median_family_rows(tracking, realisations=None, rows=None) -> list:
    """``(family, realisation id, mode, frequency_hz, real_part)`` of each unstable family's median
    realisation (module docstring), by family; among ``realisations`` (ids) only, when given.
    ``rows``: the tracking's :meth:`family_rows`, if already at hand."""
    fr = tracking.family_rows() if rows is None else rows
    fr = fr[fr["unstable"].astype(bool)]
    if realisations is not None:
        fr = fr[fr["realisation"].isin(set(realisations))]
    out = []
    for fam, g in fr.groupby("family", sort=True):
        f = g["frequency_hz"].to_numpy(float)
        k = int(np.argmin(np.abs(f - np.median(f))))
        row = g.iloc[k]
        out.append((int(fam), row["realisation"], int(row["mode"]), float(row["frequency_hz"]),
                    float(row["real_part"])))
    return out


def store_shape_map(root, spec=None):
    """``(dofmap, components)`` the stored shapes of a run store live on: the store's copy of its
    DOF map (``matrices`` studies with ``dof_map``) with its component sets, else the FE brake's
    (``fe_brake`` studies, :func:`oracle.dofmap.from_brake_model`, :data:`oracle.dofmap.BRAKE_COMPONENTS`);
    ``None`` for a store with neither."""
    from uqbrake.analysis.dof_labels import store_dof_map, store_dof_map_settings

    dm = store_dof_map(root)
    if dm is not None:
        settings = store_dof_map_settings(root)
        return dm, (list(settings.components) if settings is not None else None)
    if spec is None:
        from uqbrake.analysis.study import load_store_spec

        spec = load_store_spec(root)
    if spec is None or spec.oracle.name != "fe_brake":
        return None
    from oracle.dofmap import BRAKE_COMPONENTS, from_brake_model
    from uqbrake.oracles import build_oracle

    orc = build_oracle(spec)
    return from_brake_model(orc.model()), list(BRAKE_COMPONENTS)


def write_family_vtus(folder, tracking, reals: Mapping, dofmap, *, components=None, families=None) -> list:
    """Write ``FOLDER/family_{F}.vtu`` (and its ``.modes.csv``) per unstable family.

    Parameters
    ----------
    folder : path
        Created when missing.
    tracking : TrackingResult
    reals : mapping realisation id -> record (``mode_shapes``, ``observation_dofs``)
    dofmap : oracle.dofmap.DofMap
        The full map of the model (the records' ``observation_dofs`` index its rows).
    components : sequence of str, optional
        Component sets for the ``component`` point data.
    families : collection of int, optional
        Only these (default every unstable family).

    Returns
    -------
    list of pathlib.Path
        The files written, by family.
    """
    from oracle.shapes_vtu import write_modes_vtu

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for fam, rid, mode, freq, real in median_family_rows(tracking):
        if families is not None and fam not in families:
            continue
        rec = reals[rid]
        path = folder / f"family_{fam}.vtu"
        write_modes_vtu(path, dofmap, np.asarray(rec.mode_shapes)[:, [mode]], [freq], [real],
                        rows=rec.observation_dofs, components=components)
        paths.append(path)
    return paths

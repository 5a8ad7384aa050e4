"""Spec-level entry points of the FE brake: info, CEA summary as JSON, matrix and mesh export.

These are the library functions behind ``uqbrake model info|export`` and ``uqbrake cea --model``.
Overrides are ``name -> value`` where ``name`` is a realisation parameter
(:data:`~oracle.fe.realisation.PARAMETERS`, SI or a string with units) or a spec field
(``"rotor.outer_radius"``, ``"mesh.level"``, ``"damping.model"``, ...).

Models are built once per process by :func:`load_model`, the one FE model cache (bounded, keyed
by the spec's path and content); the study oracles of ``uqbrake`` take their models from it too.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import json
import time
from pathlib import Path
from typing import Mapping

import numpy as np
from oracle.fe.export_formats import (EXPORT_FORMATS, hexahedron_corners, write_abaqus_export, write_ansys_export,
                                      write_mtx_matrices, write_nastran_export)
from oracle.fe.model import COMPONENTS, ENERGY_GROUPS, BrakeModel, build_model
from oracle.fe.realisation import PARAMETERS, evaluate, realisation_matrices
from oracle.fe.spec import CHOICES, SCHEMA, BrakeSpec, load_spec
from oracle.fe.units import quantity

__all__ = ["split_overrides", "load_model", "model_key", "clear_model_cache", "component_dofs", "model_info",
           "model_cea", "export_model", "export_modes_vtu", "PARAMETER_DIMENSIONS", "MODEL_CACHE_SIZE"]

#: SI dimension of each realisation parameter (for values given with units)
PARAMETER_DIMENSIONS = {"mu_c": "1", "mu_s": "1", "mu_k": "1", "v_s": "m/s", "sigma0": "1/m", "sigma1": "s/m",
                        "sigma2": "s/m", "E_x": "Pa", "E_z": "Pa", "G_xz": "Pa", "pressure": "Pa", "speed": "m/s"}

#: FE brake models kept per process (least recently used dropped first): a default-level model
#: holds hundreds of MB, and a study needs one.
MODEL_CACHE_SIZE = 2


def _value(v, dim, name):
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return quantity(v, dim, name)
    return float(v)


def split_overrides(spec: BrakeSpec, overrides: Mapping | None) -> tuple[BrakeSpec, dict]:
    """Apply spec-field overrides and return ``(spec, realisation params)``."""
    fields = {f"{s}.{f}": d for s, fs in SCHEMA.items() for f, d in fs.items()}
    values, choices, params, level = {}, {}, {}, None
    for name, v in (overrides or {}).items():
        if name in PARAMETERS:
            params[name] = _value(v, PARAMETER_DIMENSIONS[name], name)
        elif name in fields:
            values[name] = _value(v, fields[name], name)
        elif name == "mesh.level":
            level = str(v)
        elif name in CHOICES:
            choices[name] = str(v)
        else:
            raise ValueError(f"unknown override {name!r}: expected a parameter ({', '.join(PARAMETERS)}) "
                             f"or a spec field such as 'rotor.outer_radius' or 'mesh.level'")
    if values or choices or level:
        spec = spec.replace(level=level, values=values, choices=choices)
    return spec, params


def model_key(spec: BrakeSpec) -> tuple[str, str]:
    """Cache key of a spec's model: ``(source, SHA-256 of its values, choices and tables)``.

    The source is the spec file's path; the digest covers its content as read (and any overrides),
    the mesh level (``choices["mesh.level"]``) included.
    """
    payload = json.dumps({"values": sorted(spec.values.items()), "choices": sorted(spec.choices.items()),
                          "tables": sorted((k, list(v)) for k, v in spec.tables.items())})
    return spec.source, hashlib.sha256(payload.encode()).hexdigest()


class _Keyed:
    """A spec as an argument of the cached builder: hashed and compared by :func:`model_key`."""

    __slots__ = ("key", "spec", "builder")

    def __init__(self, spec: BrakeSpec, builder=None):
        self.key = model_key(spec)
        self.spec = spec
        self.builder = build_model if builder is None else builder

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other) -> bool:
        return isinstance(other, _Keyed) and other.key == self.key


@functools.lru_cache(maxsize=MODEL_CACHE_SIZE)
def _cached_model(keyed: _Keyed) -> BrakeModel:
    return keyed.builder(keyed.spec)


def load_model(spec: BrakeSpec, builder=None) -> BrakeModel:
    """The model of ``spec``, built once per process: the one FE model cache.

    Keyed by :func:`model_key` (the spec's path and a hash of its content and mesh level), it
    holds at most :data:`MODEL_CACHE_SIZE` models, dropping the least recently used; the study
    oracles (``uqbrake.oracles``) take their models from here too. Callers must not modify the
    returned model beyond its own ``cache`` of derived quantities.

    Parameters
    ----------
    spec : BrakeSpec
    builder : callable, optional
        ``builder(spec) -> BrakeModel`` used on a miss (default :func:`~oracle.fe.model.build_model`;
        the on-disk warm cache of ``uqbrake`` passes one that loads a stored model). The key does
        not include it: whichever call misses first decides where the process's model comes from.
    """
    return _cached_model(_Keyed(spec, builder))


def clear_model_cache() -> None:
    """Drop every cached model (:func:`load_model`)."""
    _cached_model.cache_clear()


def component_dofs(m: BrakeModel) -> dict:
    """Free DOFs per component of :data:`oracle.fe.model.COMPONENTS` (a lumped body's rotations
    counted with the body; empty components left out)."""
    counts = np.bincount(m.node_component[m.free // 3], minlength=len(COMPONENTS))
    out: dict = {}
    for name, c in zip(COMPONENTS, counts, strict=True):
        body = name.removesuffix("_rotation")
        out[body] = out.get(body, 0) + int(c)
    return {k: v for k, v in out.items() if v}


def model_info(spec_path=None, overrides: Mapping | None = None) -> dict:
    """DOFs (all and per component), elements, nodes, component masses [kg] and volumes [m^3] of a
    spec's model."""
    spec, _ = split_overrides(load_spec(spec_path), overrides)
    m = load_model(spec)
    g = m.geometry
    return {
        "spec": spec.source,
        "level": spec.level,
        "n_dof": m.n_dof,
        "n_nodes": m.n_nodes,
        "n_clamped_dof": int(3 * m.n_nodes - m.n_dof),
        "calliper_model": spec.choice("calliper.model"),
        "elements": {"rotor": g.rotor.n_elements, "inner_pad": g.inner_pad.n_elements,
                     "outer_pad": g.outer_pad.n_elements,
                     **({} if m.housing is None else {"calliper": m.housing.calliper.n_elements,
                                                      "bracket": m.housing.bracket.n_elements})},
        "dofs": component_dofs(m),
        "element_type": "27-node hexahedron (Hex27), quadratic geometry",
        "contact_pairs": m.pairs.n,
        "observation_dofs": int(m.observation_dofs.size),
        "lining_arc_deg": float(np.degrees(g.lining_arc)),
        "loaded_area_m2": [float(a) for a in m.loaded_area],
        "masses_kg": dict(m.masses),
        "volumes_m3": dict(m.volumes),
        "timings_s": dict(m.timings),
    }


def model_cea(spec_path=None, overrides: Mapping | None = None, *, roughness=None, method: str = "projection",
              fmin: float | None = None, fmax: float | None = None, basis: str = "realisation",
              on_result=None) -> dict:
    """CEA of a spec's model as JSON-ready dict.

    Keys are those of the matrices route (``n_dof``, ``method``, ``eigenvalues`` with ``freq_hz``,
    ``real`` [1/s], ``imag`` [rad/s], ``damping_ratio``, ``unstable``, ``residual``; ``n_unstable``,
    ``unstable_tol``, ``timings``, ``inputs``, ``diagnostics``) plus, per eigenvalue,
    ``energy_fractions`` (group -> share of kinetic energy) and ``dominant`` (the largest group),
    and a top-level ``contact`` summary.

    Parameters
    ----------
    spec_path : str or Path, optional
        Model spec (default: the shipped default spec).
    overrides : mapping, optional
        See :func:`split_overrides`.
    roughness : array_like, optional
        Lining-surface heights [m], one per contact pair.
    method, fmin, fmax, basis
        As :func:`oracle.fe.realisation.evaluate`.
    on_result : callable, optional
        ``on_result(model, result)`` receives the model and its :class:`oracle.cea.CEAResult`
        (e.g. to write the mode shapes).
    """
    t0 = time.perf_counter()
    spec, params = split_overrides(load_spec(spec_path), overrides)
    m = load_model(spec)
    t_build = time.perf_counter() - t0
    res, ex = evaluate(m, params, roughness, method=method, fmin=fmin, fmax=fmax, basis=basis)
    if on_result is not None:
        on_result(m, res)
    d = res.to_dict()
    for e, frac, dom in zip(d["eigenvalues"], ex["energy_fractions"], ex["dominant"], strict=True):
        e["energy_fractions"] = {g: float(x) for g, x in zip(ENERGY_GROUPS, frac, strict=True)}
        e["dominant"] = dom
    st = ex["contact"]
    diag = {k: v for k, v in res.diagnostics.items() if not k.startswith("t_") and k != "basis"}
    return {
        "n_dof": int(m.n_dof),
        "method": res.method,
        "eigenvalues": d["eigenvalues"],
        "n_unstable": int(np.count_nonzero(res.unstable)),
        "unstable_tol": float(res.unstable_tol),
        "timings": {"build_s": t_build, **ex["timings"]},
        "inputs": {"spec": spec.source, "level": spec.level, "params": ex["params"], "basis": basis,
                   "roughness": None if roughness is None else "given"},
        "diagnostics": {k: (float(v) if isinstance(v, (np.floating, float)) else v) for k, v in diag.items()},
        "contact": {"fraction": st.contact_fraction, "iterations": st.iterations,
                    "total_force_n": st.total_force, "equilibrium_error": float(st.equilibrium_error.max())},
    }


def export_model(spec_path=None, out_dir=".", overrides: Mapping | None = None, roughness=None, *,
                 format: str = "mtx", jobname: str = "brake") -> dict:
    """Write the realisation's matrices and mesh to ``out_dir``.

    Parameters
    ----------
    spec_path : str or Path, optional
        Model spec (default: the shipped default spec).
    out_dir : str or Path
        Created if missing.
    overrides : mapping, optional
        See :func:`split_overrides`.
    roughness : array_like, optional
        Lining-surface heights [m], one per contact pair.
    format : {"mtx", "abaqus", "nastran", "ansys"}
        ``"mtx"``: ``M.mtx``, ``K.mtx`` (elastic + springs + contact, symmetric), ``Kf.mtx``,
        ``Cf.mtx``, ``C.mtx`` (Rayleigh or zero: modal damping lives in the modal basis only).
        ``"abaqus"``: the same matrices as ABAQUS MATRIX INPUT files ``{jobname}_MASS1.mtx``,
        ``_STIF1``, ``_STIF_FRICTION``, ``_DMPV_FRICTION``, ``_DMPV1`` and ``{jobname}.inp``
        (nodes, component sets, C3D8 corner elements). ``"nastran"``: ``{jobname}_dmig.bdf``
        (DMIG ``MASS``, ``STIF``, ``STIFFRIC``, ``DMPVFRIC``, ``DMPV``) and ``{jobname}_grids.bdf``
        (GRID, SET1). ``"ansys"``: Harwell-Boeing files as ANSYS's ``HBMAT`` writes them,
        ``{jobname}_MASS.matrix``, ``_STIFF``, ``_STIFF_FRICTION``, ``_DAMP_FRICTION``, ``_DAMP``,
        each with its ``.mapping`` file, and ``{jobname}_nodes.csv`` (node, x, y, z, component).
        Labels, units and symmetry: :mod:`oracle.fe.export_formats`.
    jobname : str, optional
        Stem of the ABAQUS, NASTRAN and ANSYS file names.

    Every format also writes ``nodes.csv`` (node, component, x, y, z [m]), ``dofs.csv`` (free
    DOF index, node, direction, component) and ``mesh.vtu`` (hexahedra with ``component`` and
    ``material`` cell tags).

    Returns
    -------
    dict
        Paths written (``files``), ``n_dof``, ``n_nodes``, ``contact_fraction`` and ``format``.
    """
    import meshio

    if format not in EXPORT_FORMATS:
        raise ValueError(f"export format {format!r}; expected one of {', '.join(EXPORT_FORMATS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    spec, params = split_overrides(load_spec(spec_path), overrides)
    m = load_model(spec)
    mats = realisation_matrices(m, params, roughness)
    writers = {"mtx": lambda: write_mtx_matrices(out, m, mats),
               "abaqus": lambda: write_abaqus_export(out, m, mats, jobname),
               "nastran": lambda: write_nastran_export(out, m, mats, jobname),
               "ansys": lambda: write_ansys_export(out, m, mats, jobname)}
    files = writers[format]()
    with open(out / "nodes.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["node", "component", "x_m", "y_m", "z_m"])
        for k in range(m.n_nodes):
            w.writerow([k, COMPONENTS[m.node_component[k]], *(f"{c:.9g}" for c in m.coords[k])])
    with open(out / "dofs.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["dof", "node", "direction", "component", "energy_group"])
        for i, a in enumerate(m.free):
            node = a // 3
            comp = COMPONENTS[m.node_component[node]]
            # the lumped bodies' rotation nodes carry rotations [rad] about x, y, z, not translations
            axis = ("rx", "ry", "rz") if comp.endswith("_rotation") else ("x", "y", "z")
            w.writerow([i, node, axis[a % 3], comp, ENERGY_GROUPS[m.dof_group[i]]])
    cells, comp, mat = hexahedron_corners(m)
    meshio.write(str(out / "mesh.vtu"), meshio.Mesh(m.coords, [("hexahedron", cells)],
                                                    cell_data={"component": [comp], "material": [mat]}))
    files.update({"nodes": str(out / "nodes.csv"), "dofs": str(out / "dofs.csv"), "mesh": str(out / "mesh.vtu")})
    return {"files": files, "n_dof": m.n_dof, "n_nodes": m.n_nodes, "format": format,
            "contact_fraction": mats["contact"].contact_fraction}


def export_modes_vtu(model: BrakeModel, X: np.ndarray, path, labels=None) -> str:
    """Write complex mode shapes (real and imaginary parts) on the solid mesh as VTU.

    Parameters
    ----------
    model : BrakeModel
    X : ndarray of complex, shape (n_free, k)
        Full mode shapes (``evaluate(..., full_shapes=True)``).
    path : str or Path
    labels : list of str, optional
        Names of the modes (default ``mode_0``, ...).
    """
    import meshio

    cells, comp, mat = hexahedron_corners(model)
    n_solid = model.geometry.rotor.n_nodes + model.geometry.inner_pad.n_nodes + model.geometry.outer_pad.n_nodes
    if model.housing is not None:  # the FE calliper and bracket follow the pads
        n_solid += model.housing.calliper.n_nodes + model.housing.bracket.n_nodes
    point_data = {}
    labels = labels or [f"mode_{j}" for j in range(X.shape[1])]
    for j, lab in enumerate(labels):
        full = np.zeros(3 * model.n_nodes, complex)
        full[model.free] = X[:, j]
        U = full.reshape(-1, 3)[:n_solid]
        point_data[f"{lab}_real"] = U.real
        point_data[f"{lab}_imag"] = U.imag
    meshio.write(str(path), meshio.Mesh(model.coords[:n_solid], [("hexahedron", cells)], point_data=point_data,
                                        cell_data={"component": [comp], "material": [mat]}))
    return str(path)

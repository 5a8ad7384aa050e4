"""``uqbrake model info|export``: facts and exported matrices of an FE brake model spec (a thin layer
over :mod:`oracle.fe.service`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from uqbrake.cli import CLIError
from uqbrake.cli.output import STDOUT, add_json_option, check_json_target, summary_stream, write_json

#: ``--format`` choices of ``model export`` (as :data:`oracle.fe.export_formats.EXPORT_FORMATS`).
EXPORT_FORMATS = ("mtx", "abaqus", "nastran", "ansys")

__all__ = ["add_parser", "run_info", "run_export", "run_dofmap", "parse_sets", "factorisation_info"]

_DESCRIPTION = """\
Facts and matrices of the FE disc-brake model described by a spec (TOML with units; the shipped
default is oracle/fe/default_brake.toml, use DEFAULT for it).

  info    DOFs, elements, contact pairs, component masses [kg] and volumes [m^3]
  export  M.mtx, K.mtx (elastic + springs + contact, symmetric part), Kf.mtx (friction stiffness),
          Cf.mtx (friction damping), C.mtx (Rayleigh damping or zero: modal-table damping lives
          in the modal basis only), nodes.csv, dofs.csv (free DOF -> node, direction, component)
          and mesh.vtu (hexahedra with component/material tags, for ParaView).
          --format abaqus: the same matrices as ABAQUS MATRIX INPUT files brake_MASS1.mtx (M),
          brake_STIF1.mtx (K), brake_STIF_FRICTION.mtx (Kf), brake_DMPV_FRICTION.mtx (Cf),
          brake_DMPV1.mtx (C) and brake.inp (*NODE in m, *NSET per component, C3D8 corner
          elements); --format nastran: brake_dmig.bdf (free-field DMIG MASS, STIF, STIFFRIC,
          DMPVFRIC, DMPV) and brake_grids.bdf (GRID in m, SET1 per component); --format ansys:
          Harwell-Boeing files as ANSYS HBMAT writes them, brake_MASS.matrix, brake_STIFF.matrix,
          brake_STIFF_FRICTION.matrix, brake_DAMP_FRICTION.matrix, brake_DAMP.matrix, each with
          its .mapping file (equation, node, UX..ROTZ), and brake_nodes.csv (node,x,y,z,component).
          DOF labels: node = node index + 1, dof = direction + 1 (rotation nodes of the lumped
          bodies: dofs 4-6). SI units: kg, N/m, N s/m, m.
  dofmap  the DOF map of any model's ABAQUS MATRIX INPUT / DMIG / ANSYS Harwell-Boeing (+ .mapping)
          files and its .inp, bulk data or node CSV (node,x,y,z[,component]): node,dof,x,y,z,component
          per matrix row (ABAQUS set names in lower case), for the matrices oracle's dof_map
          (labels, (m, n), MAC sets, VTU shapes)

--set NAME=VALUE (repeatable) overrides a realisation parameter (mu_c, mu_s, mu_k, v_s, E_x, E_z,
G_xz, pressure, speed; SI numbers or strings with units such as '3 GPa') or a spec field such as
mesh.level=coarse or rotor.outer_radius='165 mm'.
"""


def parse_sets(items) -> dict:
    """``["a=1", "b=3 GPa"]`` -> ``{"a": "1", "b": "3 GPa"}`` (values converted downstream)."""
    out = {}
    for it in items or ():
        name, sep, value = it.partition("=")
        if not sep or not name.strip():
            raise CLIError(f"--set expects NAME=VALUE, got {it!r}")
        out[name.strip()] = value.strip()
    return out


def _spec_path(arg: str):
    return None if arg.lower() == "default" else arg  # "default" or "DEFAULT": the shipped spec


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``model`` sub-command with its ``info``, ``export`` and ``dofmap`` actions."""
    p = subparsers.add_parser("model", help="facts and exported matrices of an FE brake model spec",
                              description=_DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="action", metavar="ACTION")
    pi = sub.add_parser("info", help="DOFs, elements, masses and volumes")
    pi.add_argument("spec", metavar="SPEC", help="model spec TOML (DEFAULT: the shipped default)")
    pi.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    add_json_option(pi, bare=True, what="the facts", text="the text summary is then not printed")
    pi.set_defaults(func=run_info)
    pe = sub.add_parser("export", help="matrices (Matrix Market, ABAQUS, NASTRAN or ANSYS), node/DOF tables "
                                       "(.csv) and the mesh (.vtu)")
    pe.add_argument("spec", metavar="SPEC", help="model spec TOML (DEFAULT: the shipped default)")
    pe.add_argument("--out", required=True, metavar="DIR", help="output folder (created)")
    pe.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    add_json_option(pe, what="the list of files written and the model's size")
    pe.add_argument("--format", choices=EXPORT_FORMATS, default="mtx",
                    help="matrix files: Matrix Market (default), ABAQUS MATRIX INPUT + .inp, NASTRAN DMIG + GRID, "
                         "or ANSYS Harwell-Boeing + .mapping + node CSV")
    pe.set_defaults(func=run_export)
    pd = sub.add_parser("dofmap", help="a DOF map (node,dof,x,y,z,component CSV) from ABAQUS, NASTRAN or ANSYS files")
    pd.add_argument("matrices", nargs="+", metavar="MATRIX",
                    help="ABAQUS MATRIX INPUT, DMIG or ANSYS Harwell-Boeing files (with their .mapping) of the "
                         "model (their DOF labels give the rows)")
    pd.add_argument("--nodes", required=True, metavar="FILE",
                    help="ABAQUS .inp, NASTRAN bulk data (.bdf, .dat) or a node CSV (node,x,y,z[,component])")
    pd.add_argument("--out", required=True, metavar="CSV", help="the DOF map to write")
    pd.set_defaults(func=run_dofmap)
    p.set_defaults(func=lambda args: p.error("expected an action, one of info, export, dofmap"))
    return p


def _call(fn, *a, **k):
    try:
        return fn(*a, **k)
    except KeyError as exc:
        raise CLIError(str(exc.args[0]) if exc.args else str(exc)) from None
    except (ValueError, FileNotFoundError) as exc:
        raise CLIError(str(exc)) from None


def run_info(args) -> int:
    from oracle.fe.service import model_info

    sets = _check_spec(args)
    check_json_target(args.json_out)
    info = _call(model_info, _spec_path(args.spec), sets)
    info["factorisation"] = factorisation_info()
    if args.json_out is not None:
        write_json(info, args.json_out)
        if args.json_out == STDOUT:
            return 0
    print(f"spec {info['spec']} (level {info['level']}): {info['n_dof']} free DOFs, {info['n_nodes']} nodes, "
          f"{info['contact_pairs']} contact pairs")
    print(f"calliper and bracket: {info['calliper_model']}")
    print("elements: " + ", ".join(f"{k} {v}" for k, v in info["elements"].items()) + f" ({info['element_type']})")
    print("free DOFs: " + ", ".join(f"{k} {v}" for k, v in info["dofs"].items()))
    print("masses [kg]: " + ", ".join(f"{k} {v:.4g}" for k, v in info["masses_kg"].items()))
    print("volumes [m^3]: " + ", ".join(f"{k} {v:.4g}" for k, v in info["volumes_m3"].items()))
    print("sparse factorisation: " + info["factorisation"]["line"])
    return 0


def factorisation_info() -> dict:
    """Which sparse factorisation this machine gives the FE oracle, and with which BLAS.

    Returns
    -------
    dict
        ``backend`` (``"cholmod"`` or ``"superlu"``), ``blas`` (:func:`oracle.factorize.cholmod_blas`)
        and ``line``, one sentence for the summary (with the fix where CHOLMOD is missing or runs
        on the reference BLAS).
    """
    from oracle.factorize import cholmod_available, cholmod_blas

    if not cholmod_available():
        return {"backend": "superlu", "blas": None,
                "line": "SuperLU (CHOLMOD is faster: apt-get install libsuitesparse-dev libopenblas-dev, "
                        "then pip install 'uqbrake[fast]')"}
    blas = cholmod_blas()
    if blas is None:
        line = "CHOLMOD (its BLAS library not found in the process's memory map)"
    elif blas["reference"]:
        line = (f"CHOLMOD with the reference BLAS {blas['library']}: 3-6x slower than with OpenBLAS; "
                "apt-get install libopenblas-dev")
    else:
        line = f"CHOLMOD with {blas['library']}"
    return {"backend": "cholmod", "blas": blas, "line": line}


def _check_spec(args) -> dict:
    """The spec file and the ``--set`` overrides, read and applied before any model is built or
    folder made; returns the overrides."""
    from oracle.fe.service import split_overrides
    from oracle.fe.spec import load_spec

    path = _spec_path(args.spec)
    if path is not None and not Path(path).is_file():
        raise CLIError(f"{path}: no such file; expected a model spec TOML (or DEFAULT for the shipped one)")
    sets = parse_sets(args.set)
    _call(lambda: split_overrides(load_spec(path), sets))
    return sets


def run_export(args) -> int:
    from oracle.fe.service import export_model

    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise CLIError(f"--out {args.out}: is a file; expected a folder (created if missing)")
    sets = _check_spec(args)
    check_json_target(args.json_out)
    out = _call(export_model, _spec_path(args.spec), args.out, sets, format=args.format)
    if args.json_out is not None:
        write_json(out, args.json_out)
    stream = summary_stream(args.json_out)
    print(f"wrote {len(out['files'])} {args.format} files for {out['n_dof']} free DOFs to {args.out} "
          f"(contact fraction {out['contact_fraction']:.3f})", file=stream)
    for k, v in out["files"].items():
        print(f"  {k}: {v}", file=stream)
    return 0


def run_dofmap(args) -> int:
    """``uqbrake model dofmap``: the DOF map of a user's labelled matrices and node file, as CSV."""
    from uqbrake.inputs.dof_map_csv import write_dof_map_csv
    from uqbrake.inputs.dof_map_files import dof_map_from_files
    from uqbrake.run.preflight import check_out_file

    check_out_file(args.out, option="--out")
    dm = dof_map_from_files(args.matrices, args.nodes)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_dof_map_csv(args.out, dm)
    print(f"wrote the DOF map of {dm.n_dof} DOFs on {dm.node_ids.size} nodes, sets {sorted(dm.sets)} -> {args.out}")
    return 0

"""``uqbrake track``: group the modes of run stores into tracked families (MAC tracker)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from uqbrake.cli import CLIError
from uqbrake.cli.output import add_json_option, check_json_target, summary_stream, write_json

__all__ = ["add_parser", "run", "add_tracker_options", "family_records", "tracker_settings", "read_studies", "MAC_DOFS"]

#: fixed choices of ``--mac-dofs`` (stores with a DOF map also take its set names)
MAC_DOFS = ("auto", "all", "rotor")


def add_tracker_options(p: argparse.ArgumentParser) -> None:
    """Tracker options shared by ``track`` and ``analyze``."""
    from uqbrake.modes.tracking import TrackerSettings

    d = TrackerSettings()
    p.add_argument("--strategy", choices=("reference", "continuation"), default=d.strategy,
                   help="candidates: the reference's modes, or the nearest tracked realisation in parameter "
                        f"space (one store only; follows veering branches) (default {d.strategy})")
    p.add_argument("--mac-threshold", type=float, default=d.mac_threshold,
                   help=f"below this MAC a mode starts a new family (default {d.mac_threshold})")
    p.add_argument("--freq-weight", type=float, default=d.freq_weight,
                   help=f"weight of the relative frequency distance in the assignment cost (default {d.freq_weight})")
    p.add_argument("--coupling-mac", type=float, default=d.coupling_mac,
                   help=f"mutual MAC of a coalescing (mode-coupling) pair (default {d.coupling_mac})")
    p.add_argument("--coupling-rtol", type=float, default=d.coupling_rtol,
                   help=f"largest relative frequency gap of a coalescing pair (default {d.coupling_rtol})")
    p.add_argument("--cluster-rtol", type=float, default=d.cluster_rtol,
                   help="candidates this close in relative frequency form a cluster (rotor doublets) matched by "
                        f"subspace MAC; 0: off (default {d.cluster_rtol})")
    p.add_argument("--coupled-span", type=float, default=d.coupled_span_rtol, metavar="RTOL",
                   help="largest relative frequency span of a coupled family's members; a coalescing pair "
                        "beyond it is flagged but not merged (default: no bound)")
    p.add_argument("--mac-dofs", default="auto", metavar="{auto,all,rotor,SET[,SET...]}",
                   help="observation DOFs on which shapes are compared: all, or the rotor's (fe_brake studies: "
                        "the pads' observed shapes change with the random contact state), or the node sets of "
                        "a matrices study's DOF map (e.g. rotor or rotor,pad_in); auto: rotor for fe_brake "
                        "stores, the spec's mac_dofs for stores with a DOF map, else all (default auto)")
    p.add_argument("--laws", nargs="+", default=None, metavar="NAME",
                   help="names of the stores in comparisons (friction laws), in DIR order (default: study names)")
    p.add_argument("--reference", default=None, metavar="ID",
                   help="reference realisation 'STUDY:INDEX' (default: the deterministic smooth baseline when "
                        "computed, else the realisation nearest the parameter medians)")


def _mac_rows(root, choice: str):
    from uqbrake.analysis.occurrence import store_mac_rows

    try:
        return store_mac_rows(root, choice)
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def tracker_settings(args):
    from uqbrake.modes.tracking import TrackerSettings

    from uqbrake.run.preflight import check_run_store

    for d in getattr(args, "dirs", None) or ():
        check_run_store(d)
    rows = _mac_rows(args.dirs[0], getattr(args, "mac_dofs", "all")) if getattr(args, "dirs", None) else None
    try:
        return TrackerSettings(mac_threshold=args.mac_threshold, freq_weight=args.freq_weight,
                               coupling_mac=args.coupling_mac, coupling_rtol=args.coupling_rtol,
                               cluster_rtol=args.cluster_rtol, strategy=args.strategy,
                               coupled_span_rtol=getattr(args, "coupled_span", None), mac_rows=rows)
    except ValueError as exc:
        raise CLIError(str(exc)) from None


def read_studies(dirs, laws=None):
    from uqbrake.analysis.occurrence import read_study
    from uqbrake.run.preflight import check_run_store
    from uqbrake.run.store import StoreError

    if laws is not None and len(laws) != len(dirs):
        raise CLIError(f"--laws gives {len(laws)} names for {len(dirs)} stores")
    for d in dirs:
        check_run_store(d)
    try:
        return [read_study(d, law) for d, law in zip(dirs, laws or [None] * len(dirs), strict=True)]
    except StoreError as exc:
        raise CLIError(str(exc)) from None


def family_records(fams) -> list[dict]:
    """The family table as JSON records, ``members`` as a list of int (``"0+1"`` -> ``[0, 1]``)."""
    rows = json.loads(fams.to_json(orient="records"))
    for r in rows:
        r["members"] = [int(k) for k in str(r["members"]).split("+")]
    return rows


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``track`` sub-command."""
    p = subparsers.add_parser(
        "track",
        help="tracked mode families of run stores (MAC, Hungarian assignment, coupled pairs)",
        description="Match every realisation's modes to reference modes by MAC (Hungarian method on "
                    "1 - MAC plus a frequency term), start new families below a MAC threshold, merge "
                    "mode-coupling pairs. Several stores (one per friction law) are tracked jointly. Writes "
                    "modes.parquet, families.parquet, member_shapes.npz, tracking.json to --out "
                    "(default DIR/tracking of the first store).",
    )
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run store folder(s)")
    p.add_argument("--out", default=None, metavar="FOLDER", help="output folder (default DIR/tracking)")
    add_tracker_options(p)
    add_json_option(p, bare=True, what="the family table")
    p.add_argument("--vtu", default=None, metavar="FOLDER",
                   help="write FOLDER/family_F.vtu: the median-realisation shape of each unstable family on the "
                        "nodes of the store's DOF map (matrices studies with dof_map) or of the FE brake")
    p.set_defaults(func=run)
    return p


def _write_vtus(folder, tr, studies, stream) -> None:
    """``--vtu``: family shapes on the first store's DOF map (its copy, else the FE brake's)."""
    from uqbrake.analysis.family_vtu import store_shape_map, write_family_vtus

    root = studies[0].root
    found = store_shape_map(root)
    if found is None:
        raise CLIError(f"--vtu {folder}: {root} keeps no DOF map (give [oracle] dof_map for matrices "
                       "studies); expected a store with one or of an fe_brake study")
    dm, comps = found
    reals = {rid: rec for st in studies for rid, rec in zip(st.ids, st.records, strict=True)}
    paths = write_family_vtus(folder, tr, reals, dm, components=comps)
    print(f"{len(paths)} unstable families' shapes -> {folder}", file=stream)


def run(args) -> int:
    from uqbrake.analysis.occurrence import track_studies

    if args.out is not None and Path(args.out).exists() and not Path(args.out).is_dir():
        raise CLIError(f"--out {args.out}: is a file; expected a tracking folder")
    check_json_target(args.json_out)
    settings = tracker_settings(args)
    studies = read_studies(args.dirs, args.laws)
    try:
        tr = track_studies(studies, settings=settings, reference=args.reference)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    out = tr.save(Path(args.out) if args.out else studies[0].root / "tracking")
    if args.vtu is not None:
        _write_vtus(args.vtu, tr, studies, summary_stream(args.json_out))
    fams = tr.families
    n_coupled = int((fams["n_members"] > 1).sum())
    if args.json_out is not None:
        write_json({"out": str(out), "reference": str(tr.reference), "n_families": tr.n_families,
                    "families": family_records(fams)}, args.json_out)
    n_real = sum(st.n for st in studies)
    print(f"{tr.n_families} families ({n_coupled} coupled) from {n_real} realisations of "
          f"{', '.join(st.law for st in studies)}; reference {tr.reference} -> {out}",
          file=summary_stream(args.json_out))
    return 0

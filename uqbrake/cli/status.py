"""``uqbrake status``: progress of a run store."""

from __future__ import annotations

import argparse

from uqbrake.cli import CLIError
from uqbrake.cli.output import STDOUT, add_json_option, check_json_target, write_json

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``status`` sub-command."""
    p = subparsers.add_parser(
        "status",
        help="progress of a run store: design size, done, failed (with messages)",
        description="Report a run store's progress. JSON keys: store, study, spec_hash, n_design, n_done, "
                    "n_failed, n_damaged, n_pending, n_records, failures [{index, key, error, attempts, params}], "
                    "damaged [{index, name, reason}], verified (size or sha256), repair (the command that "
                    "heals the store, or null), writer (a live writer, or null), quarantined, last_run; "
                    "for fe_brake_rom stores also rom {n_rom, n_fell_back, fell_back [{index, indicator_max, "
                    "reason}], max_indicator_accepted}.",
    )
    p.add_argument("dir", metavar="DIR", help="run store folder")
    add_json_option(p, bare=True, what="the status",
                    text="the text summary is then not printed (a file path: printed as well)")
    p.add_argument("--max-failures", type=int, default=None, help="list at most this many failures")
    p.add_argument("--verify", action="store_true",
                   help="check every record's SHA-256 (reads them all) instead of its size")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """``uqbrake status``: :meth:`uqbrake.run.store.RunStore.status` of the store, as text or JSON; exit 0,
    or 1 when records are damaged."""
    from uqbrake.run.preflight import check_run_store
    from uqbrake.run.store import RunStore, StoreError

    check_run_store(args.dir)
    check_json_target(args.json_out)
    if args.max_failures is not None and args.max_failures < 0:
        raise CLIError(f"--max-failures {args.max_failures}: expected an integer >= 0")
    try:
        store = RunStore.read(args.dir)
        st = store.status(max_failures=args.max_failures, deep=args.verify)
        if store.manifest().get("oracle") == "fe_brake_rom" and not st["n_damaged"]:
            from uqbrake.oracles.rom import rom_fallbacks

            st["rom"] = rom_fallbacks(store.iter_records())
    except StoreError as exc:
        raise CLIError(str(exc)) from None
    if args.json_out is not None:
        write_json(st, args.json_out)
    if args.json_out != STDOUT:  # under --json - the JSON replaces the text summary
        _print_status(st)
    return 1 if st["n_damaged"] else 0


def _print_status(st: dict) -> None:
    """The text summary of a status dict: one line, then writer, damage, repair, ROM fallbacks, failures."""
    damaged = f", {st['n_damaged']} damaged" if st["n_damaged"] else ""
    print(f"{st['study']}: {st['n_done']}/{st['n_design']} done, {st['n_failed']} failed{damaged}, "
          f"{st['n_pending']} pending ({st['store']}; records checked by {st['verified']})")
    if st["writer"]:
        print(f"  being written by {st['writer']}")
    for d in st["damaged"]:
        print(f"  damaged #{d['index']} ({d['name']}): {d['reason']}")
    if st["repair"]:
        print(f"  repair: {st['repair']}")
    if "rom" in st:
        r = st["rom"]
        print(f"  reduced-order oracle: {r['n_fell_back']} of {r['n_rom']} realisations fell back to the full FE oracle"
              + "".join(f"\n    #{f['index']}: {f['reason']}" for f in r["fell_back"]))
    for f in st["failures"]:
        print(f"  failed #{f['index']} ({f['key']}, {f['attempts']} attempts): {f['error']}")

"""``uqbrake cache``: list and prune the FE brake's on-disk warm cache."""

from __future__ import annotations

import argparse

from uqbrake.cli.output import add_json_option, check_json_target, summary_stream, write_json

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``cache`` sub-command."""
    p = subparsers.add_parser(
        "cache",
        help="list or prune the FE brake's warm cache (built models, nominal modes, static bases)",
        description="List the entries of the FE brake's warm cache (uqbrake.oracles.fe_warm): one built model "
                    "per brake spec and mesh level, one warm-up per study setting. Stale entries (built by other "
                    "code) are never used; --prune removes them and the refused ones. JSON: a list of {path, "
                    "kind, bytes, created_utc, spec_source, level, settings, stale, refused}.",
    )
    p.add_argument("--root", default=None, metavar="DIR",
                   help="cache root (default: $UQBRAKE_CACHE, else $XDG_CACHE_HOME/uqbrake or ~/.cache/uqbrake)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--prune", action="store_true", help="remove stale and refused entries")
    g.add_argument("--clear", action="store_true", help="remove every entry")
    add_json_option(p, bare=True, what="the entries (listed, or removed with --prune/--clear)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """``uqbrake cache``: :func:`~uqbrake.oracles.fe_warm.cache_entries` (or what was pruned); exit 0."""
    from uqbrake.cli import CLIError
    from uqbrake.oracles.fe_warm import cache_entries, default_cache_root, prune_entries

    check_json_target(args.json_out)
    root = default_cache_root() if args.root is None else args.root
    if root is None:
        raise CLIError("the warm cache is off ($UQBRAKE_CACHE); name one with --root DIR")
    from pathlib import Path

    root = Path(root).expanduser()
    if root.exists() and not root.is_dir():
        raise CLIError(f"--root {root}: expected a folder, found a file")
    if args.prune or args.clear:
        entries, verb = prune_entries(root, everything=args.clear), "removed"
    else:
        entries, verb = cache_entries(root), "entries"
    if args.json_out is not None:
        write_json(entries, args.json_out)
    out = summary_stream(args.json_out)
    total = sum(e["bytes"] for e in entries)
    print(f"{root}: {len(entries)} {verb}, {total / 2**30:.2f} GiB", file=out)
    for e in entries:
        state = "refused" if e["refused"] else ("stale" if e["stale"] else "current")
        what = e["kind"] if e["kind"] != "warm" else f"warm {e['settings']}"
        print(f"  {state:8s} {e['bytes'] / 2**20:9.1f} MiB  {what}  {e['spec_source']} [{e['level']}]  "
              f"{e['created_utc']}", file=out)
    return 0

"""The ``uqbrake`` command line: one verb per step, each a few lines over a library function.

Each verb lives in its own module ``uqbrake/cli/<verb>.py`` exposing ``add_parser(subparsers)``
(which registers the sub-command and sets ``func``) and is listed in :data:`_VERBS`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from uqbrake.errors import UqbrakeError

__all__ = ["main", "CLIError"]

#: Sub-command modules, in the order ``uqbrake --help`` lists them.
_VERBS = ["cea", "sample", "run", "status", "track", "fit", "validate", "analyze", "calibrate", "model", "report", "demo"]


class CLIError(UqbrakeError):
    """Bad user input: printed as one line ``uqbrake: error: ...`` and exit status 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uqbrake",
        description="Stochastic complex eigenvalue analysis of disc-brake squeal.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for verb in _VERBS:
        importlib.import_module(f"uqbrake.cli.{verb}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 failure, 2 bad input)."""
    import os

    from uqbrake.run.threads import pin_blas_threads

    # one BLAS thread unless asked otherwise: sparse eigensolvers gain nothing from a second one
    # on the 2-core machines we measured, and worker pools must not oversubscribe
    pin_blas_threads(int(os.environ.get("UQBRAKE_BLAS_THREADS", "1")))
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except UqbrakeError as exc:
        print(f"uqbrake: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

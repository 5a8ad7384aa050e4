"""The ``uqbrake`` command line: one verb per step, each a few lines over a library function.

Each verb lives in its own module ``uqbrake/cli/<verb>.py`` exposing ``add_parser(subparsers)``
(which registers the sub-command and sets ``func``) and is listed in :data:`VERBS`.

The command line owns its process, so :func:`main` sets the process-wide BLAS/OpenMP thread count
(one thread, or ``UQBRAKE_BLAS_THREADS``) before anything computes; library functions never do.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from uqbrake.errors import UqbrakeError
from uqbrake.version import __version__

__all__ = ["BLAS_THREADS_VAR", "CLIError", "OneLineParser", "VERBS", "build_parser", "main"]

#: Sub-command modules, in the order ``uqbrake --help`` lists them.
VERBS = ("cea", "sample", "run", "learn", "status", "track", "fit", "validate", "analyze", "sweep", "calibrate",
         "model", "report", "demo", "cache")

#: Environment variable with the BLAS/OpenMP thread count of a ``uqbrake`` process (default 1).
BLAS_THREADS_VAR = "UQBRAKE_BLAS_THREADS"


class CLIError(UqbrakeError):
    """Bad user input: printed as one line ``uqbrake: error: ...`` and exit status 2."""


class OneLineParser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose errors are one line on standard error and exit 2.

    ``PROG: error: MESSAGE (see 'PROG --help')`` replaces argparse's usage block; sub-parsers made
    by :meth:`add_subparsers` are of this class too.
    """

    def error(self, message: str):
        """Print ``PROG: error: MESSAGE (see 'PROG --help')`` on standard error and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see '{self.prog} --help')\n")

    def add_subparsers(self, **kwargs):
        """:meth:`argparse.ArgumentParser.add_subparsers` with one-line errors in every sub-parser."""
        kwargs.setdefault("parser_class", OneLineParser)
        return super().add_subparsers(**kwargs)


def build_parser() -> argparse.ArgumentParser:
    """The ``uqbrake`` argument parser with every verb of :data:`VERBS` and ``--version``."""
    parser = OneLineParser(
        prog="uqbrake",
        description="Stochastic complex eigenvalue analysis of disc-brake squeal.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for verb in VERBS:
        importlib.import_module(f"uqbrake.cli.{verb}").add_parser(sub)
    return parser


def _blas_threads_setting() -> int:
    """The thread count of :data:`BLAS_THREADS_VAR` (1 when unset)."""
    raw = os.environ.get(BLAS_THREADS_VAR, "1")
    try:
        n = int(raw)
    except ValueError:
        n = 0
    if n < 1:
        raise CLIError(f"{BLAS_THREADS_VAR}={raw!r}: expected an integer >= 1")
    return n


def main(argv: list[str] | None = None) -> int:
    """Run the command line.

    Pins this process's BLAS/OpenMP pools to one thread (``UQBRAKE_BLAS_THREADS`` to change it):
    the sparse eigensolvers gain nothing from a second thread on the 2-core machines measured,
    and worker pools must not oversubscribe the cores.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after ``uqbrake`` (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 ok, 1 a computation failed (e.g. failed realisations), 2 bad input (one
        line ``uqbrake: error: ...`` on standard error).

    Raises
    ------
    SystemExit
        From the argument parser: status 0 after ``--help`` or ``--version``, status 2 after one
        line ``uqbrake VERB: error: ...`` for an option it cannot parse, or a missing command.
    """
    from uqbrake.run.threads import pin_blas_threads

    try:
        pin_blas_threads(_blas_threads_setting())
    except CLIError as exc:
        print(f"uqbrake: error: {exc}", file=sys.stderr)
        return 2
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.error(f"expected a command, one of {', '.join(VERBS)}")
    try:
        return int(args.func(args) or 0)
    except UqbrakeError as exc:
        print(f"uqbrake: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

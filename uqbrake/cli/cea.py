"""``uqbrake cea``: complex eigenvalue analysis of user-supplied matrices (a thin layer over
:func:`uqbrake.matrix_cea.matrix_cea`)."""

from __future__ import annotations

import argparse
import json
import os
import sys

from oracle.matrix_io import MatrixInputError
from uqbrake.cli import CLIError
from uqbrake.matrix_cea import METHODS, matrix_cea

__all__ = ["add_parser", "run", "format_table"]

_DESCRIPTION = """\
Complex eigenvalue analysis (CEA) of (lambda^2 M + lambda C + K) x = 0 for matrices exported from an
FE code. lambda = sigma + i*omega: sigma [1/s] is the growth rate, omega [rad/s] the circular
frequency; a mode is UNSTABLE (may squeal) where sigma > 0 (beyond a round-off tolerance). Only the
positive-frequency half of each conjugate pair is reported, sorted by frequency.

Matrix files (chosen by their ending): Matrix Market .mtx or .mtx.gz; scipy .npz
(scipy.sparse.save_npz); MATLAB .mat (v4-v7.2) holding exactly one matrix variable, sparse or dense.
Every matrix must be real, square, finite and of the same size.

Terms FILE[:SCALE]: --stiffness and --damping may be repeated; the terms are summed, each times its
SCALE (default 1). SCALE is a number or an arithmetic expression of numbers, pi, + - * / ** and
parentheses, written after the LAST colon (quote it for the shell).
"""

_EPILOG = """\
example (TU Berlin brake, ../shared/data/tub-brake-4669dof, at disc speed W = 2*pi with Wref = 1):
  C = D1 + DR*Wref/W + DG*W/Wref,  K = K1 + KR + KGeo*(W/Wref)^2

  uqbrake cea --mass BMLL00.mat \\
      --stiffness BKLL00.mat --stiffness BKQLL00.mat --stiffness 'BWLL00.mat:(2*pi)**2' \\
      --damping BDLL00.mat --damping 'BDIWLL00.mat:1/(2*pi)' --damping 'BYLL00.mat:2*pi' \\
      --fmax 10000 --method full --json tub.json

exit status: 0 success, 2 bad input (one line on stderr naming the file or option).
"""


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``cea`` sub-command."""
    p = subparsers.add_parser(
        "cea",
        help="complex eigenvalue analysis of user-supplied M, C, K matrices",
        description=_DESCRIPTION,
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    src = p.add_argument_group("system matrices")
    # Not required=True here: a model specification (--model) may replace the matrix files later.
    src.add_argument("--mass", metavar="FILE", help="mass matrix M (required)")
    src.add_argument("--stiffness", metavar="FILE[:SCALE]", action="append", default=[],
                     help="stiffness term, summed into K (at least one; repeat for more)")
    src.add_argument("--damping", metavar="FILE[:SCALE]", action="append", default=[],
                     help="damping term, summed into C (optional; repeat for more; none = undamped)")
    solver = p.add_argument_group("solver")
    solver.add_argument("--fmin", type=float, default=0.0, metavar="HZ",
                        help="lowest frequency reported [Hz], >= 0 (default 0)")
    solver.add_argument("--fmax", type=float, default=None, metavar="HZ",
                        help="highest frequency reported [Hz], > fmin; required for --method full "
                             "(default: no upper limit for dense and projection)")
    solver.add_argument("--method", choices=METHODS, default="full",
                        help="full: sparse shift-invert Arnoldi in the full space (the reference); "
                             "projection: projection on --modes real modes of the symmetrised "
                             "problem, as commercial codes do; dense: QZ on the dense companion "
                             "pencil, for systems up to a few thousand DOFs (default full)")
    solver.add_argument("--modes", type=int, default=None, metavar="N",
                        help="real-mode cut-off of --method projection, 1 <= N < number of DOFs "
                             "(required there, ignored otherwise; take at least twice the number of "
                             "modes below fmax)")
    solver.add_argument("--seed", type=int, default=0, metavar="S",
                        help="seed of the Arnoldi start vectors of --method full (default 0)")
    out = p.add_argument_group("output")
    out.add_argument("--json", metavar="OUT", default=None,
                     help="also write the result as JSON to OUT ('-' for stdout, which then "
                          "replaces the table)")
    p.set_defaults(func=run)
    return p


def format_table(summary: dict) -> str:
    """Readable table of a :func:`matrix_cea` summary: one line per mode and a count of unstable ones."""
    rows = summary["eigenvalues"]
    lines = [
        f"CEA ({summary['method']}) of a {summary['n_dof']}-DOF system: {len(rows)} modes, "
        f"{summary['n_unstable']} unstable",
        f"{'#':>4} {'freq [Hz]':>14} {'real [1/s]':>14} {'damping ratio':>14}",
    ]
    for i, row in enumerate(rows, 1):
        flag = "  UNSTABLE" if row["unstable"] else ""
        real, zeta = row["real"] + 0.0, row["damping_ratio"] + 0.0  # + 0.0 prints -0.0 as 0
        lines.append(f"{i:>4} {row['freq_hz']:>14.6g} {real:>14.6g} {zeta:>14.6g}{flag}")
    t = summary["timings"]
    lines.append(f"unstable modes: {summary['n_unstable']}   (read {sum(t['read_s'].values()):.3g} s, "
                 f"assembly {t['assembly_s']:.3g} s, solve {t['solve_s']:.3g} s)")
    return "\n".join(lines)


def _check_args(args) -> None:
    if not args.mass or not args.stiffness:
        raise CLIError("--mass FILE and at least one --stiffness FILE[:SCALE] are required")
    if args.json not in (None, "-"):
        folder = os.path.dirname(os.path.abspath(args.json))
        if not os.path.isdir(folder):  # fail before a long solve, not after
            raise CLIError(f"--json {args.json}: folder {folder} does not exist")


def run(args) -> int:
    """Run ``uqbrake cea`` on parsed arguments; returns the exit status."""
    _check_args(args)
    try:
        summary = matrix_cea(args.mass, args.stiffness, args.damping, fmin=args.fmin, fmax=args.fmax,
                             method=args.method, n_modes=args.modes, seed=args.seed)
    except MatrixInputError as exc:
        raise CLIError(_option_names(str(exc))) from exc
    text = json.dumps(summary, indent=2)
    if args.json == "-":
        print(text)
        return 0
    print(format_table(summary))
    if args.json is not None:
        try:
            with open(args.json, "w", encoding="utf-8") as handle:
                handle.write(text + "\n")
        except OSError as exc:
            raise CLIError(f"--json {args.json}: cannot write ({exc.strerror})") from exc
    return 0


_OPTION_NAMES = {"fmin:": "--fmin:", "fmax:": "--fmax:", "n_modes:": "--modes:", "method:": "--method:",
                 "stiffness:": "--stiffness:"}


def _option_names(message: str) -> str:
    """Library option names (``n_modes: ...``) as the command-line options (``--modes: ...``)."""
    for lib, cli in _OPTION_NAMES.items():
        if message.startswith(lib):
            return cli + message[len(lib):]
    return message


if __name__ == "__main__":  # pragma: no cover
    from uqbrake.cli import main

    sys.exit(main(["cea", *sys.argv[1:]]))

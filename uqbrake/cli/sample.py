"""``uqbrake sample``: the input samples of a study as a table (no oracle is run)."""

from __future__ import annotations

import argparse
from pathlib import Path

from uqbrake.cli import CLIError

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``sample`` sub-command."""
    p = subparsers.add_parser(
        "sample",
        help="write a study's input samples (design) as CSV or Parquet",
        description="Draw the design of a study spec (inverse CDFs of its LHS / Sobol / MC / grid "
                    "uniforms) and write one row per realisation: index, record key, seed spawn key, "
                    "one column per uncertain parameter.",
    )
    p.add_argument("spec", help="study spec (TOML)")
    p.add_argument("--n", type=int, default=None, help="sample size instead of the spec's study.n")
    p.add_argument("--out", required=True, help="output table, .csv or .parquet")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """``uqbrake sample``: :func:`uqbrake.run.runner.design_table` of the spec written as CSV or Parquet; exit 0."""
    from uqbrake.oracles import OracleUnavailable
    from uqbrake.run.preflight import check_input_file, check_out_file
    from uqbrake.run.runner import design_table
    from uqbrake.study.spec import SpecError, load_spec

    out = Path(args.out)
    if out.suffix.lower() not in (".csv", ".parquet"):
        raise CLIError(f"--out {args.out}: expected a file ending in .csv or .parquet")
    if args.n is not None and args.n < 1:
        raise CLIError(f"--n {args.n}: expected an integer >= 1")
    check_out_file(out, option="--out")
    check_input_file(args.spec, option="spec", what="a study spec (TOML)")
    try:
        spec = load_spec(args.spec)
        if args.n is not None:
            spec = spec.with_n(args.n)
        try:
            from uqbrake.oracles import build_oracle

            oracle = build_oracle(spec)
        except OracleUnavailable:
            oracle = object()  # samples do not need the oracle; keys assume it draws random numbers
        table = design_table(spec, oracle)
    except (SpecError, ValueError, FileNotFoundError) as exc:
        raise CLIError(str(exc)) from None
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix.lower() == ".csv":
        table.to_csv(out, index=False, float_format="%.17g")
    else:
        table.to_parquet(out, index=False)
    print(f"{len(table)} samples of {', '.join(spec.parameters)} -> {out}")
    return 0

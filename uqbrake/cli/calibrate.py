"""``uqbrake calibrate``: calibrate against measured modes, diagnose the residual, report before/after."""

from __future__ import annotations

import argparse
from pathlib import Path

from uqbrake.cli import CLIError
from uqbrake.cli.output import add_json_option, check_json_target, summary_stream, write_json

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``calibrate`` sub-command."""
    p = subparsers.add_parser(
        "calibrate",
        help="calibrate a model against measured modes, trace the residual to a candidate effect",
        description="Pair model and measured modes, calibrate the declared parameters (weighted least "
                    "squares), test the residual against the stated noise, rank and refit candidate effects, "
                    "select by AICc/BIC and held-out modes. JSON keys: verdict, text, effect, magnitude, "
                    "interval, summary, nominal, calibrated, final, ranking, comparisons, modes, "
                    "unpaired_measured.",
    )
    p.add_argument("spec", metavar="SPEC.toml", help="calibration spec (model kind and settings)")
    p.add_argument("--measured", required=True, metavar="FILE", help="measured modes (.csv, .uff, .unv)")
    p.add_argument("--candidates", default="all", help="'all' or comma-separated candidate effect names")
    p.add_argument("--holdout", type=int, default=3, metavar="K", help="modes held out per fold (default 3)")
    p.add_argument("--noise-rel", type=float, default=None, help="stated relative frequency noise [-]")
    add_json_option(p, what="the report")
    p.add_argument("--report", dest="report_dir", default=None, metavar="DIR",
                   help="write report.json, report.md, errors.png into DIR")
    keep = p.add_mutually_exclusive_group()
    keep.add_argument("--store", default=None, metavar="DIR",
                   help="keep every model evaluation in DIR as it is computed, so that rerunning the same "
                        "command resumes an interrupted calibration (default: DIR/evaluations of --report)")
    keep.add_argument("--no-store", action="store_true", help="keep no evaluations on disk")
    p.set_defaults(func=run)
    return p


def _check_paths(args) -> None:
    """The spec and measured files exist and the outputs can be written, before anything is computed."""
    from uqbrake.run.preflight import check_input_file

    check_input_file(args.spec, option="spec", what="a calibration spec (TOML)")
    check_input_file(args.measured, option="--measured", what="measured modes", suffixes=(".csv", ".uff", ".unv"))
    check_json_target(args.json_out)
    for option, value in (("--report", args.report_dir), ("--store", args.store)):
        if value is not None and Path(value).exists() and not Path(value).is_dir():
            raise CLIError(f"{option} {value}: is a file; expected a folder (a new one, or one written before)")


def run(args) -> int:
    from uqbrake.calibration.spec import load_calibration_spec, run_calibration

    _check_paths(args)  # a UqbrakeError: one line from main
    cands = None if args.candidates.strip() == "all" else [c.strip() for c in args.candidates.split(",") if c.strip()]
    try:
        spec = load_calibration_spec(args.spec)
        rep = run_calibration(spec, args.measured, candidates=cands, holdout=args.holdout, noise_rel=args.noise_rel,
                              report_dir=args.report_dir,
                              store=False if args.no_store else args.store)
    except KeyError as exc:
        raise CLIError(str(exc.args[0]) if exc.args else str(exc)) from None
    except (ValueError, FileNotFoundError) as exc:
        text = str(exc)
        raise CLIError(f"--measured {text}" if text.startswith(f"{args.measured}:") else text) from None
    if args.json_out is not None:
        write_json(rep, args.json_out)
    s = rep["summary"]
    print(f"{rep['text']}: mean |error| {s['mean_abs_error_pct_before']:.2f} % nominal, "
          f"{s['mean_abs_error_pct_calibrated']:.2f} % calibrated, {s['mean_abs_error_pct_final']:.2f} % final "
          f"({rep['n_paired']} modes, {len(rep['unpaired_measured'])} unpaired)", file=summary_stream(args.json_out))
    return 0

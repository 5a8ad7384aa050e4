"""``uqbrake report``: HTML + Markdown report of one or more run stores (one per friction law)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from uqbrake.cli import CLIError
from uqbrake.cli.output import add_json_option, check_json_target, summary_stream, write_json

__all__ = ["add_parser", "add_report_options", "add_squeal_lines_option", "squeal_lines_from_args", "run"]

#: The ``--squeal-lines`` value naming the paper's dyno squeal frequencies
#: (``uqbrake/data/measured/paper_dyno_squeal.csv``).
PAPER = "paper"


def add_squeal_lines_option(p: argparse.ArgumentParser, *, default: str = "none") -> None:
    """Add ``--squeal-lines CSV|paper|none`` (``dest="squeal_lines"``; ``--measured`` is its deprecated alias).

    Parameters
    ----------
    p : argparse.ArgumentParser
    default : str
        What the help says happens without the option.
    """
    p.add_argument("--squeal-lines", "--measured", dest="squeal_lines", default=None, metavar="CSV|paper",
                   help="measured squeal frequencies to compare the families with: a CSV with a frequency_hz "
                        f"column [Hz], 'paper' for the paper's dyno squeal lines, or 'none' (default {default}: "
                        "no comparison); --measured is a deprecated alias")


def squeal_lines_from_args(value):
    """Squeal frequencies [Hz] of ``--squeal-lines`` (``None`` for none, the paper's for ``paper``).

    Raises
    ------
    CLIError
        The CSV is missing, empty, or holds a value that is not a positive finite number (one
        line naming ``--squeal-lines``, the file, its line and column).
    """
    from uqbrake.stats.mc import load_measured_squeal

    if value is None or value == "none":
        return None
    try:
        return load_measured_squeal(None if value == PAPER else value)
    except (FileNotFoundError, ValueError) as exc:
        raise CLIError(f"--squeal-lines {exc}" if value != PAPER else str(exc)) from None


def add_report_options(p: argparse.ArgumentParser) -> None:
    """Options shared by ``report`` and ``demo`` (``--squeal-lines`` is each verb's own)."""
    p.add_argument("--baselines", action="store_true",
                   help="run the deterministic smooth/rough models (spec medians) through the oracle and tracker")
    p.add_argument("--thresholds", type=float, nargs="+", default=[0.5, 0.7],
                   help="robustness thresholds (default 0.5 0.7); the table and chart use the lowest")
    p.add_argument("--confidence", type=float, default=0.95, help="interval coverage (default 0.95)")
    p.add_argument("--max-rows", type=int, default=8, help="rows of the robust-mode table (default 8)")
    p.add_argument("--max-surrogates", type=int, default=4,
                   help="families of the table (from the top) that get a PCE and Sobol chart (default 4)")
    p.add_argument("--seed", type=int, default=0, help="seed of the PCE bootstrap and surrogate MC (default 0)")
    p.add_argument("--calibration", default=None, metavar="JSON",
                   help="a 'uqbrake calibrate' JSON report to summarise in the model section")
    p.add_argument("--surrogate", choices=("auto", "pce", "gp", "classified"), default="auto",
                   help="surrogate of the why-section: auto (default) keeps the first of pce, gp, classified "
                        "whose check passes (Q2 >= 0.5; classifier: held-out P inside the direct-MC interval)")
    p.add_argument("--onsets", type=int, default=0, metavar="N",
                   help="critical friction and coupling partner of each why-section family from N of its unstable "
                        "realisations per law, swept in friction on the study's oracle (costs about 24 oracle "
                        "runs each; default 0: not computed)")
    p.add_argument("--onset-param", default=None, metavar="NAME",
                   help="the parameter --onsets sweeps (default mu_c, else mu)")
    p.add_argument("--sensitivities", action="store_true",
                   help="growth-rate sensitivities of each why-section family at its median unstable realisation "
                        "per law (left/right eigenvectors; matrices studies and the FE brake with basis = static) "
                        "and the stabilising changes, each checked by one oracle run (default: not computed)")
    p.add_argument("--no-vtu", dest="vtu", action="store_false",
                   help="do not write the why-section families' mode shapes as VTU under the report's vtu/")


def check_report_args(args) -> None:
    """The shared options in range, and ``--calibration`` (when given) a readable calibration report."""
    if not (0 < args.confidence < 1):
        raise CLIError(f"--confidence {args.confidence}: expected a number in (0, 1)")
    if any(not (0 <= t < 1) for t in args.thresholds):
        raise CLIError(f"--thresholds {args.thresholds}: expected numbers in [0, 1)")
    for name in ("max_rows", "max_surrogates", "onsets"):
        if getattr(args, name) < 0:
            raise CLIError(f"--{name.replace('_', '-')} {getattr(args, name)}: expected an integer >= 0")
    if args.calibration is not None:
        from uqbrake.report.build import calibration_summary

        try:
            calibration_summary(args.calibration)
        except FileNotFoundError:
            raise CLIError(f"--calibration {args.calibration}: no such file; expected a 'uqbrake calibrate' "
                           "JSON report") from None
        except (OSError, ValueError) as exc:
            text = " ".join(str(exc).split())
            if not text.startswith(str(args.calibration)):
                text = f"{args.calibration}: not a 'uqbrake calibrate' JSON report ({text})"
            raise CLIError(f"--calibration {text}") from None


def report_kwargs(args) -> dict:
    """Keyword arguments of :func:`uqbrake.report.build_report` from the shared options."""
    return {"baselines": args.baselines, "measured_hz": squeal_lines_from_args(args.squeal_lines),
            "max_rows": args.max_rows,
            "max_surrogates": args.max_surrogates, "surrogate_options": {"seed": args.seed},
            "analysis_options": {"thresholds": args.thresholds, "confidence": args.confidence},
            "calibration": args.calibration, "surrogate": args.surrogate, "vtu": args.vtu,
            "sensitivities": args.sensitivities,
            "onsets": {"max_realisations": args.onsets, "param": args.onset_param} if args.onsets else None}


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``report`` sub-command."""
    p = subparsers.add_parser(
        "report",
        help="self-contained HTML + Markdown report of run stores (families, occurrence, robust modes, Sobol)",
        description="Track the stores jointly (one per friction law), compute the direct MC occurrence of "
                    "instability per family, fit a PCE of the growth rate of the robust (else most unstable) "
                    "families for Sobol indices and a surrogate probability, and write report.html "
                    "(figures embedded), report.md, report.json and figures/ to --out (default DIR/report).",
    )
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run store folder(s), one per friction law")
    p.add_argument("--out", default=None, metavar="FOLDER", help="report folder (default DIR/report of the first)")
    p.add_argument("--laws", nargs="+", default=None, metavar="NAME",
                   help="names of the stores (friction laws), in DIR order (default: study names)")
    p.add_argument("--title", default=None, help="report title")
    add_squeal_lines_option(p)
    add_report_options(p)
    add_json_option(p, what="report.json (also written to the report folder)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from uqbrake.report import build_report
    from uqbrake.run.preflight import check_run_store
    from uqbrake.run.store import StoreError

    for d in args.dirs:
        check_run_store(d)
    check_report_args(args)
    if args.laws is not None and len(args.laws) != len(args.dirs):
        raise CLIError(f"--laws gives {len(args.laws)} names for {len(args.dirs)} stores")
    out = Path(args.out) if args.out else Path(args.dirs[0]) / "report"
    if out.exists() and not out.is_dir():
        raise CLIError(f"--out {out}: is a file; expected a report folder")
    check_json_target(args.json_out)
    try:
        files = build_report(args.dirs, out, laws=args.laws, title=args.title, **report_kwargs(args))
    except (StoreError, FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    if args.json_out is not None:
        write_json(json.loads(files.json.read_text(encoding="utf-8")), args.json_out)
    print(f"report -> {files.html} ({len(files.figures)} figures), {files.md}", file=summary_stream(args.json_out))
    return 0

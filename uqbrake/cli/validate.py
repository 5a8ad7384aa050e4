"""``uqbrake validate``: per-family surrogates of a training store against a direct MC store
(over :func:`uqbrake.analysis.validation.validate_surrogates`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from uqbrake.cli import CLIError
from uqbrake.cli.output import STDOUT, add_json_option, check_json_target, shown, summary_stream, write_json
from uqbrake.cli.track import add_tracker_options, tracker_settings
from uqbrake.analysis.family_fit import KINDS as SURROGATES

__all__ = ["add_parser", "run"]


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(f"expected sizes >= 1, got {text!r}")
    return sizes


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``validate`` sub-command."""
    p = subparsers.add_parser(
        "validate", help="validate per-family surrogates of a training store against a direct MC store",
        description="Track a training-design store (e.g. LHS) and a direct MC store of the same inputs jointly, "
                    "then per family: Q2 (leave-one-out; per side for classified) of the surrogate fitted on the "
                    "whole training store, its P[unstable] with interval (sampling + surrogate error) against "
                    "the direct MC occurrence with its Clopper-Pearson interval, and |P_surrogate - P_MC| for "
                    "surrogates fitted on the first n training runs (--sizes). A family absent from a "
                    "realisation counts as stable there (in n, not unstable). Writes the JSON, a Markdown table "
                    "and, with --plot, the convergence chart (PNG + SVG). Default families: every family "
                    "unstable in some realisation of either store. Tracker options as for 'uqbrake analyze' "
                    "(realisation ids are 'train:INDEX' and 'mc:INDEX'; --laws is not used, see --law).")
    p.add_argument("train_dir", metavar="TRAIN_DIR", help="run store of the training design")
    p.add_argument("--mc", required=True, metavar="MC_DIR", help="run store of direct Monte Carlo, same inputs")
    p.add_argument("--law", default=None, metavar="NAME", help="name in the table (default: the study name)")
    p.add_argument("--surrogate", nargs="+", choices=SURROGATES, default=["pce"],
                   help="surrogate kind(s), one validation each (default pce)")
    p.add_argument("--sizes", type=_sizes, default=[25, 50, 100, 200], metavar="N,N,...",
                   help="training prefix sizes of the convergence study (default 25,50,100,200)")
    p.add_argument("--families", type=int, nargs="+", default=None, metavar="F", help="only these families")
    p.add_argument("--all-families", action="store_true", help="every family present in the training store")
    add_json_option(p, required=True, what="the result (required)")
    p.add_argument("--md", default=None, metavar="FILE",
                   help="Markdown table (default: the --json PATH with suffix .md; none for --json -)")
    p.add_argument("--plot", default=None, metavar="PREFIX", help="convergence chart PREFIX.png and PREFIX.svg")
    p.add_argument("--n-mc", type=int, default=20000, help="fresh inputs per surrogate probability (default 2e4)")
    p.add_argument("--max-degree", type=int, default=3, help="largest PCE total degree tried (default 3)")
    p.add_argument("--confidence", type=float, default=0.95, help="interval coverage (default 0.95)")
    p.add_argument("--seed", type=int, default=0, help="seed of every fit and surrogate probability (default 0)")
    add_tracker_options(p)  # as track / analyze, so the families are the ones they report
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from uqbrake.run.store import StoreError
    from uqbrake.analysis.validation import validate_surrogates, validation_markdown
    from uqbrake.report.convergence_plot import plot_convergence
    from uqbrake.run.preflight import check_out_file

    if not (0 < args.confidence < 1):
        raise CLIError(f"--confidence {args.confidence}: expected a number in (0, 1)")
    if args.n_mc < 100 or args.max_degree < 1:
        raise CLIError(f"need --n-mc >= 100 and --max-degree >= 1, got {args.n_mc} and {args.max_degree}")
    if args.laws:
        raise CLIError(f"validate names its one law with --law, got --laws {' '.join(args.laws)}")
    check_json_target(args.json_out)
    md = _md_path(args)
    if md is not None:
        check_out_file(md, option="--md")
    args.dirs = [args.train_dir, args.mc]  # tracker_settings reads the store(s) it needs from here
    settings = tracker_settings(args)
    try:
        results = validate_surrogates(args.train_dir, args.mc, law=args.law, surrogate=list(args.surrogate),
                                      sizes=args.sizes, families=args.families, all_families=args.all_families,
                                      confidence=args.confidence, seed=args.seed, n_mc=args.n_mc,
                                      settings=settings, reference=args.reference, max_degree=args.max_degree)
    except (StoreError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    write_json({"validations": [r.to_dict() for r in results]}, args.json_out)
    written = [shown(args.json_out)]
    if md is not None:
        md.parent.mkdir(parents=True, exist_ok=True)
        md.write_text(validation_markdown(results))
        written.append(md)
    if args.plot:
        written += plot_convergence(results, args.plot)
    _print_summary(results, written, summary_stream(args.json_out))
    return 0


def _md_path(args) -> Path | None:
    """The Markdown table's path: ``--md``, else the ``--json`` file with suffix ``.md``; none for ``--json -``."""
    if args.md:
        return Path(args.md)
    return None if args.json_out == STDOUT else Path(args.json_out).with_suffix(".md")


def _print_summary(results, written, stream) -> None:
    """One line per validated family, then the files written."""
    for r in results:
        for f in r.families:
            print(f"{r.surrogate:10s} family {f.family:4d}: Q2 {f.q2:.3f}, P surrogate {100 * f.p_surrogate:.1f} % "
                  f"[{100 * f.p_surrogate_ci[0]:.1f}, {100 * f.p_surrogate_ci[1]:.1f}], P MC {100 * f.p_mc:.1f} % "
                  f"[{100 * f.p_mc_ci[0]:.1f}, {100 * f.p_mc_ci[1]:.1f}], |dP| {100 * f.error:.1f} %", file=stream)
    print(f"{sum(len(r.families) for r in results)} family validations -> {', '.join(str(p) for p in written)}",
          file=stream)

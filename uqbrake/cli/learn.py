"""``uqbrake learn``: active learning of P[any mode unstable] into a run store (over
:func:`uqbrake.learn.study.learn_study`)."""

from __future__ import annotations

import argparse

from uqbrake.cli import CLIError
from uqbrake.cli.output import add_json_option, check_json_target, shown, summary_stream, write_json

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``learn`` sub-command."""
    from uqbrake.learn.families import MAX_FAMILIES, REFERENCES
    from uqbrake.learn.study import LEARN_MARGINS

    p = subparsers.add_parser(
        "learn", help="estimate P[any mode unstable] with few oracle runs: the next run where the surrogate is "
                      "least sure of the sign (AK-MCS)",
        description="The study's design of study.n rows (or --population) is the Monte Carlo population; only the "
                    "rows the learner chooses are run, into the ordinary resumable store DIR. Start from a "
                    "space-filling subset, fit a Gaussian process of the limit state (invariant: the discriminant "
                    "of the least stable mode and its nearest-frequency partner, smooth through the flutter onset; "
                    "pairs: the largest of it over adjacent pairs; families: one GP per tracked mode family, the "
                    "pair of its least stable mode and the tracker's coupling partner, in a series system; "
                    "growth: the raw largest growth rate, the baseline, flat on the stable side of undamped "
                    "models), run the rows of least U = |mean|/std (one per worker each round), stop when the "
                    "surrogate's bracket on P is within --target (never before both signs were seen) or at "
                    "--budget. P comes with its interval: the surrogate bracket and the population's sampling "
                    "error. DIR/learn.jsonl records every round's choice and why; a later uqbrake run on DIR "
                    "completes the direct Monte Carlo.")
    p.add_argument("spec", help="study spec (TOML)")
    p.add_argument("--out", required=True, metavar="DIR", help="run store folder (resumed if it exists)")
    p.add_argument("--budget", type=int, required=True, help="oracle runs at most, the initial design included")
    p.add_argument("--initial", type=int, default=None, metavar="N",
                   help="space-filling start (default max(2 d + 2, 8) for d uncertain parameters)")
    p.add_argument("--batch", type=int, default=None, help="runs per round (default: the number of workers)")
    p.add_argument("--target", type=float, default=0.005,
                   help="half-width of the surrogate's bracket on P to stop at (default 0.005)")
    p.add_argument("--margin", choices=LEARN_MARGINS, default="invariant",
                   help="limit state learned (default invariant)")
    p.add_argument("--max-families", type=int, default=MAX_FAMILIES, metavar="K",
                   help="with --margin families: families fitted at most, those ever unstable first, then the "
                        f"closest to it (default {MAX_FAMILIES})")
    p.add_argument("--references", type=int, default=REFERENCES, metavar="K",
                   help="with --margin families: reference runs tried when tracking the runs, the one giving the "
                        f"fewest families kept (default {REFERENCES})")
    p.add_argument("--surrogate", choices=("gp", "pce", "classifier"), default="gp",
                   help="GP regression of the margin, sparse PCE of it on the inputs' own polynomials (bootstrap "
                        "spread), or GP classifier of its sign (default gp)")
    p.add_argument("--band", default=None, metavar="FMIN:FMAX",
                   help="the event is an unstable mode between these frequencies [Hz] (default: any mode)")
    p.add_argument("--audit", type=int, default=0, metavar="K",
                   help="runs of the budget kept for a final check: K rows not yet run, drawn at random, held "
                        "out of the fit; P is corrected by them, with an interval that does not rest on the "
                        "surrogate's error model, and a surrogate bracket outside it is reported as contradicted "
                        "(default 0: no audit)")
    p.add_argument("--population", type=int, default=None, metavar="N",
                   help="Monte Carlo population size instead of the spec's study.n")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: spec, 1)")
    p.add_argument("--seed", type=int, default=None, help="seed of the start and the surrogate (default: the study's)")
    add_json_option(p, bare=True, what="the summary")
    p.set_defaults(func=run)
    return p


def _checked_options(args):
    """Refuse out-of-range numeric options (one-line ``CLIError``); the ``--band`` as ``(fmin, fmax)`` or None."""
    if args.budget < 2:
        raise CLIError(f"--budget must be at least 2 oracle runs, got {args.budget}")
    if args.initial is not None and not 2 <= args.initial <= args.budget:
        raise CLIError(f"--initial must be between 2 and --budget ({args.budget}), got {args.initial}")
    if not 0 <= args.audit <= args.budget - 2:
        raise CLIError(f"--audit must be between 0 and --budget less 2 ({args.budget - 2}), got {args.audit}")
    if args.batch is not None and args.batch < 1:
        raise CLIError(f"--batch must be at least 1, got {args.batch}")
    if args.references < 1:
        raise CLIError(f"--references must be at least 1, got {args.references}")
    if args.max_families < 1:
        raise CLIError(f"--max-families must be at least 1, got {args.max_families}")
    if not 0 < args.target < 1:
        raise CLIError(f"--target must be in (0, 1) (a half-width in P), got {args.target}")
    band = None
    if args.band is not None:
        try:
            band = tuple(float(x) for x in args.band.split(":"))
        except ValueError:
            band = ()
        if len(band) != 2 or not 0 <= band[0] < band[1]:
            raise CLIError(f"--band must be FMIN:FMAX in Hz with 0 <= FMIN < FMAX, got {args.band!r}")
    return band


def run(args) -> int:
    """``uqbrake learn``: exit 0, with the estimate and why it stopped on standard output."""
    from uqbrake.learn.study import learn_study
    from uqbrake.oracles import OracleUnavailable
    from uqbrake.run.preflight import check_input_file, check_out_folder
    from uqbrake.run.store import StoreError
    from uqbrake.study.spec import SpecError, load_spec

    band = _checked_options(args)
    check_input_file(args.spec, option="spec", what="a study spec (TOML)")
    try:
        spec = load_spec(args.spec)
        if args.population is not None:
            if args.population < args.budget:
                raise CLIError(f"--population ({args.population}) must be at least --budget ({args.budget})")
            spec = spec.with_n(args.population)
    except (SpecError, FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    if spec.n < args.budget:
        raise CLIError(f"the population ({spec.n} rows: study.n) is smaller than --budget ({args.budget}); "
                       "raise study.n or give --population")
    check_out_folder(args.out, option="--out")
    check_json_target(args.json_out)
    try:
        s = learn_study(spec, args.out, budget=args.budget, n_initial=args.initial, batch=args.batch,
                        target=args.target, margin=args.margin, surrogate=args.surrogate, band=band,
                        workers=args.workers, seed=args.seed, max_families=args.max_families,
                        references=args.references, audit=args.audit)
    except (SpecError, StoreError, OracleUnavailable, FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    if args.json_out is not None:
        write_json(s.to_dict(), args.json_out)
    text = summary_stream(args.json_out)
    what = f"{s.surrogate} of {s.margin}" + ("" if band is None else f", {band[0]:g}-{band[1]:g} Hz")
    print(f"P[unstable] = {s.p:.4f} [{s.interval[0]:.4f}, {s.interval[1]:.4f}] from {s.n_runs} oracle runs on a "
          f"population of {s.n_population} ({what}); surrogate [{s.surrogate_interval[0]:.4f}, "
          f"{s.surrogate_interval[1]:.4f}], sampling [{s.sampling_interval[0]:.4f}, {s.sampling_interval[1]:.4f}]; "
          f"stopped: {s.stop} -> {shown(args.json_out) if args.json_out else s.store + '/learn.json'}", file=text)
    if s.audit is not None:
        a = s.audit
        verdict = ("consistent with the surrogate's interval" if a["consistent"]
                   else "CONTRADICTS the surrogate's interval: do not trust it, raise --budget or change --margin")
        print(f"audit of {a['n_audit']} random rows held out of the fit: P = {a['p']:.4f} [{a['low']:.4f}, "
              f"{a['high']:.4f}], surrogate wrong on {a['misclassified']} of them (rate "
              f"[{a['misclassification_low']:.3f}, {a['misclassification_high']:.3f}]); {verdict}", file=text)
        if a["no_better_than_majority"]:
            print(f"the surrogate did no better on the audit than calling every row by its majority sign "
                  f"({a['misclassified']} against {a['majority_misclassified']} wrong): its P is no better informed "
                  f"than a share of random runs; plain Monte Carlo (uqbrake run on {s.store}) is the better use "
                  "of further runs", file=text)
    return 0

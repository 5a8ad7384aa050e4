"""``uqbrake analyze``: occurrence of instability per tracked family, labels, robust modes, Figure 5."""

from __future__ import annotations

import argparse
from pathlib import Path

from uqbrake.cli import CLIError
from uqbrake.cli.output import add_json_option, check_json_target, shown, summary_stream, write_json
from uqbrake.cli.report import add_squeal_lines_option, squeal_lines_from_args
from uqbrake.cli.track import add_tracker_options, read_studies, tracker_settings
from uqbrake.analysis.family_fit import KINDS as SURROGATES

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``analyze`` sub-command."""
    p = subparsers.add_parser(
        "analyze",
        help="occurrence of instability per tracked family (direct MC), labels, robust modes, Figure-5 plot",
        description="Track the stores' modes jointly (one store per friction law), then per family and law: "
                    "occurrence of instability with a binomial interval, frequency and real-part statistics, "
                    "robust flags (occurrence above each threshold under every law), nearest measured squeal "
                    "frequency when --squeal-lines are given (none by default). JSON: {laws, n_realisations, ..., "
                    "squeal_comparison (text), families: [{family, members [int], freq_hz_median, "
                    "p_unstable {law: p}, p_ci {law: [lo, hi]}, label, component, mn, robust {threshold: bool}, "
                    "nearest_squeal_hz, squeal_distance_hz, near_squeal, by_law}]}. The tracking is also written "
                    "to DIR/tracking of the first store (as by 'uqbrake track').",
    )
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run store folder(s), one per friction law")
    add_json_option(p, required=True, what="the summary (required)")
    p.add_argument("--plot", default=None, metavar="FILE",
                   help="Figure-5 chart: FILE.png and FILE.svg (suffix of FILE ignored)")
    add_squeal_lines_option(p)
    p.add_argument("--rtol", type=float, default=0.03, help="relative squeal-match tolerance (default 0.03)")
    p.add_argument("--tol-hz", type=float, default=0.0, help="absolute squeal-match tolerance [Hz] (default 0)")
    p.add_argument("--confidence", type=float, default=0.95, help="interval coverage (default 0.95)")
    p.add_argument("--interval", choices=("clopper-pearson", "wilson"), default="clopper-pearson")
    p.add_argument("--thresholds", type=float, nargs="+", default=[0.5, 0.7],
                   help="robustness thresholds (default 0.5 as in the paper, 0.7 as in Zhang et al.)")
    p.add_argument("--baselines", action="store_true",
                   help="also run the deterministic smooth/rough models (spec medians) through the oracle "
                        "and tracker; they become the reference and the plot's markers")
    p.add_argument("--no-mn", action="store_true", help="skip rotor (m, n) (needs the FE model for fe_brake)")
    p.add_argument("--surrogate", choices=SURROGATES, default=None,
                   help="also fit a surrogate (pce, gp or classified, as 'uqbrake fit') of each family's growth "
                        "rate per law and add p_unstable_surrogate, p_ci_surrogate and sobol (S1, ST per input, "
                        "groups) to every family; for gp and classified also sobol.indicator, the same indices "
                        "of the instability indicator (of 1[GP mean > 0] for gp, of the classifier's "
                        "P[unstable | x] for classified, as its 'of' says)")
    p.add_argument("--seed", type=int, default=0, help="seed of the surrogate bootstrap and MC (default 0)")
    add_tracker_options(p)
    p.set_defaults(func=run)
    return p


def _spec_of(study):
    from uqbrake.study.spec import SpecError, load_spec
    from uqbrake.run.store import RunStore

    man = RunStore.read(study.root).manifest()
    src = man.get("spec_source")
    if not src or not Path(src).is_file():
        raise CLIError(f"{study.root}: the study's spec file {src!r} is not available (needed for --baselines "
                       f"and (m, n))")
    try:
        return load_spec(src)
    except (SpecError, FileNotFoundError) as exc:
        raise CLIError(str(exc)) from None


def _first_spec(studies, specs):
    """The first store's spec (``None`` when not readable), for its labels."""
    spec = specs.get(studies[0].law)
    if spec is None:
        try:
            spec = _spec_of(studies[0])
        except CLIError:
            spec = None
    return spec


def _add_surrogates(args, studies, tr, summary) -> None:
    from uqbrake.analysis.store_fit import family_surrogate_entries, merge_surrogates

    specs = {}
    for st in studies:
        try:
            specs[st.law] = _spec_of(st)
        except CLIError:
            specs[st.law] = None
    entries, skipped = family_surrogate_entries(studies, specs, tr.family_rows(),
                                                [f["family"] for f in summary["families"]],
                                                surrogate=args.surrogate, seed=args.seed)
    merge_surrogates(summary, entries, args.surrogate)
    summary["surrogate_skipped"] = skipped


def _plot(args, stats, summary, labels, measured) -> None:
    from uqbrake.report.occurrence_plot import plot_occurrence

    marks = {}
    for rid, b in summary["baselines"].items():
        name, _, law = rid.partition("|")
        marks.setdefault(name, {})[law] = b["unstable_freq_hz"]
    plot_occurrence(stats, laws=summary["laws"], labels={f: lb.text for f, lb in labels.items()},
                    baselines=marks, measured_hz=measured,
                    threshold=min(args.thresholds) if args.thresholds else None, path=Path(args.plot),
                    title=" vs ".join(summary["laws"]))


def run(args) -> int:
    from uqbrake.analysis.occurrence import deterministic_baselines, occurrence_summary, track_studies
    from uqbrake.analysis.study import study_family_labels

    if not (0 < args.confidence < 1):
        raise CLIError(f"--confidence {args.confidence}: expected a number in (0, 1)")
    if any(not (0 <= t < 1) for t in args.thresholds):
        raise CLIError(f"--thresholds {args.thresholds}: expected numbers in [0, 1)")
    if args.rtol < 0 or args.tol_hz < 0:
        raise CLIError(f"--rtol {args.rtol} and --tol-hz {args.tol_hz}: expected numbers >= 0")
    check_json_target(args.json_out)
    settings = tracker_settings(args)
    studies = read_studies(args.dirs, args.laws)
    measured = squeal_lines_from_args(args.squeal_lines)
    specs = {}
    baselines = {}
    if args.baselines:
        specs = {st.law: _spec_of(st) for st in studies}  # all found before any oracle runs
        for st in studies:
            for name, res in deterministic_baselines(specs[st.law]).items():
                baselines[f"{name}|{st.law}"] = res
    try:
        tr = track_studies(studies, settings=settings, reference=args.reference, baselines=baselines)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    tr.save(studies[0].root / "tracking")
    labels, _, notes = study_family_labels(tr, studies, _first_spec(studies, specs), rotor_mn=not args.no_mn)
    for line in notes:
        print(line, file=summary_stream(args.json_out))
    try:
        stats, summary = occurrence_summary(tr, studies, labels=labels, measured_hz=measured, rtol=args.rtol,
                                            tol_hz=args.tol_hz, thresholds=args.thresholds,
                                            confidence=args.confidence, method=args.interval)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    if args.surrogate:
        _add_surrogates(args, studies, tr, summary)
    write_json(summary, args.json_out)
    if args.plot:
        _plot(args, stats, summary, labels, measured)
    unstable = [f for f in summary["families"] if any(p > 0 for p in f["p_unstable"].values())]
    robust = [f["family"] for f in summary["families"] if all(f["robust"].values()) and f["robust"]]
    print(f"{len(summary['families'])} families, {len(unstable)} unstable in some realisation, robust at all "
          f"thresholds: {robust} -> {shown(args.json_out)}", file=summary_stream(args.json_out))
    return 0

"""``uqbrake sweep``: a stability map of a study's oracle against one parameter (the mode-coupling
diagram), over :mod:`uqbrake.analysis.sweep`."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from uqbrake.cli import CLIError
from uqbrake.cli.output import add_json_option, check_json_target, shown, summary_stream, write_json

__all__ = ["add_parser", "run"]


def _assignment(text: str) -> tuple[str, float]:
    name, eq, value = text.partition("=")
    try:
        if not eq or not name.strip():
            raise ValueError
        return name.strip(), float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=NUMBER, got {text!r}") from None


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``sweep`` sub-command."""
    p = subparsers.add_parser(
        "sweep", help="growth rate and frequency of every mode against one parameter (mode-coupling diagram)",
        description="Run the study's oracle at --steps values of one parameter from --from to --to, the others "
                    "at their fixed values and the medians of the uncertain ones (as the deterministic "
                    "baselines; --set overrides any), follow the modes from step to step by MAC and eigenvalue "
                    "(continuation), and report each branch that goes unstable: its critical value (bisected "
                    "with --refine further CEAs), frequency and coupling partner (the branch whose frequency "
                    "approached it while its growth rate fell). Works with every oracle kind: lumped models, "
                    "matrices, the FE brake. Writes the JSON and, with --plot, PREFIX.png and PREFIX.svg.")
    p.add_argument("spec", metavar="SPEC", help="study spec TOML (its oracle, band, fixed and uncertain parameters)")
    p.add_argument("--param", required=True, metavar="NAME", help="the swept parameter (e.g. mu_c, mu, pressure)")
    p.add_argument("--from", dest="start", type=float, required=True, metavar="X", help="first value")
    p.add_argument("--to", dest="stop", type=float, required=True, metavar="X", help="last value")
    p.add_argument("--steps", type=int, default=41, help="values from --from to --to, evenly spaced (default 41)")
    p.add_argument("--set", dest="assign", type=_assignment, action="append", default=[], metavar="NAME=X",
                   help="another parameter's value (repeatable)")
    p.add_argument("--refine", type=int, default=0, metavar="K",
                   help="bisect each onset with K further CEAs (default 0: linear interpolation between steps)")
    p.add_argument("--sigma-tol", type=float, default=0.0, metavar="S",
                   help="growth rates up to S [1/s] count as stable (default 0)")
    p.add_argument("--rel-tol", type=float, default=1e-6, metavar="R",
                   help="... and so do growth rates up to R |lambda|, a damping ratio of -R (default 1e-6)")
    add_json_option(p, required=True, what="the branches and onsets (required)")
    p.add_argument("--plot", default=None, metavar="PREFIX", help="the diagram as PREFIX.png and PREFIX.svg")
    p.add_argument("--store", default=None, metavar="DIR",
                   help="per-family onsets instead: the run store of SPEC, tracked; every realisation where "
                        "--family is unstable is swept in --param from --from to its sampled value (--to unused)")
    p.add_argument("--family", type=int, default=None, metavar="F", help="the tracked family (with --store)")
    p.add_argument("--max-realisations", type=int, default=None, metavar="N",
                   help="with --store: at most N of the family's unstable realisations")
    p.set_defaults(func=run)
    return p


def _load(path):
    from uqbrake.study.spec import SpecError, load_spec

    try:
        return load_spec(path)
    except FileNotFoundError:
        raise CLIError(f"{path}: no such spec file") from None
    except SpecError as exc:
        raise CLIError(str(exc)) from None


def run(args) -> int:
    from uqbrake.analysis.sweep import onsets, sweep, track_branches
    from uqbrake.oracles.registry import build_oracle

    if args.store is not None or args.family is not None:
        return _run_family(args)
    if args.steps < 2:
        raise CLIError(f"--steps {args.steps}: expected at least 2")
    if not args.stop > args.start:
        raise CLIError(f"--to {args.stop} must be above --from {args.start}")
    if args.sigma_tol < 0 or not 0 <= args.rel_tol < 1:
        raise CLIError(f"--sigma-tol {args.sigma_tol} and --rel-tol {args.rel_tol}: expected S >= 0 and 0 <= R < 1")
    if args.refine < 0:
        raise CLIError(f"--refine {args.refine}: expected 0 or more bisection steps")
    check_json_target(args.json_out)
    spec = _load(args.spec)
    base = spec.medians()
    known = set(base)
    if args.param not in known:
        raise CLIError(f"--param {args.param!r} is not a parameter of {args.spec}; its parameters: "
                       f"{', '.join(sorted(known))}")
    for name, value in args.assign:
        if name not in known:
            raise CLIError(f"--set {name}: not a parameter of {args.spec}; its parameters: {', '.join(sorted(known))}")
        base[name] = value
    oracle = build_oracle(spec)
    seed = np.random.SeedSequence(spec.seed).spawn(1)[0]
    values = np.linspace(args.start, args.stop, args.steps)
    progress = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        def progress(it):
            return tqdm(it, desc=f"sweep {args.param}", unit="CEA", file=sys.stderr)
    try:
        results = sweep(oracle, base, args.param, values, seed=seed, progress=progress)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    br = track_branches(values, results)
    refine = (lambda v: oracle({**base, args.param: float(v)}, seed=seed)) if args.refine else None
    found = onsets(br, sigma_tol=args.sigma_tol, rel_tol=args.rel_tol, refine=refine, refine_steps=args.refine)
    doc = _document(args, spec, base, br, found)
    write_json(doc, args.json_out)
    written = [shown(args.json_out)]
    if args.plot:
        from uqbrake.report.sweep_plot import plot_sweep

        unit = spec.units.get(args.param, "")
        written += plot_sweep(br, found, args.plot, name=args.param, unit=unit or "",
                              title=f"{spec.name}: {len(found)} onset(s) in {args.param} "
                                    f"[{args.start:g}, {args.stop:g}]", sigma_tol=args.sigma_tol,
                              rel_tol=args.rel_tol)
    out = summary_stream(args.json_out)
    print(f"sweep of {args.param} over [{args.start:g}, {args.stop:g}] in {args.steps} steps: "
          f"{br.n_branches} branches, {len(found)} go unstable", file=out)
    for o in found:
        partner = ("no coupling partner (destabilised alone)" if o.partner is None else
                   f"partner branch {o.partner} (gap {o.partner_gap_hz[0]:.4g} -> {o.partner_gap_hz[1]:.4g} Hz)")
        print(f"  branch {o.branch}: {args.param}_crit = {o.value:.6g} at {o.freq_hz:.6g} Hz, max sigma "
              f"{o.max_sigma:.4g} 1/s, {partner}", file=out)
    print("wrote " + ", ".join(str(w) for w in written), file=out)
    return 0


def _run_family(args) -> int:
    from uqbrake.analysis.family_onsets import family_onsets
    from uqbrake.analysis.occurrence import track_studies
    from uqbrake.cli.track import read_studies
    from uqbrake.oracles.registry import build_oracle

    if args.store is None or args.family is None:
        raise CLIError("--store and --family go together (per-family onsets)")
    if args.steps < 2 or args.refine < 0:
        raise CLIError(f"--steps {args.steps}, --refine {args.refine}: expected at least 2 and 0 or more")
    check_json_target(args.json_out)
    spec = _load(args.spec)
    (study,) = read_studies([args.store])
    tr = track_studies([study])
    try:
        res = family_onsets(build_oracle(spec), study, tr, args.family, args.param, start=args.start,
                            n_steps=args.steps, refine=args.refine, max_realisations=args.max_realisations,
                            rel_tol=args.rel_tol)
    except ValueError as exc:
        raise CLIError(str(exc)) from None
    c = res.critical
    doc = {"spec": str(args.spec), "store": str(args.store), "family": res.family, "param": res.param,
           "rows": [{"realisation": r.realisation, "value": r.value,
                     "critical": None if not np.isfinite(r.critical) else r.critical, "sigma": r.sigma,
                     "member": r.member, "partner_family": r.partner_family, "partner_member": r.partner_member,
                     "partner_freq_hz": r.partner_freq_hz} for r in res.rows],
           "critical_quantiles": None if not c.size else dict(zip(("q10", "median", "q90"),
                                                                  np.quantile(c, [0.1, 0.5, 0.9]).tolist(),
                                                                  strict=True)),
           "partners": [{"family": None if f is None else f[0], "member": None if f is None else f[1], "count": k}
                        for f, k in res.partners()]}
    write_json(doc, args.json_out)
    out = summary_stream(args.json_out)
    print(res.text(), file=out)
    print(f"wrote {shown(args.json_out)}", file=out)
    return 0


def _document(args, spec, base, br, found) -> dict:
    def col(a):
        return [None if not np.isfinite(x) else float(x) for x in a]

    return {
        "spec": str(args.spec), "study": spec.name, "param": args.param, "values": [float(v) for v in br.values],
        "base": {k: float(v) for k, v in base.items()},
        "units": {k: u for k, u in spec.units.items() if u},
        "branches": [{"branch": b, "freq_hz": col(br.freq_hz[:, b]), "sigma": col(br.sigma[:, b])}
                     for b in range(br.n_branches)],
        "onsets": [{"branch": o.branch, "critical_value": o.value, "freq_hz": o.freq_hz, "partner": o.partner,
                    "partner_gap_hz": None if o.partner_gap_hz is None else list(o.partner_gap_hz),
                    "max_sigma": o.max_sigma} for o in found],
        "refine_steps": args.refine, "sigma_tol": args.sigma_tol, "rel_tol": args.rel_tol,
    }


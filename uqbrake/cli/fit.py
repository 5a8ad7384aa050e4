"""``uqbrake fit``: surrogates of the tracked families of run stores (over
:func:`uqbrake.analysis.store_fit.fit_store_surrogates`)."""

from __future__ import annotations

import argparse

from uqbrake.cli import CLIError
from uqbrake.cli.output import add_json_option, check_json_target, shown, summary_stream, write_json
from uqbrake.analysis.family_fit import KINDS as SURROGATES

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "fit", help="fit surrogates (PCE, GP, classified) of each tracked family's growth rate, with P[unstable] "
                    "and Sobol indices",
        description="Track the stores jointly (one per friction law), fit one surrogate of every family's growth "
                    "rate Re(lambda) [1/s] per law on the design inputs, and write per family and law: the direct "
                    "MC occurrence, the surrogate's P[unstable] with its interval (sampling error combined with the "
                    "surrogate's error: PCE bootstrap, GP posterior draws, classifier latent draws through its "
                    "link; for classified P is the mean of the classifier's P[unstable | x] over fresh inputs), the "
                    "leave-one-out Q2 (per side for classified) and the Sobol indices (S1, ST per input, groups; "
                    "from PCE coefficients, or SALib on the GP mean) of the growth rate and, under "
                    "sobol.indicator, of the instability indicator (SALib on 1[surrogate > 0], or on the "
                    "classifier's P[unstable | x]; its 'of' says which). Surrogates: pce (sparse PCE), gp (Matern "
                    "GP), classified (GP classifier of the CEA's unstable flag + GP growth rate per side: the "
                    "remedy for the kink at onset and for undamped models). Families absent from a realisation "
                    "count as stable there.")
    p.add_argument("dirs", nargs="+", metavar="DIR", help="run store folder(s), one per friction law")
    p.add_argument("--surrogate", choices=SURROGATES, default="pce", help="surrogate kind (default pce)")
    p.add_argument("--laws", nargs="+", default=None, metavar="NAME", help="names of the stores in comparisons")
    add_json_option(p, required=True, what="the result (required)")
    p.add_argument("--max-degree", type=int, default=3, help="largest PCE total degree tried (default 3)")
    p.add_argument("--n-mc", type=int, default=20000, help="fresh inputs per surrogate probability (default 2e4)")
    p.add_argument("--unstable-only", action="store_true", help="only families unstable in some realisation")
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap and the fresh inputs (default 0)")
    p.add_argument("--pce-basis", choices=("isoprobabilistic", "native", "best"), default="isoprobabilistic",
                   help="pce: Legendre/Hermite polynomials of the iso-probabilistic germ, polynomials orthonormal to "
                        "each input's own distribution (three-term recurrence), or both with the larger LOO Q2 "
                        "kept per family (default isoprobabilistic)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from uqbrake.analysis.store_fit import fit_store_surrogates
    from uqbrake.run.preflight import check_run_store
    from uqbrake.run.store import StoreError

    if args.max_degree < 1 or args.n_mc < 100:
        raise CLIError(f"need --max-degree >= 1 and --n-mc >= 100, got {args.max_degree} and {args.n_mc}")
    if args.laws is not None and len(args.laws) != len(args.dirs):
        raise CLIError(f"--laws gives {len(args.laws)} names for {len(args.dirs)} stores")
    for d in args.dirs:
        check_run_store(d)
    check_json_target(args.json_out)
    try:
        extra = {} if args.surrogate != "pce" else {"pce_basis": args.pce_basis}
        res = fit_store_surrogates(args.dirs, args.laws, surrogate=args.surrogate, unstable_only=args.unstable_only,
                                   max_degree=args.max_degree, n_mc=args.n_mc, seed=args.seed, **extra)
    except (StoreError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    write_json(res, args.json_out)
    text = summary_stream(args.json_out)
    for e in res["families"]:
        basis = f" ({e['basis']})" if "basis" in e and args.pce_basis != "isoprobabilistic" else ""
        print(f"family {e['family']:4d} {e['law']}: Q2 {e['q2_loo']:.3f}{basis}, "
              f"P direct {100 * e['p_unstable']:.1f} %, "
              f"surrogate {100 * e['p_unstable_surrogate']:.1f} % [{100 * e['p_ci_surrogate'][0]:.1f}, "
              f"{100 * e['p_ci_surrogate'][1]:.1f}]", file=text)
    print(f"{len(res['families'])} surrogates fitted, {len(res['skipped'])} skipped -> {shown(args.json_out)}",
          file=text)
    return 0

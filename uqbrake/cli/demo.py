"""``uqbrake demo``: the built-in default study end to end (see :mod:`uqbrake.demo`)."""

from __future__ import annotations

import argparse
import json
import sys

from uqbrake.cli import CLIError
from uqbrake.cli.output import STDOUT, add_json_option, check_json_target, write_json
from uqbrake.cli.report import add_squeal_lines_option, squeal_lines_from_args

__all__ = ["add_parser", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``demo`` sub-command."""
    p = subparsers.add_parser(
        "demo",
        help="run the built-in default study end to end (run, track, MC statistics, surrogate, report)",
        description="Sample and run the default study into resumable stores (OUT/stores), track the modes, "
                    "compute the occurrence of instability, fit PCE surrogates with Sobol indices and write "
                    "OUT/report/report.html. The default is the paper's FE brake on the coarse mesh under both "
                    "friction laws (n = 24 each, nominal basis, baselines, dyno squeal lines; a few minutes on "
                    "two cores); --tub runs the TU Berlin brake matrices instead; --full is the paper-scale FE "
                    "study (140 + 180 realisations on the default mesh, hours: use --scheduler).",
    )
    p.add_argument("--out", default="uqbrake-demo", metavar="DIR", help="output folder (default ./uqbrake-demo)")
    p.add_argument("--full", action="store_true", help="the paper-scale FE study instead of the default")
    p.add_argument("--fe", action="store_true",
                   help="the coarse-mesh FE brake under both laws, n = 24 each (nominal basis), with baselines and "
                        "dyno squeal lines (the default)")
    p.add_argument("--tub", action="store_true",
                   help="the TU Berlin brake matrices (4669 DOF, full-space CEA, 60 LHS realisations) instead")
    p.add_argument("--spec", nargs="+", default=None, metavar="TOML",
                   help="run these study specs (one per friction law) instead")
    p.add_argument("--laws", nargs="+", default=None, metavar="NAME", help="names of the studies in comparisons")
    p.add_argument("--n", type=int, default=None, help="realisations per study instead of the specs' study.n")
    p.add_argument("--no-baselines", action="store_true", help="skip the deterministic baselines")
    add_squeal_lines_option(p, default="'paper' for the paper's FE brake (the default demo, --fe, --full), "
                                       "none for --tub and --spec")
    add_json_option(p, what="the report's report.json", text="the progress lines then go to standard error")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: spec, 1)")
    p.add_argument("--scheduler", default=None, metavar="ADDR", help="Dask scheduler address")
    p.add_argument("--seed", type=int, default=0, help="seed of the PCE bootstrap and surrogate MC (default 0)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
    return p


def _preflight(args, plan) -> str | None:
    """Check the plan's specs, ``--out``, the scheduler and ``--measured`` before the demo prints or
    creates anything; returns the normalised scheduler address (``None``: local workers)."""
    from uqbrake.run.preflight import check_out_folder, check_scheduler
    from uqbrake.study.spec import load_spec

    specs = [load_spec(p) for p in plan.specs]
    check_out_folder(args.out, option="--out", marker="stores", what="an earlier demo folder, which holds stores/")
    scheduler = None
    if args.scheduler is not None:
        scheduler = check_scheduler(args.scheduler, option="--scheduler")
    else:
        for path, sp in zip(plan.specs, specs, strict=True):
            if sp.run.scheduler is not None:
                check_scheduler(sp.run.scheduler, option=f"{path}: run.scheduler")
    if plan.measured not in (None, "paper"):
        squeal_lines_from_args(plan.measured)
    check_json_target(args.json_out)
    return scheduler


def run(args) -> int:
    """``uqbrake demo``: :func:`uqbrake.demo.run_demo` of the chosen plan; exit 0, or 1 when realisations failed.

    The inputs are checked first (:func:`_preflight`), so a bad one prints one line and creates nothing.
    """
    from uqbrake.demo import demo_plan, run_demo
    from uqbrake.oracles import OracleUnavailable
    from uqbrake.run.preflight import check_input_file
    from uqbrake.study.spec import SpecError
    from uqbrake.run.store import StoreError

    for name in ("n", "workers"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise CLIError(f"--{name} {v}: expected an integer >= 1")
    if sum(map(bool, (args.full, args.fe, args.tub, args.spec))) > 1:
        raise CLIError("--full, --fe, --tub and --spec exclude each other")
    for path in args.spec or ():
        check_input_file(path, option="--spec", what="a study spec (TOML)")
    try:
        plan = demo_plan(full=args.full, tub=args.tub, specs=args.spec, laws=args.laws, n=args.n,
                         baselines=False if args.no_baselines else None,
                         measured=args.squeal_lines)
        scheduler = _preflight(args, plan)
    except (SpecError, StoreError, OracleUnavailable, FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    try:
        result = run_demo(args.out, plan, workers=args.workers, scheduler=scheduler,
                          progress=not args.no_progress, seed=args.seed, echo=_echo(args.json_out))
    except (SpecError, StoreError, OracleUnavailable, FileNotFoundError, ValueError) as exc:
        raise CLIError(str(exc)) from None
    except (OSError, TimeoutError) as exc:
        if scheduler is None:
            raise
        raise CLIError(f"--scheduler {scheduler}: the Dask scheduler failed ({type(exc).__name__}: "
                       f"{' '.join(str(exc).split())})") from None
    if args.json_out is not None:
        write_json(json.loads(result.report.json.read_text(encoding="utf-8")), args.json_out)
    return 0 if all(r.n_failed == 0 for r in result.runs) else 1


def _echo(json_out):
    """The demo's progress printer: standard error under ``--json -``, else standard output."""
    stream = sys.stderr if json_out == STDOUT else sys.stdout
    return lambda line: print(line, file=stream, flush=True)

"""``uqbrake run``: run (or resume) a study into a run store."""

from __future__ import annotations

import argparse
import sys

from uqbrake.cli import CLIError
from uqbrake.cli.output import add_json_option, check_json_target, summary_stream, write_json

__all__ = ["add_parser", "check_options", "run"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``run`` sub-command."""
    p = subparsers.add_parser(
        "run",
        help="run a study into a resumable store (local processes or Dask)",
        description="Run every realisation of a study spec and store one record per realisation in "
                    "DIR. Re-running the same command resumes: finished records are kept, failed ones "
                    "are tried again. Same seed, same records, whatever the backend or worker count. One run "
                    "writes a store at a time (DIR/writer.lock); damaged records are moved to DIR/quarantine "
                    "and computed again.",
    )
    p.add_argument("spec", help="study spec (TOML)")
    p.add_argument("--out", required=True, metavar="DIR", help="run store folder")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: spec, 1)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="Dask scheduler address, e.g. tcp://host:8786 (instead of local workers)")
    p.add_argument("--n", type=int, default=None,
                   help="sample size instead of the spec's study.n; on an existing store the design grows to it "
                        "and every record is kept (Sobol and MC rows are nested, an LHS is augmented)")
    p.add_argument("--new-design", action="store_true",
                   help="give an existing store a fresh design of --n rows even if finished records then fall "
                        "outside it (refused otherwise)")
    p.add_argument("--retries", type=int, default=None, help="extra attempts per failing realisation")
    p.add_argument("--chunk-size", type=int, default=None, help="realisations per task (0: automatic)")
    p.add_argument("--wait", type=float, default=0.0, metavar="SECONDS",
                   help="wait this long for another run writing DIR to finish (default 0: refuse at once)")
    p.add_argument("--warm-cache", default="auto", metavar="DIR|off",
                   help="where the FE brake's model and warm-up (nominal modes, static basis) are kept for later "
                        "runs and other workers (default: $UQBRAKE_CACHE, else ~/.cache/uqbrake; off: none)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json_option(p, bare=True, what="the run summary")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """``uqbrake run``: :func:`uqbrake.run.runner.run_study` on the spec; exit 0, or 1 when realisations failed.

    Every input is checked before the store is created or a job starts: the options, the spec,
    the ``--out`` folder (:func:`uqbrake.run.preflight.check_out_folder`) and the scheduler of
    ``--scheduler`` or of the spec's ``[run]`` (:func:`uqbrake.run.preflight.check_scheduler`).
    """
    from uqbrake.oracles import OracleUnavailable
    from uqbrake.run.preflight import check_input_file, check_out_folder, check_scheduler
    from uqbrake.run.runner import run_study
    from uqbrake.study.spec import SpecError, load_spec
    from uqbrake.run.store import StoreError

    check_options(args)
    check_input_file(args.spec, option="spec", what="a study spec (TOML)")
    try:
        spec = load_spec(args.spec)
    except (SpecError, FileNotFoundError) as exc:
        raise CLIError(str(exc)) from None
    check_out_folder(args.out, option="--out")
    check_json_target(args.json_out)
    scheduler = args.scheduler if args.scheduler is not None else spec.run.scheduler
    where = "--scheduler" if args.scheduler is not None else f"{args.spec}: run.scheduler"
    if scheduler is not None:
        scheduler = check_scheduler(scheduler, option=where)
    try:
        summary = run_study(spec, args.out, workers=args.workers, scheduler=scheduler, retries=args.retries,
                            n=args.n, chunk_size=args.chunk_size, progress=False if args.no_progress else None,
                            wait_s=args.wait, warm_cache=args.warm_cache, new_design=args.new_design)
    except (SpecError, StoreError, OracleUnavailable, FileNotFoundError) as exc:
        raise CLIError(str(exc)) from None
    if summary.stale_lock:
        print(f"uqbrake: note: took over {summary.store}/writer.lock from {summary.stale_lock}, which ended "
              f"without releasing it", file=sys.stderr)
    if summary.grown_from is not None:
        how = {"lhs": "Latin hypercube augmented in the strata its points left empty",
               "sobol": "the scrambled Sobol sequence continued", "mc": "more i.i.d. rows"}[spec.design.method]
        print(f"uqbrake: note: design grown from {summary.grown_from} to {summary.n_design} rows ({how}); the "
              f"{summary.grown_from} earlier rows and their records kept", file=sys.stderr)
    if summary.n_orphaned:
        print(f"uqbrake: note: --new-design: {summary.n_orphaned} finished records of the earlier design fall "
              f"outside the new one (kept in {summary.store}/records, unused)", file=sys.stderr)
    for q in summary.quarantined:
        print(f"uqbrake: note: damaged record {q['name']} ({q['reason']}) moved to {summary.store}/quarantine "
              f"and computed again", file=sys.stderr)
    if args.json_out is not None:
        write_json(summary.to_dict(), args.json_out)
    print(f"{summary.n_done}/{summary.n_design} done, {summary.n_failed} failed, {summary.n_computed} computed "
          f"now ({summary.backend}, {summary.wall_s:.2f} s) -> {summary.store}", file=summary_stream(args.json_out))
    return 0 if summary.n_failed == 0 else 1


def check_options(args) -> None:
    """``--workers`` and ``--n`` >= 1, ``--retries`` and ``--chunk-size`` >= 0 (those given)."""
    for name in ("workers", "n"):
        v = getattr(args, name)
        if v is not None and v < 1:
            raise CLIError(f"--{name} {v}: expected an integer >= 1")
    if args.wait < 0:
        raise CLIError(f"--wait {args.wait:g}: expected seconds >= 0")
    for name in ("retries", "chunk_size"):
        v = getattr(args, name)
        if v is not None and v < 0:
            raise CLIError(f"--{name.replace('_', '-')} {v}: expected an integer >= 0")

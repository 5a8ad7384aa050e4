"""The paper's stochastic CEA study end to end on our FE brake.

Runs, from ``uqbrake/data/studies/paper_coulomb.toml`` and ``uqbrake/data/studies/paper_velocity.toml`` (the paper's
inputs as read in ``uqbrake/data/paper_inputs.toml``: 1 MPa, 10 km/h, uncertain friction, lining moduli and
i.i.d. lining roughness):

1. the deterministic smooth and rough baselines and the optimised-LHS studies under the Coulomb
   (140 realisations) and the velocity-dependent law (180), through the runner (resumable stores);
2. joint mode tracking of both laws, occurrence of instability per family with Clopper-Pearson
   intervals, robust modes under both laws, comparison with the paper's dyno squeal frequencies,
   PCE surrogates of each family's growth rate with Sobol indices, and the calibration loop's
   result, as the HTML/Markdown report of ``uqbrake report`` (:func:`uqbrake.demo.run_demo`);
3. with ``--mc N``: a direct Monte Carlo store of ``N`` realisations per law (same inputs, plain
   MC design, another seed) and the surrogate validation of ``uqbrake validate`` (LHS store as
   training set, nested prefixes of it, against the direct MC occurrence). A later run without
   ``--mc`` remakes the report only and keeps the validation recorded in ``summary.json``.

The committed outputs go to ``--results`` (specs, analysis JSON, report, figures, validation, and a
README.md from them by ``experiments/paper_study_readme.py``);
the stores to ``--out``. ``--level`` picks the FE mesh (``coarse``: 15,834 DOF; ``default``: 80,922
DOF, hours per study on two cores with the ``nominal`` basis, 32 min of worker time with ``static``;
``--scheduler`` takes a Dask cluster); ``--basis`` the oracle's projection basis (``nominal``:
nominal modes with static corrections, ``oracle/fe/ritz.py``; ``static``: one fixed basis for every
realisation, ``oracle/fe/static_basis.py``).

Usage::

    python experiments/paper_study.py --level coarse --out runs/paper_study_coarse \\
        --results experiments/results/paper_study_coarse [--mc 500] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPECS = {"coulomb": "studies/paper_coulomb.toml", "velocity": "studies/paper_velocity.toml"}  # in uqbrake/data
PAPER_N = {"coulomb": 140, "velocity": 180}


def _level_calibration(level: str):
    """The Table 1 calibration report of the same mesh level (the report shows it), or None."""
    folder = "calibration_table1" if level == "coarse" else f"calibration_table1_{level}"
    path = ROOT / "experiments" / "results" / folder / "report.json"
    return path if path.is_file() else None


def derived_spec(law: str, folder: Path, *, level: str, basis: str, n: int, name: str, design: str | None = None,
                 seed: int | None = None, brake: Path | None = None) -> Path:
    """Write the paper spec of ``law`` into ``folder`` with the mesh level, basis, size and name set.

    Relative paths of the original (model, inputs) are rewritten for the new location; ``brake``
    (a brake spec TOML) replaces the default FE brake.
    """
    from uqbrake.resources import data_path

    src = data_path(SPECS[law])
    text = src.read_text()
    folder = Path(folder).resolve()

    def fix(m):
        target = (src.parent / m.group(2)).resolve()
        return f'{m.group(1)} = "{Path(os.path.relpath(target, folder)).as_posix()}"'

    text = re.sub(r'^(model|file) = "(\.\./[^"]+)"', fix, text, flags=re.M)
    if brake is not None:
        rel = Path(os.path.relpath(Path(brake).resolve(), folder)).as_posix()
        text = re.sub(r'^model = "[^"]+"', f'model = "{rel}"', text, count=1, flags=re.M)
    text = re.sub(r'^name = "paper_[a-z]+"', f'name = "{name}"', text, count=1, flags=re.M)
    text = re.sub(r"^n = \d+", f"n = {int(n)}", text, count=1, flags=re.M)
    what = "plain Monte Carlo" if design == "mc" else "optimised LHS"
    text = re.sub(r'^description = "[^"]*"',
                  f'description = "FE brake ({level} mesh), {law} friction, paper\'s inputs, {what} of {int(n)}"',
                  text, count=1, flags=re.M)
    if seed is not None:
        text = re.sub(r"^seed = \d+", f"seed = {int(seed)}", text, count=1, flags=re.M)
    if design is not None:
        text = re.sub(r'(\[design\]\n)method = "[a-z]+"\noptimization = "[a-z-]+"', rf'\1method = "{design}"', text)
    text = text.replace('[oracle]\nname = "fe_brake"\n',
                        f'[oracle]\nname = "fe_brake"\nlevel = "{level}"\nbasis = "{basis}"\n')
    head = (f"# Derived by experiments/paper_study.py from uqbrake/data/{SPECS[law]}: level {level}, basis "
            f"{basis}, n = {n}{', design ' + design if design else ''}"
            f"{', brake ' + Path(brake).name if brake is not None else ''}.\n")
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"spec_{name}.toml"
    path.write_text(head + text)
    return path


def main(argv=None) -> int:
    from uqbrake.run.threads import pin_blas_threads

    pin_blas_threads(1)  # this script owns its process; library runs limit BLAS threads only inside their calls
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="coarse", choices=("coarse", "default", "fine"))
    ap.add_argument("--basis", default="nominal", choices=("nominal", "realisation", "static", "static2"))
    ap.add_argument("--n-coulomb", type=int, default=PAPER_N["coulomb"])
    ap.add_argument("--n-velocity", type=int, default=PAPER_N["velocity"])
    ap.add_argument("--mc", type=int, default=0, help="direct MC realisations per law for the surrogate validation")
    ap.add_argument("--mc-velocity", type=int, default=None, help="direct MC realisations of the velocity law "
                    "(default --mc)")
    ap.add_argument("--out", default="runs/paper_study", help="stores and the full report (default runs/paper_study)")
    ap.add_argument("--results", default=None, help="folder of the committed outputs")
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--scheduler", default=None, help="Dask scheduler address")
    ap.add_argument("--n-mc", type=int, default=1_000_000, help="surrogate samples per probability (default 1e6)")
    ap.add_argument("--validate-only", action="store_true",
                    help="keep the report of an earlier run (its summary.json); only the MC stores and validation")
    ap.add_argument("--cluster-rtol", type=float, default=0.05, help="tracker cluster window (default 0.05)")
    ap.add_argument("--coupled-span", type=float, default=0.05, help="tracker coupled-family span (default 0.05)")
    ap.add_argument("--surrogates", nargs="+", default=["pce", "classified"], help="kinds validated with --mc")
    ap.add_argument("--brake", default=None, help="brake spec TOML in place of oracle/fe/default_brake.toml "
                    "(e.g. the calibrated brake of experiments/table1_geometry.py)")
    ap.add_argument("--sensitivities", action="store_true",
                    help="the report's growth-rate sensitivities and checked stabilising changes (oracle runs)")
    ap.add_argument("--onsets", type=int, default=0, help="the report's critical friction from N unstable "
                    "realisations per family and law (about 24 oracle runs each; default 0)")
    ap.add_argument("--calibration", default=None, help="calibration report.json the report shows (default: the "
                    "Table 1 calibration of the mesh level)")
    args = ap.parse_args(argv)

    from uqbrake.cli import main as cli
    from uqbrake.demo import DemoPlan, run_demo

    out = Path(args.out)
    results = Path(args.results) if args.results else out / "results"
    results.mkdir(parents=True, exist_ok=True)
    n = {"coulomb": args.n_coulomb, "velocity": args.n_velocity}
    specs = [derived_spec(law, results, level=args.level, basis=args.basis, n=n[law], name=f"{law}", brake=args.brake)
             for law in n]
    desc = (f"Paper study on our FE brake ({args.level} mesh, {args.basis} basis): Coulomb and velocity-dependent "
            f"friction, {n['coulomb']} + {n['velocity']} optimised-LHS realisations (the paper: 140 + 180), "
            "deterministic smooth and rough baselines, compared with the paper's dyno squeal frequencies.")
    t0 = time.perf_counter()
    from uqbrake.analysis.occurrence import store_mac_rows
    from uqbrake.run.runner import run_study
    from uqbrake.study.spec import load_spec
    from uqbrake.modes.tracking import TrackerSettings

    computed_now = {}  # realisations this command computed per LHS store (0: read from an earlier run)
    for spec in specs:  # the stores first (resumable), so that the tracker can read their observation rows
        sp = load_spec(spec)
        print(f"[run] {sp.name}: {sp.n} realisations", flush=True)
        computed_now[sp.name] = run_study(sp, out / "stores" / sp.name, workers=args.workers,
                                          scheduler=args.scheduler, progress=None).n_computed
    # FE stores: MAC on the rotor's observation rows, 5 % cluster window and coupled span (measured on the
    # coarse FE study: experiments/results/paper_fig5_coarse100/README.md)
    settings = TrackerSettings(cluster_rtol=args.cluster_rtol, coupled_span_rtol=args.coupled_span,
                               mac_rows=store_mac_rows(out / "stores" / "coulomb", "auto"))
    summary_path = results / "summary.json"
    if args.validate_only:
        if summary_path.is_file():
            summary = json.loads(summary_path.read_text())
        else:  # an earlier run stopped after its report
            rep = json.loads((results / "report" / "report.json").read_text())
            summary = {"n_families": rep["families"]["n_families"]}
        timings = summary.get("timings_s", {})
    else:
        calibration = Path(args.calibration) if args.calibration else _level_calibration(args.level)
        res = run_demo(out, DemoPlan(tuple(specs), ("coulomb", "velocity"), None, True, "paper", desc, calibration),
                       workers=args.workers, scheduler=args.scheduler,
                       report_options={"analysis_options": {"settings": settings},
                                       "sensitivities": args.sensitivities,
                                       "onsets": {"max_realisations": args.onsets} if args.onsets else None})
        timings = {k: float(v) for k, v in res.timings.items()}
        report = Path(res.report.html).parent
        dest = results / "report"
        if dest.exists():
            shutil.rmtree(dest)
        shutil.copytree(report, dest)
        summary = {"n_families": res.n_families, "stores": [str(st) for st in res.stores]}
        if not args.mc and summary_path.is_file():  # a report-only rerun keeps the earlier validation
            earlier = json.loads(summary_path.read_text())
            for key in ("validation", "wall_validate_s"):
                if key in earlier:
                    summary[key] = earlier[key]
            timings.update({k: v for k, v in earlier.get("timings_s", {}).items() if k.endswith("_mc")})
    summary = {**summary, "level": args.level, "basis": args.basis, "n": n, "brake": args.brake,
               "sensitivities": bool(args.sensitivities), "onsets": int(args.onsets),
               "tracker": {"cluster_rtol": args.cluster_rtol, "coupled_span_rtol": args.coupled_span,
                           "mac_rows": "rotor" if settings.mac_rows is not None else "all"},
               "timings_s": timings, "lhs_computed_now": computed_now}
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    if args.mc:
        summary["validation"] = {}
        n_mc_law = {"coulomb": args.mc, "velocity": args.mc_velocity or args.mc}
        for law, _spec in zip(n, specs, strict=True):
            mc_spec = derived_spec(law, results, level=args.level, basis=args.basis, n=n_mc_law[law], name=f"{law}_mc",
                                   design="mc", seed=10_000 + PAPER_N[law], brake=args.brake)
            store = out / "stores" / f"{law}_mc"
            t1 = time.perf_counter()
            s = run_study(load_spec(mc_spec), store, workers=args.workers, scheduler=args.scheduler, progress=None)
            timings[f"run {law}_mc"] = time.perf_counter() - t1
            sizes = ",".join(str(k) for k in (25, 50, 100, n[law]) if k <= n[law])
            js = results / f"validation_{law}.json"
            rc = cli(["validate", str(out / "stores" / law), "--mc", str(store), "--law", law, "--surrogate",
                      *args.surrogates, "--sizes", sizes, "--json", str(js), "--plot",
                      str(results / f"validation_{law}"), "--n-mc", str(args.n_mc),
                      "--cluster-rtol", str(args.cluster_rtol), "--coupled-span", str(args.coupled_span)])
            summary["validation"][law] = {"mc_done": s.n_done, "mc_failed": s.n_failed, "json": js.name, "rc": rc}
    # --validate-only keeps the wall time of the run that made the report
    summary["wall_validate_s" if args.validate_only else "wall_s"] = time.perf_counter() - t0
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    from paper_study_readme import main as write_readme  # beside this script

    write_readme([str(results)])
    print(f"[paper_study] {summary['n_families']} families; results in {results} (README.md written)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

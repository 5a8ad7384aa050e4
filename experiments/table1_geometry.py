"""Table 1 with the unknown geometry calibrated: DOE of FE runs, surrogates, calibration, FE check.

Geometry changes the mesh, so it cannot enter the calibration as a matrix modification. This
script

1. ``doe``: draws a seeded Latin hypercube over :func:`uqbrake.calibration.geometry.geometry_parameters`
   (ring radii, cheek and vane thickness, hat offset and wall, flange clamp radius, iron modulus,
   vane-layer stiffness, lining E_z), meshes each brake at the given level and stores its labelled real
   modes, one JSON per point under ``--out`` (written atomically; a missing or unreadable point is
   computed again on the next run, so an interrupted DOE loses at most the points in flight);
2. ``calibrate``: fits a sparse PCE of each label-paired Table 1 mode's log-frequency on the DOE
   (:class:`uqbrake.calibration.surrogate_model.SurrogateCalibrationModel`), calibrates the declared
   parameters on it with leave-modes-out folds (the calibration's own diagnosis), and writes the report;
3. ``verify``: meshes the brake at the calibrated point and solves the FE model again, so the report
   states the FE's errors at the optimum beside the surrogate's.

Usage::

    python experiments/table1_geometry.py doe --n 50 --workers 2 --out runs/table1_geometry
    python experiments/table1_geometry.py calibrate --out runs/table1_geometry \\
        --results experiments/results/calibration_table1_geometry
    python experiments/table1_geometry.py verify --out runs/table1_geometry \\
        --results experiments/results/calibration_table1_geometry
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _write_json(path: Path, doc) -> None:
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(doc, indent=1))
    os.replace(tmp, path)


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _evaluate(level: str, theta: dict, n_modes: int, fmax_hz: float) -> dict:
    from oracle.fe import load_spec
    from uqbrake.calibration.geometry import geometry_spec, labelled_modes

    t0 = time.time()
    spec = geometry_spec(load_spec(None, level=level), theta)
    out = labelled_modes(spec, n_modes=n_modes, fmax_hz=fmax_hz)
    out["theta"] = dict(theta)
    out["seconds"] = time.time() - t0
    return out


def design(out: Path, n: int, seed: int, level: str) -> list:
    """The DOE's points (nominal first), fixed in ``out/design.json`` by the first run."""
    import numpy as np

    from oracle.fe import load_spec
    from uqbrake.calibration.geometry import design_points, geometry_parameters

    path = out / "design.json"
    doc = _read_json(path)
    if doc is not None:
        if (doc["n"], doc["seed"], doc["level"]) != (n, seed, level):
            raise SystemExit(f"error: {path} holds a design of n={doc['n']}, seed={doc['seed']}, "
                             f"level={doc['level']!r}, asked for n={n}, seed={seed}, level={level!r}")
        return doc["points"]
    params = geometry_parameters(load_spec(None, level=level))
    points = [{p.name: p.nominal for p in params}] + design_points(params, n, np.random.default_rng(seed))
    out.mkdir(parents=True, exist_ok=True)
    _write_json(path, {"n": n, "seed": seed, "level": level, "points": points})
    return points


def run_doe(args) -> None:
    from tqdm import tqdm

    out = Path(args.out)
    points = design(out, args.n, args.seed, args.level)
    todo = [i for i in range(len(points)) if _read_json(out / f"point_{i:04d}.json") is None]
    print(f"{len(points)} points ({len(points) - len(todo)} stored), {len(todo)} to compute at level "
          f"{args.level!r} with {args.workers} worker(s)", flush=True)
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futs = {pool.submit(_evaluate, args.level, points[i], args.n_modes, args.fmax_hz): i for i in todo}
        for fut in tqdm(as_completed(futs), total=len(futs), desc="FE brakes", unit="brake"):
            i = futs[fut]
            try:
                doc = fut.result()
            except Exception as exc:  # a geometry the mesher or solver refuses is recorded, not fatal
                doc = {"theta": points[i], "error": f"{type(exc).__name__}: {exc}"}
            _write_json(out / f"point_{i:04d}.json", doc)


MEASURED = ROOT / "uqbrake" / "data" / "measured" / "paper_table1_modes.csv"


def _paper_mean(path: Path) -> float:
    """Mean |difference| [%] of the paper's own updated model over its Table 1 modes (from the file)."""
    import csv

    rows = list(csv.DictReader(line for line in path.open() if not line.startswith("#")))
    return sum(abs(float(r["predicted_hz"]) / float(r["frequency_hz"]) - 1.0) for r in rows) / len(rows) * 100.0


def load_doe(out: Path):
    """(design points, stored runs) of the DOE in ``out``; runs that failed are listed apart."""
    doc = _read_json(out / "design.json")
    if doc is None:
        raise SystemExit(f"error: {out / 'design.json'} is missing or unreadable: run the doe command first")
    runs, failed = {}, {}
    for i in range(len(doc["points"])):
        r = _read_json(out / f"point_{i:04d}.json")
        if r is None:
            continue
        (failed if "error" in r else runs)[i] = r
    return doc, runs, failed


def _problem(out: Path, noise_rel: float, max_rel_gap: float, min_points: int, follow_gap: float = 0.1):
    import numpy as np

    from oracle.fe import load_spec
    from uqbrake.calibration.fit import CalibrationProblem
    from uqbrake.calibration.geometry import geometry_parameters
    from uqbrake.calibration.measured import MeasuredModes, read_measured
    from uqbrake.calibration.model import ModalPrediction
    from uqbrake.calibration.pairing import pair_by_label
    from uqbrake.calibration.model import to_unit
    from uqbrake.calibration.surrogate_model import SurrogateCalibrationModel, follow_target, target_frequencies

    doc, runs, failed = load_doe(out)
    if 0 not in runs:
        raise SystemExit("error: the nominal point (point 0) of the DOE is not computed yet")
    meas = read_measured(MEASURED).with_sigma(rel=noise_rel)
    nominal = runs[0]
    pred0 = ModalPrediction(np.array(nominal["freq_hz"]), tuple(nominal["labels"]))
    ref = pair_by_label(pred0, meas, max_rel_gap=max_rel_gap)
    seen: dict = {}
    targets = []
    for i in np.argsort(meas.freq_hz, kind="stable"):
        lab = meas.labels[i].replace(" ", "")
        seen[lab] = seen.get(lab, -1) + 1
        if i in set(ref.measured.tolist()):
            targets.append((lab, seen[lab]))
    idx = sorted(runs)
    thetas = [runs[i]["theta"] for i in idx]
    params = geometry_parameters(load_spec(None, level=doc["level"]))
    # each target followed through the design from its nominal pairing (follow_target), not by rank
    U = np.array([[(to_unit(p, th[p.name]) - to_unit(p, p.lower)) / (to_unit(p, p.upper) - to_unit(p, p.lower))
                   for p in params] for th in thetas])
    f0 = target_frequencies(nominal["labels"], nominal["freq_hz"], targets)
    cols = []
    for (lab, _), fk in zip(targets, f0, strict=True):
        cands = [[f for l_, f in zip(runs[i]["labels"], runs[i]["freq_hz"], strict=True) if l_.replace(" ", "") == lab]
                 for i in idx]
        cols.append(follow_target(U, cands, idx.index(0), fk, max_rel_gap=follow_gap))
    F = np.column_stack(cols)
    model = SurrogateCalibrationModel(params, thetas, F, targets, max_degree=3, min_points=min_points)
    sig = model.noise_with_surrogate(meas.freq_hz, meas.sigma_hz, meas.labels)
    meas = MeasuredModes(labels=meas.labels, freq_hz=meas.freq_hz, sigma_hz=sig, components=meas.components)
    problem = CalibrationProblem(model, meas, max_rel_gap=max_rel_gap)
    return doc, runs, failed, model, problem, ref, targets, F


def run_calibrate(args) -> None:
    import numpy as np

    from uqbrake.calibration.declared_selection import score_set, select_declared
    from uqbrake.calibration.diagnosis import cross_validate, diagnose, leave_out_folds
    from uqbrake.calibration.report import write_report

    out, results = Path(args.out), Path(args.results)
    results.mkdir(parents=True, exist_ok=True)
    doc, runs, failed, model, problem, ref, targets, F = _problem(out, args.noise_rel, args.max_rel_gap,
                                                                   args.min_points)
    names = [p.name for p in model.parameters]
    t0 = time.time()
    from tqdm import tqdm

    sel = select_declared(problem, names, holdout=args.holdout, seed=args.seed, min_gain=args.min_gain,
                          search=args.search, max_params=args.max_params,
                          progress=lambda it: tqdm(it, desc="parameter sets", unit="set", file=sys.stderr))
    chosen = sel.chosen.names
    d = diagnose(problem, declared=chosen, candidates=(), holdout=args.holdout, seed=args.seed, alpha=args.alpha)
    rep = write_report(d, problem, results, title="Table 1 with the geometry calibrated (PCE surrogates of the FE DOE)")
    # the keys `uqbrake calibrate` adds, so that a report (uqbrake report --calibration) can show it
    rep = {"spec": "experiments/table1_geometry.py", "model": "fe_brake geometry (PCE surrogates of an FE DOE)",
           "measured": str(MEASURED.relative_to(ROOT)), "noise": f"stated: noise_rel={args.noise_rel} with each mode's "
           "surrogate error in quadrature", "holdout": args.holdout, **rep}
    (results / "report.json").write_text(json.dumps(rep, indent=2) + "\n")
    # the selection used the folds of `seed`; the held-out errors of fresh folds (another seed) check it
    fresh = {}
    for s in (args.seed + 1, args.seed + 2):
        cv = cross_validate(problem, chosen, d.baseline.fit.theta, leave_out_folds(ref.n_pairs, args.holdout, s))
        fresh[s] = float(np.mean(np.abs(100 * cv.error_hz / d.baseline.fit.freq_measured_hz)))
    everything = score_set(problem, tuple(names), leave_out_folds(ref.n_pairs, args.holdout, args.seed), None, "trf")
    S = model.sobol_total()
    summary = {
        "doe": {"folder": str(out), "level": doc["level"], "n_points": len(doc["points"]), "computed": len(runs),
                "failed": {str(i): r["error"] for i, r in failed.items()}, "seed": doc["seed"],
                "seconds_per_point_median": float(np.median([r["seconds"] for r in runs.values()])),
                "n_dof_nominal": runs[0]["n_dof"]},
        "parameters": [{"name": p.name, "nominal": p.nominal, "lower": p.lower, "upper": p.upper, "unit": p.unit,
                        "scale": p.scale, "description": p.description} for p in model.parameters],
        "targets": [{"label": lab, "rank": r, "n_train": int(n), "loo_rel_error": float(e), "q2": float(q),
                     "sobol_total": {nm: float(S[k, j]) for k, nm in enumerate(names)}}
                    for j, ((lab, r), n, e, q) in enumerate(zip(targets, model.n_train, model.rel_error, model.q2,
                                                                  strict=True))],
        "noise_rel": args.noise_rel,
        "holdout": args.holdout, "fold_seed": args.seed, "min_gain": args.min_gain, "search": args.search,
        "max_params": args.max_params,
        "selection": {
            "path": [{"names": list(s.names), "heldout_score": s.heldout_score,
                      "heldout_mean_abs_pct": s.heldout_mean_abs_pct,
                      "mean_abs_pct": float(np.mean(np.abs(s.fit.error_pct))), "chi2": s.fit.chi2, "dof": s.fit.dof}
                     for s in sel.path],
            "tried": [[{"names": list(s.names), "heldout_score": s.heldout_score,
                        "heldout_mean_abs_pct": s.heldout_mean_abs_pct} for s in step[:10]] for step in sel.tried],
            "n_tried": [len(step) for step in sel.tried],
            "stop_reason": sel.stop_reason,
            "chosen": list(chosen),
        },
        "all_parameters": {"names": names, "mean_abs_pct": float(np.mean(np.abs(everything.fit.error_pct))),
                           "heldout_mean_abs_pct": everything.heldout_mean_abs_pct,
                           "theta": everything.fit.theta},
        "calibrated_theta": {n: float(d.baseline.fit.theta[n]) for n in names},
        "intervals": {n: list(d.baseline.fit.interval(n)) for n in chosen},
        "heldout_mean_abs_pct_other_folds": {str(k): v for k, v in fresh.items()},
        "paper_mean_abs_pct": _paper_mean(MEASURED),
        "seconds": time.time() - t0,
        "report_summary": rep["summary"],
        "verdict": rep["verdict"],
    }
    _write_json(results / "geometry_calibration.json", summary)
    print(json.dumps({k: summary[k] for k in ("selection", "calibrated_theta", "verdict", "report_summary")},
                     indent=1, default=float))


def _fe_errors(run: dict, targets, meas, ref_hz=None) -> dict:
    """Per target label: the FE run's frequency and its error against the measured mode [%].

    With ``ref_hz`` (label -> Hz, the surrogate's prediction at the run's parameters) the mode of the
    label nearest to it is taken, the branch the surrogate follows (:func:`follow_target`); without,
    the label's mode of the target's rank (the nominal pairing)."""
    import numpy as np

    from uqbrake.calibration.surrogate_model import target_frequencies

    f = target_frequencies(run["labels"], run["freq_hz"], targets)
    if ref_hz is not None:
        for k, (lab, _) in enumerate(targets):
            c = np.array([fr for l_, fr in zip(run["labels"], run["freq_hz"], strict=True)
                          if l_.replace(" ", "") == lab])
            f[k] = c[np.argmin(np.abs(np.log(c / ref_hz[lab])))] if c.size else np.nan
    by_label = {lab.replace(" ", ""): fm for lab, fm in zip(meas.labels, meas.freq_hz, strict=True)}
    return {lab: {"fe_hz": float(fk), "measured_hz": float(by_label[lab]),
                  "error_pct": float(100.0 * (fk / by_label[lab] - 1.0))}
            for (lab, _), fk in zip(targets, f, strict=True)}


def run_verify(args) -> None:
    """FE runs at the calibrated point and at each fold's calibrated point (held-out modes by FE)."""
    import numpy as np

    from oracle.fe import load_spec
    from oracle.fe.spec import default_spec_path
    from uqbrake.calibration.diagnosis import leave_out_folds
    from uqbrake.calibration.fit import fit
    from uqbrake.calibration.geometry import brake_toml, calibrated_values

    out, results = Path(args.out), Path(args.results)
    cal = _read_json(results / "geometry_calibration.json")
    if cal is None:
        raise SystemExit(f"error: {results / 'geometry_calibration.json'} is missing: run the calibrate command first")
    doc, runs, failed, model, problem, ref, targets, F = _problem(out, cal["noise_rel"], args.max_rel_gap,
                                                                   args.min_points)
    chosen = tuple(cal["selection"]["chosen"])
    theta = {k: float(v) for k, v in cal["calibrated_theta"].items()}
    folds = leave_out_folds(ref.n_pairs, cal["holdout"], cal["fold_seed"])
    fold_thetas = []
    for fold in folds:
        train = np.setdiff1d(np.arange(ref.n_pairs), fold)
        fold_thetas.append(fit(problem, chosen, theta0=theta, modes=train).theta)
    jobs = {"calibrated": theta, **{f"fold_{k}": t for k, t in enumerate(fold_thetas)}}
    fe = {}
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futs = {pool.submit(_evaluate, doc["level"], {n: float(t[n]) for n in cal["calibrated_theta"]},
                            args.n_modes, args.fmax_hz): name for name, t in jobs.items()}
        for fut in as_completed(futs):
            fe[futs[fut]] = fut.result()
            print(f"FE run {futs[fut]}: {fe[futs[fut]]['seconds']:.0f} s", flush=True)
    meas = problem.measured
    labs = [lab for lab, _ in targets]

    def surrogate_hz(t):
        return dict(zip(labs, np.exp(model.log_frequencies(t)).tolist(), strict=True))

    at_opt = _fe_errors(fe["calibrated"], targets, meas, surrogate_hz(theta))
    nominal = _fe_errors(runs[0], targets, meas)
    heldout = {}
    for k, fold in enumerate(folds):
        errs = _fe_errors(fe[f"fold_{k}"], targets, meas, surrogate_hz(fold_thetas[k]))
        for j in fold:
            heldout[targets[j][0]] = errs[targets[j][0]]
    surrogate_opt = dict(zip((lab for lab, _ in targets),
                             np.exp(model.log_frequencies(theta)).tolist(), strict=True))
    labels = [lab for lab, _ in targets]
    mean = lambda d: float(np.mean([abs(d[lab]["error_pct"]) for lab in labels]))  # noqa: E731
    verify = {
        "level": doc["level"], "chosen": list(chosen), "theta": theta,
        "fold_thetas": [{n: float(t[n]) for n in chosen} for t in fold_thetas],
        "folds": [[targets[j][0] for j in f] for f in folds],
        "modes": {lab: {"measured_hz": at_opt[lab]["measured_hz"], "nominal_fe_pct": nominal[lab]["error_pct"],
                        "calibrated_fe_hz": at_opt[lab]["fe_hz"], "calibrated_fe_pct": at_opt[lab]["error_pct"],
                        "calibrated_surrogate_hz": surrogate_opt[lab],
                        "surrogate_minus_fe_pct": 100.0 * (surrogate_opt[lab] / at_opt[lab]["fe_hz"] - 1.0),
                        "heldout_fe_pct": heldout[lab]["error_pct"]} for lab in labels},
        "mean_abs_pct": {"nominal_fe": mean(nominal), "calibrated_fe": mean(at_opt), "heldout_fe": mean(heldout)},
        "fe_seconds": {k: v["seconds"] for k, v in fe.items()},
        "fe_calibrated_run": fe["calibrated"],
    }
    _write_json(results / "verify.json", verify)
    spec = load_spec(None, level="default")
    text = brake_toml(default_spec_path().read_text(), calibrated_values(spec, theta))
    head = ("# The default FE brake with the geometry and moduli calibrated against the paper's Table 1\n"
            "# (experiments/table1_geometry.py; values in experiments/results/calibration_table1_geometry/).\n"
            "# The comments below describe the nominal brake of oracle/fe/default_brake.toml; the changed\n"
            f"# quantities are: {', '.join(sorted(calibrated_values(spec, theta)))}.\n")
    (results / "calibrated_brake.toml").write_text(head + text)
    print(json.dumps(verify["mean_abs_pct"], indent=1))


def _fmt_value(p: dict, v: float) -> str:
    if p["unit"] == "m":
        return f"{v * 1e3:.2f} mm"
    if p["unit"] == "Pa":
        return f"{v / 1e9:.3g} GPa"
    return f"{v:.3g}"


def run_readme(args) -> None:
    """README.md of the results folder from its JSON files (every number read, none typed)."""
    import csv

    import numpy as np

    results = Path(args.results)
    cal = _read_json(results / "geometry_calibration.json")
    ver = _read_json(results / "verify.json")
    rep = _read_json(results / "report.json")
    if cal is None or rep is None:
        raise SystemExit(f"error: {results} has no geometry_calibration.json/report.json: run calibrate first")
    rows = {r["label"]: r for r in csv.DictReader(line for line in MEASURED.open() if not line.startswith("#"))}
    chosen = cal["selection"]["chosen"]
    doe = cal["doe"]
    L = ["# Table 1 with the unknown geometry calibrated", "",
         "Made by `experiments/table1_geometry.py` (commands below; this README by its `readme` command from",
         "`geometry_calibration.json`, `report.json` and `verify.json`).", "",
         "    python experiments/table1_geometry.py doe --n 50 --workers 2 --out runs/table1_geometry",
         "    python experiments/table1_geometry.py calibrate --out runs/table1_geometry --results " + str(results),
         "    python experiments/table1_geometry.py verify --out runs/table1_geometry --results " + str(results),
         "    python experiments/table1_geometry.py readme --results " + str(results), "",
         f"**DOE.** {doe['computed']} FE brakes ({doe['n_points'] - 1} Latin-hypercube points of seed {doe['seed']} "
         f"and the nominal brake) on the **{doe['level']}** mesh ({doe['n_dof_nominal']:,} DOF at nominal), real modes "
         f"of the assembled brake at rest, labelled as the calibration labels them; median "
         f"{doe['seconds_per_point_median']:.0f} s per brake on the shared 2-core machine, two at a time"
         + (f"; {len(doe['failed'])} failed: {doe['failed']}" if doe["failed"] else "; none failed") + ".", "",
         f"**Noise.** {100 * cal['noise_rel']:.1f} % of each frequency stated (the paper states none), with each "
         "mode's surrogate error (leave-one-out RMS of log f) added in quadrature.", "",
         "## Parameters", "",
         "| parameter | nominal | bounds | calibrated (95 % interval) |", "|:--|--:|:--|:--|"]
    for p in cal["parameters"]:
        n = p["name"]
        if n in chosen:
            lo, hi = cal["intervals"][n]
            val = (f"**{_fmt_value(p, cal['calibrated_theta'][n])}** ({_fmt_value(p, lo)} to {_fmt_value(p, hi)})")
        else:
            val = "not selected (nominal)"
        L.append(f"| `{n}` | {_fmt_value(p, p['nominal'])} | {_fmt_value(p, p['lower'])} to "
                 f"{_fmt_value(p, p['upper'])} | {val} |")
    L += ["", "Bounds and why: `uqbrake/calibration/geometry.py`.", "",
          "## Surrogates (sparse PCE of log f per label-paired mode)", "",
          "| mode | DOE points | LOO error [%] | Q2 | largest total Sobol indices |", "|:--|--:|--:|--:|:--|"]
    for t in cal["targets"]:
        top = sorted(t["sobol_total"].items(), key=lambda kv: -kv[1])[:3]
        L.append(f"| {t['label']} | {t['n_train']} | {100 * t['loo_rel_error']:.2f} | {t['q2']:.3f} | "
                 + ", ".join(f"{k} {v:.2f}" for k, v in top) + " |")
    how = ("every subset of each size fitted and scored (" + ", ".join(str(k) for k in cal["selection"]["n_tried"])
           + " sets); the best of each size below") if cal.get("search") == "exhaustive" else \
        "forward selection, one parameter added per step"
    L += ["", "## Which parameters the data carry (selection on held-out modes)", "",
          f"Folds of {cal['holdout']} modes (seed {cal['fold_seed']}); {how}; a larger set is taken when it lowers "
          f"the held-out score by {100 * cal['min_gain']:.0f} % or more.", "",
          "| fitted set | mean \\|error\\| [%] | held-out mean \\|error\\| [%] | held-out score |",
          "|:--|--:|--:|--:|"]
    for st in cal["selection"]["path"]:
        L.append(f"| {', '.join(st['names']) or '(none: nominal)'} | {st['mean_abs_pct']:.2f} | "
                 f"{st['heldout_mean_abs_pct']:.2f} | {st['heldout_score']:.3g} |")
    L += ["", f"Stopped: {cal['selection']['stop_reason']}. All ten fitted at once: "
          f"{cal['all_parameters']['mean_abs_pct']:.2f} % fitted, "
          f"{cal['all_parameters']['heldout_mean_abs_pct']:.2f} % "
          "held out.", "",
          "Held-out mean |error| of the chosen set on other fold draws: "
          + ", ".join(f"seed {k}: {v:.2f} %" for k, v in cal["heldout_mean_abs_pct_other_folds"].items())
          + " (the selection saw the seed-" + str(cal["fold_seed"]) + " folds only).", "",
          f"**Verdict** (the declared set's residual against the stated noise, no candidate effects): "
          f"**{rep['verdict']}**; {rep['text']}", ""]
    if ver is not None:
        m = ver["modes"]
        L += ["## The FE brake at the calibrated point", "",
              "The surrogate's optimum is checked by meshing and solving the FE brake there; held-out errors by FE "
              "too: each fold's modes predicted by the FE brake at that fold's calibrated point.", "",
              "| mode | measured [Hz] | nominal FE [%] | calibrated FE [Hz] | calibrated FE [%] | surrogate - FE [%] "
              "| held-out FE [%] | paper's model [%] |", "|:--|--:|--:|--:|--:|--:|--:|--:|"]
        for lab, r in m.items():
            L.append(f"| {lab} | {r['measured_hz']:.0f} | {r['nominal_fe_pct']:+.2f} | {r['calibrated_fe_hz']:.0f} | "
                     f"{r['calibrated_fe_pct']:+.2f} | {r['surrogate_minus_fe_pct']:+.2f} | "
                     f"{r['heldout_fe_pct']:+.2f} | "
                     f"{float(rows[lab]['difference_pct']):+.2f} |")
        mm = ver["mean_abs_pct"]
        paper_paired = float(np.mean([abs(float(rows[lab]["difference_pct"])) for lab in m]))
        L += ["", f"**Mean |error| over the {len(m)} paired modes, by the FE brake: {mm['nominal_fe']:.2f} % nominal, "
              f"{mm['calibrated_fe']:.2f} % calibrated, {mm['heldout_fe']:.2f} % held out**; the paper's own "
              f"updated model: {cal['paper_mean_abs_pct']:.2f} % over its 12 modes ({paper_paired:.2f} % over these "
              f"{len(m)}). Goal (held-out at most 3 %): "
              + ("met." if mm["heldout_fe"] <= 3.0 else "not met."), ""]
        loo = {t["label"]: 100 * t["loo_rel_error"] for t in cal["targets"]}
        off = [f"{lab} ({r['surrogate_minus_fe_pct']:+.1f} % against a stated {loo[lab]:.1f} %)" for lab, r in m.items()
               if abs(r["surrogate_minus_fe_pct"]) > 3 * loo[lab]]
        edge = [p["name"] for p in cal["parameters"] if p["name"] in chosen
                and min(abs(cal["calibrated_theta"][p["name"]] - p["lower"]),
                        abs(cal["calibrated_theta"][p["name"]] - p["upper"])) < 0.02 * (p["upper"] - p["lower"])]
        L += [("Surrogate and FE disagree beyond three times the surrogate's leave-one-out error at: "
               + ", ".join(off) + "." if off else "Surrogate and FE agree within three times the surrogate's "
               "leave-one-out error at every mode.")
              + (f" Calibrated parameters on (or within 2 % of) a bound: {', '.join(edge)}: the data ask for more "
                 "than the declared range, where the design is thinnest." if edge else ""), ""]
        worst = sorted(m.items(), key=lambda kv: -abs(kv[1]["heldout_fe_pct"]))[:3]
        L += ["Modes that resist (largest held-out FE errors) and the parameters that move them most:", ""]
        sob = {t["label"]: t["sobol_total"] for t in cal["targets"]}
        for lab, r in worst:
            top = sorted(sob[lab].items(), key=lambda kv: -kv[1])[:2]
            L.append(f"- {lab}: held-out {r['heldout_fe_pct']:+.2f} %, calibrated {r['calibrated_fe_pct']:+.2f} %; "
                     + ", ".join(f"{k} (total Sobol {v:.2f})" for k, v in top))
        run = ver["fe_calibrated_run"]
        ours = [f"{lab} {f:.0f} Hz" for lab, f in zip(run["labels"], run["freq_hz"], strict=True)
                if lab in ("(0,0)", "(1,0)", "(0,1)")]
        L += ["", "**Unpaired by label** (ruling: not paired by frequency): Table 1's "
              + ", ".join(f"{lab} at {float(rows[lab]['frequency_hz']):.0f} Hz" for lab in ("(0,1)", "(0,2)", "(1,2)"))
              + "; the calibrated FE brake's ring-on-hat and umbrella modes below 4 kHz beside them: "
              + ", ".join(o for o in ours if float(o.split()[1]) < 4000) + ".", "",
              "`calibrated_brake.toml` is the calibrated brake as an FE spec (`experiments/paper_study.py --brake`).",
              f"FE runs of `verify`: {', '.join(f'{k} {v:.0f} s' for k, v in ver['fe_seconds'].items())}."]
    (results / "README.md").write_text("\n".join(L) + "\n")
    print(f"wrote {results / 'README.md'}")


RESULTS = "experiments/results/calibration_table1_geometry"

#: options of each command: (flags, type, default); "fe" and "surrogate" are shared groups
_OPTIONS = {
    "fe": (("--workers", int, 2), ("--n-modes", int, 90), ("--fmax-hz", float, 10_500.0)),
    "surrogate": (("--out", str, "runs/table1_geometry"), ("--results", str, RESULTS),
                  ("--max-rel-gap", float, 0.3), ("--min-points", int, 20)),
    "doe": (("--out", str, "runs/table1_geometry"), ("--n", int, 50), ("--seed", int, 20261220),
            ("--level", str, "default")),
    "calibrate": (("--noise-rel", float, 0.005), ("--holdout", int, 3), ("--seed", int, 0), ("--alpha", float, 0.01),
                  ("--min-gain", float, 0.05), ("--search", str, "exhaustive"), ("--max-params", int, 4)),
    "readme": (("--results", str, RESULTS),),
}
_COMMANDS = {  # command -> (help, option groups, function)
    "doe": ("compute the DOE's FE runs (resumable)", ("doe", "fe"), run_doe),
    "calibrate": ("surrogates, selection of the declared parameters, calibration, report",
                  ("surrogate", "calibrate"), run_calibrate),
    "verify": ("FE runs at the calibrated point and the folds' points; calibrated brake TOML",
               ("surrogate", "fe"), run_verify),
    "readme": ("README.md of the results folder from its JSON files", ("readme",), run_readme),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    for name, (help_, groups, _) in _COMMANDS.items():
        p = sub.add_parser(name, help=help_)
        for g in groups:
            for flag, typ, default in _OPTIONS[g]:
                p.add_argument(flag, type=typ, default=default, help=f"(default {default})")
    args = ap.parse_args(argv)
    _COMMANDS[args.command][2](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Write README.md of a Table-1 calibration folder from its report.json (no number typed by hand).

Usage (from the repository root)::

    python experiments/results/calibration_table1/make_readme.py
    python experiments/results/calibration_table1/make_readme.py --folder calibration_table1_default \
        --other calibration_table1 --previous COMMIT --previous-model "..."

Reads, in the folder (default: this one), ``report.json`` (``uqbrake calibrate``) and ``run.txt``
(the command's commit and its ``/usr/bin/time -v`` output); the calibration spec it names (for the
mesh level and basis); the paper's table ``uqbrake/data/measured/paper_table1_modes.csv`` (for the paper's
own mean |difference|); the other mesh's run (``--other``) and the folder's previous report
(``--previous``, read with ``git show``) for the comparison columns.
"""

from __future__ import annotations

import argparse
import csv
import json
import tomllib
import re
import subprocess
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
#: the commit whose report.json this run replaces, and what model that was
PREVIOUS = "d3ba34f"
PREVIOUS_MODEL = "three-layer ring with a transversely isotropic vane layer"


def _paper_mean_abs_diff() -> tuple[float, int]:
    """Mean |difference| [%] of the paper's model over its Table 1 (from the frequencies), and the count."""
    with open(ROOT / "uqbrake/data/measured/paper_table1_modes.csv") as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    d = [abs(float(r["difference_pct"])) for r in rows]
    return sum(d) / len(d), len(d)


def _run_info(text: str) -> dict:
    """Commit, wall time, CPU seconds and peak memory [MB] from run.txt."""
    commit = re.search(r"^commit:\s*(\S+)", text, re.M).group(1)
    date = re.search(r"^date:\s*(.+)$", text, re.M).group(1).strip()
    wall = re.search(r"Elapsed \(wall clock\) time.*?:\s*(\S+)$", text, re.M).group(1)
    user = float(re.search(r"User time \(seconds\):\s*(\S+)", text).group(1))
    system = float(re.search(r"System time \(seconds\):\s*(\S+)", text).group(1))
    rss_kb = int(re.search(r"Maximum resident set size \(kbytes\):\s*(\d+)", text).group(1))
    # written by uqbrake calibrate when it keeps its evaluations (REPORT/evaluations)
    ev = re.search(r"^calibrate: (\d+) model evaluations computed \((\d+) s\), (\d+) read from", text, re.M)
    evals = None if ev is None else {"computed": int(ev.group(1)), "seconds": int(ev.group(2)),
                                     "read": int(ev.group(3))}
    return {"commit": commit, "date": date, "wall": wall, "cpu_s": user + system, "peak_mb": rss_kb / 1024.0,
            "evaluations": evals, "niced": "nice -n" in text}


def _brake(spec_rel: str, opts: dict) -> tuple[str, str]:
    """The brake spec a calibration spec names (its ``spec`` option, else the shipped default) and how
    its calliper and bracket are modelled."""
    from oracle.fe.spec import default_spec_path, load_spec

    path = (ROOT / spec_rel).parent / opts["spec"] if "spec" in opts else default_spec_path()
    fe = load_spec(path).choice("calliper.model") == "fe"
    parts = ("calliper and bracket as finite-element parts (`calliper.model = \"fe\"`)" if fe
             else "calliper and bracket as 6-DOF rigid lumped bodies")
    return Path(path).name, parts


def _fmt_params(params: dict) -> str:
    out = []
    for name, p in params.items():
        v, s = p["value"], p["std"]
        if name == "E_z":
            out.append(f"`E_z` {v / 1e9:.3g} GPa (± {s / 1e9:.2g})")
        else:
            out.append(f"{name.replace('_scale', '')} x{v:.4g} (± {s:.2g})")
    return ", ".join(out)


def _same_modes(rep: dict, other: dict) -> str:
    """Mean |error| of ``other`` over the modes both reports paired (empty if the sets are equal)."""
    mine = {m["label"] for m in rep["modes"]}
    common = [m for m in other["modes"] if m["label"] in mine]
    if len(common) == len(other["modes"]) or not common:
        return ""
    mean = lambda k: sum(abs(m[k]) for m in common) / len(common)  # noqa: E731
    return (f"; over the {len(common)} modes paired in both: {mean('before_pct'):.2f} % nominal, "
            f"{mean('final_pct'):.2f} % final, {mean('heldout_final_pct'):.2f} % held-out")


def _pct(x) -> str:
    return "–" if x is None else f"{x:+.2f}"


def build(rep: dict, run: dict, prev: dict | None, default: dict | None, *, folder: str, other: str,
          previous: str, previous_model: str) -> str:
    """The README text."""
    s = rep["summary"]
    opts = tomllib.loads((ROOT / rep["spec"]).read_text())["model"].get("options", {})
    level, basis = opts.get("level", "coarse"), opts.get("basis", "full")
    how = ("full sparse eigensolve per evaluation" if basis == "full" else
           "one sparse eigensolve of the nominal modes plus static corrections of every parameter and candidate "
           "direction, then a dense Rayleigh-Ritz solve per evaluation")
    paper, n_paper = _paper_mean_abs_diff()
    names = [r["name"] for r in rep["ranking"]]
    brake_file, parts = _brake(rep["spec"], opts)
    lines = [
        f"# `uqbrake calibrate`: the FE brake ({level} mesh) against the paper's Table 1",
        "",
        f"Command ({'`nice -n 5`, ' if run.get('niced', True) else ''}one BLAS thread, `/usr/bin/time -v`; "
        "output in `run.txt`):",
        "",
        f"    uqbrake calibrate {rep['spec']} --measured uqbrake/data/measured/paper_table1_modes.csv \\",
        f"        --holdout {rep['holdout']} --json experiments/results/{folder}/report.json \\",
        f"        --report experiments/results/{folder}",
        "",
        "README written by `experiments/results/calibration_table1/make_readme.py` from `report.json` and `run.txt`.",
        "",
        f"Model: `oracle.fe` brake spec `{brake_file}` on the **{level}** mesh (friction ring of two cast-iron cheeks",
        f"and a radial-vane layer orthotropic in (r, theta, z); {parts}), "
        "real",
        "modes of the assembled brake at rest (friction off, contact at the clamping",
        f"pressure), {how} (`basis = \"{basis}\"`). Declared parameters: "
        + ", ".join(f"`{n}`" for n in rep["declared"]) + f"; noise {rep['noise']} (the paper states no",
        "frequency uncertainty; the chi-square verdicts depend on this assumption). Pairing by "
        + f"{rep['pairing']}; {rep['holdout']} modes held out per fold.",
        f"Candidates: all {len(names)} of the FE adapter (" + ", ".join(f"`{n}`" for n in names) + ").",
        "",
        f"Run: {run['date']}, commit `{run['commit']}`, {run['wall']} wall, {run['cpu_s']:.0f} s CPU (user + system),",
        f"{run['peak_mb']:.0f} MB peak memory, on the shared 2-core machine"
        + ("." if run.get("evaluations") is None else
           f"; {run['evaluations']['computed']} model evaluations (eigensolves or sensitivity matrices) computed "
           f"({run['evaluations']['seconds']} s), {run['evaluations']['read']} requests answered from `evaluations/` "
           "(points asked for again, and those stored by earlier runs of the same command, see `run.txt`)."),
        "",
        "Files: `report.md` (tables), `report.json` (the same numbers), `errors.png` (per-mode errors)"
        + (". `timing.txt` (written by `time_one_evaluation.py`) is the build and evaluation timing of an"
           " earlier model, the homogenised ring at 65,802 DOF, kept as it was."
           if (ROOT / "experiments/results" / folder / "timing.txt").exists() else "."),
        "",
        "## What it says (numbers from `report.json`)",
        "",
    ]
    unp = rep["unpaired_measured"]
    lines.append(f"- {rep['n_paired']} of {rep['n_paired'] + len(unp)} modes pair by label"
                 + ("; unpaired: " + "; ".join(f"{u['label']} ({u['reason']})" for u in unp) if unp else "") + ".")
    cal, nom = rep["calibrated"], rep["nominal"]
    lines.append(
        f"- Mean |error| over the paired modes: **{s['mean_abs_error_pct_before']:.2f} % nominal, "
        f"{s['mean_abs_error_pct_calibrated']:.2f} % after calibrating the declared parameters, "
        f"{s['heldout_mean_abs_error_pct_calibrated']:.2f} % on held-out modes** (chi2 {nom['chi2']:.0f} on "
        f"{nom['dof']} -> {cal['chi2']:.0f} on {cal['dof']} dof); after the diagnosis (final): "
        f"{s['mean_abs_error_pct_final']:.2f} %, held-out {s['heldout_mean_abs_error_pct_final']:.2f} %.")
    if prev is not None:
        ps = prev["summary"]
        lines.append(
            f"  Previous run in this folder (commit `{previous}`, {previous_model}, "
            f"{len(prev['ranking'])} candidates): "
            f"{ps['mean_abs_error_pct_before']:.2f} % nominal, {ps['mean_abs_error_pct_calibrated']:.2f} % calibrated, "
            f"{ps['heldout_mean_abs_error_pct_calibrated']:.2f} % held-out over its {prev['n_paired']} paired modes"
            + _same_modes(rep, prev) + ".")
        gone = [m for m in prev["modes"] if m["label"] in {u["label"] for u in unp}]
        for m in gone:
            reason = next(u["reason"] for u in unp if u["label"] == m["label"])
            lines.append(f"  {m['label']} was paired there (model {m['before_hz']:.1f} Hz, {m['before_pct']:+.2f} % "
                         f"nominal); here: {reason}.")
    if default is not None:
        ds = default["summary"]
        lines.append(
            f"  The run compared (`../{other}/`): {ds['mean_abs_error_pct_before']:.2f} % "
            f"nominal, {ds['mean_abs_error_pct_calibrated']:.2f} % calibrated, "
            f"{ds['heldout_mean_abs_error_pct_calibrated']:.2f} % held-out over its {default['n_paired']} paired modes"
            + _same_modes(rep, default) + ".")
    lines.append(f"  The paper's own model: mean |difference| {paper:.2f} % over its {n_paper} modes "
                 "(from the frequencies of its Table 1).")
    lines.append(f"- Calibrated: {_fmt_params(cal['parameters'])}.")
    lines.append("- Ranking (share of the baseline chi2 beyond the declared span, linear and refit; linear magnitude): "
                 + "; ".join(f"`{r['name']}` {100 * r['fraction']:.1f} %"
                             + ("" if r.get("refit_fraction") is None
                                else f" (refit {100 * r['refit_fraction']:.1f} %)")
                             + f", {r['magnitude']:.3g}" for r in rep["ranking"]) + ".")
    lines.append("- Refits (declared only: held-out score "
                 f"{s['heldout_score_calibrated']:.2f}):")
    for c in rep["comparisons"]:
        if not c["effects"]:
            continue
        state = "accepted" if c["accepted"] else "not accepted: " + "; ".join(c["reasons"])
        lines.append(f"  - {'+'.join(c['effects'])}: chi2 {c['chi2']:.1f}, AICc {c['aicc']:.1f}, held-out score "
                     f"{c['heldout_score']:.2f}; {state}")
    verdict = f"- Verdict: **{rep['verdict']}**"
    if rep["effects"]:
        verdict += (f"; named {', '.join(rep['effects'])}" + (f", magnitude {rep['magnitude']:.4g} in "
                    f"[{rep['interval'][0]:.4g}, {rep['interval'][1]:.4g}]" if rep["magnitude"] is not None else ""))
    else:
        verdict += "; no effect is named"
    if rep.get("best_partial"):
        b = rep["best_partial"]
        verdict += (f"; best partial explanation, not the answer: {'+'.join(b['effects'])} leaves chi2 "
                    f"{b['chi2']:.1f} on {b['dof']} dof")
    for a in rep.get("alternatives", []):
        verdict += f"; explains the data but not named: {'+'.join(a['effects'])} (probability {a['probability']:.2f})"
    lines.append(verdict + ".")
    stiff = [m["label"] for m in rep["modes"] if m["final_pct"] > 5.0]
    soft = [m["label"] for m in rep["modes"] if m["final_pct"] < -5.0]
    if stiff or soft:
        lines.append("- Final errors beyond 5 %: too stiff " + (", ".join(stiff) or "none") + "; too soft "
                     + (", ".join(soft) or "none") + ".")
    lines += ["", "| label | measured [Hz] | nominal [%] | final [%] | held-out [%] | previous run final [%] "
              f"| {other} final [%] |", "| --- | --- | --- | --- | --- | --- | --- |"]
    by = {}
    for other, key in ((prev, "prev"), (default, "default")):
        if other is not None:
            by[key] = {m["label"]: m["final_pct"] for m in other["modes"]}
    for m in rep["modes"]:
        lines.append(f"| {m['label']} | {m['measured_hz']:.0f} | {_pct(m['before_pct'])} | {_pct(m['final_pct'])} | "
                     f"{_pct(m['heldout_final_pct'])} | {_pct(by.get('prev', {}).get(m['label']))} | "
                     f"{_pct(by.get('default', {}).get(m['label']))} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--folder", default=HERE.name, help="folder under experiments/results/")
    ap.add_argument("--other", default="calibration_table1_default",
                    help="the folder of the run compared (the other mesh, or the other calliper model)")
    ap.add_argument("--previous", default=PREVIOUS, help="commit of the report this run replaces")
    ap.add_argument("--previous-model", default=PREVIOUS_MODEL, help="what model that report was run on")
    args = ap.parse_args(argv)
    here = HERE.parent / args.folder
    rep = json.loads((here / "report.json").read_text())
    run = _run_info((here / "run.txt").read_text())
    rel = f"experiments/results/{args.folder}/report.json"
    try:
        prev = json.loads(subprocess.run(["git", "show", f"{args.previous}:{rel}"], cwd=ROOT, check=True,
                                         capture_output=True, text=True).stdout)
    except (subprocess.CalledProcessError, FileNotFoundError):
        prev = None
    dpath = HERE.parent / args.other / "report.json"
    default = json.loads(dpath.read_text()) if dpath.exists() else None
    (here / "README.md").write_text(build(rep, run, prev, default, folder=args.folder, other=args.other,
                                          previous=args.previous, previous_model=args.previous_model))


if __name__ == "__main__":
    main()

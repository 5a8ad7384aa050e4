"""Write README.md of a paper-study results folder from its report/report.json, summary.json and
validation_*.json (the folders ``experiments/paper_study.py --results`` fills).

A ``provenance.md`` in the folder (which model and code made the stores, what older results it
replaces) is copied in after the command lines.

Usage: ``python experiments/paper_study_readme.py experiments/results/paper_study_coarse``.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def pct(p):
    return f"{100 * p:.1f} %"


def ci(c):
    return f"[{100 * c[0]:.1f}, {100 * c[1]:.1f}] %"


def validation_summary(v: dict) -> str:
    """One bullet of a validation: intervals meeting direct MC, mean and largest |dP|, Q2 range."""
    fams = v["families"]
    if not fams:
        return "* no family unstable in both stores"
    dp = [f["error"] for f in fams]
    worst = fams[max(range(len(fams)), key=dp.__getitem__)]
    n_ov = sum(f["agrees"] for f in fams)  # uqbrake validate: the two intervals meet
    q2 = [f["q2"] for f in fams if f["q2"] is not None]
    return (f"* intervals meeting direct MC: {n_ov} of {len(fams)} families; mean |P surrogate - P MC| "
            f"{100 * sum(dp) / len(dp):.2f} points, largest {100 * max(dp):.1f} (family {worst['family']}, "
            f"{worst['freq_hz_median']:.0f} Hz: {pct(worst['p_surrogate'])} against {pct(worst['p_mc'])})"
            + (f"; Q2 from {min(q2):.2f} to {max(q2):.2f}" if q2 else ""))


def _why_lines(rep: dict) -> list:
    """The report's why-section in one sentence: which surrogates passed, the largest explained share."""
    if not rep.get("why"):
        return []
    kept = [ch["kind"] for w in rep["why"] for ch in w["surrogates"].values()]
    shares = [ch["entry"]["explained_share"] for w in rep["why"] for ch in w["surrogates"].values()
              if ch["entry"] and ch["entry"].get("explained_share") is not None]
    counts = ", ".join(f"{k or 'none'} {kept.count(k)}" for k in dict.fromkeys(kept))
    return ["", f"The report's why-section keeps, per family and law, the surrogate whose own check passes "
                f"({counts} of {len(kept)}; the classifier's check is held out, 5 folds)"
            + (f"; by the classifiers, the declared inputs explain at most {100 * max(shares):.0f} % of "
               "whether a realisation goes unstable" if shares else "") + "."]


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", help="a results folder of experiments/paper_study.py")
    HERE = Path(ap.parse_args(argv).results).resolve()
    rel = Path(os.path.relpath(HERE, ROOT)).as_posix()
    rep = json.loads((HERE / "report" / "report.json").read_text())
    summ = json.loads((HERE / "summary.json").read_text())
    fam = rep["families"]
    laws = fam["laws"]
    n = summ["n"]
    tr = summ.get("tracker", {})
    root = Path(summ["stores"][0]).parent
    mc_stores = [root / f"{lw}_mc" for lw in ("coulomb", "velocity")]
    n_mc = {lw: summ.get("validation", {}).get(lw, {}).get("mc_done") for lw in ("coulomb", "velocity")}
    vals = sorted(HERE.glob("validation_*.json"))
    has_validation = bool(vals)
    lines = [f"# The paper's study on our FE brake ({summ['level']} mesh, {summ['basis']} basis)", ""]
    lines += [
        "Made by `experiments/paper_study.py` (command below) from `uqbrake/data/studies/paper_coulomb.toml` and "
        "`uqbrake/data/studies/paper_velocity.toml` (the paper's inputs: 1 MPa, 10 km/h, uncertain friction, "
        "lining moduli and i.i.d. Beta lining roughness per surface node) with `[oracle] level = "
        f"\"{summ['level']}\"`, `basis = \"{summ['basis']}\"`: Coulomb n = {n['coulomb']}, velocity-dependent "
        f"n = {n['velocity']} optimised-LHS realisations (the paper's 140 and 180), the deterministic smooth and "
        "rough baselines, joint tracking of both laws (MAC on the rotor's observation rows, cluster window "
        f"{tr.get('cluster_rtol')}, coupled span {tr.get('coupled_span_rtol')}), the paper's dyno squeal frequencies.",
        "",
        f"    python experiments/paper_study.py --level {summ['level']} --basis {summ['basis']} "
        f"--out {Path(summ['stores'][0]).parent.parent.as_posix()} \\",
        f"        --results {rel} --workers 2 --n-mc 200000"
        + (f" --brake {summ['brake']}" if summ.get("brake") else "")
        + (" --sensitivities" if summ.get("sensitivities") else "")
        + (f" --onsets {summ['onsets']}" if summ.get("onsets") else ""),
        "",
    ]
    if summ.get("validation"):
        lines += [
            "The validation files (`validation_*`) come from the same command on the same stores with `--validate-only "
            f"--mc {n_mc['coulomb']} --mc-velocity {n_mc['velocity']}` (direct-MC stores "
            + ", ".join(f"`{p.as_posix()}`" for p in mc_stores)
            + ("; the velocity law's has fewer realisations for machine time" if n_mc["velocity"] < n_mc["coulomb"]
               else "") + ").",
            "",
        ]
    lines += ["`report/report.html` is the full report (self-contained); `report/report.md` the same in Markdown.", ""]
    if (HERE / "provenance.md").is_file():
        lines += [(HERE / "provenance.md").read_text().strip(), ""]
    lines += [
        "## Families and robust modes",
        "",
        f"* {fam['n_families']} tracked families; {fam['n_unstable']} unstable in at least one realisation; "
        f"robust (P[unstable] > {fam['threshold']} under both laws): {fam['n_robust']}.",
    ]
    bl = rep.get("baselines", {})
    n_bl = sum(len(v) for v in bl.values())
    lines.append(f"* Deterministic baselines ({', '.join(sorted(bl))}): {n_bl} unstable modes in all.")
    lines += ["", f"Families unstable in some realisation ({fam['confidence']:.0%} {fam['interval']} intervals; "
              "nearest dyno squeal frequency to the family's median frequency, hit = within the report's tolerance):",
              "", "| family | median f [Hz] | label | " + " | ".join(f"{lw} k/n, interval" for lw in laws)
              + " | nearest squeal [Hz] | hit |", "|---:|---:|:--|" + "---|" * len(laws) + "---:|:-:|"]
    for r in rep["table"]:
        cells = [f"{r['k'][lw]}/{r['n'][lw]}, {ci(r['ci'][lw])}" for lw in laws]
        ns = r.get("nearest_squeal_hz")
        lines.append(f"| {r['family']} | {r['freq_hz']:.0f} | {r['label']} | " + " | ".join(cells)
                     + f" | {ns:.0f} ({r.get('squeal_distance_hz', 0):+.0f}) | {'yes' if r.get('hit') else 'no'} |")
    top = max(rep["table"], key=lambda r: max(r["k"][lw] / r["n"][lw] for lw in laws)) if rep["table"] else None
    hits = sorted({r["nearest_squeal_hz"] for r in rep["table"] if r.get("hit")})
    lines += ["", f"The paper reports 3 of its 4 squeal frequencies robustly unstable. Here {fam['n_robust']} "
              "families are robust at this mesh level"
              + (f"; the most frequent, family {top['family']} ({top['label']}, {top['freq_hz']:.0f} Hz), "
                 "is unstable in "
                 + ", ".join(f"{pct(top['k'][lw] / top['n'][lw])} ({lw})" for lw in laws) + " of the realisations"
                 if top else "")
              + (f"; families of the table hit the squeal frequencies {', '.join(f'{h:.0f}' for h in hits)} Hz"
                 if hits else "")
              + f". The deterministic baselines have {n_bl} unstable modes in the band.", ""]
    if rep.get("surrogates"):
        lines += ["## Surrogates in the report", "",
                  "| family | law | Q2 (LOO) | P surrogate | P direct |", "|---:|:--|---:|---:|---:|"]
        direct = {r["family"]: r["p"] for r in rep["table"]}
        for s in rep["surrogates"]:
            pd = direct.get(s["family"], {}).get(s["law"])
            lines.append(f"| {s['family']} | {s['law']} | {s['q2_loo']:.3f} | {pct(s['p_surrogate'])} | "
                         + (pct(pd) if pd is not None else "-") + " |")
        n_bad = sum(1 for s in rep["surrogates"] if not s.get("surrogate_usable", s["q2_loo"] >= 0.5))
        where = ("below" if has_validation else "in `../paper_study_coarse/` (coarse mesh; none was run for this "
                 "folder)")
        lines += ["", f"{n_bad} of {len(rep['surrogates'])} report surrogates have Q2 below the report's bar "
                  "of 0.5 and are shown there as unusable."]
        if n_bad:
            lines[-1] += (" The declared inputs (friction, lining moduli) explain little of a "
                          "family's growth rate where the i.i.d. roughness of every lining node, which is not a "
                          "surrogate input, dominates, and a regression of the growth rate on the declared inputs is "
                          "then no estimator of P. The classifier of the CEA's flag (P = mean of P[unstable | x]) is: "
                          f"see its validation {where} and, with the roughness as a surrogate input (KL field), "
                          "`../kl_roughness_coarse/`.")
        lines += _why_lines(rep)
        lines.append("")
    if vals:
        lines += ["## Surrogates against direct Monte Carlo", ""]
        for vp in vals:
            d = json.loads(vp.read_text())
            for v in d["validations"]:
                lines += [f"### {v['law']}, {v['surrogate']}: training LHS {v['n_train']}, direct MC {v['n_mc']} "
                          f"(`{vp.relative_to(HERE).as_posix()}`)", "", validation_summary(v), "",
                          "| family | f [Hz] | Q2 | P direct MC | P surrogate (largest n) | |error| by n |",
                          "|---:|---:|---:|---|---|---|"]
                for f in v["families"]:
                    conv = ", ".join(f"{c['n_train']}: " + ("-" if c['error'] is None else f"{100 * c['error']:.1f}")
                                     for c in f["convergence"])
                    lines.append(f"| {f['family']} | {f['freq_hz_median']:.0f} | {f['q2']:.2f} | {pct(f['p_mc'])} "
                                 f"{ci(f['p_mc_ci'])} | {pct(f['p_surrogate'])} {ci(f['p_surrogate_ci'])} | {conv} |")
                lines.append("")
        lines += ["Convergence plots: `validation_<law>.png`/`.svg`; tables also in `validation_<law>.md`.", ""]
    stores = [Path(p) for p in summ.get("stores", [])]
    stores += mc_stores
    rows = []
    for st in stores:
        if not (st / "records").is_dir():
            continue
        from uqbrake.run.store import RunStore

        t = [r.timings.get("t_realisation_s", float("nan")) for r in RunStore.read(st).iter_records()]
        if t:
            import numpy as np

            rows.append(f"* {st.name}: {len(t)} realisations, median {np.median(t):.2f} s, total {np.sum(t) / 60:.1f} "
                        "min of worker time")
    if rows:
        lines += ["## Oracle time per realisation (shared 2-core machine, other work alongside)", "", *rows, ""]
    (HERE / "README.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()

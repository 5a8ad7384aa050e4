"""Which modelling choice decides whether our brake squeals robustly (issue 26, item 5).

The paper's study (both friction laws, the paper's inputs) rerun with one modelling choice changed
at a time against the baseline (the modal-table damping we use, i.i.d. per-node roughness, 1 MPa):

* damping: none (as many CEA studies do), Rayleigh (the brake spec's alpha, beta);
* roughness: Karhunen-Loeve fields of the same marginal with correlation lengths of 10 and 30 mm
  (a 30 um length, the profilometer's step, is far below the lining mesh's node spacing: on any of
  our meshes it is the i.i.d. roughness of the baseline);
* brake pressure 0.5 and 2 MPa;
* the contact's penalty stiffness a third and three times the nominal 3e12 N/m^3;
* the brake's geometry calibrated against the paper's Table 1 (ring radius, cheeks, hat wall).

For each variant the stores are computed (resumable: ``runs/.../VARIANT/LAW``), both laws are tracked
jointly with the paper study's tracker settings, and the table lists the most frequently unstable
families, their occurrence under both laws, whether they are robust (above 50 % under both) and their
distance to the three dyno squeal lines. Nothing is tuned to the lines: each choice is reported as it is.

Usage::

    python experiments/robust_instability.py run --level coarse --n-coulomb 60 --n-velocity 80 --workers 2 \\
        --out runs/robust_instability_coarse
    python experiments/robust_instability.py table --out runs/robust_instability_coarse \\
        --results experiments/results/robust_instability_coarse

On the default mesh (``experiments/results/robust_instability_default``), one in-process worker per
command so that variants sharing a brake share its warm-up (the static basis, about 7 min per process
on this machine), two commands side by side::

    python experiments/robust_instability.py run --level default --basis static --workers 1 \
        --out runs/robust_instability_default --variants baseline kl_30mm pressure_2MPa kl_10mm pressure_0.5MPa
    python experiments/robust_instability.py run --level default --basis static --workers 1 \
        --out runs/robust_instability_default --variants damping_none damping_rayleigh geometry_calibrated
    python experiments/robust_instability.py table --level default --basis static \
        --out runs/robust_instability_default --results experiments/results/robust_instability_default

about 5 min per variant and law at 60 + 80 realisations (the paper's 140 + 180 would take 2.3 times that).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

_PRESSURE = r'^pressure = \{ value = 1\.0, unit = "MPa" \}'

#: Variant -> (what changes, brake TOML substitutions, study-spec substitutions).
VARIANTS = {
    "baseline": ("modal-table damping, i.i.d. roughness, 1 MPa (the paper study)", (), ()),
    "damping_none": ("no damping", ((r'^model = "modal_table"', 'model = "none"'),), ()),
    "damping_rayleigh": ("Rayleigh damping (alpha 5 1/s, beta 2e-8 s)",
                         ((r'^model = "modal_table"', 'model = "rayleigh"'),), ()),
    "kl_10mm": ("KL roughness, correlation length 10 mm, 24 terms", (),
                ((r'^\[roughness\]\nmodel = "iid"[^\n]*',
                  '[roughness]\nmodel = "kl"\ncorr_length = 0.01\nn_terms = 24'),)),
    "kl_30mm": ("KL roughness, correlation length 30 mm, 8 terms", (),
                ((r'^\[roughness\]\nmodel = "iid"[^\n]*',
                  '[roughness]\nmodel = "kl"\ncorr_length = 0.03\nn_terms = 8'),)),
    "pressure_0.5MPa": ("brake pressure 0.5 MPa", (), ((_PRESSURE, 'pressure = { value = 0.5, unit = "MPa" }'),)),
    "pressure_2MPa": ("brake pressure 2 MPa", (), ((_PRESSURE, 'pressure = { value = 2.0, unit = "MPa" }'),)),
    "contact_1e12": ("contact stiffness 1e12 N/m^3 (a third of the nominal penalty)",
                     ((r'^stiffness_per_area = "3e12 N/m\^3"', 'stiffness_per_area = "1e12 N/m^3"'),), ()),
    "contact_9e12": ("contact stiffness 9e12 N/m^3 (three times the nominal penalty)",
                     ((r'^stiffness_per_area = "3e12 N/m\^3"', 'stiffness_per_area = "9e12 N/m^3"'),), ()),
    "geometry_calibrated": ("the brake's geometry calibrated against Table 1 (ring radius, cheeks, hat wall)", (), ()),
}

#: Variants whose brake is not oracle/fe/default_brake.toml.
BRAKE_SOURCES = {
    "geometry_calibrated": ROOT / "experiments" / "results" / "calibration_table1_geometry" / "calibrated_brake.toml",
}

LAWS = ("coulomb", "velocity")


def _sub(text: str, subs, what: str) -> str:
    for pat, rep in subs:
        new, k = re.subn(pat, rep, text, count=1, flags=re.M)
        if k != 1:
            raise SystemExit(f"{what}: pattern {pat!r} not found")
        text = new
    return text


def variant_specs(variant: str, folder: Path, *, level: str, basis: str, n: dict) -> list:
    """The two study specs (and the brake TOML where it changes) of ``variant`` in ``folder``."""
    from paper_study import derived_spec

    _, brake_subs, spec_subs = VARIANTS[variant]
    folder.mkdir(parents=True, exist_ok=True)
    brake = None
    if brake_subs or variant in BRAKE_SOURCES:
        src = BRAKE_SOURCES.get(variant, ROOT / "oracle" / "fe" / "default_brake.toml")
        brake = folder / "brake.toml"
        brake.write_text(f"# {variant}: {src.relative_to(ROOT).as_posix()} with {VARIANTS[variant][0]}\n"
                         + _sub(src.read_text(), brake_subs, f"{variant} brake"))
    out = []
    for law in LAWS:
        path = derived_spec(law, folder, level=level, basis=basis, n=n[law], name=law, brake=brake)
        if spec_subs:
            path.write_text(_sub(path.read_text(), spec_subs, f"{variant} {law} spec"))
        out.append(path)
    return out


def cmd_run(args) -> int:
    from uqbrake.run.runner import run_study
    from uqbrake.study.spec import load_spec

    n = {"coulomb": args.n_coulomb, "velocity": args.n_velocity}
    out = Path(args.out)
    for variant in args.variants:
        for path in variant_specs(variant, out / variant / "specs", level=args.level, basis=args.basis, n=n):
            sp = load_spec(path)
            t0 = time.perf_counter()
            res = run_study(sp, out / variant / sp.name, workers=args.workers, progress=None)
            print(f"[{variant}] {sp.name}: {res.n_done} done, {res.n_failed} failed, {res.n_computed} computed now "
                  f"in {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


def variant_row(variant: str, root: Path, *, n_top: int = 3, cluster_rtol: float = 0.05,
                coupled_span: float = 0.05) -> dict:
    """Occurrence of the most frequent families of ``variant`` under both laws (joint tracking)."""
    from uqbrake.analysis.occurrence import store_mac_rows
    from uqbrake.analysis.study import analyze_stores, select_report_families
    from uqbrake.modes.tracking import TrackerSettings
    from uqbrake.stats.mc import load_measured_squeal

    lines = [float(v) for v in load_measured_squeal(None)]  # the paper's dyno squeal lines
    settings = TrackerSettings(cluster_rtol=cluster_rtol, coupled_span_rtol=coupled_span,
                               mac_rows=store_mac_rows(root / variant / "coulomb", "auto"))
    a = analyze_stores([root / variant / lw for lw in LAWS], list(LAWS), settings=settings, measured_hz=lines)
    every = select_report_families(a.summary, max_rows=len(a.summary["families"]))  # robust first, then by P
    top = []
    chosen = sorted(every, key=lambda f: -max(f["p_unstable"].values()))[:n_top]
    chosen += [f for f in every if f["robust_all"] and f not in chosen]  # every robust family
    for f in chosen:
        fq = f["freq_hz_median"]
        d = [fq - s for s in lines]
        k = int(min(range(len(d)), key=lambda i: abs(d[i])))
        top.append({"family": f["family"], "freq_hz": fq, "label": f["label"],
                    "p": {lw: f["p_unstable"][lw] for lw in LAWS}, "ci": {lw: list(f["p_ci"][lw]) for lw in LAWS},
                    "robust": bool(f["robust_all"]), "nearest_line_hz": float(lines[k]), "distance_hz": float(d[k])})
    n = dict(a.summary["n_realisations"])
    return {"variant": variant, "what": VARIANTS[variant][0], "n": n, "n_families": int(a.tracking.n_families),
            "n_unstable_families": len(every), "n_robust": sum(1 for f in every if f["robust_all"]), "top": top,
            "squeal_lines_hz": [float(s) for s in lines]}


def copy_specs(variant: str, root: Path, results: Path) -> None:
    """The specs (and brake TOML) ``variant`` ran, into ``results/specs/VARIANT`` with their relative
    paths rewritten for the new folder."""
    import os

    src, dest = root / variant / "specs", results / "specs" / variant
    dest.mkdir(parents=True, exist_ok=True)
    for f in sorted(src.glob("*.toml")):
        def fix(m, f=f):
            target = (f.parent / m.group(2)).resolve()
            return f'{m.group(1)} = "{Path(os.path.relpath(target, dest.resolve())).as_posix()}"'

        text = f.read_text()
        if f.name.startswith("spec_"):
            text = re.sub(r'^(model|file) = "(\.\./[^"]+)"', fix, text, flags=re.M)
        (dest / f.name).write_text(text)


def cmd_table(args) -> int:
    out = Path(args.out)
    results = Path(args.results)
    results.mkdir(parents=True, exist_ok=True)
    for v in args.variants:
        if (out / v / "specs").is_dir():
            copy_specs(v, out, results)
    rows = [variant_row(v, out) for v in args.variants if (out / v / "coulomb").is_dir()]
    if args.keep and (results / "robust_instability.json").is_file():  # rows of variants not recomputed now
        done = {r["variant"] for r in rows}
        old = json.loads((results / "robust_instability.json").read_text())["variants"]
        rows = sorted(rows + [r for r in old if r["variant"] not in done],
                      key=lambda r: list(VARIANTS).index(r["variant"]))
    doc = {"level": args.level, "basis": args.basis, "variants": rows, "note": args.note}
    (results / "robust_instability.json").write_text(json.dumps(doc, indent=2) + "\n")
    (results / "README.md").write_text(readme(doc))
    print(f"{len(rows)} variants -> {results}")
    return 0


def _p(v) -> str:
    return f"{100 * v:.1f}"


def _borderline(t: dict) -> bool:
    """Robust, but the Clopper-Pearson interval of some law reaches down to 50 %."""
    return bool(t["robust"]) and min(t["ci"][lw][0] for lw in LAWS) <= 0.5


def _top_cell(t: dict) -> str:
    robust = (" **robust** (interval reaches 50 %)" if _borderline(t) else " **robust**") if t["robust"] else ""
    return (f"{t['freq_hz']:.0f} {t['label']} {_p(t['p']['coulomb'])} / {_p(t['p']['velocity'])}{robust} "
            f"({t['distance_hz']:+.0f} to {t['nearest_line_hz']:.0f})")


def readme(doc: dict) -> str:
    """The committed table and what it says, every number from ``doc``."""
    rows = doc["variants"]
    lines_hz = rows[0]["squeal_lines_hz"] if rows else []
    out = ["# Which modelling choice decides whether our brake squeals robustly", "",
           f"Made by `experiments/robust_instability.py` (run, then table) on the {doc['level']} mesh "
           f"({doc['basis']} basis): the paper's inputs under both friction laws, one modelling choice changed at "
           "a time against the baseline (modal-table damping, i.i.d. per-node roughness, 1 MPa). "
           f"Realisations per law: {', '.join(f'{k} {v}' for k, v in rows[0]['n'].items()) if rows else '-'} "
           "(optimised LHS). Joint tracking of both laws per variant (MAC on the rotor's observation rows, "
           "cluster window and coupled span 0.05), so family numbers are each variant's own. Robust = unstable in "
           f"more than 50 % of the realisations under both laws. Dyno squeal lines [Hz]: "
           f"{', '.join(f'{s:.0f}' for s in lines_hz)}. `specs/VARIANT/` holds the study specs (and the brake "
           "TOML where it changes) each variant ran." + (f" {doc['note']}" if doc.get("note") else ""), "",
           "| variant | families unstable / robust | the three most frequent families: f [Hz], label, P coulomb / "
           "velocity [%] (distance to the nearest squeal line [Hz]) | robust families [Hz] (distance) |",
           "|:--|:-:|:--|:--|"]
    for r in rows:
        tops = "; ".join(_top_cell(t) for t in r["top"][:3]) or "none unstable"
        rob = ", ".join(f"{t['freq_hz']:.0f} ({t['distance_hz']:+.0f}){'*' if _borderline(t) else ''}"
                        for t in r["top"] if t["robust"]) or "none"
        out.append(f"| {r['variant']}: {r['what']} | {r['n_unstable_families']} / {r['n_robust']} | {tops} | {rob} |")
    base = next((r for r in rows if r["variant"] == "baseline"), None)
    out += ["", "## Reading", ""]
    if base is not None and base["top"]:
        b = base["top"][0]
        out.append(f"* Baseline: the most frequent family ({b['freq_hz']:.0f} Hz, {b['label']}) is unstable in "
                   f"{_p(b['p']['coulomb'])} % / {_p(b['p']['velocity'])} % of the realisations; "
                   f"{base['n_robust']} robust families.")
    for r in rows:
        if r["variant"] == "baseline" or not r["top"]:
            continue
        t = r["top"][0]
        out.append(f"* {r['what']}: top family {t['freq_hz']:.0f} Hz ({t['label']}) at {_p(t['p']['coulomb'])} % / "
                   f"{_p(t['p']['velocity'])} %; {r['n_robust']} robust families, {r['n_unstable_families']} "
                   "unstable in some realisation.")
    robust = [r for r in rows if r["n_robust"] > 0]
    out += ["", "\\* robust, but the 95 % Clopper-Pearson interval of one law reaches down to 50 %."]
    out.append("")
    out.append("Variants with a robust family: " + (", ".join(r["variant"] for r in robust) or "none") + ".")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    from uqbrake.run.threads import pin_blas_threads

    pin_blas_threads(1)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("command", choices=("run", "table"))
    ap.add_argument("--level", default="coarse", choices=("coarse", "default", "fine"))
    ap.add_argument("--basis", default="nominal", choices=("nominal", "realisation", "static", "static2"))
    ap.add_argument("--n-coulomb", type=int, default=60)
    ap.add_argument("--n-velocity", type=int, default=80)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--out", default="runs/robust_instability_coarse")
    ap.add_argument("--results", default="experiments/results/robust_instability_coarse")
    ap.add_argument("--note", default="", help="table: a sentence for the README (commit, machine load)")
    ap.add_argument("--keep", action="store_true", help="table: keep the committed rows of variants not listed")
    args = ap.parse_args(argv)
    return cmd_run(args) if args.command == "run" else cmd_table(args)


if __name__ == "__main__":
    sys.exit(main())

"""Compare two runs of the paper study (e.g. the nominal and the calibrated brake): unstable families,
their occurrence under both laws and their distance to the dyno squeal frequencies.

Usage::

    python experiments/compare_paper_studies.py experiments/results/paper_study_default \\
        experiments/results/paper_study_calibrated_geometry \\
        --out experiments/results/paper_study_calibrated_geometry/comparison.md

Each folder must hold ``report/report.json`` (written by ``experiments/paper_study.py``). Families of
two studies are different trackings; they are set side by side by label and nearest frequency, not
matched by shape.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _rows(folder: Path):
    rep = json.loads((folder / "report" / "report.json").read_text())
    return rep, sorted(rep["table"], key=lambda r: -max(r["p"].values()))


SQUEAL = Path(__file__).resolve().parents[1] / "uqbrake" / "data" / "measured" / "paper_dyno_squeal.csv"


def _squeal() -> list:
    """The paper's dyno squeal frequencies [Hz] (``uqbrake/data/measured/paper_dyno_squeal.csv``)."""
    import csv

    rows = csv.reader(line for line in SQUEAL.open() if not line.startswith("#"))
    return sorted(float(r[0]) for r in rows if r and r[0].replace(".", "", 1).isdigit())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    sides = [(args.before, *_rows(args.before)), (args.after, *_rows(args.after))]
    laws = sides[0][1]["families"]["laws"]
    L = [f"# Paper study: `{args.before}` against `{args.after}`", "",
         "Written by `experiments/compare_paper_studies.py` from the two `report/report.json`.", ""]
    for folder, rep, rows in sides:
        fam = rep["families"]
        base = rep["baselines"]
        n_base = sum(len(v) for v in base.values())
        L += [f"## `{folder}`", "",
              f"{fam['n_families']} families, {fam['n_unstable']} unstable in some realisation, "
              f"{fam['n_robust']} robust "
              f"(P > {fam['threshold']} under both laws); deterministic baselines: {n_base} unstable modes "
              f"({'; '.join(f'{k}: ' + ', '.join(f'{f:.0f}' for f in v) + ' Hz' for k, v in base.items())}).", "",
              "| family | median f [Hz] | label | " + " | ".join(f"P {law}" for law in laws)
              + " | nearest squeal [Hz] | distance [Hz] |", "|---:|---:|:--|" + "---:|" * len(laws) + "---:|---:|"]
        for r in rows:
            L.append(f"| {r['family']} | {r['freq_hz']:.0f} | {r['label']} | "
                     + " | ".join(f"{100 * r['p'][law]:.1f} %" for law in laws)
                     + f" | {r['nearest_squeal_hz']:.0f} | {r['squeal_distance_hz']:+.0f} |")
        L.append("")
    # the most frequent families' distance to each squeal line, before and after
    lines = _squeal()
    L += ["## Distance of the nearest unstable family to each squeal frequency", "",
          "| squeal [Hz] | before: family, f, max P | after: family, f, max P |", "|---:|:--|:--|"]
    for s in lines:
        cells = []
        for _, _, rows in sides:
            near = min(rows, key=lambda r: abs(r["freq_hz"] - s)) if rows else None
            cells.append("none" if near is None else
                         f"{near['family']} {near['label']}, {near['freq_hz']:.0f} Hz ({near['freq_hz'] - s:+.0f}), "
                         f"{100 * max(near['p'].values()):.1f} %")
        L.append(f"| {s:.0f} | {cells[0]} | {cells[1]} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(L) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

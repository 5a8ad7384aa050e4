"""Compare two runs of the paper study (e.g. the nominal and the calibrated brake): unstable families,
their occurrence under both laws and their distance to the dyno squeal frequencies.

Usage::

    python experiments/compare_paper_studies.py experiments/results/paper_study_default \\
        experiments/results/paper_study_calibrated_geometry \\
        --out experiments/results/paper_study_calibrated_geometry/comparison.md

Each folder must hold ``report/report.json`` (written by ``experiments/paper_study.py``) and may hold
``analysis.json`` (``uqbrake analyze`` of its stores with the study's tracker settings and
``--baselines``), whose unstable families are then all set side by side. Families of two studies
are different trackings; they are set side by side by nearest frequency, not matched by shape.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _rows(folder: Path):
    rep = json.loads((folder / "report" / "report.json").read_text())
    return rep, sorted(rep["table"], key=lambda r: -max(r["p"].values()))


def _unstable(folder: Path, table: list) -> list:
    """Every family unstable in some realisation, from ``analysis.json`` of ``uqbrake analyze`` on the
    study's stores when the folder has one (else the report's table), as the table's rows."""
    path = folder / "analysis.json"
    if not path.is_file():
        return table
    fams = json.loads(path.read_text())["families"]
    return [{"family": f["family"], "freq_hz": f["freq_hz_median"], "label": f["label"], "p": f["p_unstable"]}
            for f in fams if max(f["p_unstable"].values()) > 0]


SQUEAL = Path(__file__).resolve().parents[1] / "uqbrake" / "data" / "measured" / "paper_dyno_squeal.csv"


def _squeal() -> list:
    """The paper's dyno squeal frequencies [Hz] (``uqbrake/data/measured/paper_dyno_squeal.csv``)."""
    import csv

    rows = csv.reader(line for line in SQUEAL.open() if not line.startswith("#"))
    return sorted(float(r[0]) for r in rows if r and r[0].replace(".", "", 1).isdigit())


def match_families(before: list, after: list, rtol: float) -> list:
    """Pairs ``(i, j)`` of rows of two studies' unstable families whose median frequencies lie within
    ``rtol`` of each other, matched one to one by increasing distance (greedy); a row left
    unmatched appears as ``(i, None)`` or ``(None, j)``. Labels are not used: the (m, n) label of an
    in-plane or coupled mode can differ between two models for the same motion."""
    cand = sorted((abs(a["freq_hz"] - b["freq_hz"]) / a["freq_hz"], i, j)
                  for i, a in enumerate(before) for j, b in enumerate(after)
                  if abs(a["freq_hz"] - b["freq_hz"]) <= rtol * a["freq_hz"])
    used_i, used_j, pairs = set(), set(), []
    for _, i, j in cand:
        if i not in used_i and j not in used_j:
            used_i.add(i)
            used_j.add(j)
            pairs.append((i, j))
    pairs += [(i, None) for i in range(len(before)) if i not in used_i]
    pairs += [(None, j) for j in range(len(after)) if j not in used_j]
    key = lambda p: (before[p[0]] if p[0] is not None else after[p[1]])["freq_hz"]  # noqa: E731
    return sorted(pairs, key=key)


def _side_by_side(sides, unstable, laws, rtol: float) -> list:
    """Markdown: every unstable family of either study (``unstable``, one list per side) beside its
    counterpart (:func:`match_families`)."""
    before, after = unstable
    pairs = match_families(before, after, rtol)

    def cell(r):
        if r is None:
            return "none | " + " | ".join("" for _ in laws)
        return f"{r['family']} {r['label']}, {r['freq_hz']:.0f} Hz | " + " | ".join(
            f"{100 * r['p'][law]:.1f} %" for law in laws)

    n_only = [sum(1 for p in pairs if p[1 - k] is None) for k in (0, 1)]
    src = ["`analysis.json`" if (folder / "analysis.json").is_file() else "the report's table"
           for folder, _, _ in sides]
    L = [f"## Unstable families side by side (median frequencies within {100 * rtol:g} %)", "",
         f"Every family unstable in some realisation (before: {src[0]}, after: {src[1]}). "
         f"{len(pairs) - n_only[0] - n_only[1]} matched; {n_only[0]} only before, {n_only[1]} only after. "
         "Matched by frequency alone, one to one, nearest first.", "",
         "| before | " + " | ".join(f"P {law}" for law in laws) + " | after | "
         + " | ".join(f"P {law}" for law in laws) + " | shift [Hz] |",
         "|:--|" + "---:|" * len(laws) + ":--|" + "---:|" * len(laws) + "---:|"]
    for i, j in pairs:
        a = None if i is None else before[i]
        b = None if j is None else after[j]
        shift = f"{b['freq_hz'] - a['freq_hz']:+.0f}" if a is not None and b is not None else ""
        L.append(f"| {cell(a)} | {cell(b)} | {shift} |")
    return L + [""]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before", type=Path)
    ap.add_argument("after", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--near-rtol", type=float, default=0.05,
                    help="families within this relative distance of a squeal frequency count as near it")
    ap.add_argument("--match-rtol", type=float, default=0.015,
                    help="families of the two studies within this relative frequency are set side by side")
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
    unstable = [_unstable(folder, rows) for folder, _, rows in sides]
    L += _side_by_side(sides, unstable, laws, args.match_rtol)
    # the most frequent families' distance to each squeal line, before and after
    lines = _squeal()
    L += ["## Unstable families near each squeal frequency", "",
          f"The nearest unstable family, then the most frequently unstable within {100 * args.near_rtol:g} % "
          "(max P over the laws).", "",
          "| squeal [Hz] | before: nearest | before: most frequent near | after: nearest | after: most frequent near |",
          "|---:|:--|:--|:--|:--|"]

    def fam(r, s):
        return (f"{r['family']} {r['label']}, {r['freq_hz']:.0f} Hz ({r['freq_hz'] - s:+.0f}), "
                f"{100 * max(r['p'].values()):.1f} %")

    for s in lines:
        cells = []
        for rows in unstable:
            near = min(rows, key=lambda r: abs(r["freq_hz"] - s)) if rows else None
            band = [r for r in rows if abs(r["freq_hz"] - s) <= args.near_rtol * s]
            top = max(band, key=lambda r: max(r["p"].values())) if band else None
            cells += ["none" if near is None else fam(near, s), "none" if top is None else fam(top, s)]
        L.append(f"| {s:.0f} | " + " | ".join(cells) + " |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(L) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

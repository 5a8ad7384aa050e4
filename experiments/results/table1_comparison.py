"""Nominal frequencies of the default FE brake vs the paper's measured Table 1.

Runs the default spec (default mesh level) without friction (mu = 0, flat lining, nominal lining
moduli, 1 MPa), labels every mode by the rotor's nodal diameters and circles (m, n)
(:func:`oracle.fe.modes.rotor_mode_labels`), and for each Table 1 mode takes our lowest mode with
that label whose out-of-plane rotor share of kinetic energy is at least 30 %. Writes
``table1_comparison.csv``, ``table1_comparison.md`` and ``table1_comparison.png`` (our paired modes
and the rotor-dominated modes Table 1 does not name, as pictures of the outboard rotor face, for
comparison with the paper's Table 1(a) mode shapes) beside this script, or in ``--out`` (made when
missing). No tuning happens here.

Usage: ``python experiments/results/table1_comparison.py [--level default] [--model SPEC.toml --name STEM]``
"""

from __future__ import annotations

import argparse
import csv
import time
from pathlib import Path

import numpy as np

from oracle.fe.model import ENERGY_GROUPS, build_model
from oracle.fe.modes import plot_rotor_mode, rotor_mode_labels
from oracle.fe.realisation import evaluate
from oracle.fe.spec import load_spec

#: paper Table 1(b): mode label and measured frequency [Hz]
TABLE1 = [((2, 0), 1136), ((0, 1), 1466), ((0, 2), 1615), ((1, 2), 1854), ((3, 0), 1882), ((4, 0), 2843),
          ((5, 0), 3892), ((6, 0), 4588), ((3, 1), 6261), ((7, 0), 6688), ((8, 0), 8207), ((9, 0), 9099)]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="default")
    ap.add_argument("--model", default=None, help="brake spec TOML (default: the shipped default_brake.toml)")
    ap.add_argument("--name", default="table1_comparison", help="stem of the .csv and .md written")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent))
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    # mu = 0: the projected problem is diagonal in the real modes, so a cut-off just above the
    # band loses nothing
    spec = load_spec(args.model, level=args.level).replace(values={"cea.cutoff_factor": 1.05})
    model = build_model(spec)
    res, ex = evaluate(model, {"mu_c": 0.0}, fmin=200.0, fmax=10000.0, full_shapes=True)
    labels = rotor_mode_labels(model, ex["mode_shapes_full"])
    oop = ex["energy_fractions"][:, 0]
    rows = []
    pictures = []  # (mode index, panel title)
    for lab, meas in TABLE1:
        cand = [j for j, lbl in enumerate(labels) if lbl == lab and oop[j] >= 0.3]
        if cand:
            j = cand[0]
            ours = float(res.frequency_hz[j])
            pictures.append((j, f"({lab[0]},{lab[1]}): ours {ours:.0f} Hz\nmeasured {meas} Hz"))
            rows.append({"mode": f"({lab[0]},{lab[1]})", "measured_hz": meas, "ours_hz": round(ours, 1),
                         "difference_percent": round(100 * (ours - meas) / meas, 1),
                         "rotor_out_of_plane_energy": round(float(oop[j]), 2)})
        else:
            rows.append({"mode": f"({lab[0]},{lab[1]})", "measured_hz": meas, "ours_hz": "",
                         "difference_percent": "", "rotor_out_of_plane_energy": ""})
    # rotor-dominated modes below the paper's (1,2) + 15 % whose label Table 1 does not name
    named = {lab for lab, _ in TABLE1}
    f_unnamed = 1.15 * max(meas for lab, meas in TABLE1 if lab == (1, 2))
    hat = ex["energy_fractions"][:, list(ENERGY_GROUPS).index("top_hat")]
    unnamed = [(float(res.frequency_hz[j]), labels[j], float(oop[j]), float(hat[j]))
               for j in range(len(labels))
               if labels[j] not in named and oop[j] >= 0.3 and res.frequency_hz[j] <= f_unnamed]
    pictures += [(j, f"({labels[j][0]},{labels[j][1]}): ours {res.frequency_hz[j]:.0f} Hz\nnot in Table 1")
                 for j in range(len(labels))
                 if labels[j] not in named and oop[j] >= 0.3 and res.frequency_hz[j] <= f_unnamed]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    _picture_sheet(model, ex["mode_shapes_full"], sorted(pictures, key=lambda p: res.frequency_hz[p[0]]),
                   out / f"{args.name}.png")
    with open(out / f"{args.name}.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    found = [r for r in rows if r["ours_hz"] != ""]
    within = [r for r in found if abs(r["difference_percent"]) <= 15]
    mean_abs = float(np.mean([abs(r["difference_percent"]) for r in found])) if found else float("nan")
    fam = [r for r in found if r["mode"].endswith(",0)")]
    fam_abs = float(np.mean([abs(r["difference_percent"]) for r in fam])) if fam else float("nan")
    fam_within = [r for r in fam if abs(r["difference_percent"]) <= 15]
    lines = [
        "# Nominal frequencies of the FE brake vs the paper's Table 1",
        "",
        f"Spec `{Path(spec.source).name}` (friction ring: "
        + (f"two {1e3 * spec['rotor.cheek_thickness']:g} mm cast-iron cheeks and a vane layer"
           if spec["rotor.cheek_thickness"] > 0 else "one homogenised solid")
        + f"), level `{spec.level}`, {model.n_dof} free DOFs; mu = 0, flat lining, "
        f"nominal lining moduli, {spec['operating.pressure'] / 1e6:g} MPa. Generated by `table1_comparison.py` "
        f"in {time.perf_counter() - t0:.0f} s. A mode is ours when its rotor (m, n) label matches and at least "
        "30 % of its kinetic energy is out-of-plane rotor motion; the lowest such mode is taken.",
        "",
        "| mode | measured [Hz] | ours [Hz] | difference [%] | rotor out-of-plane energy |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(f"| {r['mode']} | {r['measured_hz']} | {r['ours_hz'] or 'not identified'} | "
                     f"{r['difference_percent']} | {r['rotor_out_of_plane_energy']} |")
    lines += ["", f"Identified {len(found)} of {len(rows)} modes; {len(within)} within 15 %; mean absolute "
                  f"difference {mean_abs:.1f} % over the identified ones.",
              "",
              f"Nodal-diameter family (m,0), m = 2..9: {len(fam_within)} of {len(fam)} within 15 %, mean absolute "
              f"difference {fam_abs:.1f} %. The paper's (0,1), (0,2) and (1,2) lie at 1.5-1.9 kHz; our lowest "
              "modes with those labels lie far higher (or above the band), so those rows compare different "
              "motions; they are listed, not hidden.",
              "",
              f"Our rotor-dominated modes up to {f_unnamed:.0f} Hz (the paper's (1,2) + 15 %) whose label Table 1 "
              "does not name (at least 30 % out-of-plane rotor energy):",
              "",
              "| ours [Hz] | label | rotor out-of-plane energy | top-hat energy |",
              "|---|---|---|---|",
              *[f"| {f:.1f} | ({m},{n}) | {o:.2f} | {h:.2f} |" for f, (m, n), o, h in unnamed],
              "",
              "Any hat-mounted rotor has an axial (0,0) and a rocking (1,0) mode of the ring on its hat in "
              "this band, and Table 1 lists neither, while its (0,1), (0,2) and (1,2) lie here. Whether those "
              "rows are such ring-on-hat modes with the mounting or hat counted as nodal circles cannot be "
              "settled from the text: the mode-shape pictures of Table 1(a) are not in our copy of the paper. "
              "So they are not paired here.",
              "",
              f"`{args.name}.png` shows each of these modes on the outboard rotor face (normal displacement, "
              "real part after phase alignment; ring and hat wall), in order of frequency, for comparison "
              "with the pictures of Table 1(a)."]
    (out / f"{args.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def _picture_sheet(model, shapes, pictures, path):
    """One panel per (mode index, title) of ``pictures``: the outboard-face picture of that mode."""
    from matplotlib.figure import Figure

    ncol = 4
    nrow = -(-len(pictures) // ncol)
    fig = Figure(figsize=(3.2 * ncol, 3.4 * nrow))
    axes = fig.subplots(nrow, ncol, squeeze=False)
    for ax, (j, title) in zip(axes.flat, pictures, strict=False):  # the last row may have spare axes
        plot_rotor_mode(model, shapes[:, j], ax=ax, title=title)
        ax.set_xticks([])
        ax.set_yticks([])
        ax.set_xlabel("")
        ax.set_ylabel("")
        ax.title.set_fontsize(9)
    for ax in axes.flat[len(pictures):]:
        ax.axis("off")
    fig.suptitle("Outboard rotor face, normal displacement (red +, blue -)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()

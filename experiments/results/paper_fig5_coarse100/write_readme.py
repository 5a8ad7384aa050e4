"""Write README.md of this folder from analysis.json and the tracker's tables of the run.

    python experiments/results/<this folder>/write_readme.py STORE [STORE ...]

The stores of the run (the first holds the ``tracking`` folder that ``uqbrake analyze`` wrote).
Every number in the README is read here: from analysis.json, the tracker's tables and the records'
timings.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
COARSE10 = HERE.parent / "paper_fig5_coarse10" / "README.md"


def _ci(p):
    return f"[{100 * p[0]:.1f}, {100 * p[1]:.1f}] %"


def _realisation_seconds(stores) -> tuple[float, int, set]:
    """Summed realisation wall time [s], record count, and the observation-DOF counts of the records."""
    from uqbrake.run.store import RunStore

    total, count, n_obs = 0.0, 0, set()
    for root in stores:
        for rec in RunStore.read(root).iter_records():
            total += float(rec.timings.get("t_realisation_s", 0.0))
            count += 1
            n_obs.add(int(rec.mode_shapes.shape[0]))
    return total, count, n_obs


def main(stores) -> str:
    tracking = Path(stores[0]) / "tracking"
    seconds, n_rec, n_obs = _realisation_seconds(stores)
    a = json.loads((HERE / "analysis.json").read_text())
    fams = pd.read_parquet(tracking / "families.parquet")
    meta = json.loads((tracking / "tracking.json").read_text())
    modes = pd.read_parquet(tracking / "modes.parquet")
    laws, n = a["laws"], a["n_realisations"]
    tr = a["tracker"]
    n_rows = len(tr["mac_rows"]) if tr.get("mac_rows") else None
    n_fam = len(fams)
    n_new = int((fams["origin"] == "new").sum())
    n_single = int((fams["n_present"] == 1).sum())
    n_modes = len(modes)
    n_real = modes["realisation"].nunique()
    unstable = [f for f in a["families"] if any(v > 0 for v in f["p_unstable"].values())]
    labelled = [f for f in a["families"] if f.get("mn")]
    n_known_n = sum(1 for f in labelled if not f["mn"].endswith("?)"))
    robust = {t: [f["family"] for f in a["families"] if f["robust"][t]] for t in a["families"][0]["robust"]}
    both = [f for f in unstable if all(f["p_unstable"].get(lw, 0) > 0 for lw in laws)]
    old = None
    if COARSE10.is_file():
        import re

        hit = re.search(r"form (\d+) families; (\d+) started after the\s+reference and (\d+) occur",
                        COARSE10.read_text())
        old = tuple(int(g) for g in hit.groups()) if hit else None

    L = []
    L.append(f"# Figure 5, FE brake on the coarse mesh: Coulomb n = {n[laws[0]]}, velocity-dependent n = {n[laws[1]]}")
    L.append("")
    L.append(f"`spec_coulomb.toml` and `spec_velocity.toml` are `uqbrake/data/studies/paper_coulomb.toml` and "
             f"`uqbrake/data/studies/paper_velocity.toml` on the coarse mesh with the nominal projection basis "
             f"(`[oracle] level = \"coarse\"`, `basis = \"nominal\"`) and n = {n[laws[0]]} and {n[laws[1]]} "
             f"instead of 140 and 180 (one worker on a shared 2-core machine: {seconds / 60:.0f} min of realisation "
             f"time for the {n_rec} records, {seconds / n_rec:.1f} s each on average, the nominal basis included). "
             f"The FE model observes the rotor's friction faces on three rings (inner, middle, outer radius of the "
             "ring), "
             f"one top-hat ring and 3 x 5 grids on both faces of each pad ({'/'.join(map(str, sorted(n_obs)))} DOFs "
             f"on the coarse mesh), so rotor "
             f"labels carry nodal circles.")
    L.append("")
    rel = f"experiments/results/{HERE.name}"
    st = [f"stores/{Path(s).name}" for s in stores]
    for law, s in zip(laws, st, strict=True):
        L.append(f"    uqbrake run {rel}/spec_{law}.toml --out {s}")
    L.append(f"    uqbrake analyze {' '.join(st)} --laws {' '.join(laws)} \\")
    L.append(f"        --cluster-rtol {tr['cluster_rtol']:g} --coupled-span {tr['coupled_span_rtol']:g} --baselines "
             "--squeal-lines paper \\")
    L.append(f"        --json {rel}/analysis.json \\")
    L.append(f"        --plot {rel}/occurrence")
    L.append(f"    python {rel}/mac_subsets.py {st[0]} > {rel}/mac_subsets.txt")
    L.append("    for opt in '--mac-dofs all' '' '--cluster-rtol 0.05 --coupled-span 0.05'; do  # into /tmp/track_1..3")
    L.append(f"        uqbrake track {' '.join(st)} --laws {' '.join(laws)} $opt --out /tmp/track_$((++k)); done")
    L.append(f"    python {rel}/compare_trackers.py /tmp/track_1 /tmp/track_2 /tmp/track_3 "
             f"> {rel}/compare_trackers.txt")
    L.append(f"    python {rel}/write_readme.py {' '.join(st)}")
    L.append("")
    L.append(f"Tracker: reference `{meta['reference']}`, MAC threshold {tr['mac_threshold']:g}, frequency weight "
             f"{tr['freq_weight']:g}, cluster window {100 * tr['cluster_rtol']:g} % (subspace MAC with the candidates "
             f"that close in frequency), shapes compared on "
             + (f"the rotor's {n_rows} observation DOFs (`--mac-dofs auto`)" if n_rows else "all observation DOFs")
             + ".")
    diag = HERE / "mac_subsets.txt"
    if diag.is_file():
        L.append("")
        L.append("Why these settings: `mac_subsets.py` on the Coulomb store (output in `mac_subsets.txt`) "
                 "compares each realisation's modes with the first realisation's, on three sets of observation rows:")
        L.append("")
        L.extend("    " + line for line in diag.read_text().splitlines())
        L.append("")
        L.append("The pads' observed shapes change with the random contact state of every realisation, so on all rows "
                 "fewer than half of the assigned modes pass the tracker's MAC threshold and the rest start new "
                 "families. On the rotor's rows most modes that fail are mixtures of reference modes close in "
                 "frequency (split doublets, dense clusters above 6 kHz), which the cluster window accepts by subspace "
                 "MAC. A flutter mode coalesces with different neighbours in different realisations; without a bound "
                 "on the members' frequency span (`--coupled-span`) those merges chain many families into one.")
    cmp_file = HERE / "compare_trackers.txt"
    if cmp_file.is_file():
        L.append("")
        L.append("The same 200 realisations tracked by `uqbrake track` (no baselines, so the reference is the "
                 "realisation nearest the parameter medians) with the old defaults (all rows, 1 % window, no span "
                 "bound), with rotor rows only, and with this run's settings (`compare_trackers.py`, output in "
                 "`compare_trackers.txt`):")
        L.append("")
        L.extend("    " + line for line in cmp_file.read_text().splitlines())
    L.append("")
    L.append("## Families")
    L.append("")
    L.append(f"* {n_modes} modes of {n_real} realisations (both laws and the four deterministic baselines) form "
             f"{n_fam} families; {n_new} started after the reference and {n_single} occur in a single realisation.")
    if old is not None:
        L.append(f"* For comparison, `../paper_fig5_coarse10` (10 + 10 realisations, the FE model then observing one "
                 f"rim ring and 9 back-face points per pad, all DOFs compared, cluster window 1 %): {old[0]} families, "
                 f"{old[1]} started after the reference, {old[2]} in a single realisation (from its README).")
    L.append(f"* Rotor (m, n) of {len(labelled)} families; the number of nodal circles is known for {n_known_n} "
             "of them.")
    L.append("")
    L.append("## Unstable families")
    L.append("")
    L.append(f"{len(unstable)} families are unstable in at least one realisation, {len(both)} under both laws. Robust "
             + ", ".join(f"at {t}: {', '.join(map(str, v)) if v else 'none'}" for t, v in robust.items())
             + f". Dominant component from the modal energy fractions; nearest dyno squeal frequency to the median "
             f"frequency where unstable (signed distance in brackets; tolerance {100 * a['tolerance']['rtol']:g} %); "
             f"{100 * a['confidence']:g} % {a['interval']} intervals:")
    L.append("")
    L.append("| family | median f [Hz] | label | " + " | ".join(f"{lw} k/n, interval" for lw in laws)
             + " | nearest squeal [Hz] |")
    L.append("|---:|---:|:--|" + "---|" * len(laws) + "---|")
    for f in sorted(unstable, key=lambda f: -max(f["p_unstable"].values())):
        cells = []
        for lw in laws:
            b = f["by_law"].get(lw, {})
            k = b.get("k_unstable", 0)
            ci = f["p_ci"].get(lw)
            cells.append(f"{k}/{n[lw]}, {_ci(ci)}" if ci else f"0/{n[lw]}")
        d = f["squeal_distance_hz"]
        near = "within" if f["near_squeal"] else "outside"
        L.append(f"| {f['family']} | {f['freq_hz_median']:.0f} | {f['label']} | " + " | ".join(cells)
                 + f" | {f['nearest_squeal_hz']:.0f} ({d:+.0f}, {near}) |")
    L.append("")
    for name, b in sorted(a["baselines"].items()):
        fl = b["unstable_families"]
        L.append(f"* baseline `{name}`: {len(fl)} unstable modes"
                 + (": " + ", ".join(f"family {x} at {fr:.0f} Hz"
                                     for x, fr in zip(fl, b["unstable_freq_hz"], strict=False)) if fl else "."))
    L.append("")
    L.append("Files: `analysis.json`, `occurrence.png`, `occurrence.svg`, the two specs, `write_readme.py` (this "
             "README), `mac_subsets.py`, `compare_trackers.py` and their outputs.")
    return "\n".join(L) + "\n"


if __name__ == "__main__":
    text = main([Path(s) for s in sys.argv[1:]])
    (HERE / "README.md").write_text(text)
    print(text)

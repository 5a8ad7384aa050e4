"""README.md of a `uqbrake sweep` results folder, from its ``sweep.json`` and ``run.txt`` (the command's
output under ``/usr/bin/time -v``).

Usage::

    python experiments/sweep_readme.py experiments/results/sweep_tub
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path


def main(argv=None) -> int:
    folder = Path((argv or sys.argv[1:])[0])
    doc = json.loads((folder / "sweep.json").read_text())
    run = (folder / "run.txt").read_text() if (folder / "run.txt").is_file() else ""
    cmd = re.search(r'Command being timed: "(.*)"', run)
    wall = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): (\S+)", run)
    v = doc["values"]
    p = doc["param"]
    L = [f"# Stability map of `{doc['study']}` in `{p}`", "",
         "Written by `experiments/sweep_readme.py` from `sweep.json` and `run.txt`.", "",
         "    " + (cmd.group(1) if cmd else "uqbrake sweep ..."), "",
         f"{len(v)} CEAs at {p} = {v[0]:g} .. {v[-1]:g}, the other parameters at "
         + ", ".join(f"{k} = {x:.4g}" + (f" {doc.get('units', {})[k]}" if k in doc.get("units", {}) else "")
                     for k, x in sorted(doc["base"].items()) if k != p)
         + f" (fixed values and medians); {len(doc['branches'])} branches followed; "
         + (f"wall time {wall.group(1)} on the shared 2-core machine (niced beside other work)." if wall else ""),
         "", "![mode-coupling diagram](sweep.png)", "",
         "| branch | critical " + p + " | frequency [Hz] | largest sigma [1/s] | coupling partner |",
         "|---:|---:|---:|---:|:--|"]
    for o in doc["onsets"]:
        if o["partner"] is None:
            partner = "none (destabilised alone)"
        else:
            g0, g1 = o["partner_gap_hz"]
            partner = f"branch {o['partner']} (gap {g0:.4g} Hz at {v[0]:g} -> {g1:.4g} Hz at the onset)"
        L.append(f"| {o['branch']} | {o['critical_value']:.4g} | {o['freq_hz']:.5g} | {o['max_sigma']:.4g} "
                 f"| {partner} |")
    if not doc["onsets"]:
        L.append("| (none) | | | | |")
    L += ["", f"Onsets bisected with {doc['refine_steps']} further CEAs; growth rates up to "
          f"{doc['rel_tol']:g} |lambda| count as stable."]
    (folder / "README.md").write_text("\n".join(L) + "\n")
    print(f"wrote {folder / 'README.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

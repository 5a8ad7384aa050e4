"""Family counts of tracking folders written by ``uqbrake track`` on the same stores.

    python experiments/results/<this folder>/compare_trackers.py TRACKING_DIR [TRACKING_DIR ...]

Prints one line per folder: its settings (rows compared, cluster window, coupled span), the number
of families, how many started after the reference, how many occur in a single realisation, the
coupled families and the most members of one family.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pandas as pd


def main(folders) -> None:
    print("rows compared  cluster_rtol  coupled_span  families  after reference  single  coupled  max members")
    for d in map(Path, folders):
        f = pd.read_parquet(d / "families.parquet")
        s = json.loads((d / "tracking.json").read_text())["settings"]
        rows = f"{len(s['mac_rows'])} (rotor)" if s.get("mac_rows") else "all"
        span = s.get("coupled_span_rtol")
        print(f"{rows:13s}  {s['cluster_rtol']:12g}  {'none' if span is None else f'{span:g}':>12s}  {len(f):8d}  "
              f"{int((f['origin'] == 'new').sum()):15d}  {int((f['n_present'] == 1).sum()):6d}  "
              f"{int((f['n_members'] > 1).sum()):7d}  {int(f['n_members'].max()):11d}")


if __name__ == "__main__":
    main(sys.argv[1:])

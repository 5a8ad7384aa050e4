"""What every experiment script writes beside its figures: the commit and the machine load, and the
JSON file itself (parents created)."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path


def write_result(path, payload: dict) -> Path:
    """Write ``payload`` with ``commit`` (short hash of HEAD, or None outside a checkout) and
    ``load_average_1min`` added, as indented JSON at ``path``; print and return the path."""
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                          cwd=Path(__file__).resolve().parent).stdout.strip()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({**payload, "commit": head or None, "load_average_1min": os.getloadavg()[0]},
                              indent=1) + "\n")
    print(f"wrote {out}")
    return out

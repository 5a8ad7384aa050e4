"""Helpers shared by the benchmark scripts: the TU Berlin brake and JSON output."""

from __future__ import annotations

import json
import platform
import subprocess
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
TUB_DIR = ROOT / "data" / "tub-brake-4669dof"


def tub_matrices(W: float = 2 * np.pi, Wref: float = 1.0):
    """M, C, K of the TU Berlin brake at disc speed W [rad/s] (data/tub-brake-4669dof/README.md)."""
    from oracle.matrix_io import read_matrix

    r = lambda name: read_matrix(TUB_DIR / f"{name}.mat")  # noqa: E731
    M = r("BMLL00")
    C = r("BDLL00") + r("BDIWLL00") * (Wref / W) + r("BYLL00") * (W / Wref)
    K = r("BKLL00") + r("BKQLL00") + r("BWLL00") * (W / Wref) ** 2
    return M, C, K


def commit() -> str:
    """The short hash of the repository's HEAD (``"unknown"`` outside a git checkout)."""
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_json(name: str, payload: dict) -> Path:
    """Write ``payload`` with machine facts to benchmarks/results/<name>.json and return the path."""
    import scipy

    RESULTS.mkdir(parents=True, exist_ok=True)
    payload = {
        "written": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "scipy": scipy.__version__, "processor": platform.processor() or platform.machine()},
        **payload,
    }
    path = RESULTS / f"{name}.json"
    path.write_text(json.dumps(payload, indent=2, default=float) + "\n")
    return path


class AnonMemoryPeak:
    """Peak anonymous resident memory of this process [GiB], sampled every ``every`` seconds.

    ``ru_maxrss`` also counts pages of memory-mapped files the process has touched (page cache the
    kernel may drop); ``RssAnon`` of ``/proc/self/status`` is the memory the process itself holds.
    Use as a context manager; ``peak_gib`` is ``None`` where ``/proc`` has no such line.
    """

    def __init__(self, every: float = 1.0):
        self.every, self.peak_gib = float(every), None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    @staticmethod
    def now_gib():
        try:
            for line in Path("/proc/self/status").read_text().splitlines():
                if line.startswith("RssAnon:"):
                    return int(line.split()[1]) / 2**20
        except OSError:
            pass
        return None

    def _run(self):
        while not self._stop.is_set():
            v = self.now_gib()
            if v is not None:
                self.peak_gib = v if self.peak_gib is None else max(self.peak_gib, v)
            self._stop.wait(self.every)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        return False

"""Independent reference eigenvalues of the TU Berlin brake for the tests (run once, ~10-20 min).

LAPACK ``dgeev`` on the dense 9338 x 9338 companion matrix ``[[0, I], [-M^-1 K, -M^-1 C]]``
(``M`` by Cholesky) at W = 2*pi rad/s; keeps the eigenvalues with 0 < f <= 10 kHz and writes
``tests/data/tub_reference_W2pi.json`` (method, time, count, unstable count, eigenvalues as
[real, imag] pairs sorted by frequency). Needs about 3 GB of memory.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import scipy.linalg as sla

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import ROOT, tub_matrices  # noqa: E402

FMAX_HZ = 10000.0
OUT = ROOT / "tests" / "data" / "tub_reference_W2pi.json"
METHOD = ("dense LAPACK dgeev of the 9338x9338 companion matrix [[0, I], [-M^-1 K, -M^-1 C]] "
          "(M by Cholesky), W = 2*pi rad/s, Wref = 1")


def reference_payload(lam: np.ndarray, seconds: float) -> dict:
    lam = lam[(lam.imag > 0) & (lam.imag <= 2 * np.pi * FMAX_HZ)]
    lam = lam[np.argsort(lam.imag)]
    unstable = lam.real > 1e-8 * np.abs(lam)
    return {"method": METHOD, "fmax_hz": FMAX_HZ, "seconds": seconds, "n_eigenvalues": int(lam.size),
            "n_unstable": int(unstable.sum()),
            "eigenvalues": [[float(z.real), float(z.imag)] for z in lam]}


def main():
    from uqbrake.run.threads import pin_blas_threads

    pin_blas_threads(1)
    M, C, K = tub_matrices()
    n = M.shape[0]
    t0 = time.perf_counter()
    L = sla.cho_factor(M.toarray())
    A = np.zeros((2 * n, 2 * n))
    A[:n, n:] = np.eye(n)
    A[n:, :n] = -sla.cho_solve(L, K.toarray())
    A[n:, n:] = -sla.cho_solve(L, C.toarray())
    lam = sla.eigvals(A, overwrite_a=True, check_finite=False)
    payload = reference_payload(lam, time.perf_counter() - t0)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(json.dumps(payload, indent=1) + "\n")
    print(f"{payload['n_eigenvalues']} eigenvalues, {payload['n_unstable']} unstable, "
          f"{payload['seconds']:.0f} s -> {OUT}")


if __name__ == "__main__":
    main()

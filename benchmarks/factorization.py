"""Which sparse factorisation backs the eigensolvers: CHOLMOD vs SuperLU, measured here.

Factorises the shifted symmetric stiffness K_s - s M (s = -(2 pi 50 Hz)^2) of (a) the TU Berlin
brake (4669 DOF) and (b) a 3-D elasticity-like matrix of about 50k DOF (3 DOF per node on a
structured grid, 27-point coupling), and times factor + 40 solves for each backend of
:func:`oracle.factorize.spd_factor`. Prints and writes ``benchmarks/results/factorization.json``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import tub_matrices, write_json  # noqa: E402

from oracle.cea import symmetric_part  # noqa: E402
from oracle.factorize import cholmod_available, spd_factor  # noqa: E402
from uqbrake.run.threads import pin_blas_threads  # noqa: E402


def elastic_like(nx: int, ny: int, nz: int) -> sp.csr_matrix:
    """SPD matrix with the sparsity of trilinear-hex elasticity: 3 DOF/node, 27-node stencil."""
    def lap1(n):
        return sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])

    def mass1(n):
        return sp.diags([np.ones(n - 1), 4 * np.ones(n), np.ones(n - 1)], [-1, 0, 1]) / 6

    Lx, Ly, Lz = lap1(nx), lap1(ny), lap1(nz)
    Mx, My, Mz = mass1(nx), mass1(ny), mass1(nz)
    S = (sp.kron(sp.kron(Lx, My), Mz) + sp.kron(sp.kron(Mx, Ly), Mz) + sp.kron(sp.kron(Mx, My), Lz))
    B = np.array([[2.0, 0.5, 0.5], [0.5, 2.0, 0.5], [0.5, 0.5, 2.0]])
    A = sp.kron(S, B) + 1e-3 * sp.eye(3 * nx * ny * nz)
    return A.tocsr()


def time_backend(A, backend, nrhs=40):
    t0 = time.perf_counter()
    F = spd_factor(A, backend=backend)
    t_fac = time.perf_counter() - t0
    b = np.random.default_rng(0).standard_normal((A.shape[0], nrhs))
    t0 = time.perf_counter()
    for j in range(nrhs):
        F.solve(b[:, j])
    t_sol = (time.perf_counter() - t0) / nrhs
    x = F.solve(b[:, 0])
    rel = float(np.linalg.norm(A @ x - b[:, 0]) / np.linalg.norm(b[:, 0]))
    return {"backend": backend, "t_factor_s": t_fac, "t_solve_s": t_sol, "residual": rel}


def main():
    pin_blas_threads(1)
    M, C, K = tub_matrices()
    s = -((2 * np.pi * 50.0) ** 2)
    cases = {"tub_4669": (symmetric_part(K) - s * M).tocsc(), "elastic_like_50k": elastic_like(24, 24, 29)}
    backends = ["superlu"] + (["cholmod"] if cholmod_available() else [])
    out = {"cases": {}}
    for name, A in cases.items():
        rows = []
        for be in backends:
            try:
                rows.append(time_backend(A, be))
            except ValueError as exc:  # e.g. CHOLMOD on an indefinite shifted matrix
                rows.append({"backend": be, "error": str(exc)})
        out["cases"][name] = {"n": A.shape[0], "nnz": int(A.nnz), "results": rows}
        for r in rows:
            if "error" in r:
                print(f"{name:18s} n={A.shape[0]:6d} {r['backend']:8s} failed: {r['error'][:80]}")
            else:
                print(f"{name:18s} n={A.shape[0]:6d} {r['backend']:8s} factor {r['t_factor_s']:7.3f} s"
                      f"  solve {1e3 * r['t_solve_s']:7.2f} ms  residual {r['residual']:.1e}")
    ok = [r for r in out["cases"]["elastic_like_50k"]["results"] if "error" not in r]
    best = min(ok, key=lambda r: r["t_factor_s"] + 100 * r["t_solve_s"])["backend"]
    out["choice_for_auto"] = best
    print(f"fastest for factor + 100 solves at 50k DOF: {best} (spd_factor backend='auto' takes "
          f"{'cholmod' if cholmod_available() else 'superlu'})")
    print(f"wrote {write_json('factorization', out)}")


if __name__ == "__main__":
    main()

"""Masses, DOFs and free-free frequencies of the FE calliper and bracket (``oracle/fe/housing.py``)
on the brake's coarse and default grids, each refined (every cell cut in k along each axis: the
same geometry, a finer mesh) to show the first elastic frequencies converging.

Usage::

    python experiments/housing_convergence.py --out experiments/results/housing/convergence.json
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse.linalg as sla


def main(argv=None) -> int:
    from _results import write_result

    from oracle.fe.geometry import build_geometry
    from oracle.fe.housing import (HOUSING_MATERIALS, bracket_mesh, bracket_tag, calliper_mesh, calliper_tag,
                                   cell_volumes, housing_grid, part_matrices, refined_grid)
    from oracle.fe.spec import load_spec

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cuts", default="coarse:1,2,3;default:1,2", help="LEVEL:K,K;LEVEL:K,...")
    ap.add_argument("--material", default="cast_iron", choices=sorted(HOUSING_MATERIALS))
    ap.add_argument("--modes", type=int, default=6, help="elastic modes reported per part")
    ap.add_argument("--out", default="experiments/results/housing/convergence.json")
    args = ap.parse_args(argv)
    mat = HOUSING_MATERIALS[args.material]
    rows = []
    for item in args.cuts.split(";"):
        level, ks = item.split(":")
        s = load_spec(level=level)
        mp = s.mesh_params()
        g0 = housing_grid(build_geometry(s), rotor_outer_radius=s["rotor.outer_radius"], h_radial=mp["h_radial"],
                          h_axial=mp["h_axial"])
        for k in (int(x) for x in ks.split(",")):
            g = refined_grid(g0, k)
            for part, mesh_of, tag_of in (("calliper", calliper_mesh, calliper_tag),
                                          ("bracket", bracket_mesh, bracket_tag)):
                t0 = time.perf_counter()
                mesh = mesh_of(g)
                K, M = part_matrices(mesh, mat)
                ev = sla.eigsh(K, k=6 + args.modes, M=M, sigma=-1e3, which="LM", return_eigenvectors=False)
                f = np.sort(np.sqrt(np.abs(ev)) * np.sign(ev)) / (2 * np.pi)
                ux = np.zeros(M.shape[0])
                ux[0::3] = 1.0
                row = {"level": level, "cut": k, "part": part, "n_dof": int(M.shape[0]),
                       "n_elements": int(mesh.n_elements), "mass_kg": float(ux @ (M @ ux)),
                       "mass_exact_kg": mat.density * sum(cell_volumes(g, tag_of).values()),
                       "rigid_hz": f[:6].tolist(), "elastic_hz": f[6:].tolist(), "seconds": time.perf_counter() - t0}
                rows.append(row)
                print(f"{level:8s} cut {k} {part:8s} {row['n_dof']:7d} DOF  {row['mass_kg']:.4f} kg "
                      f"(exact {row['mass_exact_kg']:.4f})  rigid |f| <= {np.max(np.abs(f[:6])):.2e} Hz  elastic "
                      + " ".join(f"{x:.1f}" for x in f[6:]) + f" Hz  ({row['seconds']:.1f} s)", flush=True)
    write_result(args.out, {"material": args.material, "density": mat.density, "E": mat.E, "nu": mat.nu,
                            "rows": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

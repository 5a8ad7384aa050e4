"""Mesh convergence of the rotor's (m,0) frequencies: the default mesh against a finer one.

The rotor of the default spec alone (its rows and columns of the assembled model, clamped at the
bolt circle, no pads), real modes by shift-invert Lanczos on one sparse factorisation, labelled
by :func:`oracle.fe.modes.rotor_mode_labels`; for each m = 2..9 the lowest mode labelled (m, 0)
with at least 30 % of its kinetic energy in out-of-plane ring motion. The finer mesh refines all
three directions (``--n-theta``, ``--h-radial``, ``--h-axial``); the difference says how far the
default mesh is from converged for the modes of the paper's Table 1.

Usage: ``python benchmarks/rotor_mesh_convergence.py [--model SPEC.toml] [--out JSON]``
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as sla

from oracle.factorize import spd_factor
from oracle.fe.model import build_model
from oracle.fe.modes import rotor_mode_labels
from oracle.fe.spec import load_spec

M_RANGE = range(2, 10)


def rotor_m0_frequencies(spec, n_modes: int = 70) -> dict:
    """Rotor-alone (m,0) frequencies [Hz] for m = 2..9, with the rotor's DOF count and the time [s]."""
    t0 = time.perf_counter()
    m = build_model(spec)
    rot = np.nonzero(m.node_component[m.free // 3] == 0)[0]
    K = m.K_fixed[rot][:, rot].tocsc()
    M = m.M[rot][:, rot].tocsc()
    shift = -(2 * np.pi * 50.0) ** 2
    F = spd_factor((K - shift * M).tocsc())
    op = sla.LinearOperator(K.shape, matvec=F.solve, dtype=float)
    w, V = sla.eigsh(K, n_modes, M, sigma=shift, OPinv=op)
    f = np.sqrt(np.abs(w)) / (2 * np.pi)
    X = np.zeros((m.free.size, w.size))
    X[rot] = V
    labels = rotor_mode_labels(m, X)
    group, mdiag = m.dof_group[rot], M.diagonal()
    found = {}
    for j in np.argsort(f):
        e = V[:, j] ** 2 * mdiag
        oop = e[group == 0].sum() / e.sum()
        lab = labels[j]
        if lab[1] == 0 and lab[0] in M_RANGE and lab[0] not in found and oop >= 0.3:
            found[lab[0]] = float(f[j])
    return {"rotor_dof": int(rot.size), "seconds": time.perf_counter() - t0,
            "frequency_hz": {f"({k},0)": found.get(k) for k in M_RANGE}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=None, help="brake spec TOML (default: the shipped default_brake.toml)")
    ap.add_argument("--n-theta", type=int, default=84, help="cells around the rotor of the finer mesh")
    ap.add_argument("--h-radial", type=float, default=0.006, help="radial cell size of the finer mesh [m]")
    ap.add_argument("--h-axial", type=float, default=0.0045, help="axial cell size of the finer mesh [m]")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "rotor_mesh_convergence.json"))
    args = ap.parse_args(argv)
    base = load_spec(args.model, level="default")
    fine = base.replace(values={"mesh.default.n_theta": args.n_theta, "mesh.default.h_radial": args.h_radial,
                                "mesh.default.h_axial": args.h_axial})
    out = {"spec": Path(base.source).name, "cheek_thickness_m": base["rotor.cheek_thickness"],
           "load_average_1min": os.getloadavg()[0], "default": rotor_m0_frequencies(base),
           "finer": {**rotor_m0_frequencies(fine), "n_theta": args.n_theta, "h_radial_m": args.h_radial,
                     "h_axial_m": args.h_axial}}
    rel = {}
    for k in out["default"]["frequency_hz"]:
        a, b = out["default"]["frequency_hz"][k], out["finer"]["frequency_hz"][k]
        rel[k] = None if a is None or b is None else 100.0 * (a - b) / b
    out["default_minus_finer_percent"] = rel
    print(f"rotor DOF: default {out['default']['rotor_dof']}, finer {out['finer']['rotor_dof']}")
    for k, v in rel.items():
        print(f"{k}: default {out['default']['frequency_hz'][k]:.1f} Hz, finer {out['finer']['frequency_hz'][k]:.1f} Hz"
              f", default - finer {v:+.2f} %" if v is not None else f"{k}: not found on both meshes")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""Nominal real modes of the FE brake (no friction), written for a before/after comparison.

Builds the spec's model at a mesh level, forms the symmetric stiffness of the nominal realisation
(flat lining, nominal lining moduli, contact at the nominal pressure; ``K`` of
:func:`oracle.fe.realisation_matrices`, which holds no friction), and solves ``K x = omega^2 M x``
by shift-invert Lanczos for every mode between ``--fmin`` and ``--fmax``. Writes an ``.npz`` with
the frequencies [Hz], the mode shapes at the model's observation DOFs (unit max norm) and the
kinetic-energy fractions per group (:data:`oracle.fe.model.ENERGY_GROUPS`), and with ``--full`` the
shapes on all free DOFs (float32) for a MAC over every DOF two model versions share.

Usage: ``python experiments/lumped_rigid_bodies/nominal_modes.py --level coarse --out OUT.npz``
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import scipy.sparse.linalg as spla

from oracle.fe.model import ENERGY_GROUPS, build_model
from oracle.fe.realisation import energy_fractions, realisation_matrices
from oracle.fe.spec import load_spec


def nominal_modes(level: str, fmin: float, fmax: float, full: bool = False):
    """Frequencies [Hz], observation shapes and energy fractions of the nominal modes in a band."""
    t0 = time.perf_counter()
    model = build_model(load_spec(level=level))
    mats = realisation_matrices(model, {})
    K, M = mats["K"].tocsc(), model.M.tocsc()
    sigma = -((2 * np.pi * 50.0) ** 2)
    lu = spla.splu((K - sigma * M).tocsc())
    op = spla.LinearOperator(K.shape, matvec=lu.solve, dtype=float)
    k = 60
    while True:  # grow the count until the top eigenvalue passes fmax
        w2, X = spla.eigsh(K, k, M, sigma=sigma, OPinv=op, which="LM")
        f = np.sqrt(np.abs(w2)) / (2 * np.pi)
        if f.max() > fmax or k >= K.shape[0] - 2:
            break
        k = int(1.6 * k)
    order = np.argsort(f)
    f, X = f[order], X[:, order]
    keep = (f >= fmin) & (f <= fmax)
    f, X = f[keep], X[:, keep]
    obs = model.observation_dofs
    shapes = X[obs] / np.abs(X[obs]).max(axis=0)
    ef = energy_fractions(model, X)
    out = dict(frequency_hz=f, shapes=shapes, observation_dofs=obs, energy=ef, groups=np.array(ENERGY_GROUPS),
               n_dof=model.n_dof, seconds=time.perf_counter() - t0)
    if full:
        out["full_shapes"] = (X / np.abs(X).max(axis=0)).astype(np.float32)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--level", default="coarse")
    ap.add_argument("--fmin", type=float, default=1000.0)
    ap.add_argument("--fmax", type=float, default=10000.0)
    ap.add_argument("--full", action="store_true", help="also store the shapes on all free DOFs")
    ap.add_argument("--out", required=True)
    a = ap.parse_args(argv)
    r = nominal_modes(a.level, a.fmin, a.fmax, a.full)
    np.savez(a.out, **r)
    print(f"{a.level}: {r['n_dof']} DOFs, {r['frequency_hz'].size} modes in [{a.fmin:g}, {a.fmax:g}] Hz, "
          f"{r['seconds']:.0f} s")


if __name__ == "__main__":
    main()

"""How well each realisation's modes find their reference mode, by MAC on a subset of observation rows.

    python experiments/results/<this folder>/mac_subsets.py STORE

Reference: the store's first realisation. For every other realisation, modes are assigned to the
reference modes by the Hungarian method on ``1 - MAC + |df|/f`` (the tracker's cost at its default
frequency weight), and the share of assigned pairs with MAC >= 0.6 is printed; then the share of
modes whose subspace MAC with the reference modes within +-3 % / +-5 % of their frequency is >= 0.6
(a mode that is a mixture of nearby reference modes). Rows: all observation DOFs, the rotor's, the pads'.
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.optimize import linear_sum_assignment

from oracle.fe.model import build_model
from oracle.fe.spec import load_spec
from uqbrake.modes.mac import mac_matrix, subspace_mac
from uqbrake.analysis.occurrence import read_study


def main(root) -> None:
    st = read_study(root)
    model = build_model(load_spec(level="coarse"))
    obs = st.records[0].observation_dofs
    if obs.size != model.observation_dofs.size or np.any(obs != model.observation_dofs):
        raise SystemExit(f"{root}: records observe {obs.size} DOFs, the coarse model {model.observation_dofs.size}")
    comp = model.node_component[model.free[obs] // 3]
    subsets = {"all": np.ones(obs.size, bool), "rotor": comp == 0, "pads": (comp == 1) | (comp == 2)}
    ref = st.records[0]
    fr = ref.eigenvalues.imag / (2 * np.pi)
    print(f"{st.n} realisations, reference {st.ids[0]} with {fr.size} modes")
    print("rows    n_rows  assigned MAC>=0.6  subspace(3 %)>=0.6  subspace(5 %)>=0.6")
    for name, sel in subsets.items():
        hit = tot = 0
        sub = {0.03: 0, 0.05: 0}
        for rec in st.records[1:]:
            f = rec.eigenvalues.imag / (2 * np.pi)
            X, R = rec.mode_shapes[sel], ref.mode_shapes[sel]
            M = mac_matrix(X, R)
            r, c = linear_sum_assignment(1 - M + np.abs(f[:, None] - fr[None, :]) / fr[None, :])
            hit += int(np.sum(M[r, c] >= 0.6))
            tot += f.size
            for w in sub:
                for i in range(f.size):
                    near = np.flatnonzero(np.abs(fr - f[i]) <= w * f[i])
                    sub[w] += bool(near.size) and subspace_mac(X[:, i], R[:, near])[0] >= 0.6
        print(f"{name:6s}  {int(sel.sum()):6d}  {hit / tot:17.2f}  {sub[0.03] / tot:18.2f}  {sub[0.05] / tot:18.2f}")


if __name__ == "__main__":
    main(sys.argv[1])

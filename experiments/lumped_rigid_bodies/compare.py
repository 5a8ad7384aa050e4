"""Before/after comparison of two :mod:`nominal_modes` files: frequency shifts of matched modes.

Each mode of the *before* file in ``[--fmin, --fmax]`` is paired with an *after* mode by MAC on
the DOFs both share: all free DOFs of the *before* model when both files hold ``full_shapes``
(the *after* model may add DOFs after them, as the lumped rotation DOFs are), else the common
observation DOFs (the files must share ``observation_dofs``); prints
the median and maximum relative frequency shift over the pairs, the pairs with MAC below
``--mac``, and the after modes nobody paired with (new motions) with their dominant energy group.

Usage: ``python experiments/lumped_rigid_bodies/compare.py BEFORE.npz AFTER.npz [--json OUT]``
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def _clusters(f: np.ndarray, rtol: float) -> list:
    """Runs of frequencies within ``rtol`` of their neighbour (degenerate pairs of the axisymmetric rotor)."""
    out, cur = [], [0]
    for k in range(1, f.size):
        if f[k] - f[k - 1] <= rtol * f[k]:
            cur.append(k)
        else:
            out.append(cur)
            cur = [k]
    out.append(cur)
    return out


def subspace_mac(B: np.ndarray, A: np.ndarray, fa: np.ndarray, rtol: float = 1e-3) -> np.ndarray:
    """MAC of every column of ``B`` with every column of ``A``, taken against the span of the
    degenerate cluster of the ``A`` mode (so a doublet rotated within its plane still matches),
    shape (B columns, A columns)."""
    mac = np.zeros((B.shape[1], A.shape[1]))
    nb = (B**2).sum(0)
    for c in _clusters(fa, rtol):
        Q, _ = np.linalg.qr(A[:, c])
        mac[:, c] = ((Q.T @ B) ** 2).sum(0)[:, None] / nb[:, None]
    return mac


def compare(before: dict, after: dict, fmin: float, fmax: float, mac_min: float) -> dict:
    """Matched shifts and unmatched modes (see the module docstring).

    Pairs are a one-to-one assignment maximising the sum of subspace MAC minus twice the absolute
    log frequency ratio (a mode's partner is the one of its shape, near its frequency); a pair
    counts as matched when its MAC is at least ``mac_min``.
    """
    from scipy.optimize import linear_sum_assignment

    if not np.array_equal(before["observation_dofs"], after["observation_dofs"]):
        raise ValueError("the two files observe different DOFs")
    fb, fa = before["frequency_hz"], after["frequency_hz"]
    sb = np.nonzero((fb >= fmin) & (fb <= fmax))[0]
    if "full_shapes" in before and "full_shapes" in after:
        nb = before["full_shapes"].shape[0]
        B, A = before["full_shapes"][:, sb].astype(float), after["full_shapes"][:nb].astype(float)
    else:
        B, A = before["shapes"][:, sb], after["shapes"]
    mac = subspace_mac(B, A, fa)
    score = mac - 2.0 * np.abs(np.log(fa[None, :] / fb[sb, None]))
    i, j = linear_sum_assignment(-score)
    ok = mac[i, j] >= mac_min
    rel = (fa[j] - fb[sb][i]) / fb[sb][i]
    groups = [str(g) for g in after["groups"]]
    paired = set(j[ok].tolist())
    in_band_after = np.nonzero((fa >= fmin) & (fa <= fmax))[0]
    new = [int(k) for k in in_band_after if k not in paired]
    rotor = before["energy"][sb][i, :3].sum(1)  # rotor out-of-plane + in-plane + hat
    rr = np.abs(rel[ok & (rotor >= 0.5)])
    return {
        "n_before": int(sb.size), "n_after": int(in_band_after.size), "n_matched": int(ok.sum()),
        "median_abs_rel_shift": float(np.median(np.abs(rel[ok]))), "max_abs_rel_shift": float(np.abs(rel[ok]).max()),
        "max_shift_mode_hz": float(fb[sb][i][ok][np.argmax(np.abs(rel[ok]))]),
        "rotor_modes": int(rr.size), "rotor_median_abs_rel_shift": float(np.median(rr)),
        "rotor_max_abs_rel_shift": float(rr.max()),
        "unmatched_before": [(float(fb[sb][a]), float(fa[b]), float(mac[a, b]))
                             for a, b in zip(i[~ok], j[~ok], strict=True)],
        "new_modes": [(float(fa[k]), groups[int(np.argmax(after["energy"][k]))],
                       float(after["energy"][k].max())) for k in new],
        "pairs": [(float(fb[sb][a]), float(fa[b]), float(r), float(mac[a, b]))
                  for a, b, r in zip(i, j, rel, strict=True)],
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--fmin", type=float, default=1000.0)
    ap.add_argument("--fmax", type=float, default=10000.0)
    ap.add_argument("--mac", type=float, default=0.9)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    r = compare(dict(np.load(a.before)), dict(np.load(a.after)), a.fmin, a.fmax, a.mac)
    print(f"{r['n_before']} modes before, {r['n_after']} after in [{a.fmin:g}, {a.fmax:g}] Hz, {r['n_matched']} "
          f"matched (MAC >= {a.mac:g}): |shift| median {100 * r['median_abs_rel_shift']:.3f} %, max "
          f"{100 * r['max_abs_rel_shift']:.3f} % (the {r['max_shift_mode_hz']:.0f} Hz mode); {r['rotor_modes']} "
          f"rotor-dominated: median {100 * r['rotor_median_abs_rel_shift']:.4f} %, max "
          f"{100 * r['rotor_max_abs_rel_shift']:.4f} %")
    for fb, fa, m in r["unmatched_before"]:
        print(f"  unmatched: {fb:.1f} Hz (best partner {fa:.1f} Hz, MAC {m:.3f})")
    for f, g, e in r["new_modes"]:
        print(f"  new: {f:.1f} Hz, dominant {g} ({100 * e:.0f} % of the kinetic energy)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(r, fh, indent=1)


if __name__ == "__main__":
    main()

"""The TU Berlin industrial brake (4669 DOF, data/tub-brake-4669dof) through the CEA core.

Reference values: ``tests/data/tub_reference_W2pi.json`` holds every eigenvalue with frequency in
0-10 kHz at W = 2*pi rad/s (96, of which 16 unstable), computed once by an independent method —
LAPACK ``dgeev`` on the dense 9338 x 9338 companion matrix ``[[0, I], [-M^-1 K, -M^-1 C]]`` (M by
Cholesky) — by ``benchmarks/tub_reference.py``. The full-space sparse solver must reproduce them.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from oracle.cea import match_eigenvalues, projection_convergence, solve_full
from oracle.matrix_io import read_matrix

ROOT = Path(__file__).resolve().parents[1]
TUB = ROOT / "data" / "tub-brake-4669dof"
REF = Path(__file__).with_name("data") / "tub_reference_W2pi.json"


def tub(W=2 * np.pi):
    r = lambda n: read_matrix(TUB / f"{n}.mat")  # noqa: E731
    C = r("BDLL00") + r("BDIWLL00") / W + r("BYLL00") * W
    K = r("BKLL00") + r("BKQLL00") + r("BWLL00") * W**2
    return r("BMLL00"), C, K


@pytest.fixture(scope="module")
def system():
    return tub()


ZETA = 0.15  # the full-space solver's default region |Re lambda| <= ZETA |lambda|


@pytest.fixture(scope="module")
def reference():
    d = json.loads(REF.read_text())
    lam = np.array([complex(a, b) for a, b in d["eigenvalues"]])
    return lam, d


def in_region(lam, fmax):
    return (np.abs(lam.real) <= ZETA * np.abs(lam)) & (lam.imag <= 2 * np.pi * fmax)


def check_against_reference(res, lam_ref, fmax):
    ref = lam_ref[in_region(lam_ref, fmax)]
    assert res.diagnostics["max_damping_ratio"] == ZETA
    assert res.n_modes == ref.size  # every eigenvalue of the region exactly once
    i, j = match_eigenvalues(ref, res.eigenvalues)
    err = np.abs(res.eigenvalues[j] - ref[i]) / np.abs(ref[i])
    # dgeev and the sparse solver are both backward stable (residuals ~1e-13 here); the most
    # sensitive unstable pairs differ by ~2e-10 |lambda| between them, so 1e-7 is a safe bound
    assert err.max() < 1e-7
    assert res.residuals.max() < 1e-9
    unstable_ref = ref[ref.real > 1e-8 * np.abs(ref)]
    assert res.unstable.sum() == unstable_ref.size
    np.testing.assert_allclose(res.frequency_hz[res.unstable], np.sort(unstable_ref.imag) / (2 * np.pi),
                               rtol=1e-9)
    np.testing.assert_allclose(res.growth_rate[res.unstable],
                               unstable_ref.real[np.argsort(unstable_ref.imag)], rtol=1e-6)


def test_full_space_low_band_matches_dense_reference(system, reference):
    """0-4 kHz: 22 modes, one unstable pair near 2.78 kHz (fast enough for CI)."""
    res = solve_full(*system, fmin=0.0, fmax=4000.0)
    check_against_reference(res, reference[0], 4000.0)
    assert res.unstable.sum() == 1


def test_projection_vs_full_low_band(system):
    """Frequencies converge fast, real parts slowly (the reason the check is on real parts)."""
    full = solve_full(*system, fmin=0.0, fmax=4000.0)
    small, big = projection_convergence(*system, [100, 400], reference=full, fmax=4000.0)
    # measured: 100 modes pair 11 of the 20 reference modes within 2 % |lambda|, 400 modes 15;
    # median frequency error 2.8e-3 -> 4.3e-4, median real-part error 17 % -> 3.2 %, largest
    # real-part error still 130 %: converging, far from converged (DESIGN.md saw the same)
    assert big.n_matched > small.n_matched
    assert big.median_freq_rel_err < 0.5 * small.median_freq_rel_err
    assert big.median_real_rel_err < 0.5 * small.median_real_rel_err
    assert big.median_freq_rel_err < big.median_real_rel_err  # real parts lag frequencies
    assert big.unstable_found == big.unstable_ref == 1
    assert not big.converged


@pytest.mark.slow
def test_full_space_0_10khz_matches_dense_reference(system, reference):
    res = solve_full(*system, fmin=0.0, fmax=10000.0)
    check_against_reference(res, reference[0], 10000.0)
    assert reference[1]["n_unstable"] == res.unstable.sum() == 16
    split = solve_full(*system, fmin=0.0, fmax=10000.0, band_width_hz=2500.0, k=16)
    assert split.n_modes == res.n_modes  # band splitting neither loses nor duplicates
    np.testing.assert_allclose(split.eigenvalues, res.eigenvalues, rtol=1e-9)


@pytest.mark.slow
def test_projection_converges_towards_full_space_0_10khz(system):
    full = solve_full(*system, fmin=0.0, fmax=10000.0)
    small, big = projection_convergence(*system, [400, 1600], reference=full, fmax=10000.0)
    assert big.n_matched == big.n_ref == full.n_modes
    assert big.max_real_rel_err < small.max_real_rel_err
    assert big.median_real_rel_err < small.median_real_rel_err
    # measured (benchmarks/results/tub_projection.json): median frequency error 2e-4 and median
    # real-part error 0.5 % at 1600 modes, max real-part error 8.5 %: not converged at rtol 5 %
    assert big.median_freq_rel_err < 1e-3 and big.median_real_rel_err < 0.02
    assert big.unstable_found == big.unstable_ref == full.unstable.sum()
    assert not small.converged

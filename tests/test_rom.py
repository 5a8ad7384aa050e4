"""Tests of the parametric reduced-order oracle (oracle.rom).

Fast tests use a sparse two-chain model with a non-symmetric friction-like coupling (400 DOFs,
full-space solve ~0.1 s); the slow test uses the coarse FE brake (full solve ~20 s per point).
"""

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.cea import backward_errors, match_eigenvalues, solve_full
from oracle.cea.dense import dense_eigenpairs
from oracle.cea.qep import as_qep
from oracle.rom import (ESTIMATORS, LOO_KEYS, AffineTerm, ParametricQEP, RomOracle, RomRecord, RomSettings,
                        eigenpair_errors, m_orthonormal_extend, pod_basis, reduced_eigentriplets, train_basis)

BAND = dict(fmin=0.0, fmax=60.0)  # Hz, 9 to 16 modes of the chain model


def chain_problem(n_nodes: int = 100) -> ParametricQEP:
    """Two coupled spring chains (normal u, tangential v); ``mu`` scales a one-way v<-u coupling
    (non-symmetric, as friction), ``s`` the grounding springs of u; Rayleigh damping."""
    rng = np.random.default_rng(1)
    M = sp.diags(1.0 + 0.2 * rng.random(2 * n_nodes)).tocsr()

    def chain(k):
        return sp.diags([np.full(n_nodes - 1, -k), np.full(n_nodes, 2 * k), np.full(n_nodes - 1, -k)], [-1, 0, 1])

    X = sp.diags(np.full(n_nodes, 2e4))
    K0 = sp.bmat([[chain(1.0e6), X], [X, chain(1.6e6)]]).tocsr()
    Kg = sp.block_diag([sp.diags(np.full(n_nodes, 2e5)), sp.csr_matrix((n_nodes, n_nodes))]).tocsr()
    Kf = sp.coo_matrix((np.full(n_nodes, -1e5), (n_nodes + np.arange(n_nodes), np.arange(n_nodes))),
                       shape=(2 * n_nodes,) * 2).tocsr()
    terms = (AffineTerm("M", "M", M), AffineTerm("K0", "K", K0), AffineTerm("Kg", "K", Kg), AffineTerm("Kf", "K", Kf),
             AffineTerm("CM", "C", M), AffineTerm("CK", "C", K0))
    return ParametricQEP(terms, lambda p: {"M": 1.0, "K0": 1.0, "Kg": p.get("s", 1.0), "Kf": p.get("mu", 0.3),
                                           "CM": 2.0, "CK": 1e-6})


TRAIN = [{"mu": a, "s": b} for a in (0.1, 0.3, 0.5) for b in (0.5, 1.5)]
HELD_OUT = [{"mu": 0.2, "s": 1.0}, {"mu": 0.45, "s": 0.7}, {"mu": 0.25, "s": 1.3}]


@pytest.fixture(scope="module")
def chain():
    return chain_problem()


@pytest.fixture(scope="module")
def chain_basis(chain):
    return train_basis(chain, TRAIN, energy=1 - 1e-10, **BAND)  # rank 54


def _full(problem, params):
    return solve_full(*problem.matrices(params), **BAND)


def test_pod_basis_is_m_orthonormal_and_truncated_by_energy():
    rng = np.random.default_rng(0)
    n = 300
    M = sp.diags(1.0 + rng.random(n)).tocsr()
    U = np.linalg.qr(rng.standard_normal((n, 3)))[0]
    W = U @ rng.standard_normal((3, 40)) + 1e-8 * rng.standard_normal((n, 40))
    V, sigma = pod_basis(W, M, energy=1 - 1e-10)
    assert V.shape[1] == 3, sigma[:5]
    np.testing.assert_allclose(V.T @ (M @ V), np.eye(3), atol=1e-12)
    # the kept directions span U up to the noise
    P = V @ (V.T @ (M @ U))
    assert np.linalg.norm(P - U) < 1e-6
    # full energy keeps noise directions too (those the squared Gram resolves), still M-orthonormal
    V_all, _ = pod_basis(W, M, energy=1.0, rtol=1e-30)
    assert 3 < V_all.shape[1] <= 40
    np.testing.assert_allclose(V_all.T @ (M @ V_all), np.eye(V_all.shape[1]), atol=1e-9)


def test_m_orthonormal_extend_adds_only_new_directions():
    rng = np.random.default_rng(2)
    n = 200
    M = sp.diags(1.0 + rng.random(n)).tocsr()
    V, _ = pod_basis(rng.standard_normal((n, 5)), M)
    Y = np.hstack([V[:, :2] @ rng.standard_normal((2, 3)), rng.standard_normal((n, 2))])
    V2 = m_orthonormal_extend(V, Y, M)
    assert V2.shape[1] == 7
    np.testing.assert_allclose(V2.T @ (M @ V2), np.eye(7), atol=1e-11)
    np.testing.assert_array_equal(V2[:, :5], V)


def test_affine_assembly_equals_direct_sum_and_projection(chain):
    p = {"mu": 0.37, "s": 0.8}
    M, C, K = chain.matrices(p)
    th = chain.theta(p)
    terms = {t.name: t.matrix for t in chain.terms}
    K_ref = terms["K0"] + 0.8 * terms["Kg"] + 0.37 * terms["Kf"]
    C_ref = 2.0 * terms["CM"] + 1e-6 * terms["CK"]
    assert abs(K - K_ref).max() <= 1e-12 * abs(K_ref).max()
    assert abs(C - C_ref).max() <= 1e-12 * abs(C_ref).max()
    V = np.linalg.qr(np.random.default_rng(3).standard_normal((chain.n, 7)))[0]
    Mr, Cr, Kr = chain.reduced(chain.project(V), th)
    for A, Ar in ((M, Mr), (C, Cr), (K, Kr)):
        np.testing.assert_allclose(Ar, V.T @ (A @ V), rtol=1e-12, atol=1e-12 * np.abs(Ar).max())


def test_parametric_qep_rejects_bad_declarations():
    A = sp.identity(4, format="csr")
    with pytest.raises(ValueError, match="target must be one of"):
        AffineTerm("x", "D", A)
    with pytest.raises(ValueError, match="unique"):
        ParametricQEP((AffineTerm("a", "M", A), AffineTerm("a", "K", A)), lambda p: {"a": 1.0})
    q = ParametricQEP((AffineTerm("m", "M", A), AffineTerm("k", "K", A)), lambda p: {"m": 1.0})
    with pytest.raises(ValueError, match=r"no value for term\(s\) \['k'\]"):
        q.matrices({})


def test_reduced_eigentriplets_give_right_and_left_eigenvectors():
    rng = np.random.default_rng(4)
    r = 12
    A = rng.standard_normal((r, r))
    Mr = A @ A.T + r * np.eye(r)
    Cr = 0.1 * rng.standard_normal((r, r))
    Kr = 100 * (np.eye(r) + 0.3 * rng.standard_normal((r, r)))
    lam, Q, W = reduced_eigentriplets(Mr, Cr, Kr)
    assert lam.size == 2 * r
    for j in range(lam.size):
        P = lam[j] ** 2 * Mr + lam[j] * Cr + Kr
        scale = np.linalg.norm(P, 2)
        assert np.linalg.norm(P @ Q[:, j]) <= 1e-10 * scale * np.linalg.norm(Q[:, j])
        assert np.linalg.norm(np.conj(W[:, j]) @ P) <= 1e-10 * scale * np.linalg.norm(W[:, j])
    ref, _ = dense_eigenpairs(Mr, Cr, Kr)
    i, k = match_eigenvalues(ref, lam)
    np.testing.assert_allclose(lam[k], ref[i], rtol=1e-10)


def test_indicator_equals_backward_error_and_bound_covers_a_perturbed_pair(chain):
    full = _full(chain, {"mu": 0.3})
    qep = as_qep(*chain.matrices({"mu": 0.3}))
    rng = np.random.default_rng(5)
    X = full.mode_shapes + 1e-4 * (rng.standard_normal(full.mode_shapes.shape) + 0j)
    # left eigenvectors of the transposed problem: exact here, from a full solve of P^T
    left = solve_full(qep.M.T, qep.C.T, qep.K.T, **BAND)
    i, j = match_eigenvalues(full.eigenvalues, left.eigenvalues)
    lam_pert = full.eigenvalues[i] * (1 + 1e-6)
    eta, bound = eigenpair_errors(qep, lam_pert, X[:, i], np.conj(left.mode_shapes[:, j]))
    np.testing.assert_allclose(eta, backward_errors(qep, lam_pert, X[:, i]), rtol=1e-10)
    # the approximate eigenvalue is 1e-6 |lambda| off the exact one; the first-order bound holds
    assert np.all(bound >= np.abs(lam_pert - full.eigenvalues[i])), bound / np.abs(lam_pert - full.eigenvalues[i])


def test_rom_matches_full_at_training_and_held_out_points(chain, chain_basis):
    """Measured: frequency errors < 1e-8 relative, eigenvalue errors < 3e-6 1/s; we allow the
    ROM's 1e-3 in frequency (RomSettings.ftol) and 1e-3 |lambda| in real part (no unstable mode in
    this model)."""
    rom = RomOracle(chain, chain_basis, RomSettings(**BAND))
    for p in TRAIN[:3] + HELD_OUT:
        full = _full(chain, p)
        res, rec = rom.solve(p)
        assert not rec.fell_back, rec.reason
        assert res.method == "projection" and res.n_modes == full.n_modes
        i, j = match_eigenvalues(full.eigenvalues, res.eigenvalues)
        lf, lr = full.eigenvalues[i], res.eigenvalues[j]
        np.testing.assert_allclose(lr.imag, lf.imag, rtol=1e-3)
        assert np.all(np.abs(lr.real - lf.real) <= 1e-3 * np.abs(lf)), (lr - lf)
        bound = np.asarray(res.diagnostics["rom_error_bound"])[j]
        assert np.all(np.abs(lr - lf) <= bound), (np.abs(lr - lf), bound)
    assert [r.index for r in rom.records] == list(range(6))
    assert rom.basis_size == chain_basis.size  # no enrichment without fallback


def test_fallback_triggers_with_a_too_small_basis_and_enrichment_repairs_it(chain, chain_basis):
    p = HELD_OUT[0]
    full = _full(chain, p)
    rom = RomOracle(chain, chain_basis.V[:, :40], RomSettings(**BAND, indicator_tol=10 * _floor(chain, chain_basis),
                                                          min_modes=9))
    res, rec = rom.solve(p)
    # measured: 40 of 54 POD vectors give the 10 band modes with backward errors ~1e-4
    assert rec.fell_back and "rejected" in rec.reason and rec.n_added > 0 and res.method == "full", rec
    np.testing.assert_allclose(res.eigenvalues, full.eigenvalues, rtol=1e-12)
    assert rom.basis_size == 40 + rec.n_added
    res2, rec2 = rom.solve(p)  # the enriched basis holds this point's modes
    assert not rec2.fell_back, rec2.reason
    np.testing.assert_allclose(np.sort_complex(res2.eigenvalues), np.sort_complex(full.eigenvalues), rtol=1e-8)


def _floor(chain, basis):
    return RomOracle(chain, basis, RomSettings(**BAND)).training_floor


def test_too_few_modes_triggers_fallback_and_no_fallback_mode_records_it(chain, chain_basis):
    rom = RomOracle(chain, chain_basis.V[:, :2], RomSettings(**BAND, indicator_tol=1.0, min_modes=9, enrich=False))
    res, rec = rom.solve(HELD_OUT[1])
    assert rec.fell_back and "expected at least 9" in rec.reason and rec.n_added == 0
    assert res.n_modes >= 9
    quiet = RomOracle(chain, chain_basis.V[:, :40], RomSettings(**BAND, indicator_tol=1e-12, fallback=False))
    res, rec = quiet.solve(HELD_OUT[1])
    assert not rec.fell_back and rec.n_rejected == res.n_modes > 0


def test_rom_record_validates():
    with pytest.raises(ValueError, match="fell_back=True but reason=''"):
        RomRecord(index=0, fell_back=True, reason="", basis_size=3, n_modes=1, max_backward_error=0.0,
                  max_rel_bound=0.0, n_rejected=1, n_added=0, t_rom_s=0.0, t_total_s=0.0)


@pytest.mark.parametrize("kw, match", [
    (dict(fmin=60.0, fmax=10.0), "need 0 <= fmin < fmax, got fmin=60.0 Hz, fmax=10.0 Hz"),
    (dict(control="both"), "control must be 'indicator' or 'bound', got 'both'"),
    (dict(residual="implicit"), "residual must be 'reduced' or 'explicit', got 'implicit'"),
    (dict(estimator="ratio"), "estimator must be one of"),
    (dict(indicator_factor=0.5), "indicator_factor must be >= 1, got 0.5"),
    (dict(max_damping_ratio=1.0), r"max_damping_ratio must lie in \(0, 1\), got 1.0"),
    (dict(rtol_real=0.0), "rtol_real must be > 0, got 0.0"),
    (dict(effectivity=-1.0), "need effectivity > 0 and safety >= 1, got -1.0, 2.0"),
    (dict(safety=0.5), "need effectivity > 0 and safety >= 1, got None, 0.5"),
])
def test_rom_settings_reject_values_out_of_range_and_say_which(kw, match):
    with pytest.raises(ValueError, match=match):
        RomSettings(**{**BAND, **kw})


def test_rom_oracle_takes_its_settings_as_one_record(chain, chain_basis):
    settings = RomSettings(**BAND, fallback=False, rtol_real=0.1)
    rom = RomOracle(chain, chain_basis, settings)
    assert rom.settings is settings and rom.fallback is False and rom.rtol_real == 0.1
    assert (rom.fmin, rom.fmax) == (BAND["fmin"], BAND["fmax"])
    with pytest.raises(TypeError, match="settings must be a RomSettings, got dict"):
        RomOracle(chain, chain_basis, dict(BAND))


# --- the FE brake ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def fe_model():
    from oracle.fe.model import build_model
    from oracle.fe.spec import load_spec

    return build_model(load_spec(level="coarse").replace(choices={"damping.model": "rayleigh"}))


@pytest.fixture(scope="module")
def fe_housing_model():
    """The same Rayleigh-damped coarse brake with the FE calliper and bracket."""
    from oracle.fe.model import build_model
    from oracle.fe.spec import load_spec

    return build_model(load_spec(level="coarse").replace(choices={"damping.model": "rayleigh",
                                                                  "calliper.model": "fe"}))


@pytest.mark.parametrize("which", ["fe_model", "fe_housing_model"])
def test_fe_affine_matrices_equal_realisation_matrices(which, request):
    from oracle.fe.realisation import realisation_matrices
    from oracle.rom.fe import fe_parametric_qep

    fe_model = request.getfixturevalue(which)
    prob = fe_parametric_qep(fe_model)
    s = fe_model.spec
    rng = np.random.default_rng(6)
    rough = 360e-6 * rng.beta(35.79, 15.39, fe_model.pairs.n)  # as in test_fe_realisation: some pairs open
    for p in ({"mu_c": 0.45, "E_x": 1.2 * s["pads.lining.E_x"], "G_xz": 0.8 * s["pads.lining.G_xz"]},
              {"mu_c": 0.33, "E_z": 0.9 * s["pads.lining.E_z"], "pressure": 1.5 * s["operating.pressure"]},
              {"mu_c": 0.4, "roughness": rough}):
        M, C, K = prob.matrices(p)
        q = {k: v for k, v in p.items() if k != "roughness"}
        mats = realisation_matrices(fe_model, q, p.get("roughness"))
        K_ref = mats["K"] + mats["K_f"]
        assert abs(K - K_ref).max() <= 1e-12 * abs(K_ref).max()
        assert abs(C - mats["C"]).max() <= 1e-12 * abs(mats["C"]).max()
        assert abs(M - mats["M"]).max() == 0.0
    assert prob.remainder({"mu_c": 0.4}) is None
    assert prob.remainder({"mu_c": 0.4, "roughness": rough}) is not None


def test_fe_adapter_refuses_non_affine_models():
    from oracle.fe.model import build_model
    from oracle.fe.spec import load_spec
    from oracle.rom.fe import fe_parametric_qep

    with pytest.raises(ValueError, match="damping.model 'rayleigh' or 'none'"):
        fe_parametric_qep(build_model(load_spec(level="coarse")))


def _rom_against_full(fe_model, *, freq_rtol: float, real_rtol: float, check_bound: bool) -> int:
    """The slow FE ROM tests' check: band 3.0-3.8 kHz, a 2^(3-1) training design in mu_c, E_x, G_xz
    (right and left eigenvectors in a 5 % wider band plus the nominal real modes below it), then
    the first training point and two held-out points against the full oracle: no fallback, the
    same modes, frequencies within ``freq_rtol``, unstable real parts within ``real_rtol`` of
    |Re|, the same flags (and the first-order bound covering the error with ``check_bound``).
    Returns the number of unstable modes judged."""
    from oracle.rom import modes_below
    from oracle.rom.fe import fe_parametric_qep

    s = fe_model.spec
    E, G = s["pads.lining.E_x"], s["pads.lining.G_xz"]
    prob = fe_parametric_qep(fe_model)
    band = dict(fmin=3000.0, fmax=3800.0)
    wide = dict(fmin=0.95 * band["fmin"], fmax=1.05 * band["fmax"])  # 5 % margin (offline docstring)
    train = [{"mu_c": mu, "E_x": e * E, "G_xz": g * G}
             for mu, e, g in ((0.32, 0.85, 0.8), (0.52, 0.85, 1.2), (0.32, 1.15, 1.2), (0.52, 1.15, 0.8))]
    held = [{"mu_c": 0.42, "E_x": E, "G_xz": G}, {"mu_c": 0.37, "E_x": 1.08 * E, "G_xz": 0.9 * G}]
    low = modes_below(prob, {"mu_c": 0.0}, wide["fmin"])  # no spurious interior Ritz values
    basis = train_basis(prob, train, left=True, extra_vectors=low, **wide)
    rom = RomOracle(prob, basis, RomSettings(**band))
    n_unstable = 0
    for p in train[:1] + held:
        full = solve_full(*prob.matrices(p), **band)
        res, rec = rom.solve(p)
        assert not rec.fell_back, rec.reason
        assert res.n_modes == full.n_modes
        i, j = match_eigenvalues(full.eigenvalues, res.eigenvalues)
        lf, lr = full.eigenvalues[i], res.eigenvalues[j]
        np.testing.assert_allclose(lr.imag, lf.imag, rtol=freq_rtol)
        un = full.unstable[i]
        n_unstable += int(un.sum())
        assert np.all(np.abs(lr.real - lf.real)[un] <= real_rtol * np.abs(lf.real[un])), (lf[un], lr[un])
        np.testing.assert_array_equal(res.unstable[j], full.unstable[i])
        if check_bound:
            assert np.all(np.abs(lr - lf) <= np.asarray(res.diagnostics["rom_error_bound"])[j])
    return n_unstable


@pytest.mark.slow
def test_fe_rom_matches_full_oracle_at_training_and_held_out_points(fe_model):
    """Coarse FE brake, band 3.0-3.8 kHz (8 modes, 1-2 unstable per point), a 2^(3-1) design in mu_c,
    E_x, G_xz with right and left eigenvectors in a 5 % wider band plus the nominal real modes below
    it. The ROM's tolerances (RomSettings ftol, rtol_real): frequency <= 0.1 %, real part <= 5 % of
    |Re| for unstable modes; the first-order bound covers the true error; no fallback inside the
    design.

    Band: the friction-coupled pairs of the default ring (meshed cheeks, orthotropic vane layer) lie
    at 3.36 kHz (merged: Re +80..+156 1/s over the design) and 3.56 kHz (merging at mu_c ~0.4: Re
    +0.45 at train[0], +2.5 at held[0], stable at held[1]); 1-3 kHz, where the homogenised ring has
    them, holds none, and 1-4 kHz with this design fell back (backward error 1e-4 at 3.1 kHz). No
    mode crosses 3.0 or 3.8 kHz inside the design (neighbours at 2.96 and 4.01 kHz). The 26 modes
    below 2850 Hz (:func:`oracle.rom.modes_below`): without them the band vectors alone gave 1-3
    spurious Ritz values in the band at each point (backward error 1.1-1.4e-5, 2x the tolerance, no
    exact eigenvalue near them), so all 3 points fell back (measured).
    Measured (basis 91, 77 s at load ~1): 3 of 3 accepted, 8 of 8 modes each, frequency error <= 7.5e-7,
    real-part error of the unstable modes <= 0.68 % (the 3558 Hz one, Re 0.454 1/s at train[0]; the
    others <= 0.035 %), bound / error >= 817, estimate / error >= 2.6; 5 unstable modes judged."""
    n_unstable = _rom_against_full(fe_model, freq_rtol=1e-3, real_rtol=0.05, check_bound=True)
    # 5 measured: the 3.36 kHz one at every point, the 3.56 kHz one at train[0] and held[0]; >= 4
    # makes sure the near-coalescence (ill-conditioned) 3.56 kHz pair is judged too
    assert n_unstable >= 4


@pytest.mark.slow
def test_fe_rom_with_the_fe_calliper_and_bracket_matches_the_full_oracle(fe_housing_model):
    """The design and band of the test above on the brake with the FE calliper and bracket
    (``calliper.model = "fe"``, 21,312 DOF). Measured (basis 129, 80 s): 3 of 3 points accepted, 9
    of 9 modes each (one unstable per point), frequency error <= 7.3e-7, real-part error of the
    unstable modes <= 1.9e-5 relative, the same stability flags."""
    n_unstable = _rom_against_full(fe_housing_model, freq_rtol=1e-5, real_rtol=1e-3, check_bound=False)
    assert n_unstable >= 3


def _lhs_points(nominal, n, seed, box=(0.02, 0.98)):
    """mu_c ~ U(0.30, 0.55), E_x, E_z ~ nominal x LogN(0, 0.2), G_xz ~ nominal x LogN(0, 0.47)
    (as benchmarks/rom_speed.py): a Latin hypercube on a quantile box, or i.i.d. with ``box=None``."""
    from scipy.stats import lognorm, qmc

    u = (box[0] + (box[1] - box[0]) * qmc.LatinHypercube(d=4, seed=seed).random(n) if box is not None
         else np.random.default_rng(seed).random((n, 4)))
    return [{"mu_c": 0.30 + 0.25 * r[0], **{k: nominal[k] * float(lognorm(s).ppf(x))
                                             for x, (k, s) in zip(r[1:], (("E_x", 0.2), ("E_z", 0.2), ("G_xz", 0.47)),
                                                                  strict=True)}}
            for r in u]


@pytest.mark.slow
def test_fe_error_estimate_flags_every_real_part_error_above_tolerance(fe_model):
    """Coarse FE brake, band 3.0-3.8 kHz (the friction-coupled pairs at 3.36 and 3.56 kHz), 6 held-out
    i.i.d. samples of the benchmark's inputs, three bases (right + left vectors in a 5 % wider band
    and the nominal real modes below it, leave-one-out effectivity): 6 training points and
    deliberately weak ones of 3 and 2. At every held-out point the error estimate is at least the
    true eigenvalue error of every paired band mode, and every realisation with a possibly unstable
    mode whose real part is off by more than the stated tolerance (5 % of max(|Re|, 1e-4 |lambda|))
    is rejected.
    Band and basis: 1-3 kHz, where the homogenised ring has its coupled pairs, holds none on the
    default ring (no real part beyond tolerance at any point there: nothing to flag); without the
    modes below the band, spurious Ritz values (backward error ~1e-5; measured with the previous
    test's design) reject every point whatever its real parts, and the check says little.
    Measured (190 s at load ~2): effectivity 0.46 (6 points, basis 113), 0.30 (3, basis 87)
    and 0.16 (2, basis 66); estimate / error >= 3.22, 3.11 and 3.91. The 6- and 3-point bases had no
    real part beyond tolerance (largest: 3.3 % of Re 67 1/s, and 0.10 1/s on Re 0.23 1/s under its
    floor 0.11 1/s) and rejected 2 and 5 of 6 anyway (the estimate is pessimistic); the 2-point one had
    3 points beyond it (3378 Hz Re 67 1/s off by 14 %, 3557 Hz Re 0.31 off by 0.34 1/s, 3560 Hz Re
    0.23 off by 7.7 1/s) and rejected all 6. The 3-point basis, the weak one on the homogenised ring,
    is good enough on this one: hence the 2-point one."""
    from oracle.rom import modes_below
    from oracle.rom.fe import fe_parametric_qep

    s = fe_model.spec
    nominal = {k: s[f"pads.lining.{k}"] for k in ("E_x", "E_z", "G_xz")}
    prob = fe_parametric_qep(fe_model)
    band = dict(fmin=3000.0, fmax=3800.0)
    wide = dict(fmin=0.95 * band["fmin"], fmax=1.05 * band["fmax"])
    low = modes_below(prob, {"mu_c": 0.0}, wide["fmin"])  # 26 modes: no spurious Ritz values
    held = _lhs_points(nominal, 6, 1, box=None)
    fulls = [solve_full(*prob.matrices(p), **band) for p in held]
    n_need = 0
    for n_train in (6, 3, 2):
        basis = train_basis(prob, _lhs_points(nominal, n_train, 0), left=True, extra_vectors=low,
                            loo_band=(band["fmin"], band["fmax"]), **wide)
        kappa = basis.diagnostics["loo_effectivity_scaled"]  # the default estimator's
        assert kappa is not None and 0 < kappa < 10, basis.diagnostics
        rom = RomOracle(prob, basis, RomSettings(fallback=False, **band))
        assert rom.effectivity == pytest.approx(kappa / 2)
        n_flag = 0
        for p, full in zip(held, fulls, strict=True):
            rs = rom.rom_solve(p)
            i, j = match_eigenvalues(full.eigenvalues, rs.eigenvalues)
            lf, lr = full.eigenvalues[i], rs.eigenvalues[j]
            err = np.abs(lr - lf)
            paired = err <= 0.02 * np.abs(lf)  # as the leave-one-out pairs them
            assert np.all(rs.estimate[j][paired] >= err[paired]), (rs.estimate[j] / err)[paired].min()
            tol = 0.05 * np.maximum(np.abs(lf.real), 1e-4 * np.abs(lf))
            too_far = ((lf.real > 0) | (lr.real > 0)) & (np.abs(lr.real - lf.real) > tol)
            reason = rom.rejection(rs)
            n_need += int(too_far.any())
            n_flag += int(bool(reason))
            if too_far.any():
                assert reason and not np.all(rs.accepted[j[too_far]]), (
                    lf[too_far], lr[too_far], rs.estimate[j[too_far]])
        print(f"{n_train} training points: effectivity {kappa:.3g}, basis {basis.size}, {n_flag} of 6 rejected")
    print(f"{n_need} (point, basis) cases with a real part beyond tolerance")
    assert n_need >= 1  # the check was exercised


@pytest.mark.parametrize("estimator", ESTIMATORS)
def test_loo_effectivity_makes_the_estimate_cover_held_out_errors(chain, chain_basis, estimator):
    """The chain model: the leave-one-out effectivity (6 training points) of each estimator is a
    ratio below 1 (the scaled one) or far below (the product eps * eta), and the second-order
    estimate with it (safety 2) covers the true error of every held-out band mode."""
    key = LOO_KEYS[estimator]
    kappa = chain_basis.diagnostics[key]
    assert 0 < kappa < 1 and len(chain_basis.diagnostics[f"{key}_per_point"]) == len(TRAIN)
    rom = RomOracle(chain, chain_basis, RomSettings(**BAND, estimator=estimator))
    assert rom.effectivity == pytest.approx(kappa / 2)
    for p in HELD_OUT:
        full = _full(chain, p)
        rs = rom.rom_solve(p)
        i, j = match_eigenvalues(full.eigenvalues, rs.eigenvalues)
        err = np.abs(rs.eigenvalues[j] - full.eigenvalues[i])
        assert np.all(rs.estimate[j] >= err), (rs.estimate[j] / err).min()
        measure = rs.measure if estimator == "scaled" else rs.bound * rs.backward_error
        np.testing.assert_allclose(rs.estimate, measure / rom.effectivity, rtol=1e-12)


def test_scaled_measure_is_the_size_of_the_true_error(chain, chain_basis):
    """The scaled two-sided measure ||Dr|| ||Ds|| / |y^H P' x| (D = diag(K)^(-1/2)) is within a small
    factor of the true eigenvalue error of every held-out band mode of the chain with no calibration
    (measured 0.74 to 53: never below half the error), where eps * eta, uncalibrated, is 0.008 to 0.75
    of it; and it is what second_order_measure gives on the lifted vectors."""
    from oracle.cea import as_qep
    from oracle.rom import jacobi_weights, second_order_measure

    rom = RomOracle(chain, chain_basis, RomSettings(**BAND, effectivity=1.0, safety=1.0))
    np.testing.assert_allclose(rom.weights, 1.0 / np.sqrt(chain.matrices({})[2].diagonal()), rtol=1e-14)
    ratios, products = [], []
    for p in HELD_OUT:
        full = _full(chain, p)
        rs = rom.rom_solve(p)
        i, j = match_eigenvalues(full.eigenvalues, rs.eigenvalues)
        err = np.abs(rs.eigenvalues[j] - full.eigenvalues[i])
        ratios.append(rs.measure[j] / err)
        products.append((rs.bound * rs.backward_error)[j] / err)
        # the explicit measure on lifted right and left vectors
        Mr, Cr, Kr = chain.reduced(rom.projected, chain.theta(p), rom.V)
        lam, Q, W = reduced_eigentriplets(Mr, Cr, Kr)
        k = [int(np.argmin(np.abs(lam - z))) for z in rs.eigenvalues]
        explicit = second_order_measure(as_qep(*chain.matrices(p)), lam[k], rom.V @ Q[:, k], rom.V @ W[:, k],
                                        jacobi_weights(chain.matrices({})[2]))
        np.testing.assert_allclose(rs.measure, explicit, rtol=1e-8)
    ratios, products = np.concatenate(ratios), np.concatenate(products)
    assert ratios.size >= 10
    print(f"scaled measure / error {ratios.min():.3g}..{ratios.max():.3g}, "
          f"eps eta / error {products.min():.3g}..{products.max():.3g}")
    assert 0.5 <= ratios.min() and ratios.max() <= 100.0, (ratios.min(), ratios.max())
    assert products.min() < 0.05, products.min()  # uncalibrated, eps * eta underestimates


def test_loo_leaves_out_pairs_at_the_reference_round_off(chain, chain_basis, monkeypatch):
    """A decoupled oscillator (30 Hz, in the band) added to the chain is exact in every basis: its
    leave-one-out "error" is the full solver's round-off and its measure smaller still. With the
    noise floor the effectivities equal the plain chain's (within 30 %: the POD truncation moves);
    without it (noise_floor 0) that one pair made them 1e3 to 1e5 times smaller (measured)."""
    import oracle.rom.offline as offline

    k = (2 * np.pi * 30.0) ** 2
    pad = {"M": 1.0, "K0": k, "CM": 1.0, "CK": k}
    terms = tuple(AffineTerm(t.name, t.target,
                             sp.block_diag([t.matrix, sp.csr_matrix([[pad.get(t.name, 0.0)]])]).tocsr())
                  for t in chain.terms)
    prob = ParametricQEP(terms, chain.coefficients)
    with_floor = train_basis(prob, TRAIN, energy=1 - 1e-10, **BAND).diagnostics
    for key in LOO_KEYS.values():
        np.testing.assert_allclose(with_floor[f"{key}_per_point"], chain_basis.diagnostics[f"{key}_per_point"],
                                   rtol=0.3)
    plain = offline.loo_effectivity
    monkeypatch.setattr(offline, "loo_effectivity", lambda *a, **kw: plain(*a, **{**kw, "noise_floor": 0.0}))
    without = train_basis(prob, TRAIN, energy=1 - 1e-10, **BAND).diagnostics
    for key in LOO_KEYS.values():
        assert without[key] < 1e-2 * with_floor[key], (key, without[key], with_floor[key])


def _perturbed_problem(chain, n_pert=6):
    """The chain model with a non-affine remainder on a few DOFs (declared in remainder_dofs)."""
    dofs = np.array([3, 17, 120, 121, 150, 199])[:n_pert]

    def remainder(p):
        a = p.get("bump", 0.0)
        if a == 0.0:
            return None
        A = sp.coo_matrix((a * np.array([2e5, -1e5, 3e4, 1e5, -2e4, 5e4]), (dofs, np.roll(dofs, 1))),
                          shape=(chain.n, chain.n)).tocsr() + sp.diags(np.bincount(dofs, minlength=chain.n) * a * 1e5)
        return {"K": A.tocsr(), "C": (1e-6 * A).tocsr()}

    return ParametricQEP(chain.terms, chain.coefficients, remainder, remainder_dofs=dofs)


@pytest.mark.parametrize("size", [54, 40])
def test_reduced_residuals_equal_explicit_full_space_residuals(chain, chain_basis, size):
    """The offline-form residuals (oracle.rom.residual) against the explicit full-space ones, with
    a non-affine remainder on declared DOFs. They agree to round-off of the residual's own terms:
    relative 1e-10 for backward errors above 1e-5 (the remainder, which the basis was not trained
    on, or the truncated 40-vector basis) and 1e-8 for all (round-off of the residual's terms is
    ~eps/eta relative; measured 1.1e-11 at eta = 5e-8, the full basis at trained parameters);
    bounds likewise; eigenvalues identical, shapes to round-off."""
    prob = _perturbed_problem(chain)
    V = chain_basis.V[:, :size]
    fast = RomOracle(prob, V, RomSettings(**BAND, indicator_tol=1.0, min_modes=0, fallback=False))
    slow = RomOracle(prob, V, RomSettings(**BAND, indicator_tol=1.0, min_modes=0, fallback=False, residual="explicit"))
    assert fast.forms is not None and slow.forms is None
    n_big = n_small = 0
    for p in ({"mu": 0.2, "s": 1.0, "bump": 1.0}, {"mu": 0.45, "s": 0.7}, {"mu": 0.3, "s": 1.2, "bump": -0.5}):
        a, b = fast.rom_solve(p), slow.rom_solve(p)
        np.testing.assert_array_equal(a.eigenvalues, b.eigenvalues)
        assert a.eigenvalues.size >= 5
        big = b.backward_error > 1e-5
        np.testing.assert_allclose(a.backward_error[big], b.backward_error[big], rtol=1e-10)
        np.testing.assert_allclose(a.bound[big], b.bound[big], rtol=1e-10)
        np.testing.assert_allclose(a.backward_error, b.backward_error, rtol=1e-8)
        np.testing.assert_allclose(a.bound, b.bound, rtol=1e-8)
        # the scaled two-sided measure (right and left residuals, friction's transpose) likewise
        np.testing.assert_allclose(a.measure[big], b.measure[big], rtol=1e-10)
        np.testing.assert_allclose(a.measure, b.measure, rtol=1e-8)
        np.testing.assert_allclose(a.shapes, b.shapes, rtol=0, atol=1e-12)  # same normalisation and phase
        np.testing.assert_allclose(a.coordinates, b.coordinates, rtol=0, atol=1e-12)
        n_big, n_small = n_big + int(big.sum()), n_small + int((b.backward_error < 1e-6).sum())
        if p.get("bump"):
            assert prob.remainder(p) is not None
    assert n_big > 0 and (n_small > 0) == (size == 54), (n_big, n_small)  # both regimes exercised
    with pytest.raises(ValueError, match="outside the declared remainder_dofs"):
        bad = ParametricQEP(chain.terms, chain.coefficients, lambda p: {"K": sp.eye(chain.n, format="csr")},
                            remainder_dofs=[0, 1])
        RomOracle(bad, V, RomSettings(**BAND, indicator_tol=1.0, min_modes=0, fallback=False)).rom_solve({"mu": 0.3})


def test_lift_and_observation_dofs(chain, chain_basis):
    obs = np.array([0, 5, 100, 150])
    rom = RomOracle(chain, chain_basis, RomSettings(**BAND, fallback=False), observation_dofs=obs)
    rs = rom.rom_solve(HELD_OUT[0])
    X = rom.lift(rs)
    np.testing.assert_allclose(np.linalg.norm(X, axis=0), 1.0, rtol=1e-12)
    np.testing.assert_allclose(rs.shapes, X[obs], rtol=0, atol=1e-14)
    k = np.argmax(np.abs(rs.shapes), axis=0)  # phase convention on the lifted rows
    top = rs.shapes[k, np.arange(rs.shapes.shape[1])]
    np.testing.assert_allclose(top.imag, 0.0, atol=1e-14)
    assert np.all(top.real > 0)


def test_fe_reduced_residuals_equal_explicit_with_roughness(fe_model):
    """The FE brake's remainder (contact state changed by roughness) lies on the declared
    contact-pair DOFs, and the offline-form residuals equal the explicit full-space ones there:
    basis = 40 real modes of the nominal brake (no friction in it: backward errors ~1e-3, where
    round-off is ~1e-13 relative), rtol 1e-10."""
    from oracle.cea.realmodes import real_modes
    from oracle.rom.fe import fe_parametric_qep

    prob = fe_parametric_qep(fe_model)
    M, _, K = prob.matrices({})
    V = real_modes(K, M, 40, shift_hz=500.0).vectors
    rough = 360e-6 * np.random.default_rng(6).beta(35.79, 15.39, fe_model.pairs.n)  # some pairs open
    p = {"mu_c": 0.4, "E_x": 1.1 * fe_model.spec["pads.lining.E_x"], "roughness": rough}
    rem = prob.remainder(p)
    assert rem is not None and rem["K"].nnz > 0
    kw = dict(fmin=500.0, fmax=6000.0, indicator_tol=1.0, min_modes=0, fallback=False)
    a = RomOracle(prob, V, RomSettings(**kw)).rom_solve(p)
    b = RomOracle(prob, V, RomSettings(**kw, residual="explicit")).rom_solve(p)
    assert a.eigenvalues.size >= 5
    np.testing.assert_array_equal(a.eigenvalues, b.eigenvalues)
    assert np.all(b.backward_error > 1e-6), b.backward_error.min()
    np.testing.assert_allclose(a.backward_error, b.backward_error, rtol=1e-10)
    np.testing.assert_allclose(a.bound, b.bound, rtol=1e-10)
    np.testing.assert_allclose(a.measure, b.measure, rtol=1e-10)
    assert a.measure is not None and np.all(a.measure > 0)


def test_modes_below_are_the_real_modes_under_the_frequency(chain):
    from oracle.rom import modes_below

    params = {"mu": 0.0, "s": 1.0}
    M, _, K = chain.matrices(params)
    Md, Kd = M.toarray(), 0.5 * (K + K.T).toarray()
    w2 = np.sort(np.linalg.eigvalsh(np.linalg.solve(np.linalg.cholesky(Md),
                                                    np.linalg.solve(np.linalg.cholesky(Md), Kd).T)))
    f = np.sqrt(np.clip(w2, 0, None)) / (2 * np.pi)
    f_cut = 0.5 * (f[24] + f[25])  # 25 modes below, more than the 20 first requested (one doubling)
    V = modes_below(chain, params, f_cut)
    assert V.shape == (chain.n, 25)
    np.testing.assert_allclose(V.T @ (M @ V), np.eye(25), atol=1e-10)  # mass-normalised
    np.testing.assert_allclose(np.sort(np.diag(V.T @ (K @ V))), w2[:25], rtol=1e-9)
    with pytest.raises(ValueError, match="f_hz must be > 0"):
        modes_below(chain, params, 0.0)


def test_loo_bases_hold_the_extra_vectors_of_the_online_basis(chain, monkeypatch):
    """The leave-one-out calibration builds each basis from the other points' snapshots *and* the
    extra vectors (modes below the band) that the online basis holds: every POD input has the
    extra columns, and train_basis passes them on."""
    import oracle.rom.effectivity as effectivity
    import oracle.rom.offline as offline
    from oracle.rom.basis import pod_basis as real_pod

    seen = []

    def spy(W, M, **kw):
        seen.append(W.shape[1])
        return real_pod(W, M, **kw)

    monkeypatch.setattr(offline, "pod_basis", spy)  # the online basis
    monkeypatch.setattr(effectivity, "pod_basis", spy)  # the leave-one-out bases
    extra = np.random.default_rng(0).standard_normal((chain.n, 3))
    train_basis(chain, TRAIN[:3], energy=1 - 1e-10, extra_vectors=extra, **BAND)
    # the first call is the online basis (all snapshots + extras), then one per left-out point
    assert len(seen) == 4
    n_all = seen[0]
    n_snap = n_all - 3
    # each LOO input: the other two points' snapshots (about 2/3 of them) + the 3 extra columns
    assert all(3 < s < n_all for s in seen[1:])
    assert sum(s - 3 for s in seen[1:]) == 2 * n_snap

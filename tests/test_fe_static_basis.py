"""The fixed static basis of the FE oracle (oracle/fe/static_basis.py) against explicit full-space work.

Accuracy against the per-realisation basis is measured on the coarse mesh (``case``, whose
per-realisation CEA ``reference`` is computed once); the identities (backward errors, energy and
shapes from Grams, the out-of-core build) hold whatever the mesh and run on the small one
(``small``, tests/fe_helpers.py).
"""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from fe_helpers import small_spec

from oracle.cea import match_eigenvalues
from oracle.fe import build_model, evaluate, load_spec
from oracle.fe import realisation as R
from oracle.fe.combined_basis import CombinedBasis
from oracle.fe.damping import modal_damping_ratios
from oracle.fe.static_basis import reduced_stiffness, static_cea, static_dofs

PARAMS = {"mu_c": 0.6, "E_x": 10e9, "E_z": 3.5e9, "G_xz": 3.0e9}


@pytest.fixture(scope="module")
def case():
    model = build_model(load_spec(level="coarse"))
    rough = np.random.default_rng(0).beta(35.79, 15.39, size=model.pairs.n) * 360e-6
    mats = R.realisation_matrices(model, PARAMS, rough)
    s = model.spec
    fcut = s["cea.cutoff_factor"] * s["cea.fmax"]
    nom = R._nominal_modes(model, fcut, s["cea.shift"])
    sb = R.static_basis(model)
    return model, rough, mats, nom, sb, fcut


@pytest.fixture(scope="module")
def reference(case):
    """The per-realisation-basis CEA of ``case``'s realisation (the default band), computed once."""
    model, rough = case[0], case[1]
    return evaluate(model, PARAMS, rough)[0]


@pytest.fixture(scope="module")
def small():
    """The small mesh, undamped structure (only friction damping): its nominal modes and static basis."""
    model = build_model(small_spec({"damping.model": "none"}))
    s = model.spec
    fcut = s["cea.cutoff_factor"] * s["cea.fmax"]
    nom = R._nominal_modes(model, fcut, s["cea.shift"])
    sb = R.static_basis(model)
    return model, nom, sb, fcut


def _pair_k(mats):
    st = mats["contact"]
    return np.where(st.active, st.stiffness, 0.0)


def test_basis_is_m_orthonormal_and_starts_with_the_nominal_modes(case):
    model, _, _, nom, sb, _ = case
    T = sb.T
    np.testing.assert_allclose(T.T @ (model.M @ T), np.eye(sb.size), atol=1e-10)
    m = nom.Phi.shape[1]
    assert sb.n_nominal == m and sb.size > m
    # Cholesky re-orthonormalisation keeps the nominal block (up to round-off)
    assert np.abs(np.abs(np.sum(T[:, :m] * (model.M @ nom.Phi), axis=0)) - 1).max() < 1e-10


def test_first_order_static_corrections_of_a_realisation_lie_in_the_basis(case):
    """(I - Phi Phi^T M) A^{-1} (K - K0) Phi is in span T for any realisation (the basis holds the
    pair loads' and the lining terms' static responses): its part outside T is below 1e-6 of the
    unit-M-norm mode it corrects (what the rank cut drops; measured 4e-7), while the corrections
    themselves reach 5e-2."""
    model, _, mats, nom, sb, _ = case
    dK = (mats["K"] - nom.K0).tocsr()
    X = np.asarray(nom.factor.solve(np.asarray(dK @ nom.Phi))).reshape(model.n_dof, -1)
    X -= nom.Phi @ (nom.MPhi.T @ X)
    MX = model.M @ X
    out = X - sb.T @ (sb.T.T @ MX)
    nx = np.sqrt(np.sum(X * MX, axis=0))
    no = np.sqrt(np.abs(np.sum(out * (model.M @ out), axis=0)))
    assert nx.max() > 1e-2
    assert no.max() < 1e-6, no.max()


def test_reduced_stiffness_from_pieces_equals_the_projected_sparse_stiffness(case):
    model, _, mats, _, sb, _ = case
    p = mats["params"]
    Kr = reduced_stiffness(sb, model.lining_coefficients(p["E_x"], p["E_z"], p["G_xz"]), _pair_k(mats))
    ref = sb.T.T @ (mats["K"] @ sb.T)
    assert np.abs(Kr - ref).max() <= 1e-10 * np.abs(ref).max()
    assert static_dofs(model).size == sb.P.size
    with pytest.raises(ValueError, match="expected shape"):
        reduced_stiffness(sb, np.ones(2), _pair_k(mats))


def test_ritz_values_are_upper_bounds_close_to_the_realisation_modes(case):
    """Rayleigh-Ritz on the fixed basis: every Ritz value bounds the exact eigenvalue of the same
    index of (K, M) from above, and the lowest 40 frequencies are within 2e-4 of the exact ones
    (measured on this rough realisation: 5.8e-5 largest, 5e-6 median; the three-block Krylov space
    of oracle/fe/ritz.py reaches 1e-4; both well below the ~3e-3 by which the projected complex
    modes differ from the full-space solver's)."""
    model, _, mats, _, sb, fcut = case
    exact = R._modal_basis(model, mats["K"], fcut, model.spec["cea.shift"]).omega2[:40]
    p = mats["params"]
    Kr = reduced_stiffness(sb, model.lining_coefficients(p["E_x"], p["E_z"], p["G_xz"]), _pair_k(mats))
    w2 = sla.eigh(Kr, eigvals_only=True)[:40]
    assert np.all(w2 >= exact * (1 - 1e-9))
    assert np.max(np.sqrt(w2 / exact) - 1) < 2e-4


def _explicit(model, mats, lam, X, Cm=None):
    Kt = mats["K"] + mats["K_f"]
    C = mats["C"] + mats["C_f"]
    CX = C @ X if Cm is None else C @ X + Cm(X)
    res = np.linalg.norm((model.M @ X) * lam**2 + CX * lam + Kt @ X, axis=0)
    return res, spla.norm(model.M), spla.norm(Kt), spla.norm(C)


def test_backward_errors_energy_and_shapes_equal_the_lifted_modes(small):
    """Undamped structure, velocity law (friction damping C_f): the backward errors, energy shares
    and observed shapes the static basis gives without size-n work equal those of its lifted
    modes in the full space; the lifted shapes have unit 2-norm (small mesh: an identity)."""
    model = small[0]
    rough = 360e-6 * np.random.default_rng(7).beta(35.79, 15.39, model.pairs.n)
    p = {"mu_k": 0.382, "mu_s": 0.449, "v_s": 7.62}
    mats = R.realisation_matrices(model, p, rough)
    r, e = evaluate(model, p, rough, basis="static", full_shapes=True)
    X, lam = e["mode_shapes_full"], r.eigenvalues
    assert r.n_modes > 20 and mats["C_f"].nnz
    res, nM, nK, nC = _explicit(model, mats, lam, X)
    be = res / (np.abs(lam) ** 2 * nM + np.abs(lam) * nC + nK)
    np.testing.assert_allclose(r.residuals, be, rtol=1e-3, atol=1e-11)
    np.testing.assert_allclose(np.linalg.norm(X, axis=0), 1.0, rtol=1e-10)
    np.testing.assert_allclose(e["energy_fractions"], R.energy_fractions(model, X), atol=2e-6)  # float32 Grams
    np.testing.assert_allclose(r.mode_shapes, X[model.observation_dofs], atol=1e-12)


def test_modal_damping_residuals_from_grams_equal_the_explicit_ones(small):
    """Modal damping C_m = M V diag(2 zeta w) V^T M in the Ritz modes V = T Z (the spec's damping
    table): backward errors with the low-rank term and its Frobenius norm from Grams = explicit
    ones (small mesh: an identity; the rough realisation of ``case``'s parameters)."""
    model, nom, sb, fcut = small
    s = model.spec
    rough = np.random.default_rng(0).beta(35.79, 15.39, size=model.pairs.n) * 360e-6
    mats = R.realisation_matrices(model, PARAMS, rough)
    p = mats["params"]
    Kr = reduced_stiffness(sb, model.lining_coefficients(p["E_x"], p["E_z"], p["G_xz"]), _pair_k(mats))
    table = (s.table("damping.table_frequency"), s.table("damping.table_ratio"))
    dK = (mats["K"] - nom.K0).tocsr()
    Cs = mats["C"] + mats["C_f"]
    norms = {"M": spla.norm(model.M), "K_tot": spla.norm(mats["K"] + mats["K_f"]),
             "C_sparse": spla.norm(Cs) if Cs.nnz else 0.0}
    out = static_cea(sb, Kr, dK_PP=dK[sb.P][:, sb.P], K_f=mats["K_f"], C_f=mats["C_f"], fmin=1000.0, fmax=10000.0,
                     fcut_hz=fcut, modal_zeta=lambda f: modal_damping_ratios(f, *table), norms=norms)
    V = sb.T @ out.Z
    MV = model.M @ V
    w = np.sqrt(out.omega2)
    cm = 2 * modal_damping_ratios(w / (2 * np.pi), *table) * w
    X = sb.T @ out.coefficients
    res, nM, nK, _ = _explicit(model, mats, out.eigenvalues, X, Cm=lambda Y: MV @ (cm[:, None] * (MV.T @ Y)))
    Cfull = Cs.toarray() + MV @ (cm[:, None] * MV.T)
    lam = out.eigenvalues
    be = res / (np.abs(lam) ** 2 * nM + np.abs(lam) * np.linalg.norm(Cfull) + nK)
    assert lam.size > 50
    np.testing.assert_allclose(out.residuals, be, rtol=1e-3, atol=1e-11)


@pytest.mark.parametrize("basis, tol_re, tol_unstable", [
    ("static", 6.0, 0.05),
    # its second basis build is the suite's most expensive single test (CI time): run with -m slow
    pytest.param("static2", 3.0, 0.025, marks=pytest.mark.slow),
])
def test_static_basis_agrees_with_the_per_realisation_basis_and_is_deterministic(case, reference, basis, tol_re,
                                                                                 tol_unstable):
    """Same rough realisation as the nominal basis's test: the fixed basis gives the same mode
    count and stability verdicts as the per-realisation real-mode basis, frequencies within 1e-3,
    growth rates within 6 1/s and the unstable modes' within 5 % (with the second-order pair terms,
    ``static2``: 3 1/s and 2.5 %). Measured on the coarse mesh, three-layer ring with the
    radial-vane layer orthotropic in (r, theta, z), mu = 0.6 (three unstable modes, 228.2, 463.7
    and 122.4 1/s): ``static`` frequencies 1.6e-4, growth rates 5.17 1/s largest, unstable 229.9,
    465.9 and 127.6 (4.2 %); ``static2`` 1.0e-4, 2.24 1/s, 228.9, 465.9 and 124.6 (1.8 %). Other
    rings at mu = 0.5: homogenised ring ``static`` 3.7 1/s, unstable pair 263.6 vs 267.4 1/s,
    ``static2`` 1.27 1/s; transversely isotropic vane layer ``static`` 3.8 1/s, ``static2``
    1.13 1/s. Repeated calls give the same bits."""
    model, rough, _, _, _, _ = case
    a = reference
    b, eb = evaluate(model, PARAMS, rough, basis=basis)
    assert b.n_modes == a.n_modes
    i, j = match_eigenvalues(a.eigenvalues, b.eigenvalues)
    la, lb = a.eigenvalues[i], b.eigenvalues[j]
    print(f"{basis}: max freq rel {np.max(np.abs(lb.imag / la.imag - 1)):.3g}, max |d re| "
          f"{np.max(np.abs(lb.real - la.real)):.3g}, unstable {la.real[a.unstable[i]]} vs {lb.real[a.unstable[i]]}")
    assert np.max(np.abs(lb.imag / la.imag - 1)) < 1e-3
    assert np.max(np.abs(lb.real - la.real)) < tol_re
    assert np.array_equal(a.unstable[i], b.unstable[j]) and a.unstable.any()
    u = a.unstable[i]
    assert np.all(np.abs(lb.real[u] / la.real[u] - 1) < tol_unstable)
    c, ec = evaluate(model, PARAMS, rough, basis=basis)
    np.testing.assert_array_equal(b.eigenvalues, c.eigenvalues)
    np.testing.assert_array_equal(eb["energy_fractions"], ec["energy_fractions"])
    assert b.diagnostics["basis"]["basis"] == "nominal+static modes"


def test_nominal_corrected_basis_matches_the_per_realisation_basis(case, reference):
    """A rough lining with changed moduli: the nominal basis + 3 block-Krylov static corrections
    (Rayleigh-Ritz) reproduces the per-realisation real-mode projection. Measured on the coarse
    mesh (three-layer ring, radial-vane layer orthotropic in (r, theta, z)) at mu = 0.6: same mode
    count (75), frequencies within 4.7e-4 (tolerance 1e-3), growth rates below 200 1/s in
    magnitude within 1.33 1/s; the friction-coupled pair at 8.87/8.88 kHz within 2.0 %
    (-682.6 vs -670.8 and +463.7 vs +454.6 1/s; with a transversely isotropic vane layer the
    coupled pairs are 2.3 % off, and with the homogenised ring 0.04 %). Tolerance on growth rates:
    2 1/s + 3 % of their size (modal damping alone reaches 570 1/s, so size does not tell
    coupled from damped); the same three unstable modes. (Two correction blocks miss the growth
    rates by up to 11 1/s beyond that tolerance.) The realisation of ``case``, so its
    per-realisation CEA is ``reference``; the flat-lining identity of the nominal basis is in
    tests/test_fe_realisation.py."""
    model, rough, _, _, _, _ = case
    a = reference
    b, _ = evaluate(model, PARAMS, rough, basis="nominal")
    assert b.n_modes == a.n_modes
    i, j = match_eigenvalues(a.eigenvalues, b.eigenvalues)
    assert np.max(np.abs(b.eigenvalues[j].imag / a.eigenvalues[i].imag - 1)) < 1e-3
    ra, rb = a.eigenvalues[i].real, b.eigenvalues[j].real
    assert ra.max() > 200.0 and a.unstable.sum() >= 2  # a strongly friction-coupled, unstable pair
    assert np.all(np.abs(rb - ra) <= 2.0 + 0.03 * np.abs(ra)), np.max(np.abs(rb - ra) - 0.03 * np.abs(ra))
    assert np.array_equal(a.unstable[i], b.unstable[j])


def test_a_change_outside_the_basis_dofs_is_refused(case):
    model, rough, mats, _, _, fcut = case
    bad = dict(mats)
    n = model.n_dof
    i = int(np.setdiff1d(np.arange(n), R.static_basis(model).P)[0])
    bad["K"] = (mats["K"] + sp.csr_matrix(([1.0], ([i], [i])), shape=(n, n))).tocsr()
    with pytest.raises(RuntimeError, match="outside the lining and contact DOFs"):
        R._projection_static(model, bad, 1000.0, 10000.0, fcut, model.spec["cea.shift"], model.observation_dofs,
                             None, None, False)


def test_lugre_friction_on_the_static_basis_matches_the_krylov_basis(case):
    """LuGre (modes refined per mode on the projection's space, rebuilt from the static basis):
    same mode count and frequencies within 1e-3 of the nominal Krylov basis in a narrow band."""
    model, rough, _, _, _, _ = case
    p = {"mu_c": 0.3, "mu_s": 0.6, "v_s": 1.0, "sigma0": 1e4}
    a, _ = evaluate(model, p, rough, fmin=1000.0, fmax=2000.0, basis="nominal")
    b, eb = evaluate(model, p, rough, fmin=1000.0, fmax=2000.0, basis="static")
    assert b.n_modes == a.n_modes > 3 and "lugre" in b.diagnostics
    i, j = match_eigenvalues(a.eigenvalues, b.eigenvalues)
    assert np.max(np.abs(b.eigenvalues[j].imag / a.eigenvalues[i].imag - 1)) < 1e-3
    assert eb["energy_fractions"].shape == (b.n_modes, 7)


def test_out_of_core_build_equals_the_in_ram_build(small, tmp_path, monkeypatch):
    """The disk-streamed build (oracle/fe/static_ooc.py, forced on the small mesh with 7 column
    chunks and 3 row blocks) gives the in-RAM basis: same size, the same span (principal cosines 1
    to 1e-8), the same Ritz values of a rough realisation (to 1e-8) and complex modes, backward
    errors and energy shares; no temporary file is left behind. The reduced pieces equal the
    in-RAM ones in rotated coordinates to 1e-4 of their largest entry (the directions near the rank
    cut, 1e-12 of the largest M-Gram eigenvalue, are fixed only to about that). The tall T is
    M-orthonormal to 1e-5: it is formed once from the corrections, and the directions near the cut
    carry the round-off of their Gram over their eigenvalue (the in-RAM build re-orthonormalises
    the formed basis). Measured with this build: small mesh T^T M T - I 4.6e-7, cosines
    of the re-orthonormalised T 2e-15, Ritz values 1.9e-10, complex modes 1.1e-11, energy shares
    4.8e-8, reduced pieces 1e-8 and below; coarse mesh (10 column chunks, 2 row blocks) 1.6e-6,
    Ritz values 9.1e-10 (1.1e-9 on an AMD EPYC CI machine with the earlier build), complex modes
    5.5e-10, energy shares 5.4e-8, reduced pieces 1.5e-9 to 1.4e-5. The tolerances are those of the
    coarse mesh."""
    from functools import partial

    import oracle.fe.static_basis as SB
    import oracle.fe.static_ooc as OOC

    model, nom, sb, fcut = small
    rough = np.random.default_rng(0).beta(35.79, 15.39, size=model.pairs.n) * 360e-6
    mats = R.realisation_matrices(model, PARAMS, rough)
    # 3 row blocks of the 6726 rows (the default ROW_BLOCK = 8192 makes one)
    monkeypatch.setattr(SB, "build_static_basis_ooc", partial(OOC.build_static_basis_ooc, row_block=2500))
    ob = R.build_static_basis(model, nom, fcut_hz=fcut, out_of_core=True, ooc_chunk=128, workdir=str(tmp_path))
    assert isinstance(ob.T, CombinedBasis) and ob.T.shape == sb.T.shape
    assert not list(tmp_path.iterdir())
    assert ob.diagnostics["out_of_core"] and not sb.diagnostics["out_of_core"]
    stages = ("t_solves_s", "t_gram_s", "t_forms_s")
    assert all(0.0 <= ob.diagnostics[s] <= ob.diagnostics["t_total_s"] for s in stages)
    assert ob.size == sb.size and ob.n_nominal == sb.n_nominal
    T = np.asarray(ob.T)
    # M-orthonormal to the rank cut's conditioning (the reduced forms are exact in M-orthonormal
    # coordinates; the tall T is formed from the corrections once, not re-orthonormalised)
    E = T.T @ (model.M @ T) - np.eye(ob.size)
    assert np.abs(E).max() < 1e-5, np.abs(E).max()
    Tq = sla.solve_triangular(np.linalg.cholesky(np.eye(ob.size) + 0.5 * (E + E.T)), T.T, lower=True).T
    cos = np.linalg.svd(sb.T.T @ (model.M @ Tq), compute_uv=False)
    assert np.abs(cos - 1).max() < 1e-8, np.abs(cos - 1).max()
    p = mats["params"]
    voigt = model.lining_coefficients(p["E_x"], p["E_z"], p["G_xz"])
    k = _pair_k(mats)
    w_ram = sla.eigh(reduced_stiffness(sb, voigt, k), eigvals_only=True)
    w_ooc = sla.eigh(reduced_stiffness(ob, voigt, k), eigvals_only=True)
    low = w_ram < (2 * np.pi * fcut) ** 2
    # Ritz values are stationary in the subspace: a span equal to principal cosines 1 - 1e-8 moves
    # them by about sin^2 of the largest angle (<= 2e-8) of the spectrum's spread; measured 1.7e-10 on
    # one machine and 1.08e-9 (at 13.3e9 rad^2/s^2, just below the cut) on an AMD EPYC CI machine.
    np.testing.assert_allclose(w_ooc[low], w_ram[low], rtol=1e-8)
    # every reduced piece is the in-RAM one in the rotated coordinates Q = T_ram^T M T_ooc
    Q = sb.T.T @ (model.M @ T)
    for name in ("K_fixed", "H_MM", "H_MK", "H_KK", "H_TT"):
        a, b = getattr(sb, name), getattr(ob, name)
        assert np.abs(Q.T @ a @ Q - b).max() <= 1e-4 * np.abs(a).max(), name
    for name in ("T_P", "MT_P", "KT_P", "pad_z", "rotor_z", "T_obs"):
        a, b = getattr(sb, name), getattr(ob, name)
        assert np.abs(a @ Q - b).max() <= 1e-4 * np.abs(a).max(), name
    dK = (mats["K"] - nom.K0).tocsr()
    Cs = mats["C"] + mats["C_f"]
    norms = {"M": spla.norm(model.M), "K_tot": spla.norm(mats["K"] + mats["K_f"]),
             "C_sparse": spla.norm(Cs) if Cs.nnz else 0.0}
    table = (model.spec.table("damping.table_frequency"), model.spec.table("damping.table_ratio"))
    outs = [static_cea(b, reduced_stiffness(b, voigt, k), dK_PP=dK[b.P][:, b.P], K_f=mats["K_f"], C_f=mats["C_f"],
                       fmin=1000.0, fmax=10000.0, fcut_hz=fcut, modal_zeta=lambda f: modal_damping_ratios(f, *table),
                       norms=norms) for b in (sb, ob)]
    assert outs[0].eigenvalues.size == outs[1].eigenvalues.size > 50
    np.testing.assert_allclose(outs[1].eigenvalues, outs[0].eigenvalues, rtol=1e-8)
    np.testing.assert_allclose(outs[1].residuals, outs[0].residuals, rtol=1e-3, atol=1e-11)
    np.testing.assert_allclose(outs[1].energy, outs[0].energy, atol=1e-6)  # float32 group Grams
    # design terms read the basis by rows: kept as factors, it gives the formed array's terms
    from oracle.fe.design import reduced_design_terms

    lazy, formed = (reduced_design_terms(model, B, ["pad_mass", "backplate_stiffness"]) for B in (ob.T, T))
    for name in formed:
        for a, b in zip(lazy[name], formed[name], strict=True):
            if b is not None:
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())
    with pytest.raises(ValueError, match="out-of-core"):
        R.build_static_basis(model, nom, fcut_hz=fcut, out_of_core=True, enrich=("mass",))


def test_energy_shares_stay_in_unit_interval_under_float32_round_off():
    """A mode all in one group whose float32 group energy overshoots the total by 2.5e-8 (the
    default-mesh paper study met one: share 1.0000000247, refused by the family labels) gets
    shares 0 and 1, not -2.5e-8 and 1 + 2.5e-8; ordinary rows are the plain ratios."""
    from oracle.fe.static_basis import energy_shares

    total = np.array([1.0, 2.0])
    rest = np.array([[1.0 + 2.5e-8, 0.0], [0.5, 0.5]])
    e = energy_shares(total, rest)
    np.testing.assert_array_equal(e[0], [0.0, 1.0, 0.0])
    np.testing.assert_allclose(e[1], [0.5, 0.25, 0.25], rtol=1e-15)
    assert e.min() >= 0.0 and e.max() <= 1.0

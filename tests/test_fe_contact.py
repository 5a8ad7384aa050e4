"""FE brake oracle: static contact under brake pressure."""

import numpy as np
import pytest
from fe_helpers import small_spec

from oracle.fe.contact import ContactNotConverged, initial_gaps, solve_contact
from oracle.fe.model import build_model
from oracle.fe.spec import load_spec


@pytest.fixture(scope="module")
def setup():
    m = build_model(load_spec(level="coarse"))
    K = (m.K_static_fixed + m.lining_stiffness(10.66e9, 2.99e9, 2.48e9)).tocsr()
    rough = 360e-6 * np.random.default_rng(7).beta(35.79, 15.39, m.pairs.n)
    return m, K, rough


@pytest.fixture(scope="module")
def small():
    """The same set-up on the small mesh (tests/fe_helpers.py), for the condensation identities:
    they are exact whatever the mesh, and their dense references cost O(n^3) (67 s on the coarse
    mesh's 13k rotor DOFs)."""
    m = build_model(small_spec())
    K = (m.K_static_fixed + m.lining_stiffness(10.66e9, 2.99e9, 2.48e9)).tocsr()
    rough = 360e-6 * np.random.default_rng(7).beta(35.79, 15.39, m.pairs.n)
    return m, K, rough


def test_initial_gap_is_height_minus_pad_minimum():
    pad = np.array([0, 0, 1, 1])
    g = initial_gaps([3.0, 1.0, 5.0, 7.0], pad)
    np.testing.assert_array_equal(g, [2.0, 0.0, 0.0, 2.0])
    with pytest.raises(ValueError, match="expected 4"):
        initial_gaps([1.0, 2.0], pad)


@pytest.mark.parametrize("rough_on", [False, True])
def test_normal_forces_balance_pressure_times_area(setup, rough_on):
    m, K, rough = setup
    st = solve_contact(m, K, pressure=1e6, roughness=rough if rough_on else None)
    for p in (0, 1):
        total = st.normal_force[m.pairs.pad == p].sum()
        assert total == pytest.approx(1e6 * m.loaded_area[p], rel=1e-6)
    assert np.all(st.equilibrium_error < 1e-6)
    # no tension and no penetration off the active set
    assert np.all(st.normal_force >= 0)
    assert np.all(st.penetration[st.active] > 0) and np.all(st.penetration[~st.active] <= 0)


def test_rough_lining_touches_fewer_nodes_than_flat(setup):
    m, K, rough = setup
    flat = solve_contact(m, K, pressure=1e6)
    r = solve_contact(m, K, pressure=1e6, roughness=rough)
    assert flat.contact_fraction == 1.0
    assert r.contact_fraction < 0.6 * flat.contact_fraction
    # every pad touches first with its highest asperity (zero gap)
    for p in (0, 1):
        sel = m.pairs.pad == p
        assert r.active[sel][np.argmin(r.gap[sel])]


def test_contact_fraction_rises_with_pressure(setup):
    m, K, rough = setup
    frac = [solve_contact(m, K, pressure=p, roughness=rough).contact_fraction for p in (0.25e6, 1e6, 4e6)]
    assert frac[0] < frac[1] < frac[2], frac


def test_contact_reports_iterations_and_fails_clearly(setup):
    m, K, rough = setup
    st = solve_contact(m, K, pressure=1e6, roughness=rough)
    assert st.iterations == len(st.history) and st.iterations > 1
    with pytest.raises(ContactNotConverged, match="did not settle in 1 iterations"):
        solve_contact(m, K, pressure=1e6, roughness=rough, max_iterations=1)
    with pytest.raises(ValueError, match="pressure must be positive"):
        solve_contact(m, K, pressure=0.0)


def test_hub_spring_mounting_and_free_rotor():
    spec = small_spec({"rotor.mounting": "hub_spring"})  # a statement about the mounting, not the mesh
    m = build_model(spec)
    assert m.n_dof == 3 * m.n_nodes  # nothing clamped
    K = (m.K_static_fixed + m.lining_stiffness(10.66e9, 2.99e9, 2.48e9)).tocsr()
    st = solve_contact(m, K, pressure=1e6)
    assert np.all(st.equilibrium_error < 1e-6)
    free = build_model(spec.replace(choices={"rotor.mounting": "free"}))
    with pytest.raises(ValueError, match="needs a supported rotor"):
        solve_contact(free, K, pressure=1e6)


def test_condensed_stiffness_equals_the_dense_schur_complement(small):
    """The pad-side condensation eliminates each pad's interior on its own (the bracket kept, then
    condensed densely): equal to the Schur complement of the whole static stiffness formed densely,
    onto the pad contact DOFs, with its condensed load; the rotor block likewise. An identity, so
    on the small mesh (the dense reference is O(n^3))."""
    import scipy.sparse as sp

    from oracle.fe.contact import condensed_stiffness

    model, K_static = small[0], small[1]
    sd = model.static_dofs
    Ks = sp.csr_matrix(K_static)[sd][:, sd].toarray()
    fs = model.f_pressure[sd]
    loc = np.full(model.n_dof, -1)
    loc[sd] = np.arange(sd.size)
    rotor = model.node_component[model.free[sd] // 3] == 0
    S, f = condensed_stiffness(model, K_static)
    nc = model.pairs.n
    for part, dofs, Sblk, fblk in ((~rotor, model.pairs.pad_dof, S[:nc, :nc], f[:nc]),
                                   (rotor, model.pairs.rotor_dof, S[nc:, nc:], f[nc:])):
        idx = np.nonzero(part)[0]
        c = np.searchsorted(idx, loc[dofs])
        A = Ks[np.ix_(idx, idx)]
        i = np.setdiff1d(np.arange(idx.size), c)
        X = np.linalg.solve(A[np.ix_(i, i)], np.column_stack([A[np.ix_(i, c)], fs[idx][i]]))
        Sref = A[np.ix_(c, c)] - A[np.ix_(c, i)] @ X[:, :c.size]
        fref = fs[idx][c] - A[np.ix_(c, i)] @ X[:, c.size]
        assert np.abs(Sblk - Sref).max() <= 1e-9 * np.abs(Sref).max()
        assert np.abs(fblk - fref).max() <= 1e-9 * max(np.abs(fref).max(), 1e-300) or not np.any(fref)
    assert np.array_equal(S[:nc, nc:], np.zeros((nc, nc)))
    # from the lining stiffness alone (the pad block factorised whole, the kept DOFs last, the
    # condensed stiffness read off the trailing block of the factors): the same to round-off
    S2, f2 = condensed_stiffness(model, lining=model.lining_stiffness(10.66e9, 2.99e9, 2.48e9))
    assert np.abs(S2 - S).max() <= 1e-12 * np.abs(S).max()
    assert np.abs(f2 - f).max() <= 1e-12 * np.abs(f).max()
    with pytest.raises(ValueError, match="either K_static or lining"):
        condensed_stiffness(model)


def test_chunked_schur_equals_the_dense_one(small, monkeypatch):
    """The condensation of a large block solves its kept columns in chunks (the fine mesh's rotor);
    forced on the small mesh (the rotor's 15 columns one at a time, each pad's 21 in two chunks): the
    same condensed stiffness and load, and the same contact state, to round-off."""
    import oracle.fe.contact as C

    m, K, rough = small
    m.cache.rotor_schur = None
    S0, f0 = C.condensed_stiffness(m, K)
    st0 = solve_contact(m, K, pressure=1e6, roughness=rough)
    monkeypatch.setattr(C, "SCHUR_DENSE_BYTES", 40_000)
    m.cache.rotor_schur = None
    S1, f1 = C.condensed_stiffness(m, K)
    st1 = solve_contact(m, K, pressure=1e6, roughness=rough)
    m.cache.rotor_schur = None
    assert np.abs(S1 - S0).max() <= 1e-12 * np.abs(S0).max()
    np.testing.assert_allclose(f1, f0, rtol=1e-12, atol=1e-15 * np.abs(f0).max())
    np.testing.assert_array_equal(st1.active, st0.active)
    np.testing.assert_allclose(st1.normal_force, st0.normal_force, rtol=1e-9, atol=1e-12 * st0.normal_force.max())


def _superlu_only(model, monkeypatch):
    """As on a machine without CHOLMOD: the pad order and the factorisation by SuperLU."""
    import oracle.fe.contact as C

    monkeypatch.setattr(C, "cholmod_available", lambda: False)
    model.cache.pad_elimination = None


def test_pad_condensation_by_cholmod_and_by_superlu_agree(small, monkeypatch):
    """The trailing block of CHOLMOD's LL^T (the kept block's diagonal added and taken off again)
    and of SuperLU's LU, each in its own fill-reducing order: the same condensed stiffness and
    load."""
    pytest.importorskip("sksparse.cholmod")
    import oracle.fe.contact as C

    model = small[0]
    K_lin = model.lining_stiffness(10.66e9, 2.99e9, 2.48e9)
    model.cache.pad_elimination = None
    S0, f0 = C.condensed_stiffness(model, lining=K_lin)
    _superlu_only(model, monkeypatch)
    S1, f1 = C.condensed_stiffness(model, lining=K_lin)
    model.cache.pad_elimination = None
    assert np.abs(S1 - S0).max() <= 1e-12 * np.abs(S0).max()
    assert np.abs(f1 - f0).max() <= 1e-12 * np.abs(f0).max()


def test_pad_condensation_by_trailing_block_falls_back_where_superlu_pivots(small, monkeypatch):
    """Where SuperLU leaves the diagonal (a permuted row order), the trailing block of the factors
    is not the Schur complement; the condensation then eliminates pad by pad as before: the same
    result either way."""
    import scipy.sparse.linalg as spla

    import oracle.fe.contact as C

    model = small[0]
    _superlu_only(model, monkeypatch)
    K_lin = model.lining_stiffness(10.66e9, 2.99e9, 2.48e9)
    S0, f0 = C.condensed_stiffness(model, lining=K_lin)
    real = spla.splu

    class Pivoted:
        def __init__(self, lu):
            self.solve, self.perm_c = lu.solve, lu.perm_c
            self.perm_r = np.roll(lu.perm_r, 1)

    monkeypatch.setattr(spla, "splu", lambda *a, **k: Pivoted(real(*a, **k)))
    S1, f1 = C.condensed_stiffness(model, lining=K_lin)
    model.cache.pad_elimination = None
    assert np.abs(S1 - S0).max() <= 1e-12 * np.abs(S0).max()
    assert np.abs(f1 - f0).max() <= 1e-12 * np.abs(f0).max()


def test_pad_condensation_by_cholmod_falls_back_where_it_permutes(small, monkeypatch):
    """Where CHOLMOD's factor is not in the given order (or the matrix not positive definite), the
    condensation eliminates pad by pad: the same result."""
    cm = pytest.importorskip("sksparse.cholmod")
    import oracle.fe.contact as C

    model = small[0]
    model.cache.pad_elimination = None
    K_lin = model.lining_stiffness(10.66e9, 2.99e9, 2.48e9)
    S0, f0 = C.condensed_stiffness(model, lining=K_lin)
    real = cm.cholesky

    class Permuted:
        def __init__(self, fac):
            self.L, self.solve_L = fac.L, fac.solve_L
            self.P = lambda: np.roll(fac.P(), 1)

    def indefinite(*a, **k):
        raise cm.CholmodNotPositiveDefiniteError("not positive definite")

    def only_the_pad_block(fake):  # the pad-by-pad elimination factorises with the real CHOLMOD
        return lambda *a, **k: fake(*a, **k) if k.get("ordering_method") == "natural" else real(*a, **k)

    fell_back = []
    schur = C._schur
    monkeypatch.setattr(C, "_schur", lambda *a, **k: fell_back.append(1) or schur(*a, **k))
    for i, fake in enumerate((lambda *a, **k: Permuted(real(*a, **k)), indefinite)):
        monkeypatch.setattr(cm, "cholesky", only_the_pad_block(fake))
        S1, f1 = C.condensed_stiffness(model, lining=K_lin)
        assert len(fell_back) == i + 1
        assert np.abs(S1 - S0).max() <= 1e-12 * np.abs(S0).max()
        assert np.abs(f1 - f0).max() <= 1e-12 * np.abs(f0).max()
    model.cache.pad_elimination = None


def test_rotor_condensation_by_one_factorisation_equals_the_elimination(small, monkeypatch):
    """The rotor block condensed by one CHOLMOD factorisation (pair DOFs last, the complement read off
    the trailing block) equals the interior's elimination with a solve per pair DOF; without
    CHOLMOD the elimination itself runs."""
    pytest.importorskip("sksparse.cholmod")
    import oracle.fe.contact as C

    model = small[0]
    b = C.static_blocks(model)
    rd = model.static_dofs[b.rotor]
    Kr = model.K_static_fixed.tocsr()[rd][:, rd]
    ref, _ = C._schur(Kr, b.rotor_pairs)
    calls = []
    schur = C._schur
    monkeypatch.setattr(C, "_schur", lambda *a, **k: calls.append(1) or schur(*a, **k))
    S1 = C._rotor_schur(Kr, b.rotor_pairs)
    assert calls == []
    assert np.abs(S1 - ref).max() <= 1e-12 * np.abs(ref).max()
    monkeypatch.setattr(C, "cholmod_available", lambda: False)
    S2 = C._rotor_schur(Kr, b.rotor_pairs)
    assert calls == [1]
    assert np.abs(S2 - ref).max() <= 1e-12 * np.abs(ref).max()


def test_active_set_solve_through_the_rotor_compliance_equals_the_coupled_system(setup):
    """Each active-set iteration solves the pad side only, the rotor eliminated through its
    compliance (contact springs in series with it): the converged forces equal those of the
    coupled pad-and-rotor system assembled on the same active set, to round-off."""
    from oracle.fe.contact import condensed_stiffness

    m, K, rough = setup
    st = solve_contact(m, K, pressure=1.2e6, roughness=rough)
    S, f = condensed_stiffness(m, K)
    nc, s, g = m.pairs.n, m.pairs.sign, st.gap
    kA = np.where(st.active, st.stiffness, 0.0)
    i = np.arange(nc)
    H = S.copy()
    H[i, i] += kA
    H[nc + i, nc + i] += kA
    H[i, nc + i] -= kA
    H[nc + i, i] -= kA
    rhs = 1.2e6 * f
    rhs[:nc] += kA * g * s
    rhs[nc:] -= kA * g * s
    u = np.linalg.solve(H, rhs)
    pen = s * (u[:nc] - u[nc:]) - g
    N = np.where(st.active, st.stiffness * pen, 0.0)
    assert np.array_equal(pen > 0, st.active)
    assert np.linalg.norm(N - st.normal_force) <= 1e-9 * np.linalg.norm(N)

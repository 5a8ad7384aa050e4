"""Eigenvalue sensitivities from left and right eigenvectors against closed forms and finite differences."""

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.cea.dense import dense_eigenpairs
from oracle.cea.sensitivity import eigenvalue_derivatives, left_eigenvector
from oracle.lumped.hoffmann import hoffmann_qep


def test_one_dof_oscillator_matches_the_closed_form_root_derivatives():
    m, c, k = 2.0, 0.3, 50.0
    M, C, K = (np.array([[v]]) for v in (m, c, k))
    lam, X = dense_eigenpairs(M, C, K)
    s = eigenvalue_derivatives(M, C, K, lam, X, {"k": (None, None, np.eye(1)), "c": (None, np.eye(1), None),
                                                  "m": (np.eye(1), None, None)})
    disc = np.sqrt(complex(c * c - 4 * m * k))
    for j, lj in enumerate(lam):
        sign = 1.0 if np.isclose(lj, (-c + disc) / (2 * m)) else -1.0
        root = sign * disc
        np.testing.assert_allclose(s.dlam["k"][j], -1.0 / root, rtol=1e-12)           # d/dk of (-c + root)/2m
        np.testing.assert_allclose(s.dlam["c"][j], (-1.0 + c / root) / (2 * m), rtol=1e-12)
        np.testing.assert_allclose(s.dlam["m"][j], -k / (m * root) - lj / m, rtol=1e-12)
    # d sigma / dc of the damped oscillator: sigma = -c / 2m, every root
    np.testing.assert_allclose(s.dsigma("c"), -1.0 / (2 * m), rtol=1e-12)


@pytest.mark.parametrize("damping", [(0.0, 0.0), (0.05, 0.02)])
def test_hoffmann_growth_rate_derivatives_match_central_differences(damping):
    c1, c2 = damping
    mu = 0.5  # above the undamped onset (0.2) of the default Hoffmann parameters: an unstable pair

    def eig(mu_, k11=1.0, c1_=c1):
        M, C, K = hoffmann_qep(mu_, k11=k11, c1=c1_, c2=c2)
        lam, X = dense_eigenpairs(M, C, K)
        order = np.argsort(-lam.real)
        return lam[order], X[:, order], (M, C, K)

    lam, X, (M, C, K) = eig(mu)
    dK_mu = np.array([[0.0, -1.0], [0.0, 0.0]])  # d/dmu of k12 - mu k3 (k3 = 1)
    dK_k11 = np.array([[1.0, 0.0], [0.0, 0.0]])
    dC_c1 = np.array([[1.0, 0.0], [0.0, 0.0]])
    s = eigenvalue_derivatives(M, C, K, lam, X, {"mu": (None, None, dK_mu), "k11": (None, None, dK_k11),
                                                  "c1": (None, dC_c1, None)})
    h = 1e-6
    for name, up, dn in (("mu", eig(mu + h)[0], eig(mu - h)[0]),
                         ("k11", eig(mu, k11=1.0 + h)[0], eig(mu, k11=1.0 - h)[0]),
                         ("c1", eig(mu, c1_=c1 + h)[0], eig(mu, c1_=c1 - h)[0])):
        fd = (up - dn) / (2 * h)
        np.testing.assert_allclose(s.dlam[name], fd, rtol=1e-6, atol=1e-8, err_msg=name)
    assert lam[0].real > 0 and s.dsigma("mu")[0] > 0  # more friction, faster growth of the unstable mode
    assert np.all(s.conditioning > 1e-3)


def test_the_conditioning_vanishes_at_the_undamped_merging_point():
    k11, k12, k21, k22, k3 = 1.0, 0.1, 0.1, 1.2, 1.0
    mu_c = ((k11 - k22) ** 2 + 4 * k12 * k21) / (4 * k21 * k3)
    far = hoffmann_qep(mu_c + 0.2)
    near = hoffmann_qep(mu_c + 1e-8)
    c_far = eigenvalue_derivatives(*far, *dense_eigenpairs(*far), {}).conditioning
    c_near = eigenvalue_derivatives(*near, *dense_eigenpairs(*near), {}).conditioning
    assert np.all(c_near < 1e-2 * c_far.min())


def test_sparse_and_dense_paths_agree_and_the_left_vector_is_a_left_null_vector():
    rng = np.random.default_rng(4)
    n = 30
    A = rng.standard_normal((n, n))
    K = A @ A.T + n * np.eye(n)
    K[0, 5] += 3.0  # a non-symmetric (friction-like) entry
    M = np.diag(1.0 + rng.random(n))
    C = 0.01 * np.eye(n)
    lam, X = dense_eigenpairs(M, C, K)
    dK = sp.random(n, n, density=0.1, random_state=1).toarray()
    dense = eigenvalue_derivatives(M, C, K, lam[:6], X[:, :6], {"p": (None, None, dK)})
    sparse = eigenvalue_derivatives(sp.csr_matrix(M), sp.csr_matrix(C), sp.csr_matrix(K), lam[:6], X[:, :6],
                                    {"p": (None, None, sp.csr_matrix(dK))})
    np.testing.assert_allclose(sparse.dlam["p"], dense.dlam["p"], rtol=1e-9)
    y = left_eigenvector(M, C, K, lam[0], X[:, 0])
    P = lam[0] ** 2 * M + lam[0] * C + K
    assert np.linalg.norm(y.conj() @ P) < 1e-9 * np.linalg.norm(P)


def test_a_derivative_of_the_wrong_shape_is_refused():
    M, C, K = hoffmann_qep(0.5)
    lam, X = dense_eigenpairs(M, C, K)
    with pytest.raises(ValueError, match=r"derivatives\['p'\] dK has shape \(3, 3\), expected \(2, 2\)"):
        eigenvalue_derivatives(M, C, K, lam, X, {"p": (None, None, np.eye(3))})

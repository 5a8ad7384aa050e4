"""The out-of-core basis held as its factors: products, rows, the formed array, files, pickles."""

import pickle

import numpy as np
import pytest

from oracle.fe.block_file import BlockFile
from oracle.fe.combined_basis import CombinedBasis


@pytest.fixture
def parts(tmp_path):
    rng = np.random.default_rng(7)
    n, m, c, N = 1003, 5, 17, 19
    Phi, A, B = rng.standard_normal((n, m)), rng.standard_normal((m, N)), rng.standard_normal((c, N))
    S = rng.standard_normal((n, c))
    f = BlockFile(n, c, 128, str(tmp_path))  # 8 blocks, the last of 107 rows
    f.write_columns(0, S[:, :9])
    f.write_columns(9, S[:, 9:])
    return CombinedBasis(Phi, A, f, B), Phi @ A + S @ B


def test_products_and_rows_equal_the_formed_basis(parts):
    T, ref = parts
    rng = np.random.default_rng(1)
    assert T.shape == ref.shape and len(T) == ref.shape[0]
    a = rng.standard_normal((ref.shape[1], 3))
    np.testing.assert_allclose(T @ a, ref @ a, rtol=0, atol=1e-12)
    np.testing.assert_allclose(T @ a[:, 0], ref @ a[:, 0], rtol=0, atol=1e-12)
    rows = np.array([1002, 0, 127, 128, 129, 500, 0])  # across blocks, unsorted, repeated
    np.testing.assert_allclose(T[rows], ref[rows], rtol=0, atol=1e-12)
    np.testing.assert_allclose(T[5], ref[5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(T[100:300], ref[100:300], rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(T), ref, rtol=0, atol=1e-12)


def test_written_file_and_pickle_hold_the_formed_basis(parts, tmp_path):
    T, ref = parts
    T.write_npy(tmp_path / "T.npy")
    back = np.load(tmp_path / "T.npy", mmap_mode="r")
    assert back.shape == ref.shape and back.flags.f_contiguous
    np.testing.assert_allclose(back, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(pickle.loads(pickle.dumps(T)), ref, rtol=0, atol=1e-12)


def test_bad_shapes_refused(parts):
    T, ref = parts
    with pytest.raises(ValueError, match=r"times an array of shape \(18, 2\)"):
        T @ np.zeros((18, 2))
    with pytest.raises(TypeError, match="rows only"):
        T[0, 1]
    with pytest.raises(ValueError, match="expected Phi"):
        CombinedBasis(T.Phi, T.A[:, :3], T.S, T.B)

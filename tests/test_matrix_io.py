"""Matrix files (oracle/matrix_io.py)."""

import gzip
import math

import numpy as np
import pytest
import scipy.io as sio
import scipy.sparse as sp

from oracle.matrix_io import MatrixInputError, read_matrix, write_matrix

FORMATS = [".mtx", ".mtx.gz", ".npz", ".mat"]


def _random_sparse(n=7, seed=0):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.4, random_state=rng, format="csr")
    A.data = rng.standard_normal(A.nnz) * 10.0 ** rng.integers(-8, 9, A.nnz)  # wide dynamic range
    return A


@pytest.mark.parametrize("suffix", FORMATS)
def test_round_trip_is_bit_exact(tmp_path, suffix):
    A = _random_sparse()
    path = write_matrix(tmp_path / f"A{suffix}", A)
    B = read_matrix(path)
    assert isinstance(B, sp.csr_matrix) and B.dtype == np.float64
    assert B.shape == A.shape
    # 17 significant digits in Matrix Market and binary elsewhere: no rounding at all
    assert abs(B - A).max() == 0.0


def test_dense_inputs_become_sparse(tmp_path):
    D = np.arange(9.0).reshape(3, 3) - 4.0
    sio.mmwrite(str(tmp_path / "d.mtx"), D)  # Matrix Market 'array' format
    sio.savemat(str(tmp_path / "d.mat"), {"D": D, "W": np.array([[2 * math.pi]])})
    sio.mmwrite(str(tmp_path / "i.mtx"), sp.coo_matrix(np.eye(3, dtype=int) * 3))  # integer field
    np.testing.assert_array_equal(read_matrix(tmp_path / "d.mtx").toarray(), D)
    # the 1 x 1 scalar W beside the matrix is not counted as a second matrix
    np.testing.assert_array_equal(read_matrix(tmp_path / "d.mat").toarray(), D)
    np.testing.assert_array_equal(read_matrix(tmp_path / "i.mtx").toarray(), 3 * np.eye(3))


def test_upper_case_and_gzip_written_by_others(tmp_path):
    A = _random_sparse(5, seed=3)
    sio.mmwrite(str(tmp_path / "plain.mtx"), A)
    with open(tmp_path / "plain.mtx", "rb") as src, gzip.open(tmp_path / "K.MTX.GZ", "wb") as dst:
        dst.write(src.read())
    np.testing.assert_allclose(read_matrix(tmp_path / "K.MTX.GZ").toarray(), A.toarray(), rtol=1e-15)


def _message(exc_info) -> str:
    return str(exc_info.value)


def test_missing_file_and_unknown_format(tmp_path):
    with pytest.raises(MatrixInputError) as e:
        read_matrix(tmp_path / "nope.mtx")
    assert "nope.mtx" in _message(e) and "not found" in _message(e)
    (tmp_path / "K.txt").write_text("1 2\n3 4\n")
    with pytest.raises(MatrixInputError) as e:
        read_matrix(tmp_path / "K.txt")
    assert all(word in _message(e) for word in ("K.txt", ".mtx", ".npz", ".mat"))
    with pytest.raises(MatrixInputError, match="directory"):
        (tmp_path / "dir.mtx").mkdir()
        read_matrix(tmp_path / "dir.mtx")


@pytest.mark.parametrize("suffix", [".mtx", ".npz", ".mat"])
def test_non_square_nan_inf_rejected(tmp_path, suffix):
    def save(name, A):
        path = tmp_path / f"{name}{suffix}"
        if suffix == ".mtx":
            sio.mmwrite(str(path), sp.coo_matrix(A))
        elif suffix == ".npz":
            sp.save_npz(path, sp.csr_matrix(A))
        else:
            sio.savemat(str(path), {"A": sp.csc_matrix(A)})
        return path

    with pytest.raises(MatrixInputError) as e:
        read_matrix(save("rect", np.ones((3, 4))))
    assert f"rect{suffix}" in _message(e) and "3 x 4" in _message(e) and "square" in _message(e)
    A = np.eye(3)
    A[2, 1] = np.nan
    with pytest.raises(MatrixInputError) as e:
        read_matrix(save("nan", A))
    assert f"nan{suffix}" in _message(e) and "row 2, column 1" in _message(e) and "finite" in _message(e)
    A[2, 1] = -np.inf
    with pytest.raises(MatrixInputError, match="1 NaN or infinite"):
        read_matrix(save("inf", A))


@pytest.mark.parametrize("suffix", [".mtx", ".npz", ".mat"])
def test_complex_rejected(tmp_path, suffix):
    A = sp.csr_matrix(np.eye(2) * (1 + 1j))
    path = tmp_path / f"z{suffix}"
    if suffix == ".mtx":
        sio.mmwrite(str(path), A)
    elif suffix == ".npz":
        sp.save_npz(path, A)
    else:
        sio.savemat(str(path), {"Z": A})
    with pytest.raises(MatrixInputError) as e:
        read_matrix(path)
    assert f"z{suffix}" in _message(e) and "complex" in _message(e) and "real" in _message(e)


def test_mat_needs_exactly_one_matrix(tmp_path):
    sio.savemat(str(tmp_path / "two.mat"), {"K1": sp.eye(3, format="csc"), "K2": np.eye(3)})
    with pytest.raises(MatrixInputError) as e:
        read_matrix(tmp_path / "two.mat")
    assert "two.mat" in _message(e) and "found 2" in _message(e)
    assert "K1" in _message(e) and "K2" in _message(e)
    sio.savemat(str(tmp_path / "none.mat"), {"name": "brake"})
    with pytest.raises(MatrixInputError) as e:
        read_matrix(tmp_path / "none.mat")
    assert "found 0" in _message(e) and "name" in _message(e)


def test_corrupt_files(tmp_path):
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    (tmp_path / "bad.mat").write_bytes(b"\x00" * 10)
    (tmp_path / "bad.mtx").write_text("hello\n")
    np.savez(tmp_path / "plain.npz", a=np.eye(2))  # np.savez, not scipy.sparse.save_npz
    for name in ("bad.npz", "bad.mat", "bad.mtx", "plain.npz"):
        with pytest.raises(MatrixInputError) as e:
            read_matrix(tmp_path / name)
        assert name in _message(e)


def test_write_matrix_validates(tmp_path):
    with pytest.raises(MatrixInputError, match="square"):
        write_matrix(tmp_path / "r.mtx", np.ones((2, 3)))
    with pytest.raises(MatrixInputError, match="unknown matrix format"):
        write_matrix(tmp_path / "r.csv", np.eye(2))

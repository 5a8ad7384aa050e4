"""Matrix files, FILE[:SCALE] terms and their sums (oracle/matrix_io.py)."""

import gzip
import math

import numpy as np
import pytest
import scipy.io as sio
import scipy.sparse as sp

from oracle.matrix_io import (
    MatrixInputError,
    MatrixTerm,
    parse_scale,
    parse_term,
    read_matrix,
    sum_terms,
    write_matrix,
)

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


# --- scales and terms --------------------------------------------------------------------------
@pytest.mark.parametrize(
    "text, value",
    [
        ("2", 2.0),
        ("-3e2", -300.0),
        ("(2*pi)**2", (2 * math.pi) ** 2),
        ("1/(2*pi)", 1 / (2 * math.pi)),
        ("2*pi", 2 * math.pi),
        ("+1 - 2**-1", 0.5),
        (" 2 ** 3 ** 2 ", 512.0),  # right-associative, as in Python
    ],
)
def test_parse_scale_values(text, value):
    assert parse_scale(text) == value


@pytest.mark.parametrize(
    "text", ["", "x", "e", "exp(1)", "__import__('os')", "pi.real", "1j", "True", "(-1)**0.5",
             "1/0", "10**10**10", "[1]", "lambda: 1", "2 if 1 else 3", "1,2"]
)
def test_parse_scale_rejects(text):
    with pytest.raises(ValueError):
        parse_scale(text)


def test_parse_term_splits_on_last_colon_only_for_a_scale(tmp_path):
    assert parse_term("K.mtx") == MatrixTerm("K.mtx", 1.0, "K.mtx")
    t = parse_term("BWLL00.mat:(2*pi)**2")
    assert t.path.name == "BWLL00.mat" and t.scale == (2 * math.pi) ** 2
    t = parse_term("run:3/K.npz:1/2")  # a colon in the directory name
    assert str(t.path) == "run:3/K.npz" and t.scale == 0.5
    t = parse_term("run:3/K.npz")  # the tail 3/K.npz is not a scale: the whole text is the path
    assert str(t.path) == "run:3/K.npz" and t.scale == 1.0
    assert parse_term(("K.mtx", 4)).scale == 4.0
    assert parse_term(tmp_path / "a:2.mtx").path == tmp_path / "a:2.mtx"


def test_parse_term_reports_a_bad_scale_on_an_existing_file(tmp_path):
    write_matrix(tmp_path / "K.npz", np.eye(2))
    with pytest.raises(MatrixInputError) as e:
        parse_term(f"{tmp_path}/K.npz:2*W")
    assert "K.npz:2*W" in _message(e) and "scale" in _message(e)


def test_sum_terms_values_and_single_read(tmp_path):
    A, B = _random_sparse(6, 1), _random_sparse(6, 2)
    write_matrix(tmp_path / "A.mtx", A)
    write_matrix(tmp_path / "B.npz", B)
    calls = []

    def counting_read(path):
        calls.append(path.name)
        return read_matrix(path)

    S = sum_terms([f"{tmp_path}/A.mtx:(2*pi)**2", f"{tmp_path}/B.npz:-1/2", (tmp_path / "A.mtx", 1.0)],
                  read=counting_read)
    np.testing.assert_allclose(S.toarray(), ((2 * math.pi) ** 2 + 1) * A.toarray() - 0.5 * B.toarray(),
                               rtol=1e-14, atol=1e-14 * abs(A).max())
    assert calls == ["A.mtx", "B.npz", "A.mtx"]  # sum_terms itself does not cache; readers may


def test_sum_terms_mismatched_sizes_name_both(tmp_path):
    write_matrix(tmp_path / "K3.mtx", np.eye(3))
    write_matrix(tmp_path / "K4.npz", np.eye(4))
    with pytest.raises(MatrixInputError) as e:
        sum_terms([tmp_path / "K3.mtx", f"{tmp_path}/K4.npz:2"])
    msg = _message(e)
    assert "K3.mtx" in msg and "K4.npz" in msg and "3 x 3" in msg and "4 x 4" in msg
    with pytest.raises(MatrixInputError, match="at least one"):
        sum_terms([])


def test_write_matrix_validates(tmp_path):
    with pytest.raises(MatrixInputError, match="square"):
        write_matrix(tmp_path / "r.mtx", np.ones((2, 3)))
    with pytest.raises(MatrixInputError, match="unknown matrix format"):
        write_matrix(tmp_path / "r.csv", np.eye(2))

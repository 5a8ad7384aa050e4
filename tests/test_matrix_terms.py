"""FILE[:SCALE] terms and their sums (uqbrake/oracles/matrix_terms.py)."""

import math

import numpy as np
import pytest
import scipy.sparse as sp

from oracle.matrix_io import MatrixInputError, read_matrix, write_matrix
from uqbrake.oracles.matrix_cea import matrix_cea
from uqbrake.oracles.matrix_terms import MatrixTerm, parse_term, sum_terms


def _random_sparse(n=7, seed=0):
    rng = np.random.default_rng(seed)
    A = sp.random(n, n, density=0.4, random_state=rng, format="csr")
    A.data = rng.standard_normal(A.nnz) * 10.0 ** rng.integers(-8, 9, A.nnz)  # wide dynamic range
    return A


def _message(exc_info) -> str:
    return str(exc_info.value)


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
        ("e", math.e),
        ("exp(1)", math.exp(1.0)),
        ("sqrt(2)/2", math.sqrt(2.0) / 2),
    ],
)
def test_term_scales_are_constant_expressions(text, value):
    t = parse_term(f"K.mtx:{text}")
    assert str(t.path) == "K.mtx" and t.scale == value and t.text == f"K.mtx:{text}"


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
    for bad in ("2*W", "open('x')", "1/0"):
        with pytest.raises(MatrixInputError) as e:
            parse_term(f"{tmp_path}/K.npz:{bad}")
        assert f"K.npz:{bad}" in _message(e) and "scale" in _message(e) and "sqrt" in _message(e)


def test_a_missing_file_with_a_colon_says_what_a_scale_may_be(tmp_path):
    write_matrix(tmp_path / "M.npz", np.eye(2))
    with pytest.raises(MatrixInputError) as e:
        matrix_cea(tmp_path / "M.npz", [f"{tmp_path}/nope.npz:W"], method="dense")
    assert "nope.npz:W: not found" in _message(e) and "a scale after ':' must be" in _message(e)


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


def test_nothing_in_oracle_parses_terms():
    # the term syntax is the workflow's (one expression language in uqbrake.inputs.expressions)
    import oracle.matrix_io as mio

    assert not {"parse_term", "parse_scale", "sum_terms", "MatrixTerm"} & set(dir(mio))

"""FE model files (oracle/formats/): round trips, DOF alignment, sniffing, errors."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from oracle.formats.abaqus_inp import read_abaqus_inp, write_abaqus_inp
from oracle.formats.abaqus_matrix import read_abaqus_matrices, read_abaqus_matrix, write_abaqus_matrix
from oracle.formats.errors import FormatError
from oracle.formats.nastran_bdf import read_nastran_grids, write_nastran_grids
from oracle.formats.nastran_dmig import read_dmig, write_dmig
from oracle.formats.nastran_op4 import read_op4, write_op4
from oracle.formats.nodes import NodeTable
from oracle.formats.sniff import sniff_format
from oracle.matrix_io import MatrixInputError, matrix_header, read_matrix


def _dofs(n_nodes, per_node=3, first=1):
    nodes = np.repeat(np.arange(first, first + n_nodes) * 10, per_node)  # labels 10, 20, ... not 0-based
    return np.column_stack([nodes, np.tile(np.arange(1, per_node + 1), n_nodes)]).astype(np.int64)


def _matrices(n=12, seed=7):
    """A random sparse symmetric and an unsymmetric matrix with a wide dynamic range."""
    rng = np.random.default_rng(seed)
    R = sp.random(n, n, density=0.3, random_state=rng, format="csr")
    R.data = rng.standard_normal(R.nnz) * 10.0 ** rng.integers(-6, 7, R.nnz)
    S = (R + R.T + sp.diags(rng.uniform(1, 2, n))).tocsr()
    U = (R + sp.diags(rng.uniform(1, 2, n))).tocsr()
    assert (S != S.T).nnz == 0 and (U != U.T).nnz > 0
    return S, U


def _same(A, B, rtol=0.0):
    assert A.shape == B.shape
    assert abs(sp.csr_matrix(A) - sp.csr_matrix(B)).max() <= rtol * abs(A).max()


# --------------------------------------------------------------------------------------------
# ABAQUS matrices
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("fmt", ["matrix input", "coordinate"])
def test_abaqus_round_trip_is_exact(tmp_path, fmt):
    S, U = _matrices()
    dofs = _dofs(4)
    for A, tri in ((S, True), (U, False)):
        path = write_abaqus_matrix(tmp_path / "A.mtx", A, dofs, format=fmt, symmetric_triangle=tri)
        read = read_abaqus_matrix(path)
        _same(A, read.matrix)  # %.16e: 17 significant digits, exact
        assert read.symmetric_triangle is tri and read.format == fmt
        if fmt == "matrix input":
            np.testing.assert_array_equal(read.dofs, dofs)
        else:
            assert read.dofs is None


def test_abaqus_symmetric_writes_lower_triangle_and_reader_takes_upper(tmp_path):
    S, _ = _matrices()
    dofs = _dofs(4)
    path = write_abaqus_matrix(tmp_path / "S.mtx", S, dofs)
    rows = np.loadtxt(path, delimiter=",")
    key = rows[:, 0] * 10 + rows[:, 1], rows[:, 2] * 10 + rows[:, 3]
    assert (key[0] >= key[1]).all() and len(rows) == sp.tril(S).nnz
    upper = tmp_path / "upper.mtx"
    mirrored = [f"{int(c)},{int(d)}, {int(a)},{int(b)}, {float(v)!r}\n" for a, b, c, d, v in rows]
    upper.write_text("".join(mirrored))  # the same entries as the upper triangle
    _same(S, read_abaqus_matrix(upper).matrix)
    with pytest.raises(FormatError, match="not symmetric"):
        write_abaqus_matrix(tmp_path / "U.mtx", _matrices()[1], dofs)


def test_abaqus_symmetric_false_and_true(tmp_path):
    (tmp_path / "t.mtx").write_text("1,1, 1,1, 2.0\n1,1, 2,1, 0.5\n2,1, 2,1, 3.0\n")
    np.testing.assert_array_equal(read_abaqus_matrix(tmp_path / "t.mtx").matrix.toarray(), [[2, .5], [.5, 3]])
    np.testing.assert_array_equal(read_abaqus_matrix(tmp_path / "t.mtx", symmetric=False).matrix.toarray(),
                                  [[2, .5], [0, 3]])
    (tmp_path / "u.mtx").write_text("1,1, 2,1, 0.5\n2,1, 1,1, 0.25\n")
    np.testing.assert_array_equal(read_abaqus_matrix(tmp_path / "u.mtx").matrix.toarray(), [[0, .5], [.25, 0]])
    with pytest.raises(FormatError, match=r"u\.mtx.*differ"):
        read_abaqus_matrix(tmp_path / "u.mtx", symmetric=True)


def _chain(n, k=3.0e5, m=0.25):
    """Fixed-fixed spring-mass chain: K tridiagonal (2k, -k), M = m I."""
    K = sp.diags([-k * np.ones(n - 1), 2 * k * np.ones(n), -k * np.ones(n - 1)], [-1, 0, 1], format="csr")
    omega = 2 * np.sqrt(k / m) * np.sin(np.arange(1, n + 1) * np.pi / (2 * (n + 1)))
    return sp.identity(n, format="csr") * m, K, omega


def test_chain_eigenvalues_survive_abaqus_export(tmp_path):
    n = 9
    M, K, omega = _chain(n)
    dofs = np.column_stack([np.arange(101, 101 + n)[::-1], np.full(n, 1)])  # labels in reverse order
    write_abaqus_matrix(tmp_path / "job_MASS1.mtx", M, dofs)
    write_abaqus_matrix(tmp_path / "job_STIF1.mtx", K, dofs)
    (Mr, Kr), read_dofs = read_abaqus_matrices([tmp_path / "job_MASS1.mtx", tmp_path / "job_STIF1.mtx"])
    np.testing.assert_array_equal(read_dofs[:, 0], np.sort(dofs[:, 0]))  # ascending node labels
    w = np.sqrt(sla.eigh(Kr.toarray(), Mr.toarray(), eigvals_only=True))
    np.testing.assert_allclose(w, omega, rtol=1e-12)
    np.testing.assert_allclose(w, np.sqrt(sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)), rtol=1e-14)


def test_mismatched_dof_sets_aligned_by_union(tmp_path):
    (tmp_path / "M.mtx").write_text("1,1, 1,1, 1.0\n2,1, 2,1, 2.0\n")  # mass at nodes 1, 2
    (tmp_path / "K.mtx").write_text("2,1, 2,1, 5.0\n3,2, 2,1, -1.0\n3,2, 3,2, 7.0\n")  # stiffness at 2, 3
    (M, K), dofs = read_abaqus_matrices([tmp_path / "M.mtx", tmp_path / "K.mtx"])
    np.testing.assert_array_equal(dofs, [[1, 1], [2, 1], [3, 2]])
    np.testing.assert_array_equal(M.toarray(), np.diag([1.0, 2.0, 0.0]))
    np.testing.assert_array_equal(K.toarray(), [[0, 0, 0], [0, 5, -1], [0, -1, 7]])


def test_negative_node_labels_kept_apart(tmp_path):
    (tmp_path / "K.mtx").write_text("1,1, 1,1, 4.0\n-5,1, 1,1, 1.0\n-5,1, -5,1, 0.0\n2,3, 1,1, -2.0\n2,3, 2,3, 6.0\n")
    read = read_abaqus_matrix(tmp_path / "K.mtx")
    np.testing.assert_array_equal(read.internal_dofs, [[-5, 1]])
    np.testing.assert_array_equal(read.dofs, [[1, 1], [2, 3]])
    np.testing.assert_array_equal(read.matrix.toarray(), [[4, -2], [-2, 6]])
    full = read_abaqus_matrix(tmp_path / "K.mtx", keep_internal=True)
    np.testing.assert_array_equal(full.dofs, [[-5, 1], [1, 1], [2, 3]])
    np.testing.assert_array_equal(full.matrix.toarray(), [[0, 1, 0], [1, 4, -2], [0, -2, 6]])


def test_abaqus_malformed_lines_name_file_and_line(tmp_path):
    cases = {"fields.mtx": "1,1, 1,1, 2.0\n\n1,1, 2.0\n", "value.mtx": "** comment\n1,1, 1,1, 2.0x\n",
             "index.mtx": "1,1, 1,a, 2.0\n", "twice.mtx": "1,1, 1,1, 2.0\n1,1, 1,1, 3.0\n"}
    expected = {"fields.mtx": ":3: 3 fields; expected 5", "value.mtx": ":2: value '2.0x'",
                "index.mtx": ":1: non-integer", "twice.mtx": "given twice"}
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(FormatError) as e:
            read_abaqus_matrix(tmp_path / name)
        message = str(e.value)
        assert name in message and expected[name] in message and "\n" not in message


# --------------------------------------------------------------------------------------------
# NASTRAN DMIG and OP4
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("style, rtol", [("free", 0.0), ("large", 1e-9), ("small", 1e-3)])
def test_dmig_round_trip(tmp_path, style, rtol):
    S, U = _matrices()
    dofs = _dofs(2, per_node=6)
    dofs[-1] = [99, 0]  # a scalar point, component 0
    path = write_dmig(tmp_path / "kaa.bdf", {"KAAX": S, "KFRIC": U}, dofs, style=style)
    read = read_dmig(path)
    assert list(read) == ["KAAX", "KFRIC"]
    assert (read["KAAX"].form, read["KAAX"].symmetric_triangle) == (6, True)
    assert (read["KFRIC"].form, read["KFRIC"].symmetric_triangle) == (1, False)
    for name, A in (("KAAX", S), ("KFRIC", U)):
        np.testing.assert_array_equal(read[name].dofs, dofs)
        B = read[name].matrix
        # entries to the digits the field holds, relative to each entry
        np.testing.assert_allclose(B[A.nonzero()].A1, A[A.nonzero()].A1, rtol=rtol, atol=0)
        assert B.nnz == A.nnz
    with pytest.raises(MatrixInputError, match="2 DMIG matrices"):
        read_matrix(path)
    _same(S, read_matrix(path, name="kaax"), rtol)


def test_dmig_written_by_hand_small_and_free_field(tmp_path):
    text = ("$ stiffness of two grids\n"
            "DMIG    KAAX    0       6       2\n"
            "DMIG    KAAX    1       3               1       3       1.5+3\n"
            "+       2       3       -5.-1\n"
            "DMIG,KAAX,2,3,,2,3,2.5D3\n")
    (tmp_path / "k.dat").write_text(text)
    read = read_dmig(tmp_path / "k.dat")["KAAX"]
    np.testing.assert_array_equal(read.dofs, [[1, 3], [2, 3]])
    np.testing.assert_array_equal(read.matrix.toarray(), [[1500, -0.5], [-0.5, 2500]])
    assert sniff_format(tmp_path / "k.dat") == "dmig"
    (tmp_path / "bad.dat").write_text("DMIG,K,0,6,2\nDMIG,K,1,3,,1,3,one\n")
    with pytest.raises(FormatError, match=r"bad\.dat:2: value A 'one'; expected a real number"):
        read_dmig(tmp_path / "bad.dat")
    (tmp_path / "rect.dat").write_text("DMIG,K,0,2,2\n")
    with pytest.raises(FormatError, match=r"rect\.dat:1: .*form 2; expected 1 \(square\) or 6"):
        read_dmig(tmp_path / "rect.dat")


def test_op4_round_trip_is_exact(tmp_path):
    S, U = _matrices()
    U = U.tolil()
    U[3, 4] = -1.0e-200  # a three-digit exponent of a negative number
    U[0, 1] = 3.0e150
    U = U.tocsr()
    R = sp.random(5, 3, density=0.5, random_state=np.random.default_rng(1), format="csr")
    path = write_op4(tmp_path / "m.op4", {"KAA": S, "KFR": U, "RECT": R})
    read = read_op4(path)
    assert list(read) == ["KAA", "KFR", "RECT"]
    for name, A in (("KAA", S), ("KFR", U), ("RECT", R)):
        _same(A, read[name])
    assert read["KFR"][3, 4] == -1.0e-200
    assert sniff_format(path) == "op4"
    assert matrix_header(path, name="KAA").shape == S.shape
    _same(U, read_matrix(path, name="kfr"))


def test_op4_errors(tmp_path):
    path = write_op4(tmp_path / "m.op4", {"K": np.eye(2)})
    lines = path.read_text().splitlines()
    (tmp_path / "cut.op4").write_text("\n".join(lines[:3]) + "\n")
    with pytest.raises(FormatError, match=r"cut\.op4: ends inside matrix K"):
        read_op4(tmp_path / "cut.op4")
    (tmp_path / "big.op4").write_text(lines[0].replace("       2       2", "       2      -2", 1) + "\n")
    with pytest.raises(FormatError, match=r"big\.op4:1: K: BIGMAT"):
        read_op4(tmp_path / "big.op4")


# --------------------------------------------------------------------------------------------
# sniffing in read_matrix
# --------------------------------------------------------------------------------------------
def test_read_matrix_sniffs_abaqus_mtx(tmp_path):
    S, U = _matrices()
    write_abaqus_matrix(tmp_path / "job_STIF1.mtx", S, _dofs(4))
    write_abaqus_matrix(tmp_path / "job_FRIC1.mtx", U, format="coordinate", symmetric_triangle=False)
    assert sniff_format(tmp_path / "job_STIF1.mtx") == "abaqus matrix input"
    assert sniff_format(tmp_path / "job_FRIC1.mtx") == "abaqus coordinate"
    _same(S, read_matrix(tmp_path / "job_STIF1.mtx"))
    _same(U, read_matrix(tmp_path / "job_FRIC1.mtx"))
    header = matrix_header(tmp_path / "job_STIF1.mtx")
    assert header.shape == S.shape and header.format == "abaqus matrix input"
    (tmp_path / "bad_STIF1.mtx").write_text("1,1, 1,1, 2.0\n1,1, 2,1\n")
    with pytest.raises(MatrixInputError, match=r"bad_STIF1\.mtx:2: 4 fields"):
        read_matrix(tmp_path / "bad_STIF1.mtx")


# --------------------------------------------------------------------------------------------
# node tables
# --------------------------------------------------------------------------------------------
def _nodes():
    rng = np.random.default_rng(3)
    ids = np.array([7, 3, 1001, 12, 5], dtype=np.int64)
    return NodeTable(ids, rng.standard_normal((5, 3)) * 100.0, {"PAD": np.array([3, 7]), "ALL": np.sort(ids)},
                     {})


def test_abaqus_inp_round_trip_keeps_node_ids(tmp_path):
    nodes = _nodes()
    elements = {"QUADS": ("S4", np.array([1, 2]), np.array([[7, 3, 1001, 12], [3, 1001, 12, 5]]))}
    path = write_abaqus_inp(tmp_path / "brake.inp", nodes, {"EDGE": [12, 5]}, elements)
    read = read_abaqus_inp(path)
    np.testing.assert_array_equal(read.ids, nodes.ids)
    np.testing.assert_array_equal(read.xyz, nodes.xyz)  # repr: exact
    assert set(read.node_sets) == {"PAD", "ALL", "EDGE"}
    np.testing.assert_array_equal(read.node_sets["EDGE"], [5, 12])
    np.testing.assert_array_equal(read.element_sets["QUADS"], [1, 2])
    np.testing.assert_array_equal(read.coordinates([1001, 7]), nodes.xyz[[2, 0]])


def test_abaqus_inp_generate_include_and_errors(tmp_path):
    (tmp_path / "nodes.inp").write_text("*Node, nset=N\n10, 0., 0., 0.\n20, 1., 0.\n30, 2., 0., 1.5\n")
    (tmp_path / "main.inp").write_text("** model\n*INCLUDE, INPUT=nodes.inp\n*Nset, nset=gen, generate\n10, 30, 10\n"
                                       "*NSET, NSET=both\ngen, 20\n*Elset, elset=E, GENERATE\n1, 7, 3\n")
    read = read_abaqus_inp(tmp_path / "main.inp")
    np.testing.assert_array_equal(read.xyz[1], [1.0, 0.0, 0.0])
    np.testing.assert_array_equal(read.node_sets["GEN"], [10, 20, 30])
    np.testing.assert_array_equal(read.node_sets["BOTH"], [10, 20, 30])
    np.testing.assert_array_equal(read.node_sets["N"], [10, 20, 30])
    np.testing.assert_array_equal(read.element_sets["E"], [1, 4, 7])
    (tmp_path / "dup.inp").write_text("*NODE\n1, 0, 0, 0\n1, 1, 0, 0\n")
    with pytest.raises(FormatError, match=r"dup\.inp: node id 1 defined 2 times"):
        read_abaqus_inp(tmp_path / "dup.inp")
    (tmp_path / "bad.inp").write_text("*NODE\n1, 0, 0, 0\n2, 1, x, 0\n")
    with pytest.raises(FormatError, match=r"bad\.inp:3: node line"):
        read_abaqus_inp(tmp_path / "bad.inp")


@pytest.mark.parametrize("style, rtol", [("free", 0.0), ("large", 1e-10), ("small", 1e-4)])
def test_nastran_grids_round_trip(tmp_path, style, rtol):
    nodes = _nodes()
    path = write_nastran_grids(tmp_path / "g.bdf", nodes, {"12": [3, 7, 1001]}, style=style)
    read = read_nastran_grids(path)
    np.testing.assert_array_equal(read.ids, nodes.ids)
    np.testing.assert_allclose(read.xyz, nodes.xyz, rtol=rtol, atol=0)
    np.testing.assert_array_equal(read.node_sets["12"], [3, 7, 1001])


def test_nastran_grids_by_hand_and_cp_refused(tmp_path):
    (tmp_path / "m.bdf").write_text("SOL 103\nCEND\nBEGIN BULK\n"
                                    f"{'GRID':<8}{'1':>8}{'':8}{'1.':>8}{'2.5':>8}{'-3.':>8}\n"
                                    "GRID,2,0,1.5-2,,4.\nSET1,5,1,THRU,2\nSPOINT,99\nENDDATA\nGRID,3,,9.,9.,9.\n")
    read = read_nastran_grids(tmp_path / "m.bdf")
    np.testing.assert_array_equal(read.ids, [1, 2])
    np.testing.assert_array_equal(read.xyz, [[1.0, 2.5, -3.0], [0.015, 0.0, 4.0]])
    np.testing.assert_array_equal(read.node_sets["5"], [1, 2])
    np.testing.assert_array_equal(read.node_sets["SPOINT"], [99])
    (tmp_path / "cp.bdf").write_text("GRID,1,0,0.,0.,0.\nGRID,2,3,0.,0.,0.\n")
    with pytest.raises(FormatError, match=r"cp\.bdf:2: GRID 2 in coordinate system CP=3"):
        read_nastran_grids(tmp_path / "cp.bdf")

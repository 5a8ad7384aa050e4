"""``uqbrake cea`` in-process on tiny systems with closed-form eigenvalues, and each bad input.

The 4-DOF test system is block diagonal:

* DOFs 0, 1: decoupled damped oscillators :math:`m\\ddot x + c\\dot x + kx = 0`, whose eigenvalues
  are :math:`\\lambda = -c/2m \\pm i\\sqrt{k/m - (c/2m)^2}`;
* DOFs 2, 3: a Hoffmann-type circulatory block, :math:`M = I`, :math:`C = cI`,
  :math:`K = \\begin{bmatrix}k & -b\\\\ b & k\\end{bmatrix}`. Its eigenvalues solve
  :math:`\\lambda^2 + c\\lambda + \\kappa = 0` with :math:`\\kappa = k \\pm ib` the eigenvalues of
  :math:`K`; the real parts are :math:`-c/2 \\pm q`, :math:`q = \\Im\\sqrt{k - c^2/4 + ib}`, so one mode
  is unstable when :math:`q > c/2`.
"""

import json
import math

import numpy as np
import pytest
import scipy.io as sio
import scipy.sparse as sp

from oracle.matrix_io import write_matrix
from uqbrake.cli import main
from uqbrake.oracles.matrix_cea import matrix_cea

# oscillators (DOFs 0, 1) and the circulatory block (DOFs 2, 3)
M_OSC, C_OSC, K_OSC = np.array([1.0, 2.0]), np.array([0.2, 0.8]), np.array([100.0, 800.0])
K_HOFF, B_HOFF, C_HOFF = 900.0, 300.0, 2.0


def system():
    """Dense (M, C, K) of the 4-DOF system."""
    M = np.diag([*M_OSC, 1.0, 1.0])
    C = np.diag([*C_OSC, C_HOFF, C_HOFF])
    K = np.diag([*K_OSC, K_HOFF, K_HOFF])
    K[2, 3], K[3, 2] = -B_HOFF, B_HOFF
    return M, C, K


def analytic_eigenvalues() -> np.ndarray:
    """Positive-frequency eigenvalues from the closed forms, sorted by frequency [1/s + i rad/s]."""
    lam = [-c / (2 * m) + 1j * math.sqrt(k / m - (c / (2 * m)) ** 2)
           for m, c, k in zip(M_OSC, C_OSC, K_OSC, strict=True)]
    for kappa in (K_HOFF + 1j * B_HOFF, K_HOFF - 1j * B_HOFF):
        disc = np.sqrt(complex(C_HOFF**2 - 4 * kappa))
        lam += [(-C_HOFF + disc) / 2, (-C_HOFF - disc) / 2]
    lam = np.array([z for z in lam if z.imag > 0])
    return lam[np.argsort(lam.imag)]


def test_reference_system_has_one_unstable_mode():
    lam = analytic_eigenvalues()
    assert lam.size == 4 and np.sum(lam.real > 0) == 1
    # the two circulatory modes share |omega|: real parts -c/2 -+ q with q = Im sqrt(k - c^2/4 + ib)
    q = np.sqrt(complex(K_HOFF - C_HOFF**2 / 4, B_HOFF)).imag
    np.testing.assert_allclose(sorted(lam.real[2:]), [-C_HOFF / 2 - q, -C_HOFF / 2 + q], rtol=1e-12)


def _write_system(tmp_path, suffix, split_stiffness=False):
    M, C, K = system()
    files = {"mass": write_matrix(tmp_path / f"M{suffix}", M)}
    files["damping"] = [str(write_matrix(tmp_path / f"C{suffix}", C))]
    if split_stiffness:
        # K = Ka * (2 pi)^2 + Kb * 1/2 with an arbitrary non-symmetric split
        rng = np.random.default_rng(1)
        Ka = rng.standard_normal(K.shape) * (np.abs(K) > 0)
        Kb = (K - Ka * (2 * math.pi) ** 2) / 0.5
        files["stiffness"] = [f"{write_matrix(tmp_path / f'Ka{suffix}', Ka)}:(2*pi)**2",
                              f"{write_matrix(tmp_path / f'Kb{suffix}', Kb)}:1/2"]
    else:
        files["stiffness"] = [str(write_matrix(tmp_path / f"K{suffix}", K))]
    return files


def _argv(files, *extra):
    argv = ["cea", "--mass", str(files["mass"])]
    for term in files["stiffness"]:
        argv += ["--stiffness", term]
    for term in files["damping"]:
        argv += ["--damping", term]
    return argv + list(extra)


def _assert_matches_analytic(summary, rtol):
    lam_ref = analytic_eigenvalues()
    rows = summary["eigenvalues"]
    lam = np.array([r["real"] + 1j * r["imag"] for r in rows])
    assert lam.size == lam_ref.size
    # the two circulatory modes have equal frequency, so pair by distance, not by position
    dist = np.abs(lam[:, None] - lam_ref[None, :])
    pair = dist.argmin(axis=1)
    assert sorted(pair) == list(range(lam_ref.size))
    np.testing.assert_allclose(lam, lam_ref[pair], rtol=rtol)
    freqs = [r["freq_hz"] for r in rows]
    assert freqs == sorted(freqs)
    for r, z in zip(rows, lam_ref[pair], strict=True):
        assert r["freq_hz"] == pytest.approx(z.imag / (2 * math.pi), rel=rtol)
        assert r["damping_ratio"] == pytest.approx(-z.real / abs(z), rel=1e-9, abs=rtol)
        assert r["unstable"] == bool(z.real > 0)
    assert summary["n_unstable"] == 1


@pytest.mark.parametrize("suffix", [".mtx", ".mtx.gz", ".npz", ".mat"])
@pytest.mark.parametrize("method", ["dense", "full"])
def test_every_format_gives_the_analytic_eigenvalues(tmp_path, capsys, suffix, method):
    files = _write_system(tmp_path, suffix)
    out = tmp_path / "cea.json"
    assert main(_argv(files, "--method", method, "--fmax", "20", "--json", str(out))) == 0
    summary = json.loads(out.read_text())
    assert summary["n_dof"] == 4 and summary["method"] == method
    assert set(summary["timings"]) >= {"read_s", "assembly_s", "solve_s", "total_s"}
    assert len(summary["timings"]["read_s"]) == 3  # M, C, K each read once
    # backward-stable solvers on a condition-1 problem: eigenvalues to ~1e-13; 1e-10 leaves margin
    _assert_matches_analytic(summary, rtol=1e-10)
    table = capsys.readouterr().out
    assert table.count("UNSTABLE") == 1 and "unstable modes: 1" in table


def test_scaled_split_stiffness_mixed_formats(tmp_path, capsys):
    files = _write_system(tmp_path, ".npz", split_stiffness=True)
    # damping from a dense-matrix .mat and halves given twice with scale 1/2 each
    sio.savemat(str(tmp_path / "C.mat"), {"C": system()[1]})
    files["damping"] = [f"{tmp_path}/C.mat:1/2", f"{tmp_path}/C.mat:0.5"]
    assert main(_argv(files, "--method", "dense", "--json", "-")) == 0
    summary = json.loads(capsys.readouterr().out)
    # the split loses a few ulps of K (Ka * (2 pi)^2 is rounded); the eigenvalues stay within 1e-11
    _assert_matches_analytic(summary, rtol=1e-11)
    assert [t["scale"] for t in summary["inputs"]["stiffness"]] == [(2 * math.pi) ** 2, 0.5]
    assert len(summary["timings"]["read_s"]) == 4  # C.mat read once though used twice


def test_band_limits_select_modes(tmp_path, capsys):
    files = _write_system(tmp_path, ".mtx")
    lam = analytic_eigenvalues()
    f = lam.imag / (2 * math.pi)
    fmin, fmax = 0.5 * (f[0] + f[1]), 0.5 * (f[1] + f[2])  # keeps exactly the second mode
    assert main(_argv(files, "--method", "dense", "--fmin", str(fmin), "--fmax", str(fmax),
                      "--json", "-")) == 0
    rows = json.loads(capsys.readouterr().out)["eigenvalues"]
    assert len(rows) == 1 and rows[0]["freq_hz"] == pytest.approx(f[1], rel=1e-12)


def test_library_function_and_projection(tmp_path):
    files = _write_system(tmp_path, ".npz")
    ref = matrix_cea(files["mass"], files["stiffness"], files["damping"], method="dense")
    _assert_matches_analytic(ref, rtol=1e-10)
    # projection on the 3 lowest real modes (omega^2 = 100, 400, 900 of the symmetrised problem):
    # the two oscillators are decoupled real modes inside the basis, so their eigenvalues are exact;
    # the circulatory block keeps only one of its two DOFs and cannot be.
    proj = matrix_cea(files["mass"], files["stiffness"], files["damping"], method="projection", n_modes=3)
    assert proj["method"] == "projection" and proj["diagnostics"]["basis_size"] == 3
    lam = np.array([r["real"] + 1j * r["imag"] for r in proj["eigenvalues"]])
    np.testing.assert_allclose(lam[:2], analytic_eigenvalues()[:2], rtol=1e-10)
    # full-space runs are reproducible bit for bit with the same seed
    a = matrix_cea(files["mass"], files["stiffness"], files["damping"], method="full", fmax=20, seed=5)
    b = matrix_cea(files["mass"], files["stiffness"], files["damping"], method="full", fmax=20, seed=5)
    assert a["eigenvalues"] == b["eigenvalues"]


def test_undamped_system_without_damping_terms(tmp_path, capsys):
    M, _, K = system()
    write_matrix(tmp_path / "M.mtx", M)
    write_matrix(tmp_path / "K.mtx", K)
    assert main(["cea", "--mass", f"{tmp_path}/M.mtx", "--stiffness", f"{tmp_path}/K.mtx",
                 "--method", "dense", "--json", "-"]) == 0
    rows = json.loads(capsys.readouterr().out)["eigenvalues"]
    # oscillators: lambda = i sqrt(k/m); circulatory block: lambda = +-i sqrt(k -+ ib)
    expected = sorted(np.sqrt(K_OSC / M_OSC)) + [np.sqrt(complex(K_HOFF, B_HOFF)).real] * 2
    np.testing.assert_allclose(sorted(r["imag"] for r in rows), sorted(expected), rtol=1e-12)
    assert sum(r["unstable"] for r in rows) == 1


def test_help_explains_every_option(capsys):
    with pytest.raises(SystemExit) as e:
        main(["cea", "--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    for option in ("--mass", "--stiffness", "--damping", "--fmin", "--fmax", "--method", "--modes",
                   "--json", "--seed", "[Hz]", "FILE[:SCALE]", "pi", "(2*pi)**2", "1/(2*pi)",
                   "Wref", ".mtx", ".npz", ".mat"):
        assert option in text, option


# --- bad input: exit status 2 and one line naming the file or option ------------------------------
def _bad(tmp_path):
    """Valid 4-DOF files plus broken ones."""
    files = _write_system(tmp_path, ".npz")
    sp.save_npz(tmp_path / "rect.npz", sp.csr_matrix(np.ones((4, 3))))
    write_matrix(tmp_path / "K3.mtx", np.eye(3))
    A = system()[2]
    A[1, 1] = np.nan
    sp.save_npz(tmp_path / "nan.npz", sp.csr_matrix(A))
    (tmp_path / "K.csv").write_text("1,0\n0,1\n")
    return files


DENSE = ("--method", "dense")


def _swap(files, **changes):
    """argv of the good files with some replaced, solved densely."""
    return _argv({**files, **changes}, *DENSE)


BAD_CASES = [
    # (name, argv from (good files, folder), text that must appear in the message)
    ("missing file", lambda f, d: _swap(f, mass=f"{d}/nope.mtx"), "nope.mtx"),
    ("non-square", lambda f, d: _swap(f, stiffness=[f"{d}/rect.npz"]), "rect.npz"),
    ("mismatched sizes", lambda f, d: _swap(f, stiffness=[f"{d}/K3.mtx"]), "K3.mtx"),
    ("mismatched terms", lambda f, d: _swap(f, stiffness=[*f["stiffness"], f"{d}/K3.mtx:2"]), "K3.mtx"),
    ("NaN", lambda f, d: _swap(f, damping=[f"{d}/nan.npz"]), "nan.npz"),
    ("unknown format", lambda f, d: _swap(f, stiffness=[f"{d}/K.csv"]), "K.csv"),
    ("bad scale", lambda f, d: _swap(f, stiffness=[f["stiffness"][0] + ":2*W"]), "scale"),
    ("fmax <= fmin", lambda f, d: _argv(f, *DENSE, "--fmin", "10", "--fmax", "10"), "--fmax"),
    ("negative fmin", lambda f, d: _argv(f, *DENSE, "--fmin", "-1"), "--fmin"),
    ("full without fmax", lambda f, d: _argv(f, "--method", "full"), "--fmax"),
    ("modes < 1", lambda f, d: _argv(f, "--method", "projection", "--modes", "0"), "--modes"),
    ("projection without modes", lambda f, d: _argv(f, "--method", "projection"), "--modes"),
    ("projection modes >= n", lambda f, d: _argv(f, "--method", "projection", "--modes", "4"), "--modes"),
    ("no mass", lambda f, d: ["cea", *_argv(f, *DENSE)[3:]], "--mass"),
    ("no stiffness", lambda f, d: ["cea", "--mass", str(f["mass"])], "--stiffness"),
    ("unwritable json", lambda f, d: _argv(f, *DENSE, "--json", f"{f['mass']}/x.json"), "is a file"),
]


@pytest.mark.parametrize("name, make_argv, needle", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, name, make_argv, needle):
    files = _bad(tmp_path)
    assert main(make_argv(files, tmp_path)) == 2
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("uqbrake: error: ") and needle in lines[0], lines[0]


def test_expected_value_is_stated(tmp_path, capsys):
    files = _bad(tmp_path)
    main(_argv(files, "--method", "projection", "--modes", "4"))
    assert "1 <= n_modes < 4" in capsys.readouterr().err
    main(_swap(files, stiffness=[f"{tmp_path}/K3.mtx"]))
    err = capsys.readouterr().err
    assert "3 x 3" in err and "4 x 4" in err and "M.npz" in err


def test_scales_speak_the_spec_expression_language(tmp_path, capsys):
    # the scale language of study specs on the command line too: e, sqrt, exp, log, sin, cos
    files = _write_system(tmp_path, ".npz")
    ref = files["stiffness"][0]
    assert main(_argv(files, "--method", "dense", "--json", "-")) == 0
    plain = json.loads(capsys.readouterr().out)
    halves = [f"{ref}:sqrt(4)/4", f"{ref}:exp(log(0.5))*(sin(pi/2)**2 + cos(pi/2)**2)"]
    assert main(_argv({**files, "stiffness": halves}, "--method", "dense", "--json", "-")) == 0
    summed = json.loads(capsys.readouterr().out)
    assert [t["scale"] for t in summed["inputs"]["stiffness"]] == [0.5, math.exp(math.log(0.5)) * 1.0]
    np.testing.assert_allclose([r["imag"] for r in summed["eigenvalues"]], [r["imag"] for r in plain["eigenvalues"]],
                               rtol=1e-12)
    assert main(_argv({**files, "stiffness": [f"{ref}:tan(1)"]}, "--method", "dense")) == 2
    err = capsys.readouterr().err
    assert "bad scale" in err and "tan(1)" in err and "sqrt, exp, log, sin, cos" in err

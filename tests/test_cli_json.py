"""``--json PATH`` on every verb that produces a result: ``-`` writes exactly one JSON document to
standard output (the human-readable summary goes to standard error or is not printed), a file path
writes the same document there, and numbers in it are JSON numbers, never display strings.

Inputs are cheap: the Hoffmann study of ``tests/test_runner.py`` (12 realisations, plus an MC store
of 40 for ``validate``), the 4-DOF matrices of ``tests/test_cli_cea.py``, the annular-rotor
calibration of ``tests/test_calibration_cli.py`` and ``model info`` of the coarse FE mesh (no solve).
"""

import json
import math
from pathlib import Path

import pytest

from test_calibration_cli import SPEC as CALIBRATION_SPEC
from test_cli_cea import system, write_matrix
from test_runner import HOFFMANN
from uqbrake.cli import main
from uqbrake.cli.output import json_ready, write_json
from uqbrake.errors import UqbrakeError

#: Keys whose string values are text even where they read as a number: ids, names, keys, versions,
#: hashes, labels and paths (a store or study may be named "2", a version is "1.26").
TEXT_KEYS = frozenset({
    "store", "study", "spec", "spec_hash", "study_hash", "name", "key", "law", "laws", "reference", "version",
    "versions", "python", "uqbrake", "numpy", "scipy", "pandas", "pyarrow", "scikit-learn", "matplotlib",
    "scikit-fem", "chaospy", "SALib", "scikit-sparse", "label", "title", "out", "source", "measured", "text",
    "path", "files", "figures", "mn",
})

#: Keys of values that change between two runs of the same command (times, clocks, resumed counts).
VOLATILE = frozenset({"wall_s", "timings", "timings_s", "generated_utc", "last_run", "n_computed", "n_skipped",
                      "diagnostics"})


def number_strings(doc, path="$", key=None):
    """``(json path, value)`` of every string that parses as a number outside :data:`TEXT_KEYS`."""
    found = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            found += number_strings(v, f"{path}.{k}", k)
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            found += number_strings(v, f"{path}[{i}]", key)
    elif isinstance(doc, str) and key not in TEXT_KEYS:
        try:
            float(doc.replace("%", "").strip())
        except ValueError:
            pass
        else:
            found.append((path, doc))
    return found


def stable(doc):
    """``doc`` without the :data:`VOLATILE` keys, at any depth."""
    if isinstance(doc, dict):
        return {k: stable(v) for k, v in doc.items() if k not in VOLATILE}
    if isinstance(doc, list):
        return [stable(v) for v in doc]
    return doc


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """A folder with the Hoffmann spec and stores, the cea matrices and the calibration inputs."""
    from uqbrake.calibration import AnnularRotorModel, synthesize, write_measured_csv

    b = tmp_path_factory.mktemp("cli_json")
    (b / "h.toml").write_text(HOFFMANN.format(n=12, seed=1))
    (b / "mc.toml").write_text(HOFFMANN.format(n=40, seed=5))
    assert main(["run", str(b / "h.toml"), "--out", str(b / "store"), "--no-progress"]) == 0
    assert main(["run", str(b / "mc.toml"), "--out", str(b / "mc"), "--no-progress"]) == 0
    M, C, K = system()
    for name, mat in (("M", M), ("C", C), ("K", K)):
        write_matrix(b / f"{name}.mtx", mat)
    (b / "cal.toml").write_text(CALIBRATION_SPEC)
    model = AnnularRotorModel()
    write_measured_csv(synthesize(model, {"E": 1.02 * model.modulus}, noise_rel=5e-4, seed=3), b / "modes.csv")
    return b


#: verb -> argv after ``uqbrake`` with ``{b}`` the base folder; ``--json`` and its PATH come last.
VERBS = {
    "run": ["run", "{b}/h.toml", "--out", "{b}/store", "--no-progress"],
    "status": ["status", "{b}/store"],
    "track": ["track", "{b}/store", "--out", "{b}/tracking"],
    "analyze": ["analyze", "{b}/store", "--no-mn"],
    "fit": ["fit", "{b}/store", "--n-mc", "200", "--max-degree", "2"],
    "validate": ["validate", "{b}/store", "--mc", "{b}/mc", "--sizes", "6,12", "--n-mc", "200", "--max-degree",
                 "2", "--all-families"],
    "cea": ["cea", "--mass", "{b}/M.mtx", "--stiffness", "{b}/K.mtx", "--damping", "{b}/C.mtx", "--method", "dense"],
    "calibrate": ["calibrate", "{b}/cal.toml", "--measured", "{b}/modes.csv", "--no-store", "--candidates",
                  "added_mass"],
    "model-info": ["model", "info", "DEFAULT", "--set", "mesh.level=coarse"],
}


def _argv(verb, b, *json_args):
    return [a.format(b=b) for a in VERBS[verb]] + list(json_args)


@pytest.fixture(scope="module")
def documents(base):
    """Each verb's JSON under ``--json -`` (stdout, stderr, exit status) and under ``--json FILE``."""
    import contextlib
    import io

    out = {}
    for verb in VERBS:
        stdout, stderr = io.StringIO(), io.StringIO()
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            rc = main(_argv(verb, base, "--json", "-"))
        file = base / "json" / f"{verb}.json"
        with contextlib.redirect_stdout(io.StringIO()) as printed, contextlib.redirect_stderr(io.StringIO()):
            rc_file = main(_argv(verb, base, "--json", str(file)))
        out[verb] = {"rc": rc, "stdout": stdout.getvalue(), "stderr": stderr.getvalue(), "rc_file": rc_file,
                     "file": file, "printed": printed.getvalue()}
    return out


@pytest.mark.parametrize("verb", list(VERBS))
def test_dash_writes_exactly_one_json_document_to_stdout(documents, verb):
    d = documents[verb]
    assert d["rc"] == 0, d["stderr"]
    doc = json.loads(d["stdout"])  # the whole of stdout, nothing before or after the document
    assert isinstance(doc, dict) and doc
    assert d["stdout"].endswith("}\n") and d["stdout"].count("\n{") == 0


@pytest.mark.parametrize("verb", list(VERBS))
def test_a_file_path_gets_the_same_document(documents, verb):
    d = documents[verb]
    assert d["rc_file"] == 0
    assert stable(json.loads(d["file"].read_text())) == stable(json.loads(d["stdout"]))
    assert not any(p.name.endswith(".tmp") for p in d["file"].parent.iterdir())  # the temporary is gone


@pytest.mark.parametrize("verb", list(VERBS))
def test_numbers_are_numbers(documents, verb):
    doc = json.loads(documents[verb]["stdout"])
    assert number_strings(doc) == []


def test_summaries_move_to_stderr_or_are_not_printed(documents):
    assert documents["run"]["stderr"].startswith("12/12 done, 0 failed, 0 computed now")
    assert documents["analyze"]["stderr"].endswith("-> standard output\n")
    assert documents["cea"]["stderr"] == "" and documents["status"]["stderr"] == ""
    # with a file, the summary is on stdout as before
    assert documents["run"]["printed"].startswith("12/12 done")
    assert documents["cea"]["printed"].startswith("CEA (dense) of a 4-DOF system: 4 modes, 1 unstable")


def test_values_of_the_documents(documents):
    run = json.loads(documents["run"]["stdout"])
    assert (run["n_design"], run["n_done"], run["n_failed"]) == (12, 12, 0)
    track = json.loads(documents["track"]["stdout"])
    assert track["families"][0]["members"] == [0, 1] and track["n_families"] == 1
    analyzed = json.loads(documents["analyze"]["stdout"])
    assert analyzed["measured_hz"] is None and analyzed["squeal_comparison"] == "no squeal lines given"
    assert analyzed["families"][0]["nearest_squeal_hz"] is None
    cea = json.loads(documents["cea"]["stdout"])
    assert cea["n_dof"] == 4 and isinstance(cea["n_dof"], int) and cea["n_unstable"] == 1
    info = json.loads(documents["model-info"]["stdout"])
    assert isinstance(info["n_dof"], int) and info["n_dof"] > 10_000


@pytest.mark.parametrize("flag_verb", [["status", "{b}/store"], ["model", "info", "DEFAULT", "--set",
                                                                 "mesh.level=coarse"]])
def test_bare_json_still_means_stdout(base, capsys, flag_verb):
    assert main([a.format(b=base) for a in flag_verb] + ["--json"]) == 0
    assert isinstance(json.loads(capsys.readouterr().out), dict)


def test_json_path_is_checked_before_any_work(base, capsys):
    assert main(_argv("analyze", base, "--json", str(base / "h.toml" / "x.json"))) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--json" in err and "is a file" in err
    assert not (base / "store" / "tracking" / "x.json").exists()


def test_report_json_and_its_renderings_say_no_squeal_lines(base, capsys):
    out = base / "rep"
    assert main(["report", str(base / "store"), "--out", str(out), "--max-surrogates", "0", "--json", "-"]) == 0
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert json.loads((out / "report.json").read_text())["table"] == doc["table"]
    assert number_strings(doc) == []
    model = doc["model"][0]
    assert model["n_dof"] == [2] and model["modes_per_realisation"] == 2.0 and model["n_realisations"] == 12
    assert doc["families"]["squeal_lines_hz"] is None
    md = (out / "report.md").read_text()
    assert "no squeal lines given" in md and "nearest squeal" not in md
    assert "| degrees of freedom | 2 |" in md and "| modes per realisation (median) | 2 |" in md
    assert "no squeal lines given" in (out / "report.html").read_text()


def test_report_with_squeal_lines_compares(base, capsys, tmp_path):
    lines = tmp_path / "lines.csv"
    lines.write_text("frequency_hz\n0.17\n")
    out = base / "rep_lines"
    assert main(["report", str(base / "store"), "--out", str(out), "--max-surrogates", "0",
                 "--squeal-lines", str(lines)]) == 0
    doc = json.loads((out / "report.json").read_text())
    assert doc["families"]["squeal_lines_hz"] == [0.17]
    assert doc["table"][0]["nearest_squeal_hz"] == 0.17
    assert "nearest squeal [Hz]" in (out / "report.md").read_text()


def test_json_ready_turns_numpy_and_nan_into_json_numbers_and_null():
    import numpy as np

    doc = json_ready({"a": np.float64(1.5), "b": np.int64(3), "c": np.array([1.0, np.nan]), "d": math.inf,
                      "e": (np.bool_(True), Path("x/y")), 2: "two"})
    assert doc == {"a": 1.5, "b": 3, "c": [1.0, None], "d": None, "e": [True, "x/y"], "2": "two"}
    assert type(doc["b"]) is int and type(doc["a"]) is float


def test_write_json_to_a_file_is_atomic_and_indented(tmp_path, capsys):
    target = tmp_path / "new" / "x.json"
    write_json({"n": 1}, target)
    assert target.read_text() == '{\n  "n": 1\n}\n'
    write_json({"n": 2}, "-")
    assert capsys.readouterr().out == '{\n  "n": 2\n}\n'
    with pytest.raises(UqbrakeError, match=r"--json .*: cannot write"):
        write_json({"n": 3}, tmp_path / "new")  # a folder
    assert [p.name for p in (tmp_path / "new").iterdir()] == ["x.json"]


def test_version_prints_the_package_version(capsys):
    from uqbrake.version import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"uqbrake {__version__}\n"

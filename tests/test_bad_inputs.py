"""Every verb refuses bad input the same way: exit status 2, one line ``uqbrake...: error: ...`` on
standard error naming what was wrong and what was expected, nothing on standard output, no
traceback, and no store, folder or output file created.

The cases run in-process through :func:`uqbrake.cli.main` (argparse errors raise ``SystemExit(2)``,
the others return 2: both count); a few run again as real subprocesses, to show that no traceback
reaches a terminal. Valid bases: the Hoffmann study of ``tests/test_runner.py`` (a real store of
six realisations, written once), tiny Matrix Market files, and the annular-rotor calibration spec
of ``tests/test_calibration_cli.py``. No FE model is built and no oracle is solved in a case.
"""

import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import scipy.io as sio
import scipy.sparse as sp

from test_runner import HOFFMANN as RUNNER_HOFFMANN
from uqbrake.cli import main
from uqbrake.run.runner import run_study
from uqbrake.study.spec import parse_spec

ROOT = Path(__file__).resolve().parents[1]

# the Hoffmann study of tests/test_runner.py with a study name, six realisations and room for extra tables
HOFFMANN = (RUNNER_HOFFMANN.replace('name = "small_hoffmann"', 'name = "{name}"').replace("n = {n}", "n = 6")
            + "{extra}")

MATRICES = """
[study]
name = "matrices_bad"
seed = 0
n = 4
[design]
method = "mc"
[parameters.f]
dist = "uniform"
low = 0.5
high = 1.5
[oracle]
name = "matrices"
dir = "mats"
method = "dense"
M = [{{ file = "M.mtx" }}]
K = [{{ file = "K0.mtx" }}, {{ file = "{k1}", scale = "f" }}]
"""

CALIBRATION = """
[model]
kind = "annular_rotor"

[calibration]
declared = ["E", "rho"]
noise_rel = 0.0005
"""


def _free_port() -> int:
    """A localhost port nothing listens on (bound once, then closed)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """One folder of valid and broken inputs, shared by every case (each case names its own outputs)."""
    b = tmp_path_factory.mktemp("bad_inputs")
    (b / "hoffmann.toml").write_text(HOFFMANN.format(name="small_hoffmann", seed=1, extra=""))
    (b / "other.toml").write_text(HOFFMANN.format(name="other_hoffmann", seed=2, extra=""))
    port = _free_port()
    (b / "spec_scheduler.toml").write_text(HOFFMANN.format(name="small_hoffmann", seed=1,
                                                           extra=f'[run]\nscheduler = "tcp://127.0.0.1:{port}"\n'))
    spec = parse_spec((b / "hoffmann.toml").read_text(), source=str(b / "hoffmann.toml"))
    run_study(spec, b / "store", progress=False)
    (b / "syntax.toml").write_text("[study\nname = 'x'\n")
    (b / "unknown_key.toml").write_text(HOFFMANN.format(name="s", seed=1, extra="[study2]\nx = 1\n"))
    (b / "bad_dist.toml").write_text(HOFFMANN.format(name="s", seed=1, extra="").replace(
        'dist = "uniform"\nlow = 0.1', 'dist = "weibull3"\nlow = 0.1'))
    (b / "inverted.toml").write_text(HOFFMANN.format(name="s", seed=1, extra="").replace("high = 0.4", "high = 0.05"))
    (b / "results.txt").write_text("not a folder\n")
    (b / "notastore").mkdir()
    for name in ("a.txt", "b.txt"):
        (b / "notastore" / name).write_text("x\n")
    mats = b / "mats"
    mats.mkdir()
    sio.mmwrite(str(mats / "M.mtx"), sp.identity(3, format="coo"))
    sio.mmwrite(str(mats / "K0.mtx"), sp.identity(3, format="coo"))
    sio.mmwrite(str(mats / "K1.mtx"), sp.identity(4, format="coo"))
    sio.mmwrite(str(mats / "R.mtx"), sp.coo_matrix(np.ones((3, 2))))
    (b / "matrices_mismatch.toml").write_text(MATRICES.format(k1="K1.mtx"))
    (b / "matrices_rect.toml").write_text(MATRICES.format(k1="R.mtx"))
    (b / "nan.csv").write_text("# dyno squeal lines\nfrequency_hz,source\n4751,a\nnan,b\n")
    (b / "word.csv").write_text("frequency_hz\n4751\nabc\n")
    (b / "negative.csv").write_text("frequency_hz\n-5\n")
    (b / "empty.csv").write_text("")
    (b / "nocolumn.csv").write_text("freq\n4751\n")
    (b / "cal.toml").write_text(CALIBRATION)
    (b / "modes_nan.csv").write_text('label,frequency_hz\n"(2,0)",1136\n"(0,1)",nan\n')
    (b / "modes.txt").write_text('label,frequency_hz\n"(2,0)",1136\n')
    (b / "garbage.uff").write_text("this is not a universal file\n" * 3)
    (b / "not_report.json").write_text('{"a": 1}\n')
    return b


# (id, argv with {b} for the folder above, fragment of the message, outputs that must not exist)
CASES = [
    # the parser: one line instead of a usage block
    ("no-verb", [], "expected a command, one of cea, sample", []),
    ("unknown-verb", ["squeal"], "invalid choice: 'squeal'", []),
    ("run-workers-abc", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_wabc", "--workers", "abc"],
     "argument --workers: invalid int value: 'abc'", ["o_wabc"]),
    ("run-json-under-file", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_json", "--json", "{b}/results.txt/r.json"],
     "--json {b}/results.txt/r.json: {b}/results.txt is a file", ["o_json"]),
    ("run-no-out", ["run", "{b}/hoffmann.toml"], "required: --out", []),
    # run: the spec
    ("run-spec-missing", ["run", "{b}/missing.toml", "--out", "{b}/o_missing"], "missing.toml: no such file",
     ["o_missing"]),
    ("run-spec-folder", ["run", "{b}/notastore", "--out", "{b}/o_specdir"], "is a folder", ["o_specdir"]),
    ("run-spec-toml-syntax", ["run", "{b}/syntax.toml", "--out", "{b}/o_syntax"], "not valid TOML", ["o_syntax"]),
    ("run-spec-unknown-key", ["run", "{b}/unknown_key.toml", "--out", "{b}/o_key"], "study2: unknown key",
     ["o_key"]),
    ("run-spec-bad-dist", ["run", "{b}/bad_dist.toml", "--out", "{b}/o_dist"], "weibull3", ["o_dist"]),
    ("run-spec-inverted-bounds", ["run", "{b}/inverted.toml", "--out", "{b}/o_inv"], "parameters.mu", ["o_inv"]),
    # run: options
    ("run-n-0", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_n0", "--n", "0"], "--n 0: expected an integer >= 1",
     ["o_n0"]),
    ("run-workers-0", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_w0", "--workers", "0"],
     "--workers 0: expected an integer >= 1", ["o_w0"]),
    ("run-retries-negative", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_r", "--retries", "-1"],
     "--retries -1: expected an integer >= 0", ["o_r"]),
    # run: the store folder
    ("run-out-file", ["run", "{b}/hoffmann.toml", "--out", "{b}/results.txt"],
     "results.txt: is a file; expected a folder", []),
    ("run-out-non-store", ["run", "{b}/hoffmann.toml", "--out", "{b}/notastore"],
     "folder holds 2 entries and no manifest.json", ["notastore/records", "notastore/manifest.json"]),
    ("run-out-under-file", ["run", "{b}/hoffmann.toml", "--out", "{b}/results.txt/store"], "is a file", []),
    ("run-store-of-other-study", ["run", "{b}/other.toml", "--out", "{b}/store"], "holds study 'small_hoffmann'",
     []),
    # run: the scheduler
    ("run-scheduler-no-scheme", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_s1", "--scheduler", "localhost:8786"],
     "--scheduler localhost:8786: expected an address like tcp://host:8786", ["o_s1"]),
    ("run-scheduler-bad-scheme", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_s2", "--scheduler", "http://h:8786"],
     "unknown scheme 'http'", ["o_s2"]),
    ("run-scheduler-bad-port", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_s3", "--scheduler",
                                "tcp://localhost:99999"], "in 1..65535", ["o_s3"]),
    ("run-scheduler-no-port", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_s4", "--scheduler", "tcp://localhost"],
     "no port", ["o_s4"]),
    ("run-scheduler-unreachable", ["run", "{b}/hoffmann.toml", "--out", "{b}/o_s5", "--scheduler",
                                   "tcp://127.0.0.1:{port}"], "no Dask scheduler reachable within 3 s", ["o_s5"]),
    ("run-spec-scheduler-unreachable", ["run", "{b}/spec_scheduler.toml", "--out", "{b}/o_s6"],
     "run.scheduler tcp://127.0.0.1:", ["o_s6"]),
    # run and sample: matrix files checked on loading the spec
    ("run-matrices-mismatch", ["run", "{b}/matrices_mismatch.toml", "--out", "{b}/o_m1"],
     "oracle.K[1] mats/K1.mtx: shape 4 x 4; expected 3 x 3 like oracle.M[0] mats/M.mtx", ["o_m1"]),
    ("run-matrices-not-square", ["run", "{b}/matrices_rect.toml", "--out", "{b}/o_m2"],
     "oracle.K[1] mats/R.mtx: shape 3 x 2; expected a square matrix", ["o_m2"]),
    ("sample-matrices-mismatch", ["sample", "{b}/matrices_mismatch.toml", "--out", "{b}/s_m.csv"],
     "oracle.K[1] mats/K1.mtx", ["s_m.csv"]),
    ("sample-bad-suffix", ["sample", "{b}/hoffmann.toml", "--out", "{b}/s.txt"], "ending in .csv or .parquet",
     ["s.txt"]),
    ("sample-n-0", ["sample", "{b}/hoffmann.toml", "--out", "{b}/s0.csv", "--n", "0"], "--n 0", ["s0.csv"]),
    ("sample-spec-missing", ["sample", "{b}/missing.toml", "--out", "{b}/s1.csv"], "no such file", ["s1.csv"]),
    ("sample-out-under-file", ["sample", "{b}/hoffmann.toml", "--out", "{b}/results.txt/s.csv"],
     "results.txt is a file", []),
    # status
    ("status-missing", ["status", "{b}/nowhere"], "nowhere: is not a run store (no such folder); expected a run store",
     ["nowhere"]),
    ("status-not-store", ["status", "{b}/notastore"], "is not a run store (no manifest.json)", []),
    ("status-file", ["status", "{b}/results.txt"], "results.txt: is not a run store (a file)", []),
    ("status-max-failures-abc", ["status", "{b}/store", "--max-failures", "abc"], "invalid int value", []),
    # track
    ("track-not-store", ["track", "{b}/notastore"], "is not a run store", ["notastore/tracking"]),
    ("track-missing", ["track", "{b}/nowhere", "--out", "{b}/t1"], "no such folder", ["t1", "nowhere"]),
    ("track-laws-count", ["track", "{b}/store", "--laws", "a", "b", "--out", "{b}/t2"],
     "--laws gives 2 names for 1 stores", ["t2"]),
    ("track-out-file", ["track", "{b}/store", "--out", "{b}/results.txt"], "results.txt: is a file", []),
    ("track-strategy-bogus", ["track", "{b}/store", "--strategy", "nearest"], "invalid choice: 'nearest'", []),
    # fit
    ("fit-surrogate-bogus", ["fit", "{b}/store", "--json", "{b}/f1.json", "--surrogate", "bogus"],
     "argument --surrogate: invalid choice: 'bogus'", ["f1.json"]),
    ("fit-not-store", ["fit", "{b}/notastore", "--json", "{b}/f2.json"], "is not a run store", ["f2.json"]),
    ("fit-n-mc-small", ["fit", "{b}/store", "--json", "{b}/f3.json", "--n-mc", "5"], "--n-mc >= 100",
     ["f3.json"]),
    ("fit-no-json", ["fit", "{b}/store"], "required: --json", []),
    ("fit-json-folder", ["fit", "{b}/store", "--json", "{b}/notastore"], "is a folder", []),
    # validate
    ("validate-missing-train", ["validate", "{b}/nowhere", "--mc", "{b}/store", "--json", "{b}/v1.json"],
     "nowhere: is not a run store (no such folder)", ["v1.json", "v1.md"]),
    ("validate-mc-not-store", ["validate", "{b}/store", "--mc", "{b}/notastore", "--json", "{b}/v2.json"],
     "is not a run store", ["v2.json", "v2.md"]),
    ("validate-sizes-bad", ["validate", "{b}/store", "--mc", "{b}/store", "--json", "{b}/v3.json", "--sizes", "0,a"],
     "argument --sizes: expected comma-separated whole numbers", ["v3.json"]),
    ("validate-confidence", ["validate", "{b}/store", "--mc", "{b}/store", "--json", "{b}/v4.json",
                             "--confidence", "2"], "--confidence 2.0: expected a number in (0, 1)", ["v4.json"]),
    ("status-json-folder", ["status", "{b}/store", "--json", "{b}/notastore"],
     "--json {b}/notastore: is a folder", []),
    ("track-json-under-file", ["track", "{b}/store", "--out", "{b}/t9", "--json", "{b}/results.txt/t.json"],
     "{b}/results.txt is a file", ["t9"]),
    # analyze
    ("analyze-not-store", ["analyze", "{b}/notastore", "--json", "{b}/a1.json"], "is not a run store",
     ["a1.json"]),
    ("analyze-missing", ["analyze", "{b}/nowhere", "--json", "{b}/a2.json"], "no such folder", ["a2.json"]),
    ("analyze-squeal-lines-missing", ["analyze", "{b}/store", "--json", "{b}/a3.json", "--squeal-lines",
                                      "{b}/missing.csv"],
     "--squeal-lines {b}/missing.csv: no such file", ["a3.json", "store/tracking"]),
    ("analyze-measured-alias-missing", ["analyze", "{b}/store", "--json", "{b}/a3.json", "--measured",
                                        "{b}/missing.csv"],
     "--squeal-lines {b}/missing.csv: no such file", ["a3.json", "store/tracking"]),
    ("analyze-json-folder", ["analyze", "{b}/store", "--json", "{b}/notastore"],
     "--json {b}/notastore: is a folder; expected a file name to write", ["store/tracking"]),
    ("analyze-squeal-lines-nan", ["analyze", "{b}/store", "--json", "{b}/a4.json", "--squeal-lines",
                                  "{b}/nan.csv"],
     "nan.csv: line 4, column 'frequency_hz': 'nan' is not a positive finite number", ["a4.json",
                                                                                       "store/tracking"]),
    ("analyze-squeal-lines-word", ["analyze", "{b}/store", "--json", "{b}/a5.json", "--squeal-lines", "{b}/word.csv"],
     "word.csv: line 3, column 'frequency_hz': 'abc' is not a positive finite number", ["a5.json"]),
    ("analyze-squeal-lines-negative", ["analyze", "{b}/store", "--json", "{b}/a6.json", "--squeal-lines",
                                   "{b}/negative.csv"], "line 2, column 'frequency_hz': '-5'", ["a6.json"]),
    ("analyze-squeal-lines-empty", ["analyze", "{b}/store", "--json", "{b}/a7.json", "--squeal-lines", "{b}/empty.csv"],
     "empty.csv: empty (no header line)", ["a7.json"]),
    ("analyze-squeal-lines-no-column", ["analyze", "{b}/store", "--json", "{b}/a8.json", "--squeal-lines",
                                    "{b}/nocolumn.csv"], "missing columns ['frequency_hz']", ["a8.json"]),
    ("analyze-confidence", ["analyze", "{b}/store", "--json", "{b}/a9.json", "--confidence", "1.5"],
     "--confidence 1.5", ["a9.json"]),
    ("analyze-thresholds", ["analyze", "{b}/store", "--json", "{b}/a10.json", "--thresholds", "1.2"],
     "--thresholds [1.2]: expected numbers in [0, 1)", ["a10.json"]),
    # calibrate
    ("calibrate-measured-missing-uff", ["calibrate", "{b}/cal.toml", "--measured", "{b}/missing.uff",
                                        "--json", "{b}/c1.json", "--report", "{b}/c1"],
     "--measured {b}/missing.uff: no such file", ["c1.json", "c1"]),
    ("calibrate-measured-nan-csv", ["calibrate", "{b}/cal.toml", "--measured", "{b}/modes_nan.csv",
                                    "--report", "{b}/c2"],
     "--measured {b}/modes_nan.csv: line 3, column 'frequency_hz': 'nan' is not a positive finite number", ["c2"]),
    ("calibrate-measured-bad-suffix", ["calibrate", "{b}/cal.toml", "--measured", "{b}/modes.txt",
                                       "--store", "{b}/c3"], "unknown ending '.txt'", ["c3"]),
    ("calibrate-measured-unreadable-uff", ["calibrate", "{b}/cal.toml", "--measured", "{b}/garbage.uff",
                                           "--report", "{b}/c4"],
     "--measured {b}/garbage.uff: not a readable UFF file", ["c4"]),
    ("calibrate-spec-missing", ["calibrate", "{b}/nocal.toml", "--measured", "{b}/modes_nan.csv",
                                "--report", "{b}/c5"], "nocal.toml: no such file", ["c5"]),
    ("calibrate-report-file", ["calibrate", "{b}/cal.toml", "--measured", "{b}/modes_nan.csv",
                               "--report", "{b}/results.txt"], "--report {b}/results.txt: is a file", []),
    ("calibrate-json-under-file", ["calibrate", "{b}/cal.toml", "--measured", "{b}/modes_nan.csv",
                                   "--json", "{b}/results.txt/out.json"], "results.txt is a file", []),
    ("calibrate-measured-missing-csv", ["calibrate", "{b}/cal.toml", "--measured", "{b}/missing.csv",
                                        "--json", "{b}/c7.json"], "--measured {b}/missing.csv: no such file",
     ["c7.json"]),
    ("calibrate-holdout-abc", ["calibrate", "{b}/cal.toml", "--measured", "{b}/modes_nan.csv", "--holdout", "x"],
     "argument --holdout: invalid int value: 'x'", []),
    # model
    ("model-info-json-under-file", ["model", "info", "DEFAULT", "--json", "{b}/results.txt/i.json"],
     "{b}/results.txt is a file", []),
    ("model-no-action", ["model"], "uqbrake model: error: expected an action, one of info, export", []),
    ("model-info-bad-set-name", ["model", "info", "DEFAULT", "--set", "bogus=1"], "unknown override 'bogus'", []),
    ("model-export-bad-set-value", ["model", "export", "DEFAULT", "--out", "{b}/e1", "--set", "mu_c=abc"],
     "mu_c: cannot read 'abc'", ["e1"]),
    ("model-set-no-equals", ["model", "export", "DEFAULT", "--out", "{b}/e2", "--set", "mu_c"],
     "--set expects NAME=VALUE, got 'mu_c'", ["e2"]),
    ("model-spec-missing", ["model", "export", "{b}/nomodel.toml", "--out", "{b}/e3"], "nomodel.toml: no such file",
     ["e3"]),
    # cea
    ("cea-mismatched-files", ["cea", "--mass", "{b}/mats/M.mtx", "--stiffness", "{b}/mats/K1.mtx",
                              "--method", "dense", "--json", "{b}/cea1.json"],
     "--stiffness {b}/mats/K1.mtx: shape 4 x 4; expected 3 x 3 like --mass {b}/mats/M.mtx", ["cea1.json"]),
    ("cea-mismatched-damping", ["cea", "--mass", "{b}/mats/M.mtx", "--stiffness", "{b}/mats/K0.mtx",
                                "--damping", "{b}/mats/K1.mtx:2", "--method", "dense", "--json", "{b}/cea2.json"],
     "--damping {b}/mats/K1.mtx: shape 4 x 4", ["cea2.json"]),
    ("cea-not-square", ["cea", "--mass", "{b}/mats/R.mtx", "--stiffness", "{b}/mats/K0.mtx", "--method", "dense"],
     "R.mtx: shape 3 x 2; expected a square matrix", []),
    ("cea-missing-file", ["cea", "--mass", "{b}/mats/none.mtx", "--stiffness", "{b}/mats/K0.mtx",
                          "--method", "dense"], "--mass {b}/mats/none.mtx: not found", []),
    ("cea-fmin-abc", ["cea", "--mass", "{b}/mats/M.mtx", "--stiffness", "{b}/mats/K0.mtx", "--fmin", "low"],
     "argument --fmin: invalid float value: 'low'", []),
    # report
    ("report-thresholds", ["report", "{b}/store", "--out", "{b}/r1", "--thresholds", "1.5"],
     "--thresholds [1.5]: expected numbers in [0, 1)", ["r1", "store/report"]),
    ("report-not-store", ["report", "{b}/notastore", "--out", "{b}/r2"], "is not a run store", ["r2"]),
    ("report-missing-store", ["report", "{b}/nowhere"], "no such folder", ["nowhere"]),
    ("report-squeal-lines-nan", ["report", "{b}/store", "--out", "{b}/r3", "--squeal-lines", "{b}/nan.csv"],
     "--squeal-lines {b}/nan.csv: line 4, column 'frequency_hz'", ["r3"]),
    ("report-squeal-lines-missing", ["report", "{b}/store", "--out", "{b}/r6", "--squeal-lines",
                                     "{b}/missing.csv"], "--squeal-lines {b}/missing.csv: no such file", ["r6"]),
    ("report-json-under-file", ["report", "{b}/store", "--out", "{b}/r7", "--json", "{b}/results.txt/r.json"],
     "--json {b}/results.txt/r.json: {b}/results.txt is a file", ["r7", "store/report"]),
    ("report-calibration-missing", ["report", "{b}/store", "--out", "{b}/r4", "--calibration", "{b}/nope.json"],
     "--calibration {b}/nope.json: no such file", ["r4"]),
    ("report-calibration-not-report", ["report", "{b}/store", "--out", "{b}/r5", "--calibration",
                                       "{b}/not_report.json"], "is not a 'uqbrake calibrate' report", ["r5"]),
    ("report-out-file", ["report", "{b}/store", "--out", "{b}/results.txt"], "results.txt: is a file", []),
    # demo
    ("demo-out-file", ["demo", "--spec", "{b}/hoffmann.toml", "--out", "{b}/results.txt"],
     "--out {b}/results.txt: is a file; expected a folder", []),
    ("demo-out-non-demo-folder", ["demo", "--spec", "{b}/hoffmann.toml", "--out", "{b}/notastore"],
     "folder holds 2 entries and no stores", ["notastore/stores"]),
    ("demo-n-0", ["demo", "--out", "{b}/d1", "--n", "0"], "--n 0: expected an integer >= 1", ["d1"]),
    ("demo-scheduler-not-url", ["demo", "--spec", "{b}/hoffmann.toml", "--out", "{b}/d2", "--scheduler", "host:1"],
     "expected an address like tcp://host:8786", ["d2"]),
    ("demo-squeal-lines-nan", ["demo", "--spec", "{b}/hoffmann.toml", "--out", "{b}/d3", "--squeal-lines",
                               "{b}/nan.csv"],
     "--squeal-lines {b}/nan.csv: line 4, column 'frequency_hz': 'nan'", ["d3"]),
    ("demo-squeal-lines-missing", ["demo", "--spec", "{b}/hoffmann.toml", "--out", "{b}/d4", "--squeal-lines",
                               "{b}/missing.csv"], "missing.csv: no such file", ["d4"]),
    ("demo-spec-missing", ["demo", "--spec", "{b}/missing.toml", "--out", "{b}/d5"], "missing.toml: no such file",
     ["d5"]),
    ("demo-exclusive", ["demo", "--full", "--tub", "--out", "{b}/d6"], "exclude each other", ["d6"]),
    ("demo-matrices-mismatch", ["demo", "--spec", "{b}/matrices_mismatch.toml", "--out", "{b}/d7"],
     "oracle.K[1] mats/K1.mtx", ["d7"]),
]

#: Cases also run as a subprocess.
SUBPROCESS = ("run-workers-abc", "run-out-file", "calibrate-measured-missing-uff", "cea-mismatched-files")


def _fill(items, base: Path, port: int):
    return [s.format(b=base, port=port) for s in items]


def _exit_status(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse
        return exc.code


def _check(err: str, out: str, needle: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), err
    line = lines[0]
    assert line.startswith("uqbrake") and ": error: " in line, line
    assert "Traceback" not in err
    assert needle in line, f"{needle!r} not in {line!r}"
    assert out == "", out
    return line


def test_enough_cases_on_every_verb():
    verbs = {c[1][0] if c[1] else "" for c in CASES}
    assert verbs >= {"cea", "sample", "run", "status", "track", "fit", "validate", "analyze", "calibrate", "model",
                     "report", "demo"}
    assert len(CASES) >= 45
    assert len({c[0] for c in CASES}) == len(CASES)


@pytest.mark.parametrize("argv, needle, absent", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2_and_creates_nothing(base, capsys, argv, needle, absent):
    port = _free_port()
    before = sorted(p.relative_to(base) for p in base.rglob("*"))
    t0 = time.perf_counter()
    status = _exit_status(_fill(argv, base, port))
    elapsed = time.perf_counter() - t0
    captured = capsys.readouterr()
    assert status == 2, captured
    _check(captured.err, captured.out, needle.format(b=base, port=port))
    assert elapsed < 10, f"{elapsed:.1f} s"
    for rel in absent:
        assert not (base / rel).exists(), rel
    after = sorted(p.relative_to(base) for p in base.rglob("*"))
    assert after == before  # nothing created anywhere, not only the paths named


@pytest.mark.parametrize("case", SUBPROCESS)
def test_no_traceback_reaches_a_terminal(base, case):
    _, argv, needle, absent = next(c for c in CASES if c[0] == case)
    port = _free_port()
    code = "import sys; from uqbrake.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.run([sys.executable, "-c", code, *_fill(argv, base, port)], capture_output=True, text=True,
                          cwd=base, timeout=60, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin",
                                                     "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    assert proc.returncode == 2, proc
    _check(proc.stderr, proc.stdout, needle.format(b=base, port=port))
    for rel in absent:
        assert not (base / rel).exists(), rel


def test_unreachable_scheduler_is_refused_quickly(base):
    from uqbrake.errors import UqbrakeError
    from uqbrake.run.preflight import check_scheduler

    port = _free_port()
    t0 = time.perf_counter()
    with pytest.raises(UqbrakeError, match=rf"tcp://127.0.0.1:{port}: no Dask scheduler reachable within 3 s "
                                           r"\(connection refused\)"):
        check_scheduler(f"tcp://127.0.0.1:{port}")
    assert time.perf_counter() - t0 < 10


def test_preflight_accepts_what_a_run_may_use(base, tmp_path):
    from uqbrake.run.preflight import check_out_folder, check_scheduler

    assert check_out_folder(tmp_path / "new" / "store") == tmp_path / "new" / "store"
    assert check_out_folder(tmp_path) == tmp_path  # empty
    assert check_out_folder(base / "store") == base / "store"  # a store: resumed
    assert not (tmp_path / "new").exists()
    assert check_scheduler("inproc://10.0.0.1/123/1") == "inproc://10.0.0.1/123/1"
    assert check_scheduler("UCX://node7") == "ucx://node7"
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        assert check_scheduler(f"TCP://127.0.0.1:{port}/") == f"tcp://127.0.0.1:{port}"

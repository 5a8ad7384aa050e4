"""``uqbrake calibrate`` end to end on synthetic UFF and CSV files, and the report it writes."""

import json

import numpy as np
import pytest

from uqbrake.calibration import AnnularRotorModel, synthesize, write_measured_csv, write_measured_uff
from uqbrake.cli import main

SPEC = """
[model]
kind = "annular_rotor"

[calibration]
declared = ["E", "rho"]
noise_rel = 0.0005
point_tol = 1e-4
"""


@pytest.fixture(scope="module")
def model():
    return AnnularRotorModel()


def test_calibrate_uff_names_the_effect_and_writes_the_report(tmp_path, model, capsys):
    meas = synthesize(model, {"E": 1.03 * model.modulus, "lining_pressure": 3.0}, noise_rel=5e-4, seed=21)
    uff = write_measured_uff(meas, tmp_path / "rotor.uff")
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "cal.json"
    rc = main(["calibrate", str(spec), "--measured", str(uff), "--holdout", "4", "--json", str(out),
               "--report", str(tmp_path / "rep")])
    assert rc == 0
    rep = json.loads(out.read_text())
    assert rep["verdict"] == "effect" and rep["effect"] == "lining_pressure"
    assert rep["pairing"] == "mac" and rep["n_paired"] == meas.n_modes and rep["unpaired_measured"] == []
    lo, hi = rep["interval"]
    assert lo <= 3.0 <= hi
    # the summary is the mean of the per-mode table
    final = np.array([m["final_pct"] for m in rep["modes"]])
    assert rep["summary"]["mean_abs_error_pct_final"] == pytest.approx(np.mean(np.abs(final)))
    assert rep["summary"]["mean_abs_error_pct_final"] < 0.1 < rep["summary"]["mean_abs_error_pct_calibrated"]
    assert rep["summary"]["mean_mac_final"] > 0.999
    assert [c["effects"] for c in rep["comparisons"]][0] == []
    assert rep["ranking"][0]["name"] == "lining_pressure"
    md = (tmp_path / "rep" / "report.md").read_text()
    assert "**Verdict:** effect lining_pressure" in md and md.count("\n| (") == meas.n_modes
    assert (tmp_path / "rep" / "errors.png").stat().st_size > 10_000
    assert json.loads((tmp_path / "rep" / "report.json").read_text())["text"] == rep["text"]
    printed = capsys.readouterr().out
    assert printed.startswith("effect lining_pressure")


def test_calibrate_csv_with_chosen_candidates_never_forces_a_name(tmp_path, model):
    # the effect in the data is not among the candidates offered: no false attribution
    meas = synthesize(model, {"added_mass": 0.08}, noise_rel=5e-4, seed=22)
    csv = write_measured_csv(meas, tmp_path / "rotor.csv")
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    out = tmp_path / "cal.json"
    rc = main(["calibrate", str(spec), "--measured", str(csv), "--candidates", "thermal_gradient,rotation_speed",
               "--json", str(out)])
    assert rc == 0
    rep = json.loads(out.read_text())
    assert rep["pairing"] == "label"
    assert rep["verdict"] == "unexplained structured residual" and rep["effect"] is None
    assert {r["name"] for r in rep["ranking"]} == {"thermal_gradient", "rotation_speed"}


def test_bad_input_is_one_line_and_status_2(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text('[model]\nkind = "brake9000"\n')
    csv = tmp_path / "m.csv"
    csv.write_text('label,frequency_hz\n"(2,0)",1000\n')
    assert main(["calibrate", str(spec), "--measured", str(csv)]) == 2
    err = capsys.readouterr().err
    assert "model kind 'brake9000' unknown" in err and err.count("\n") == 1
    spec.write_text('[model]\nkind = "annular_rotor"\n[calibration]\nnoise = 1\n')
    assert main(["calibrate", str(spec), "--measured", str(csv)]) == 2
    assert "unknown keys ['calibration.noise']" in capsys.readouterr().err
    spec.write_text('[model]\nkind = "annular_rotor"\n')
    assert main(["calibrate", str(spec), "--measured", str(csv)]) == 2
    assert "states no sigma_hz" in capsys.readouterr().err

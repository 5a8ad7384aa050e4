"""``uqbrake demo`` at a tiny size on the cheapest oracle (Hoffmann), its resume, and its plans."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from uqbrake.cli import main

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "d"
    rc = main(["demo", "--out", str(out), "--spec", str(SPEC), "--n", "24", "--no-progress"])
    assert rc == 0
    return out


def test_tiny_demo_writes_a_report_whose_numbers_are_the_store(demo):
    from uqbrake.run.store import RunStore

    rep = demo / "report"
    for name in ("report.html", "report.md", "report.json"):
        assert (rep / name).stat().st_size > 500
    content = json.loads((rep / "report.json").read_text())
    assert content["families"]["n_families"] == 1  # Hoffmann: one coupled pair
    recs = list(RunStore.read(demo / "stores" / "hoffmann_mc").iter_records())
    assert len(recs) == 24
    k = sum(bool(np.any(r.unstable)) for r in recs)
    (row,) = content["table"]
    assert (row["k"]["hoffmann_mc"], row["n"]["hoffmann_mc"]) == (k, 24)
    html = (rep / "report.html").read_text()
    assert len(re.findall(r"<img[^>]*src='data:image/png;base64,", html)) == len(content["figures"]) >= 3
    for p in content["figures"].values():
        assert Path(p).is_file() and Path(p).stat().st_size > 1000
    assert content["notes"] and "hoffmann_mc.toml" in content["notes"][0]


def test_the_demo_output_is_ignored_by_git_wherever_it_is_written(demo, tmp_path):
    import shutil
    import subprocess

    if shutil.which("git") is None:
        pytest.skip("no git")
    assert (demo / ".gitignore").read_text().splitlines()[-1] == "*"
    clone = tmp_path / "clone"
    (clone / "docs").mkdir(parents=True)
    subprocess.run(["git", "init", "-q", str(clone)], check=True)
    shutil.copytree(demo, clone / "docs" / "my-demo")  # any name, any depth
    (clone / "notes.txt").write_text("mine")
    st = subprocess.run(["git", "-C", str(clone), "status", "--porcelain", "--untracked-files=all"],
                        capture_output=True, text=True, check=True).stdout
    assert st.splitlines() == ["?? notes.txt"]
    # the clone's own .gitignore names the default folder at any depth too
    root_ignore = (Path(__file__).resolve().parents[1] / ".gitignore").read_text().splitlines()
    assert "uqbrake-demo/" in root_ignore


def test_demo_resumes_and_extends(demo, capsys):
    assert main(["demo", "--out", str(demo), "--spec", str(SPEC), "--n", "24", "--no-progress"]) == 0
    assert "24/24 done, 0 failed, 0 computed now" in capsys.readouterr().out
    assert main(["demo", "--out", str(demo), "--spec", str(SPEC), "--n", "30", "--no-progress",
                 "--no-baselines"]) == 0
    out = capsys.readouterr().out
    assert "30/30 done, 0 failed, 6 computed now" in out
    content = json.loads((demo / "report" / "report.json").read_text())
    assert content["table"][0]["n"]["hoffmann_mc"] == 30 and content["baselines"] == {}


def test_plans_default_and_full():
    from uqbrake.demo import (
        CALIBRATION_REPORT,
        DEFAULT_SPEC,
        FE_SPECS,
        FULL_SPECS,
        demo_plan,
    )
    from uqbrake.study.spec import load_spec

    assert demo_plan() == demo_plan(fe=True)  # the default is the coarse FE study
    plan = demo_plan(tub=True)
    assert plan.specs == (DEFAULT_SPEC,) and plan.measured is None and plan.baselines and plan.calibration is None
    spec = load_spec(DEFAULT_SPEC)
    assert spec.oracle.name == "matrices" and spec.n == 60 and "NOT the paper's FE brake" in plan.description
    assert Path(spec.oracle.base_dir).is_dir()
    full = demo_plan(full=True)
    assert full.specs == FULL_SPECS and full.laws == ("coulomb", "velocity") and full.measured == "paper"
    assert [load_spec(p).n for p in full.specs] == [140, 180]
    assert {load_spec(p).oracle.name for p in full.specs} == {"fe_brake"}
    assert demo_plan(n=5).n == 5 and "n = 5" in demo_plan(n=5).description
    fe = demo_plan(fe=True)
    assert fe.specs == FE_SPECS and fe.laws == ("coulomb", "velocity") and fe.measured == "paper" and fe.baselines
    assert fe.calibration == full.calibration == (CALIBRATION_REPORT if CALIBRATION_REPORT.is_file() else None)
    fe_specs = [load_spec(p) for p in fe.specs]
    assert [(s.n, s.oracle.name, s.oracle.options["level"], s.oracle.options["basis"], s.friction_law)
            for s in fe_specs] == [(24, "fe_brake", "coarse", "nominal", "coulomb"),
                                   (24, "fe_brake", "coarse", "nominal", "velocity")]
    # the paper's inputs, only the mesh and n differ from the paper-scale specs
    assert [dict(s.parameters) for s in fe_specs] == [dict(load_spec(p).parameters) for p in full.specs]
    with pytest.raises(ValueError, match="choose one"):
        demo_plan(full=True, fe=True)


def test_refused_inputs(tmp_path, capsys):
    assert main(["demo", "--full", "--spec", str(SPEC), "--out", str(tmp_path)]) == 2
    assert main(["demo", "--full", "--fe", "--out", str(tmp_path)]) == 2
    assert main(["demo", "--tub", "--fe", "--out", str(tmp_path)]) == 2
    assert main(["demo", "--n", "0", "--out", str(tmp_path)]) == 2
    assert main(["demo", "--spec", str(tmp_path / "none.toml"), "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err.count("uqbrake: error:") == 5


def test_tub_demo_without_the_matrices_is_one_clear_line(tmp_path, monkeypatch, capsys):
    """As in an installed package outside a source checkout: the spec is there, data/ is not."""
    import uqbrake.demo
    from uqbrake.demo import DEFAULT_SPEC

    spec = tmp_path / "site" / "uqbrake" / "data" / "studies" / "demo_tub.toml"
    spec.parent.mkdir(parents=True)
    spec.write_bytes(DEFAULT_SPEC.read_bytes())
    monkeypatch.setattr(uqbrake.demo, "DEFAULT_SPEC", spec)
    assert main(["demo", "--tub", "--n", "2", "--no-progress", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("uqbrake: error: the --tub demo needs the TU Berlin brake matrices")
    assert "not shipped with the package" in err and str(tmp_path / "site" / "data" / "tub-brake-4669dof") in err
    assert not (tmp_path / "out").exists()

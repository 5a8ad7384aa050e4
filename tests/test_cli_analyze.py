"""``uqbrake track`` / ``uqbrake analyze`` in-process on a small Hoffmann Monte Carlo store."""

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from uqbrake.cli import main

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    out = tmp_path_factory.mktemp("hoffmann") / "store"
    assert main(["run", str(SPEC), "--out", str(out), "--n", "150", "--no-progress"]) == 0
    return out


def test_track_writes_families_with_one_coupled_family(store, capsys):
    assert main(["track", str(store), "--strategy", "continuation", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    fams = pd.read_parquet(store / "tracking" / "families.parquet")
    assert info["n_families"] == len(fams)
    # continuation over (mu, k22): both modes of the 2-dof model form one coupled family
    assert len(fams) == 1 and fams.loc[0, "members"] == "0+1"
    modes = pd.read_parquet(store / "tracking" / "modes.parquet")
    assert len(modes) == 2 * 150 and modes["realisation"].nunique() == 150


def test_analyze_occurrence_equals_onset_count_and_covers_exact_probability(store, tmp_path, capsys):
    out = tmp_path / "analysis.json"
    rc = main(["analyze", str(store), "--json", str(out), "--plot", str(tmp_path / "fig5"), "--baselines",
               "--squeal-lines", "none"])
    assert rc == 0
    summary = json.loads(out.read_text())
    law = summary["laws"][0]
    design = pd.read_parquet(store / "design.parquet")
    k_exact = int(np.sum(design["mu"] > ((1 - design["k22"]) ** 2 + 0.04) / 0.4))
    unstable = [f for f in summary["families"] if f["p_unstable"][law] > 0]
    assert len(unstable) == 1  # every unstable realisation lands in one family
    fam = unstable[0]
    assert fam["p_unstable"][law] == pytest.approx(k_exact / 150, abs=1e-15)
    p_exact = (0.4 - ((0.3**3 - 0.1**3) / 0.6 + 0.04) / 0.4) / 0.3  # closed-form onset, uniform inputs
    lo, hi = fam["p_ci"][law]
    assert lo <= p_exact <= hi
    assert fam["robust"] == {"0.5": fam["p_unstable"][law] > 0.5, "0.7": fam["p_unstable"][law] > 0.7}
    # the deterministic smooth baseline (medians mu = 0.25, k22 = 1.2, onset 0.2) is unstable in that family
    base = summary["baselines"][f"deterministic smooth|{law}"]
    assert base["unstable_families"] == [fam["family"]]
    assert summary["tracker"]["reference"] == f"deterministic smooth|{law}"
    assert (tmp_path / "fig5.png").stat().st_size > 1000 and (tmp_path / "fig5.svg").is_file()


def test_two_stores_compared_as_two_laws(store, tmp_path):
    other = tmp_path / "other"
    assert main(["run", str(SPEC), "--out", str(other), "--n", "60", "--no-progress"]) == 0
    out = tmp_path / "two.json"
    assert main(["analyze", str(store), str(other), "--laws", "a", "b", "--json", str(out), "--squeal-lines", "none",
                 "--thresholds", "0.5"]) == 0
    summary = json.loads(out.read_text())
    assert summary["laws"] == ["a", "b"] and summary["n_realisations"] == {"a": 150, "b": 60}
    fam = [f for f in summary["families"] if f["p_unstable"]["a"] > 0]
    assert len(fam) == 1 and fam[0]["p_unstable"]["b"] > 0
    p = fam[0]["p_unstable"]
    assert fam[0]["robust"] == {"0.5": p["a"] > 0.5 and p["b"] > 0.5}
    assert main(["analyze", str(store), "--laws", "a", "b", "--json", str(out)]) == 2


def test_bad_input_is_one_line_and_status_2(tmp_path, capsys):
    assert main(["track", str(tmp_path / "nowhere")]) == 2
    assert "is not a run store" in capsys.readouterr().err
    assert main(["analyze", str(tmp_path / "nowhere"), "--json", str(tmp_path / "a.json")]) == 2

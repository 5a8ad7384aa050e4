"""``uqbrake validate``: surrogates of a Hoffmann LHS training store (200 runs) against a direct MC
store (2000 runs) of the same inputs (``experiments/hoffmann_mc.toml``)."""

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from uqbrake.cli import main

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("validation")
    lhs = tmp / "hoffmann_lhs.toml"
    lhs.write_text(SPEC.read_text().replace('method = "mc"', 'method = "lhs"').replace("seed = 1", "seed = 7"))
    assert main(["run", str(lhs), "--out", str(tmp / "train"), "--n", "200", "--no-progress"]) == 0
    assert main(["run", str(SPEC), "--out", str(tmp / "mc"), "--n", "2000", "--no-progress"]) == 0
    return tmp / "train", tmp / "mc"


@pytest.fixture(scope="module")
def validated(stores):
    train, mc = stores
    out = train.parent / "out"
    assert main(["validate", str(train), "--mc", str(mc), "--law", "hoffmann", "--surrogate", "pce", "classified",
                 "--sizes", "25,50,100,200", "--json", str(out / "v.json"), "--plot", str(out / "conv")]) == 0
    return out, {v["surrogate"]: v for v in json.loads((out / "v.json").read_text())["validations"]}


def test_direct_mc_occurrence_is_the_closed_form_count(stores, validated):
    _, mc = stores
    _, res = validated
    design = pd.read_parquet(mc / "design.parquet")
    k = int(np.sum(design["mu"] > ((1 - design["k22"]) ** 2 + 0.04) / 0.4))  # undamped onset
    for v in res.values():
        assert v["n_train"] == 200 and v["n_mc"] == 2000 and v["law"] == "hoffmann"
        fam = v["families"][0]
        assert fam["p_mc"] == k / 2000
        lo, hi = fam["p_mc_ci"]
        assert lo < k / 2000 < hi and hi - lo < 0.05


def test_classified_converges_to_direct_mc(validated):
    _, res = validated
    fam = res["classified"]["families"][0]  # dominant family (largest P_MC)
    conv = {c["n_train"]: c for c in fam["convergence"]}
    assert sorted(conv) == [25, 50, 100, 200]
    assert conv[200]["error"] == pytest.approx(fam["error"], abs=0)  # n = 200 is the whole store
    assert fam["error"] < fam["tolerance"]  # below the sum of the two half-widths
    assert fam["agrees"]
    assert conv[200]["error"] < conv[25]["error"]


def test_pce_of_the_kinked_growth_rate_is_flagged(validated):
    # undamped Hoffmann: sigma = 0 on the stable side; a PCE's sign there is ringing, so its P is far
    # off and the validation says so (this is what the classified remedy is for)
    _, res = validated
    fam = res["pce"]["families"][0]
    assert fam["q2_method"] == "loo" and fam["q2"] > 0.9
    assert not fam["agrees"] and fam["error"] > 0.1


def test_table_and_plot_are_written(validated):
    out, res = validated
    md = (out / "v.md").read_text()
    rows = [ln for ln in md.splitlines() if ln.startswith("| hoffmann |")]
    assert len(rows) == sum(len(v["families"]) for v in res.values()) == 2
    assert "\\|ΔP\\| n=25 [%]" in md.splitlines()[0]
    for ext in ("png", "svg"):
        assert (out / f"conv.{ext}").stat().st_size > 1000


def test_absent_realisations_count_as_stable_in_direct_mc():
    from uqbrake.analysis.validation import mc_occurrence

    ids = tuple(f"mc:{i}" for i in range(10))
    rows = pd.DataFrame({"realisation": ["mc:0", "mc:1", "mc:2", "mc:3", "train:0"], "family": [4, 4, 4, 4, 4],
                         "unstable": [True, True, False, True, True], "frequency_hz": [100.0, 102, 104, 106, 1]})
    p, (lo, hi), n_present, freq = mc_occurrence(rows, SimpleNamespace(ids=ids, n=10), 4, 0.95)
    assert (p, n_present, freq) == (0.3, 4, 103.0)
    assert 0 < lo < 0.3 < hi < 1


def test_validate_bad_input(stores, tmp_path, capsys):
    train, mc = stores
    assert main(["validate", str(tmp_path), "--mc", str(mc), "--json", str(tmp_path / "x.json")]) == 2
    assert "uqbrake: error:" in capsys.readouterr().err
    assert main(["validate", str(train), "--mc", str(mc), "--sizes", "500", "--json", str(tmp_path / "x.json")]) == 2
    assert "no training size" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["validate", str(train), "--mc", str(mc), "--sizes", "0,x", "--json", str(tmp_path / "x.json")])

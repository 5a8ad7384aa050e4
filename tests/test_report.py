"""``uqbrake report`` on two small Hoffmann Monte Carlo stores (two 'laws': two friction ranges).

Hoffmann's 2-dof model has one coupled pair, so every unstable realisation puts its instability in
one family; its occurrence is then the count of records with an unstable eigenvalue, read straight
from the store (no tracking), and the closed-form flutter onset gives the same count from the design.
"""

import base64
import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from uqbrake.cli import main

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"


def _second_spec(folder: Path) -> Path:
    """hoffmann_mc with mu on [0.2, 0.5] under another study name (a second 'law')."""
    text = SPEC.read_text().replace('name = "hoffmann_mc"', 'name = "hoffmann_high"')
    text = text.replace("low = 0.1\nhigh = 0.4", "low = 0.2\nhigh = 0.5")
    assert "low = 0.2\nhigh = 0.5" in text
    p = folder / "hoffmann_high.toml"
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def stores(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    a, b = root / "low", root / "high"
    assert main(["run", str(SPEC), "--out", str(a), "--n", "60", "--no-progress"]) == 0
    assert main(["run", str(_second_spec(root)), "--out", str(b), "--n", "50", "--no-progress"]) == 0
    return a, b


@pytest.fixture(scope="module")
def report(stores, tmp_path_factory):
    out = tmp_path_factory.mktemp("out") / "rep"
    rc = main(["report", str(stores[0]), str(stores[1]), "--laws", "low", "high", "--out", str(out), "--baselines"])
    assert rc == 0
    return out, json.loads((out / "report.json").read_text())


def _unstable_count(store: Path) -> tuple[int, int]:
    from uqbrake.run.store import RunStore

    recs = list(RunStore.read(store).iter_records())
    return sum(bool(np.any(r.unstable)) for r in recs), len(recs)


def test_table_probabilities_equal_store_counts_and_closed_form(stores, report):
    from uqbrake.stats.probability import clopper_pearson_interval

    _, content = report
    assert content["families"]["n_families"] == 1  # the 2-dof model: one coupled pair
    (row,) = content["table"]
    for law, store, _mu_hi in (("low", stores[0], 0.4), ("high", stores[1], 0.5)):
        k, n = _unstable_count(store)
        design = pd.read_parquet(store / "design.parquet")
        onset = ((1 - design["k22"]) ** 2 + 0.04) / 0.4  # mu_c of the undamped model (k11=1, k12=k21=0.1, k3=1)
        assert int(np.sum(design["mu"] > onset)) == k
        assert (row["k"][law], row["n"][law]) == (k, n)
        assert row["p"][law] == pytest.approx(k / n, abs=1e-15)
        lo, hi = clopper_pearson_interval(k, n)
        assert row["ci"][law] == pytest.approx([float(lo), float(hi)], abs=1e-12)
    # robust = above 50 % under both laws
    assert row["robust"] == (min(row["p"].values()) > 0.5)
    # the smooth baselines (mu = 0.25 and 0.35, k22 = 1.2, onset 0.2) are unstable
    assert all(len(v) == 1 for v in content["baselines"].values()) and len(content["baselines"]) == 2


def test_surrogate_matches_direct_mc_and_names_mu(report):
    _, content = report
    sur = {s["law"]: s for s in content["surrogates"]}
    assert set(sur) == {"low", "high"}
    row = content["table"][0]
    for law, s in sur.items():
        assert s["p_direct"] == pytest.approx(row["p"][law], abs=1e-15)
        assert s["n_train"] == s["n"] == row["n"][law]
        assert s["q2_loo"] > 0.9  # smooth away from the onset kink
        st = s["sobol"]["outputs"][f"family {row['family']} ({law})"]["ST"]
        assert set(st) == {"mu", "k22"}
        # the surrogate probability is a different estimator (kink at the onset): same ballpark
        assert abs(s["p_surrogate"] - s["p_direct"]) < 0.2


def test_every_figure_exists_and_html_is_self_contained(report):
    out, content = report
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    assert (out / "report.html").stat().st_size > 10_000 and len(md) > 500
    srcs = re.findall(r"<img[^>]*src='([^']*)'", html)
    assert len(srcs) == len(content["figures"]) >= 3  # occurrence, 2 Sobol charts, validation
    for s in srcs:
        assert s.startswith("data:image/png;base64,")
        assert base64.b64decode(s.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert not re.search(r"(src|href)='(?!data:)", html)  # nothing fetched from elsewhere
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) == len(content["figures"])
    for link in links:
        assert (out / link).is_file() and (out / link).stat().st_size > 1000
    # every table number in the HTML is the JSON's
    row = content["table"][0]
    assert f"({row['k']['low']}/{row['n']['low']})" in html and f"({row['k']['high']}/{row['n']['high']})" in md


def test_provenance_is_the_stores(stores, report):
    from uqbrake.run.store import RunStore

    _, content = report
    prov = content["provenance"]
    for s, store in zip(prov["studies"], stores, strict=True):
        man = RunStore.read(store).manifest()
        assert s["spec_hash"] == man["spec_hash"] and s["seed"] == man["seed"] and s["n"] == man["n_design"]
    assert prov["versions"]["numpy"] == np.__version__
    model = {m["law"]: m for m in content["model"]}
    assert model["low"]["n_dof"] == [2] and model["high"]["parameters"][0]["median"] == pytest.approx(0.35)


def test_format_and_refused_inputs(stores, tmp_path, capsys):
    from uqbrake.report import ReportContent
    from uqbrake.report.render import format_hz, format_percent_ci

    assert format_percent_ci(0.4, (0.262, 0.556)) == "40.0 % [26.2, 55.6]"
    assert format_hz(2776.87) == "2777" and format_hz(0.15915) == "0.1592" and format_hz(None) == "–"
    with pytest.raises(ValueError, match="do not exist"):
        ReportContent("t", [], {}, [], {}, [], [], {}, figures={"occurrence": tmp_path / "nope.png"})
    assert main(["report", str(stores[0]), "--confidence", "1.5", "--out", str(tmp_path / "r")]) == 2
    assert main(["report", str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.count("uqbrake: error:") == 2


def test_ring_profile_turns_a_rotated_nodal_diameter_shape_real():
    from uqbrake.modes.labels import RotorSurface
    from uqbrake.report.figures import ring_profile

    rng = np.random.default_rng(3)
    th = rng.permutation(np.linspace(-np.pi, np.pi, 36, endpoint=False))
    # outer ring (r = 0.15) of 36 nodes plus an inner ring that must be ignored, in scrambled rows
    surf = RotorSurface(np.arange(72), np.concatenate([th, th]), np.concatenate([np.full(36, 0.15),
                                                                                 np.full(36, 0.1)]))
    shape = np.concatenate([2.5 * np.cos(3 * th + 0.4), rng.normal(size=36)]) * np.exp(1.1j)
    theta, w = ring_profile(surf, shape)
    assert np.all(np.diff(theta) > 0) and theta.size == 36
    c = np.cos(3 * theta + 0.4)
    np.testing.assert_allclose(w, c / c[np.argmax(np.abs(c))], atol=1e-12)  # largest entry turned to +1
    assert int(np.sum(np.sign(w) != np.roll(np.sign(w), 1))) == 6  # 3 nodal diameters: 6 sign changes


def test_calibration_summary_is_read_from_the_calibrate_report(stores, tmp_path, monkeypatch):
    from uqbrake.report.build import calibration_summary

    rep = {"model": "fe_brake", "measured": "m.csv", "n_paired": 9, "pairing": "label", "holdout": 3,
           "verdict": "no effect", "summary": {"mean_abs_error_pct_before": 13.5,
                                              "mean_abs_error_pct_calibrated": 11.25,
                                              "heldout_mean_abs_error_pct_final": 14.0},
           "final": {"parameters": {"E_z": {"value": 1.5e9, "std": 2e8}}}}
    path = tmp_path / "cal.json"
    path.write_text(json.dumps(rep))
    cal = calibration_summary(path)
    assert cal["summary"]["mean_abs_error_pct_calibrated"] == 11.25 and cal["parameters"]["E_z"]["value"] == 1.5e9
    assert cal["source"] == str(path)  # outside the working folder: as given
    monkeypatch.chdir(tmp_path)
    assert calibration_summary(path)["source"] == "cal.json"  # inside it: relative, no absolute path committed
    out = tmp_path / "r"
    assert main(["report", str(stores[0]), "--out", str(out), "--calibration", str(path)]) == 0
    md = (out / "report.md").read_text()
    assert "| mean \\|frequency error\\|, calibrated | 11.25 % |" in md and "1.5e+09 ± 2e+08" in md
    (tmp_path / "bad.json").write_text("{}")
    assert main(["report", str(stores[0]), "--out", str(out), "--calibration", str(tmp_path / "bad.json")]) == 2

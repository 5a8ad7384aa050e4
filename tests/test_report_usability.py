"""The report flags a family whose surrogate has leave-one-out Q2 < 0.5 as unusable:
two laws of a damped Hoffmann model, one whose growth rate follows the declared inputs (usable) and
one whose friction and stiffness come from each realisation's seed (pure noise to the surrogate)."""

import json
import re

import pytest

from report_doubles import SPEC

from uqbrake.cli import main



@pytest.fixture(scope="module")
def report(tmp_path_factory):
    root = tmp_path_factory.mktemp("usability")
    stores = []
    for name, fn in (("declared", "declared"), ("noise", "seed_driven")):
        spec = root / f"{name}.toml"
        spec.write_text(SPEC.format(name=name, fn=fn))
        assert main(["run", str(spec), "--out", str(root / name), "--n", "60", "--no-progress"]) == 0
        stores.append(str(root / name))
    out = root / "rep"
    # the growth-rate PCE's usability is the subject here; the why-section's choice of surrogate is
    # tests/test_report_why.py's
    assert main(["report", *stores, "--laws", "declared", "noise", "--out", str(out), "--squeal-lines", "none",
                 "--surrogate", "pce", "--no-vtu"]) == 0
    return out, json.loads((out / "report.json").read_text())


def test_usability_rule():
    from uqbrake.analysis.family_pce import MIN_USABLE_Q2, surrogate_usable, surrogate_verdict

    assert MIN_USABLE_Q2 == 0.5
    assert surrogate_usable(0.5) and not surrogate_usable(0.4999) and not surrogate_usable(float("nan"))
    assert surrogate_verdict(0.93) is None
    assert surrogate_verdict(-0.0213) == "unusable (Q2 = -0.02)"


def test_json_flags_the_noise_law_only(report):
    _, content = report
    sur = {s["law"]: s for s in content["surrogates"]}
    assert set(sur) == {"declared", "noise"}
    good, bad = sur["declared"], sur["noise"]
    assert good["q2"] == good["q2_loo"] > 0.9 and good["surrogate_usable"] is True and good["verdict"] is None
    assert bad["q2"] == bad["q2_loo"] < 0.5 and bad["surrogate_usable"] is False
    assert bad["verdict"] == f"unusable (Q2 = {bad['q2']:.2f})"
    # no Sobol chart for the unusable surrogate, one for the usable
    sobol = [k for k in content["figures"] if k.startswith("sobol:")]
    assert sobol == [f"sobol:{good['family']}:declared"]


def test_html_and_markdown_show_unusable_with_the_reason(report):
    out, content = report
    bad = next(s for s in content["surrogates"] if s["law"] == "noise")
    good = next(s for s in content["surrogates"] if s["law"] == "declared")
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    verdict = bad["verdict"]
    for text in (html, md):
        assert "explains less than half of the growth rate" in text
        assert f"family {bad['family']} under noise: {verdict}" in text
        assert f"family {bad['family']} under noise: Sobol indices {verdict}" in text
    # the table row: P surrogate and the Sobol column are the verdict; the usable row keeps its numbers
    row = next(ln for ln in md.splitlines() if re.match(rf"\| {bad['family']} \| noise \|", ln))
    assert row.count(verdict) == 2 and "%" in row  # the direct MC P stays
    good_row = next(ln for ln in md.splitlines() if re.match(rf"\| {good['family']} \| declared \|", ln))
    assert "unusable" not in good_row and f"{100 * good['p_surrogate']:.1f} %" in good_row
    assert html.count(f"<td>{verdict}</td>") == 2

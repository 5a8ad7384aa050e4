"""Critical friction and coupling partner per family over a store's unstable realisations (Hoffmann)."""

import pytest

from oracle.lumped.hoffmann import hoffmann_onset_undamped
from uqbrake.analysis.family_onsets import family_onsets


@pytest.fixture(scope="module")
def hoffmann_store(tmp_path_factory):
    from uqbrake.run.runner import run_study
    from uqbrake.study.spec import load_spec

    root = tmp_path_factory.mktemp("h")
    spec = root / "h.toml"
    spec.write_text('[study]\nname = "h"\nseed = 3\nn = 24\n[design]\nmethod = "mc"\n[oracle]\nname = "hoffmann"\n'
                    '[fixed]\nm = 1.0\nk11 = 1.0\nk12 = 0.1\nk21 = 0.1\nk3 = 1.0\nc1 = 0.0\nc2 = 0.0\n'
                    '[parameters.mu]\ndist = "uniform"\nlow = 0.1\nhigh = 0.4\nunit = "-"\n'
                    '[parameters.k22]\ndist = "uniform"\nlow = 1.1\nhigh = 1.3\nunit = "N/m"\n'
                    '[output]\nobservation_dofs = "all"\nmode_shapes = true\n')
    sp = load_spec(spec)
    run_study(sp, root / "store", workers=1, progress=False)
    return sp, root / "store"


def test_every_unstable_realisation_has_the_closed_form_onset_and_the_other_mode_as_partner(hoffmann_store):
    from uqbrake.analysis.occurrence import read_study, track_studies
    from uqbrake.oracles.registry import build_oracle

    sp, store = hoffmann_store
    study = read_study(store)
    tr = track_studies([study])
    modes = tr.modes
    unstable = modes[modes["unstable"].astype(bool)]
    fam = int(unstable["family"].mode().iloc[0])
    res = family_onsets(build_oracle(sp), study, tr, fam, "mu", n_steps=11, refine=40)
    assert len(res.rows) == int((unstable["family"] == fam).sum()) > 3
    by_id = dict(zip(study.ids, study.records, strict=True))
    for r in res.rows:
        k22 = by_id[r.realisation].params["k22"]
        assert r.critical == pytest.approx(hoffmann_onset_undamped(k22=k22), abs=1e-6)
        assert r.critical < r.value
        # the tracker merges the coalescing pair into one family: the partner is its other member
        assert r.partner_family is not None and (r.partner_family, r.partner_member) != (fam, r.member)
    assert len(res.partners()) == 1  # always the same partner family
    assert "coupling partner: family" in res.text()
    with pytest.raises(ValueError, match="unstable in no realisation"):
        family_onsets(build_oracle(sp), study, tr, 10_000, "mu")


def test_the_sweep_verb_reports_a_familys_onsets_from_its_store(hoffmann_store, tmp_path, capsys):
    import json

    from uqbrake.analysis.occurrence import read_study, track_studies
    from uqbrake.cli import main

    sp, store = hoffmann_store
    modes = track_studies([read_study(store)]).modes
    fam = int(modes[modes["unstable"].astype(bool)]["family"].mode().iloc[0])
    out = tmp_path / "f.json"
    assert main(["sweep", str(store.parent / "h.toml"), "--store", str(store), "--family", str(fam), "--param", "mu",
                 "--from", "0", "--to", "1", "--steps", "9", "--refine", "30", "--json", str(out)]) == 0
    doc = json.loads(out.read_text())
    lo, hi = sorted((hoffmann_onset_undamped(k22=1.1), hoffmann_onset_undamped(k22=1.3)))
    assert lo - 1e-6 <= doc["critical_quantiles"]["median"] <= hi + 1e-6
    assert len(doc["partners"]) == 1 and doc["partners"][0]["count"] == len(doc["rows"])
    assert "unstable from mu =" in capsys.readouterr().out
    assert main(["sweep", str(store.parent / "h.toml"), "--family", "0", "--param", "mu", "--from", "0", "--to", "1",
                 "--json", str(out)]) == 2
    assert "--store and --family go together" in capsys.readouterr().err


def test_the_velocity_laws_friction_level_is_swept_to_its_closed_form_onset(tmp_path):
    """No coefficient of the velocity law starts at 0: ``friction_scale`` scales mu_s and mu_k
    together, and its critical value times the sampled mu_k is Hoffmann's closed-form onset."""
    from uqbrake.analysis.family_onsets import FRICTION_SCALE, study_onsets
    from uqbrake.analysis.study import analyze_stores
    from uqbrake.cli import main

    spec = tmp_path / "v.toml"
    spec.write_text('[study]\nname = "v"\nseed = 4\nn = 16\n[design]\nmethod = "mc"\n[oracle]\nname = "python"\n'
                    'function = "report_doubles:velocity_hoffmann"\n'
                    '[parameters.mu_s]\ndist = "uniform"\nlow = 0.45\nhigh = 0.5\n'
                    '[parameters.mu_k]\ndist = "uniform"\nlow = 0.2\nhigh = 0.4\n'
                    '[parameters.k22]\ndist = "uniform"\nlow = 1.1\nhigh = 1.3\n'
                    '[output]\nobservation_dofs = "all"\nmode_shapes = true\n')
    store = tmp_path / "store"
    assert main(["run", str(spec), "--out", str(store), "--no-progress"]) == 0
    a = analyze_stores([store], ["v"])
    modes = a.tracking.modes
    fam = int(modes[modes["unstable"].astype(bool)]["family"].mode().iloc[0])
    out, notes = study_onsets(a, [fam], max_realisations=3, n_steps=11, refine=40)
    res = out[fam]["v"]
    assert res.param == FRICTION_SCALE and len(res.rows) == 3 and not notes
    by_id = {rid: rec for st in a.studies for rid, rec in zip(st.ids, st.records, strict=True)}
    for r in res.rows:
        p = by_id[r.realisation].params
        assert r.value == 1.0
        assert r.critical * p["mu_k"] == pytest.approx(hoffmann_onset_undamped(k22=p["k22"]), abs=1e-6)
    assert f"unstable from {FRICTION_SCALE} = " in res.text()

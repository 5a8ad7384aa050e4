"""Direct MC statistics: occurrence tables with intervals from uqbrake.stats.probability, robustness logic,
squeal matching, and a Hoffmann MC whose occurrence has a closed form."""

import numpy as np
import pandas as pd
import pytest

from oracle.cea import solve_dense
from oracle.lumped import hoffmann_qep
from uqbrake.stats.mc import family_statistics, load_measured_squeal, nearest_squeal, robust_flags
from uqbrake.stats.probability import clopper_pearson_interval
from uqbrake.modes.tracking import TrackerSettings, track_modes


def _rows(fams_unstable: dict, n: int, law: str):
    recs = []
    for fam, k in fams_unstable.items():
        for r in range(n):
            recs.append({"realisation": f"{law}-{r}", "family": fam, "frequency_hz": 1000.0 * (fam + 1) + r,
                         "real_part": float(r < k) - 0.5, "unstable": r < k, "law": law})
    return pd.DataFrame(recs)


def test_family_statistics_and_robust_flags():
    rows = pd.concat([_rows({0: 60, 1: 75, 2: 90}, 100, "coulomb"), _rows({0: 80, 1: 71, 3: 99}, 100, "velocity")])
    st = family_statistics(rows)
    assert len(st) == 6
    row = st.set_index(["law", "family"]).loc[("coulomb", 1)]
    assert row["k_unstable"] == 75 and row["p_unstable"] == 0.75
    lo, hi = clopper_pearson_interval(75, 100)
    assert (row["p_lo"], row["p_hi"]) == (float(lo), float(hi))  # computed there, not repeated
    assert row["freq_hz_q50"] == pytest.approx(2049.5)
    assert row["freq_hz_unstable_median"] == pytest.approx(2037.0)
    r5 = robust_flags(st, 0.5)
    r7 = robust_flags(st, 0.7)
    # family 2 and 3 each appear under one law only: occurrence 0 under the other, never robust
    assert dict(r5) == {0: True, 1: True, 2: False, 3: False}
    assert dict(r7) == {0: False, 1: True, 2: False, 3: False}
    assert dict(robust_flags(st, 0.7, laws=["coulomb"])) == {0: False, 1: True, 2: True, 3: False}
    with pytest.raises(ValueError, match=r"laws \['lugre'\] are not in"):
        robust_flags(st, 0.5, laws=["lugre"])


def test_nearest_squeal_with_declared_tolerance_and_paper_data():
    meas = load_measured_squeal()
    np.testing.assert_array_equal(meas, [4751.0, 6672.0, 8974.0])
    m = nearest_squeal(6500.0, meas, rtol=0.03)
    assert m.nearest_hz == 6672.0 and m.distance_hz == -172.0 and m.within  # 172 <= 200.16
    assert not nearest_squeal(6450.0, meas, rtol=0.03).within  # 222 > 200.16
    assert nearest_squeal(6450.0, meas, rtol=0.0, tol_hz=250.0).within


def test_hoffmann_mc_occurrence_matches_the_closed_form_onset_probability():
    """mu ~ U(0.1, 0.4), k22 ~ U(1.1, 1.3) as in experiments/hoffmann_mc.toml; unstable iff
    mu > mu_c(k22) = ((1 - k22)^2 + 0.04) / 0.4, so P = (0.4 - E[mu_c]) / 0.3 with
    E[(1 - k22)^2] = (0.3^3 - 0.1^3) / (3 * 0.2)."""
    rng = np.random.default_rng(2026)
    n = 300
    mu = rng.uniform(0.1, 0.4, n)
    k22 = rng.uniform(1.1, 1.3, n)
    reals = [solve_dense(*hoffmann_qep(a, k22=b)) for a, b in zip(mu, k22, strict=True)]
    nominal = solve_dense(*hoffmann_qep(0.1, k22=1.2))
    tr = track_modes(reals, reference=nominal, settings=TrackerSettings(strategy="continuation"),
                     params=np.column_stack([mu, k22]))
    assert tr.n_families == 1
    rows = tr.family_rows()
    st = family_statistics(rows, law="coulomb", n_realisations=n, confidence=0.99)
    e_mu_c = ((0.3**3 - 0.1**3) / (3 * 0.2) + 0.04) / 0.4
    p_exact = (0.4 - e_mu_c) / 0.3
    assert st.loc[0, "p_lo"] <= p_exact <= st.loc[0, "p_hi"]
    # and it counts exactly the realisations above their own onset
    mu_c = ((1 - k22) ** 2 + 0.04) / 0.4
    assert st.loc[0, "k_unstable"] == int(np.sum(mu > mu_c))


def test_occurrence_plot_draws_one_panel_per_law_with_stems_at_the_occurrence(tmp_path):
    from uqbrake.report.occurrence_plot import plot_occurrence

    rows = pd.concat([_rows({0: 60, 1: 75, 2: 0}, 40, "coulomb"), _rows({0: 20, 1: 31}, 40, "velocity")])
    rows["unstable"] = rows.groupby(["law", "family"]).cumcount() < rows["family"].map({0: 30, 1: 12, 2: 0})
    st = family_statistics(rows)
    fig, written = plot_occurrence(
        st, labels={0: "R (2,0)", 1: "IP"}, measured_hz=[4751.0, 6672.0, 8974.0], threshold=0.5,
        baselines={"deterministic smooth": {"coulomb": [1500.0]}}, path=tmp_path / "fig5",
    )
    assert [p.suffix for p in written] == [".png", ".svg"] and all(p.stat().st_size > 1000 for p in written)
    assert len(fig.axes) == 2
    for ax, law in zip(fig.axes, ["coulomb", "velocity"], strict=True):
        stems = [c for c in ax.collections if c.get_gid() == "stems"][0]
        heights = sorted(seg[1, 1] for seg in stems.get_segments())
        expect = sorted(100 * st.loc[(st["law"] == law) & (st["p_unstable"] > 0), "p_unstable"])
        np.testing.assert_allclose(heights, expect)  # family 2 (never unstable) has no stem
    assert len([ln for ln in fig.axes[0].get_lines() if ln.get_linestyle() == "--"]) == 3

"""Family labels of the occurrence chart do not print over each other, and the why-section's
figures draw from plain arrays."""

import numpy as np
import pandas as pd
import pytest

from uqbrake.report.occurrence_plot import plot_occurrence, spread_labels


def test_spread_labels_keeps_the_gap_and_centres_a_crowd():
    x = np.array([10.0, 10.1, 10.2, 30.0, 9.9])
    p = spread_labels(x, 1.0)
    s = np.sort(p)
    assert np.all(np.diff(s) >= 1.0 - 1e-12)
    crowd = [0, 1, 2, 4]
    assert np.mean(p[crowd]) == pytest.approx(np.mean(x[crowd]), abs=1e-9)  # centred on its stems
    assert p[3] == 30.0  # a lone label stays on its stem
    assert np.array_equal(np.argsort(p[crowd]), np.argsort(x[crowd]))  # order kept
    np.testing.assert_array_equal(spread_labels(np.array([1.0, 5.0]), 1.0), [1.0, 5.0])


def test_crowded_labels_do_not_overlap():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    f = np.array([4380.0, 4400.0, 4420.0, 4441.0, 4460.0, 4490.0, 9761.0, 500.0])
    p = 0.1 + 0.05 * np.arange(f.size)
    stats = pd.DataFrame({"law": "coulomb", "family": range(f.size), "p_unstable": p, "p_lo": p - 0.05,
                          "p_hi": p + 0.1, "freq_hz_q50": f})
    labels = {i: f"IN (7,{i})" for i in range(f.size)}
    fig, _ = plot_occurrence(stats, labels=labels)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    ax = fig.axes[0]
    # the text's own box (an annotation's extent includes its leader line)
    boxes = [Text.get_window_extent(t, renderer) for t in ax.texts if t.get_gid() == "family-label"]
    assert len(boxes) == f.size
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), (a, b)
        assert ax.bbox.contains(a.x0, a.y0) and a.y1 <= fig.bbox.y1  # inside the panel's space


def test_why_figures_from_arrays(tmp_path):
    from uqbrake.report.why import COMPONENT_LEGEND
    from uqbrake.report.why_figures import energy_share_figure, growth_rate_figure, whole_shape_figure

    rng = np.random.default_rng(0)
    s = rng.normal(0, 5, 40)
    p = growth_rate_figure({3: {"a": (s, s > 0), "b": (s + 1, s > -1)}}, ["a", "b"], tmp_path)
    assert p.is_file() and p.with_suffix(".svg").is_file()
    p = energy_share_figure({3: {"R": 0.6, "IP": 0.3, "C": 0.1}, 4: None}, list(COMPONENT_LEGEND), COMPONENT_LEGEND,
                            tmp_path)
    assert p.is_file()
    assert energy_share_figure({4: None}, ["R"], COMPONENT_LEGEND, tmp_path) is None
    th = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    xyz = np.column_stack([0.15 * np.cos(th), 0.15 * np.sin(th), np.zeros_like(th)])
    u = np.zeros((th.size, 3), complex)
    u[:, 2] = np.cos(3 * th) * np.exp(0.3j)
    p = whole_shape_figure([{"title": "family 3", "xyz": xyz, "u": u, "component": ["rotor"] * th.size}], tmp_path)
    assert p.is_file()
    assert whole_shape_figure([], tmp_path) is None


def test_energy_shares_of_the_unstable_modes_only():
    """A family stable in one realisation (all rotor) and unstable in another (half pad): the
    unstable-only shares are the unstable realisation's, the family's mean is the average."""
    from oracle.cea.result import CEAResult
    from oracle.fe.model import ENERGY_GROUPS
    from uqbrake.analysis.occurrence import family_energy_shares
    from uqbrake.modes.tracking import track_modes

    X = np.eye(3, dtype=complex)[:, :1]
    g = list(ENERGY_GROUPS)
    stable = np.zeros((1, len(g)))
    stable[0, g.index("rotor_out_of_plane")] = 1.0
    unstable = np.zeros((1, len(g)))
    unstable[0, g.index("rotor_out_of_plane")] = 0.5
    unstable[0, g.index("inner_pad")] = 0.5
    reals = {"s:0": CEAResult(np.array([-1.0 + 6000j]), X, np.zeros(1), "dense",
                              diagnostics={"energy_groups": g, "energy_fractions": stable.tolist()}),
             "s:1": CEAResult(np.array([5.0 + 6000j]), X, np.zeros(1), "dense",
                              diagnostics={"energy_groups": g, "energy_fractions": unstable.tolist()})}
    tr = track_modes(reals, reference="s:0")
    codes, only = family_energy_shares(tr, reals, unstable_only=True)
    _, mean = family_energy_shares(tr, reals)
    (fam,) = only
    assert only[fam][codes.index("R")] == pytest.approx(0.5) and only[fam][codes.index("IP")] == pytest.approx(0.5)
    assert mean[fam][codes.index("R")] == pytest.approx(0.75)

"""Mode tracker: constructed cases with known identities (permutation, crossing, veering, coupling)."""

from types import SimpleNamespace

import numpy as np
import pytest

from oracle.cea import CEAResult, solve_dense
from oracle.lumped import hoffmann_char_poly, hoffmann_onset_undamped, hoffmann_qep
from uqbrake.modes.tracking import TrackerSettings, continuation_order, load_tracking, track_modes

TWO_PI = 2 * np.pi


def _modes(freq_hz, shapes, sigma=None):
    """A realisation in arbitrary mode order (the tracker does not need sorted modes)."""
    freq_hz = np.asarray(freq_hz, float)
    sigma = np.zeros_like(freq_hz) if sigma is None else np.asarray(sigma, float)
    lam = sigma + 1j * TWO_PI * freq_hz
    return SimpleNamespace(eigenvalues=lam, mode_shapes=shapes, unstable=sigma > 0)


def _cea(freq_hz, shapes, sigma=None):
    """A CEAResult, modes sorted by frequency; returns it and the sorting permutation."""
    freq_hz = np.asarray(freq_hz, float)
    order = np.argsort(freq_hz)
    sigma = np.zeros_like(freq_hz) if sigma is None else np.asarray(sigma, float)
    lam = (sigma + 1j * TWO_PI * freq_hz)[order]
    return CEAResult(lam, shapes[:, order], np.zeros(order.size), "dense"), order


def _random_shapes(rng, n_obs, n_modes):
    q, _ = np.linalg.qr(rng.standard_normal((n_obs, n_modes)) + 1j * rng.standard_normal((n_obs, n_modes)))
    return q


def test_permuted_noisy_jittered_realisations_keep_their_identities():
    rng = np.random.default_rng(20261212)
    n_obs, n_modes, n_real = 40, 8, 60
    ref_shapes = _random_shapes(rng, n_obs, n_modes)
    ref_freq = np.sort(rng.uniform(1000.0, 9000.0, n_modes))
    # two near-degenerate reference modes 0.5 % apart: jitter of 1 % swaps their frequency order
    ref_freq[4] = ref_freq[3] * 1.005
    reals, truth = [_modes(ref_freq, ref_shapes)], [np.arange(n_modes)]
    n_swapped = 0
    for _ in range(n_real):
        perm = rng.permutation(n_modes)
        noise = 0.1 * (rng.standard_normal((n_obs, n_modes)) + 1j * rng.standard_normal((n_obs, n_modes)))
        scale = rng.uniform(0.5, 2.0, n_modes) * np.exp(1j * rng.uniform(0, TWO_PI, n_modes))
        shapes = (ref_shapes + noise / np.sqrt(2 * n_obs)) * scale
        freq = ref_freq * (1 + 0.01 * rng.standard_normal(n_modes))
        n_swapped += freq[4] < freq[3]
        reals.append(_modes(freq[perm], shapes[:, perm], rng.normal(0, 1.0, n_modes)[perm]))
        truth.append(perm)
    assert n_swapped > 10  # the construction really reorders the close pair by frequency
    t = track_modes(reals)
    assert t.n_families == n_modes
    fam = t.modes["family"].to_numpy().reshape(len(reals), n_modes)
    errors = int(np.sum(fam != np.array(truth)))
    assert errors == 0
    assert t.modes["mac_ref"].min() > 0.8
    assert list(t.families["n_present"]) == [n_real + 1] * n_modes


def test_crossing_frequencies_with_kept_shapes_do_not_swap_identities():
    rng = np.random.default_rng(3)
    shapes = _random_shapes(rng, 20, 3)
    ts = np.linspace(-1, 1, 21)
    reals, truth = [], []
    for t in ts:
        f = np.array([2000.0 + 200.0 * t, 2000.0 - 200.0 * t, 5000.0])  # modes 0 and 1 cross at t = 0
        r, order = _cea(f, shapes * np.exp(1j * rng.uniform(0, TWO_PI, 3)))
        reals.append(r)
        truth.append(order)
    for strategy in ("reference", "continuation"):
        tr = track_modes(reals, settings=TrackerSettings(strategy=strategy), params=ts)
        fam = tr.modes["family"].to_numpy().reshape(len(ts), 3)
        # family numbering is by reference frequency: at t = -1 mode 0 is the lower
        assert np.sum(fam != np.array(truth)) == 0, strategy
    # frequency order alone would get the crossing pair wrong on one side of the crossing
    assert sum(np.any(o != np.arange(3)) for o in truth) == 10


def _veering_case(rng, ts):
    """Two branches that veer (gap 2g at t=0) while their shapes exchange smoothly, plus a spectator."""
    phi = _random_shapes(rng, 24, 3)
    f0, d, g = 3000.0, 300.0, 15.0
    reals = []
    for t in ts:
        split = np.sqrt((d * t) ** 2 + g**2)
        theta = 0.5 * (np.pi / 2 + np.arctan(d * t / g))  # 0 at t -> -inf, pi/2 at t -> +inf
        lower = np.cos(theta) * phi[:, 0] + np.sin(theta) * phi[:, 1]
        upper = -np.sin(theta) * phi[:, 0] + np.cos(theta) * phi[:, 1]
        shapes = np.column_stack([lower, upper, phi[:, 2]]) * np.exp(1j * rng.uniform(0, TWO_PI, 3))
        r, order = _cea([f0 - split, f0 + split, 4500.0], shapes)
        assert np.all(order == np.arange(3))  # branches never cross
        reals.append(r)
    return reals


def test_veering_keeps_branch_identities_under_continuation_in_any_visiting_order():
    rng = np.random.default_rng(8)
    ts = rng.permutation(np.r_[-1.0, np.linspace(-0.99, 1.0, 60)])
    ref = int(np.flatnonzero(ts == -1.0)[0])
    reals = _veering_case(rng, ts)
    tr = track_modes(reals, reference=ref, settings=TrackerSettings(strategy="continuation"), params=ts)
    assert tr.n_families == 3
    fam = tr.modes["family"].to_numpy().reshape(len(ts), 3)
    assert np.sum(fam != np.arange(3)) == 0  # lower branch stays family 0, upper family 1
    # the shapes really were exchanged: at t = 1 the lower branch has MAC ~ 0 with its t = -1 shape
    lo_first = reals[ref].mode_shapes[:, 0]
    lo_last = reals[int(np.argmax(ts))].mode_shapes[:, 0]
    mac = abs(np.vdot(lo_first, lo_last)) ** 2 / (np.vdot(lo_first, lo_first).real * np.vdot(lo_last, lo_last).real)
    assert mac < 0.01
    # a fixed reference cannot see a veering past 45 degrees: it assigns by shape (documented)
    by_shape = track_modes(reals, reference=ref).modes["family"].to_numpy().reshape(len(ts), 3)
    assert np.all(by_shape[ts > 0.5, 0] == 1) and np.all(by_shape[ts < -0.5, 0] == 0)


def test_hoffmann_sweep_through_onset_is_one_coupled_family_with_the_larger_real_part():
    rng = np.random.default_rng(4)
    mus = rng.permutation(np.linspace(0.0, 0.4, 81))
    reals = [solve_dense(*hoffmann_qep(mu)) for mu in mus]
    ref = int(np.argmin(mus))
    tr = track_modes(reals, reference=ref, settings=TrackerSettings(strategy="continuation"), params=mus)
    assert tr.n_families == 1
    rec = tr.family_records()[0]
    assert rec.members == (0, 1) and rec.coupled and rec.n_present == mus.size
    assert rec.n_coupled == np.sum(mus > hoffmann_onset_undamped() + 1e-9)
    fr = tr.family_rows().set_index("realisation").loc[np.arange(mus.size)]
    assert np.all(fr["n_members"] == 2)
    # real part = the larger root of the characteristic quartic (independent of the CEA code)
    sigma_max = np.array([np.roots(hoffmann_char_poly(mu)).real.max() for mu in mus])
    # at the double root mu = mu_c both computations carry sqrt(eps) ~ 1e-8 error; elsewhere ~1e-15
    np.testing.assert_allclose(fr["real_part"].to_numpy(), sigma_max, rtol=0, atol=1e-7)
    mu_c = hoffmann_onset_undamped()
    assert np.all(fr["unstable"].to_numpy() == (mus > mu_c + 1e-9))
    assert fr["coupled"].sum() == np.sum(mus > mu_c + 1e-9)
    # continuous through onset: square-root growth, sigma^2 linear in mu above mu_c
    s = np.argsort(mus)
    above = mus[s] > mu_c + 0.01
    slope, _ = np.polyfit(mus[s][above], fr["real_part"].to_numpy()[s][above] ** 2, 1)
    assert slope > 0 and np.max(np.abs(np.diff(fr["real_part"].to_numpy()[s]))) < 0.02


def test_hoffmann_sweep_against_a_post_onset_reference_is_one_family():
    """Reference past onset (its two modes a coupled pair): realisations below onset, whose upper
    mode resembles neither reference shape, still join the coupled family by subspace MAC."""
    mus = np.linspace(0.0, 0.4, 41)
    reals = [solve_dense(*hoffmann_qep(mu)) for mu in mus]
    tr = track_modes(reals, reference=solve_dense(*hoffmann_qep(0.3)))
    assert tr.n_families == 1 and not tr.modes["new_family"].any()
    fr = tr.family_rows()
    np.testing.assert_allclose(fr["real_part"], [r.growth_rate.max() for r in reals], rtol=0, atol=1e-7)


def test_hoffmann_from_a_separate_nominal_reference_under_fixed_reference():
    mus = np.linspace(0.25, 0.4, 16)  # all past onset
    reals = [solve_dense(*hoffmann_qep(mu)) for mu in mus]
    nominal = solve_dense(*hoffmann_qep(0.1))
    tr = track_modes(reals, reference=nominal)
    assert tr.reference == "reference"
    assert set(tr.modes["matched_to"]) == {"reference"} and tr.modes["realisation"].nunique() == mus.size
    assert tr.n_families == 1 and tr.families.loc[0, "n_members"] == 2
    fr = tr.family_rows()
    assert len(fr) == mus.size and fr["unstable"].all()
    np.testing.assert_allclose(fr["real_part"], [r.growth_rate.max() for r in reals], rtol=1e-12)


def test_rotated_doublets_stay_in_their_two_families_by_subspace_mac():
    """A rotor doublet cos(m t), sin(m t) at nearly one frequency comes out in any rotation of its
    plane: MAC about cos^2 of the angle with each reference; the cluster's subspace MAC is 1."""
    rng = np.random.default_rng(12)
    th = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    other = _random_shapes(rng, 24, 1)[:, 0]
    doublet = np.column_stack([np.cos(3 * th), np.sin(3 * th)])
    reals = [_modes([3000.0, 3001.0, 4200.0], np.column_stack([doublet, other]))]
    for phi in rng.uniform(np.pi / 6, np.pi / 3, 20):  # 30..60 degrees: MAC 0.25..0.75 with each
        rot = doublet @ np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])
        f = 3000.0 + rng.uniform(-5, 5) + np.array([0.0, 1.0])
        reals.append(_modes(np.r_[f, 4200.0], np.column_stack([rot, other])))
    tr = track_modes(reals)
    assert tr.n_families == 3 and not tr.modes["new_family"].any()
    fam = tr.modes["family"].to_numpy().reshape(len(reals), 3)
    assert np.all(np.sort(fam[:, :2], axis=1) == [0, 1]) and np.all(fam[:, 2] == 2)
    # without clusters, rotations with cos^2 and sin^2 both below 0.6 (arccos(sqrt(0.6)) to
    # arcsin(sqrt(0.6))) start new families
    plain = track_modes(reals, settings=TrackerSettings(cluster_rtol=0.0))
    assert plain.n_families > 3


def test_threshold_starts_new_family_and_save_round_trip(tmp_path):
    rng = np.random.default_rng(9)
    shapes = _random_shapes(rng, 15, 4)
    f = np.array([100.0, 200.0, 300.0])
    reals = [_modes(f, shapes[:, :3]), _modes(f, shapes[:, [0, 1, 3]]), _modes(f * 1.01, shapes[:, [0, 1, 3]])]
    tr = track_modes(reals, settings=TrackerSettings(mac_threshold=0.5))
    fam = tr.modes["family"].to_numpy().reshape(3, 3)
    np.testing.assert_array_equal(fam, [[0, 1, 2], [0, 1, 3], [0, 1, 3]])
    assert tr.modes["new_family"].sum() == 1
    assert list(tr.families["origin"]) == ["reference"] * 3 + ["new"]
    back = load_tracking(tr.save(tmp_path / "tracking"))
    # integer ids next to the string id of a separate reference survive Parquet (as strings)
    sep = track_modes(reals[1:], reference=reals[0], settings=TrackerSettings(mac_threshold=0.5))
    back_sep = load_tracking(sep.save(tmp_path / "sep"))
    assert list(back_sep.modes["matched_to"].unique()) == ["reference"]
    np.testing.assert_array_equal(back_sep.modes["family"], fam[1:].ravel())
    np.testing.assert_array_equal(back.modes["family"], tr.modes["family"])
    np.testing.assert_allclose(back.member_shapes, tr.member_shapes)
    assert back.settings == tr.settings


def test_continuation_order_is_a_nearest_neighbour_tree():
    x = np.array([0.0, 10.0, 1.0, 2.5, 9.0])
    order, parent = continuation_order(x, start=0)
    np.testing.assert_array_equal(order, [0, 2, 3, 4, 1])
    np.testing.assert_array_equal(parent, [-1, 4, 0, 2, 3])


def test_settings_validation_messages():
    with pytest.raises(ValueError, match="mac_threshold must lie in"):
        TrackerSettings(mac_threshold=1.5)
    with pytest.raises(ValueError, match="strategy must be one of"):
        TrackerSettings(strategy="nearest")
    with pytest.raises(ValueError, match="needs params"):
        track_modes([_modes([1.0], np.ones((2, 1)))], settings=TrackerSettings(strategy="continuation"))


def test_mac_rows_track_by_the_stable_rows_when_other_rows_change_per_realisation(tmp_path):
    """A 'rotor' block of rows keeps each mode's shape (small noise); a 'pad' block of equal weight is
    redrawn in every realisation (the contact state). On all rows MAC falls near 0.5 and modes start
    new families; on the rotor rows every identity is kept and the families keep all rows."""
    rng = np.random.default_rng(20261215)
    n_rot, n_pad, n_modes, n_real = 30, 30, 6, 40
    rotor = _random_shapes(rng, n_rot, n_modes)
    freq = np.linspace(1000.0, 6000.0, n_modes)
    reals, truth = [], []
    for _ in range(n_real):
        perm = rng.permutation(n_modes)
        noise = 0.05 * (rng.standard_normal((n_rot, n_modes)) + 1j * rng.standard_normal((n_rot, n_modes)))
        pads = _random_shapes(rng, n_pad, n_modes)
        shapes = np.vstack([rotor + noise / np.sqrt(n_rot), pads])
        reals.append(_modes((freq * (1 + 0.005 * rng.standard_normal(n_modes)))[perm], shapes[:, perm]))
        truth.append(perm)
    rows = tuple(range(n_rot))
    plain = track_modes(reals)
    assert plain.n_families > 3 * n_modes
    tr = track_modes(reals, settings=TrackerSettings(mac_rows=rows))
    assert tr.n_families == n_modes
    fam = tr.modes["family"].to_numpy().reshape(n_real, n_modes)
    assert int(np.sum(fam != np.array(truth))) == 0
    assert tr.member_shapes.shape == (n_rot + n_pad, n_modes)
    back = load_tracking(tr.save(tmp_path / "rows"))
    assert back.settings == tr.settings and back.settings.mac_rows == rows
    with pytest.raises(ValueError, match="mac_rows reach row 60"):
        track_modes(reals, settings=TrackerSettings(mac_rows=(0, 60)))
    with pytest.raises(ValueError, match="mac_rows must be distinct"):
        TrackerSettings(mac_rows=(1, 1))


def test_coupled_span_bounds_chains_of_coalescing_pairs():
    """Realisation j has modes j and j+1 coalescing (one unstable, shapes at MAC 0.5, frequencies
    locked between f_j and f_j+1): unbounded, the merges chain all four reference modes (30 % apart at
    the ends) into one family; a 15 % span keeps {0, 1} and {2, 3}."""
    rng = np.random.default_rng(4)
    ref = _random_shapes(rng, 20, 4)
    f_ref = np.array([1000.0, 1100.0, 1200.0, 1300.0])
    reals = [_modes(f_ref, ref)]
    for j in range(3):
        shapes, f, sigma = ref.copy(), f_ref.copy(), -np.ones(4)
        shapes[:, j + 1] = (ref[:, j] + ref[:, j + 1]) / np.sqrt(2)
        f[j], f[j + 1] = 0.5 * (f_ref[j] + f_ref[j + 1]) * np.array([0.997, 1.003])
        sigma[j] = 5.0
        reals.append(_modes(f, shapes, sigma))
    chained = track_modes(reals)
    assert chained.n_families == 1 and chained.families.loc[0, "members"] == "0+1+2+3"
    bounded = track_modes(reals, settings=TrackerSettings(coupled_span_rtol=0.15))
    assert list(bounded.families["members"]) == ["0+1", "2+3"]
    # the blocked pair (realisation 2: modes 1 and 2) is still flagged as coalescing there
    rows = bounded.modes[bounded.modes["realisation"] == 2]
    assert rows["coupled"].tolist() == [False, True, True, False]
    with pytest.raises(ValueError, match="coupled_span_rtol must be finite and > 0"):
        TrackerSettings(coupled_span_rtol=0.0)

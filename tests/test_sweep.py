"""Stability maps by continuation: onsets against Hoffmann's closed forms, the coupling partner."""

import numpy as np
import pytest

from oracle.lumped.hoffmann import hoffmann_onset, hoffmann_onset_undamped
from uqbrake.analysis.sweep import onsets, sweep, track_branches
from uqbrake.oracles.lumped import HoffmannOracle

BASE = {"m": 1.0, "k11": 1.0, "k12": 0.1, "k21": 0.1, "k22": 1.2, "k3": 1.0}


def _run(base, values):
    oracle = HoffmannOracle()
    res = sweep(oracle, base, "mu", values)
    return oracle, track_branches(values, res)


def test_undamped_hoffmann_onset_and_partner():
    values = np.linspace(0.0, 0.4, 41)
    oracle, br = _run({**BASE, "c1": 0.0, "c2": 0.0}, values)
    assert br.n_branches == 2  # the two modes are followed through the merging point as two branches
    found = onsets(br, sigma_tol=1e-9, refine=lambda mu: oracle({**BASE, "c1": 0.0, "c2": 0.0, "mu": mu}))
    assert len(found) == 1
    on = found[0]
    assert on.value == pytest.approx(hoffmann_onset_undamped(), abs=1e-6)
    assert on.partner == 1 - on.branch
    g0, g1 = on.partner_gap_hz
    assert g1 < 0.05 * g0  # the two frequencies merged


@pytest.mark.parametrize("c1,c2", [(0.02, 0.02), (0.02, 0.0)])
def test_damped_hoffmann_onset_matches_routh_hurwitz(c1, c2):
    base = {**BASE, "c1": c1, "c2": c2}
    values = np.linspace(0.0, 0.6, 31)
    oracle, br = _run(base, values)
    coarse = onsets(br)
    fine = onsets(br, refine=lambda mu: oracle({**base, "mu": mu}))
    exact = hoffmann_onset(c1=c1, c2=c2)
    assert len(fine) == 1
    assert fine[0].value == pytest.approx(exact, abs=1e-7)
    assert coarse[0].value == pytest.approx(exact, abs=0.02)  # grid step 0.02, linear interpolation
    assert fine[0].partner is not None


def test_a_mode_destabilised_by_negative_damping_has_no_partner():
    """Uncoupled modes (k12 = k21 = 0), the x mode's damping swept from +0.05 to -0.05 (as -c1 rises):
    it goes unstable alone at c1 = 0, and its frequency gap to the other mode does not close."""
    base = {**BASE, "k12": 0.0, "k21": 0.0, "c2": 0.01, "mu": 0.3}
    oracle = HoffmannOracle()
    neg_c1 = np.linspace(-0.05, 0.05, 11)
    br = track_branches(neg_c1, [oracle({**base, "c1": -v}) for v in neg_c1])
    found = onsets(br)
    assert len(found) == 1 and found[0].partner is None
    assert found[0].value == pytest.approx(0.0, abs=1e-9)


def test_sweep_refuses_values_that_do_not_increase():
    with pytest.raises(ValueError, match="must increase"):
        sweep(HoffmannOracle(), BASE, "mu", [0.1, 0.1, 0.2])
    with pytest.raises(ValueError, match="at least 2 values"):
        sweep(HoffmannOracle(), BASE, "mu", [0.1])


def test_the_sweep_verb_writes_the_onset_and_the_diagram(tmp_path, capsys):
    import json

    from uqbrake.cli import main

    spec = tmp_path / "h.toml"
    spec.write_text('[study]\nname = "h"\nseed = 1\nn = 4\n[design]\nmethod = "mc"\n[oracle]\nname = "hoffmann"\n'
                    '[fixed]\nm = 1.0\nk11 = 1.0\nk12 = 0.1\nk21 = 0.1\nk3 = 1.0\nc1 = 0.02\nc2 = 0.02\n'
                    '[parameters.mu]\ndist = "uniform"\nlow = 0.1\nhigh = 0.4\nunit = "-"\n'
                    '[parameters.k22]\ndist = "uniform"\nlow = 1.1\nhigh = 1.3\nunit = "N/m"\n')
    out = tmp_path / "s.json"
    rc = main(["sweep", str(spec), "--param", "mu", "--from", "0", "--to", "0.6", "--steps", "13", "--refine", "30",
               "--sigma-tol", "1e-12", "--rel-tol", "0", "--set", "k22=1.2", "--json", str(out),
               "--plot", str(tmp_path / "d")])
    assert rc == 0
    doc = json.loads(out.read_text())
    assert doc["base"]["k22"] == 1.2 and len(doc["values"]) == 13
    (on,) = doc["onsets"]
    assert on["critical_value"] == pytest.approx(hoffmann_onset(c1=0.02, c2=0.02), abs=1e-7)
    assert on["partner"] is not None
    assert (tmp_path / "d.png").stat().st_size > 0 and (tmp_path / "d.svg").stat().st_size > 0
    assert "mu_crit = " in capsys.readouterr().out
    for bad, msg in ((["--param", "nu"], "--param 'nu' is not a parameter"),
                     (["--param", "mu", "--set", "q=1"], "--set q: not a parameter"),
                     (["--param", "mu", "--steps", "1"], "--steps 1: expected at least 2")):
        assert main(["sweep", str(spec), *bad, "--from", "0", "--to", "1", "--json", str(out)]) == 2
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_oscillator_grid_partners_belong_to_the_same_oscillator():
    """Two friction oscillators without neighbour springs, made unequal by the stiffness scatter: each
    goes unstable by coupling its own two modes, so every partner found lies in its branch's oscillator."""
    from oracle.lumped import OscillatorGrid, grid_dofs
    from uqbrake.oracles.lumped import OscillatorGridOracle

    base = {"n_rows": 1, "n_cols": 2, "k_nx": 0.0, "k_ny": 0.0, "stiffness_scatter": 0.3}
    oracle = OscillatorGridOracle()
    seed = np.random.SeedSequence(11)
    values = np.linspace(0.0, 2.0, 41)
    br = track_branches(values, sweep(oracle, base, "mu_c", values, seed=seed))
    found = onsets(br, rel_tol=1e-6)  # undamped: round-off growth rates below the onsets
    assert len(found) == 2  # one onset per oscillator
    dofs = grid_dofs(OscillatorGrid(n_rows=1, n_cols=2))
    owner = np.empty(4, int)
    for k, (x, y) in enumerate(zip(dofs["x"], dofs["y"], strict=True)):
        owner[[x, y]] = k

    def oscillator(b, step):
        shape = np.abs(br.shapes[step][:, br.mode_index[step, b]]) ** 2
        return int(np.argmax(np.bincount(owner, weights=shape)))

    for on in found:
        step = int(np.searchsorted(values, on.value))
        assert on.partner is not None
        assert oscillator(on.branch, step) == oscillator(on.partner, step)

"""The ``fe_brake_rom`` study oracle through the runner (uqbrake.oracles.rom), coarse FE brake.

Spec parsing and the oracle's plain-data set-up are fast; the studies are slow-marked. The study
of 6 realisations (inputs as benchmarks/rom_speed.py, 8 training points: 16 full-space solves, plus
6 ``fe_brake`` full solves to compare with) took 142 s under load 10 on the 2-core machine; measured
there: no fallback, 8 unstable modes compared. With 3 training points (or 6 in a narrow box) every
realisation fell back, on a badly represented mode and on a spurious Ritz value respectively.
With a basis of band vectors alone every realisation falls back with 8 training points too: the
modes of the lumped calliper and bracket bodies at 370-750 Hz, below the band, are not in the band's
eigenvectors, and give one spurious interior Ritz value per solve (backward error 5.6e-5, 21 ROM vs
20 full modes; POD energy 1 - 1e-7 and 1 - 1e-6 moved it, 1248 Hz and 1930 Hz, without removing
it). So the basis also holds the nominal real modes below the training band (oracle.rom.modes_below).
"""

from pathlib import Path

import numpy as np
import pytest

from oracle.cea import match_eigenvalues

from uqbrake.run.runner import run_study
from uqbrake.study.spec import SpecError, parse_spec
from uqbrake.run.store import RunStore

ROOT = Path(__file__).resolve().parent.parent

STUDY = """
[study]
name = "rom_small"
seed = 5
n = {n}
[design]
method = "lhs"
[oracle]
name = "{oracle}"
model = "brake.toml"
level = "coarse"
{extra}
[friction]
law = "coulomb"
[fixed]
pressure = {{ value = 1.0, unit = "MPa" }}
[parameters.mu_c]
dist = "uniform"
low = 0.30
high = 0.55
[parameters.E_x]
dist = "lognormal"
mean = 10.88
cv = 0.2
unit = "GPa"
[parameters.E_z]
dist = "lognormal"
mean = 3.05
cv = 0.2
unit = "GPa"
[parameters.G_xz]
dist = "lognormal"
mean = 2.77
cv = 0.49
unit = "GPa"
[band]
fmin_hz = 1000.0
fmax_hz = 3000.0
"""


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    """The default brake with Rayleigh damping (the ROM needs affine damping), in a temp folder."""
    text = (ROOT / "oracle" / "fe" / "default_brake.toml").read_text()
    assert 'model = "modal_table"' in text
    d = tmp_path_factory.mktemp("model")
    (d / "brake.toml").write_text(text.replace('model = "modal_table"', 'model = "rayleigh"', 1))
    return d


def study(model_dir, n=4, oracle="fe_brake_rom", extra="n_train = 3"):
    return parse_spec(STUDY.format(n=n, oracle=oracle, extra=extra), source="rom.toml", base_dir=model_dir)


def test_spec_accepts_rom_options_and_refuses_bad_ones(model_dir):
    s = study(model_dir, extra="n_train = 5\ntrain_seed = 2\ntolerance = 1e-6\nreal_tolerance = 0.1\nbasis_size = 40")
    assert s.oracle.name == "fe_brake_rom"
    o = s.oracle.options
    assert ((o["n_train"], o["train_seed"], o["tolerance"], o["real_tolerance"], o["basis_size"])
            == (5, 2, 1e-6, 0.1, 40))
    assert study(model_dir, extra="").oracle.options["n_train"] == 8  # default
    for bad, where in (("n_train = 1", "oracle.n_train"), ("tolerance = -1.0", "oracle.tolerance"),
                       ("basis_size = 0", "oracle.basis_size"), ("method = 'full'", "method")):
        with pytest.raises(SpecError, match=where):
            study(model_dir, extra=bad)


def test_rom_oracle_training_design_and_key(model_dir):
    from uqbrake.oracles import build_oracle
    from uqbrake.oracles.rom import FEBrakeRomOracle, training_key

    s = study(model_dir, extra="n_train = 5\ntrain_seed = 2")
    o = build_oracle(s)
    assert isinstance(o, FEBrakeRomOracle) and o.full.method == "full" and o.full.level == "coarse"
    pts = o.training_points
    assert len(pts) == 5 and all(p["pressure"] == 1.0 for p in pts)
    mu = sorted(p["mu_c"] for p in pts)
    # Latin hypercube on the 2 %..98 % quantile box: one point per fifth of [0.305, 0.545]
    lo, hi = 0.30 + 0.02 * 0.25, 0.30 + 0.98 * 0.25
    edges = np.linspace(lo, hi, 6)
    assert all(edges[k] <= m <= edges[k + 1] for k, m in enumerate(mu)), (mu, edges)
    assert build_oracle(s).training_points == pts  # seeded
    assert build_oracle(study(model_dir, extra="n_train = 5\ntrain_seed = 3")).training_points != pts
    # the key ignores the acceptance tolerances and n, not the training
    k = training_key(s)
    assert training_key(study(model_dir, n=9, extra="n_train = 5\ntrain_seed = 2\ntolerance = 1e-5")) == k
    assert training_key(study(model_dir, extra="n_train = 6\ntrain_seed = 2")) != k
    assert o.bind_store("/x/s").basis_path == Path(f"/x/s/rom/basis-{k}.npz")


def _records(out):
    return sorted((r for r in RunStore.read(out).iter_records() if r.status == "done"), key=lambda r: r.index)


@pytest.mark.slow
def test_rom_study_matches_fe_brake_full_and_persists_its_basis(model_dir, tmp_path, monkeypatch):
    from uqbrake.oracles import rom as rom_oracle
    from uqbrake.oracles.rom import rom_fallbacks

    s = study(model_dir, n=6, extra="n_train = 8")
    out = tmp_path / "rom"
    summary = run_study(s, out, progress=False)
    assert summary.n_done == 6 and summary.n_failed == 0
    recs = _records(out)
    basis_files = list((out / "rom").glob("basis-*.npz"))
    assert len(basis_files) == 1
    fb = rom_fallbacks(recs)
    assert fb["n_rom"] == 6, fb
    # the same samples through fe_brake, method = full (what the basis was trained on)
    full = _records(run_study(study(model_dir, n=6, oracle="fe_brake", extra='method = "full"'),
                              tmp_path / "full", progress=False).store)
    assert [r.params for r in full] == [r.params for r in recs]
    n_unstable = 0
    for r, f in zip(recs, full, strict=True):
        assert r.mode_shapes.shape == f.mode_shapes.shape and np.array_equal(r.observation_dofs, f.observation_dofs)
        assert len(r.diagnostics["dominant"]) == r.n_modes
        assert r.diagnostics["rom"] and "rom_indicator_max" in r.diagnostics
        if r.diagnostics["rom_fell_back"]:
            assert r.method == "full" and np.array_equal(r.eigenvalues, f.eigenvalues)
            continue
        assert r.method == "projection" and r.n_modes == f.n_modes
        i, j = match_eigenvalues(f.eigenvalues, r.eigenvalues)
        lf, lr = f.eigenvalues[i], r.eigenvalues[j]
        np.testing.assert_allclose(lr.imag, lf.imag, rtol=1e-3)  # RomSettings.ftol: frequency within 0.1 %
        un = f.unstable[i]
        np.testing.assert_array_equal(r.unstable[j], un)
        # the stated real-part tolerance on modes the full solver calls unstable
        assert np.all(np.abs(lr.real - lf.real)[un] <= 0.05 * np.abs(lf.real[un])), (lr[un], lf[un])
        n_unstable += int(un.sum())
    print(f"fe_brake_rom: {fb['n_fell_back']} of 6 fell back, {n_unstable} unstable modes compared")

    # resume in a fresh process (module cache cleared): the basis is loaded from the store, never
    # retrained, and the recomputed realisation gives the same record
    first = recs[0]
    RunStore.read(out).record_path(first.key).unlink()
    rom_oracle._ROMS.clear()
    monkeypatch.setattr(rom_oracle.FEBrakeRomOracle, "_train", lambda *a: pytest.fail("retrained"))
    summary = run_study(s, out, progress=False)
    assert summary.n_computed == 1 and summary.n_done == 6
    assert RunStore.read(out).read_record(first.key).fingerprint() == first.fingerprint()
    (rom,) = rom_oracle._ROMS.values()
    assert rom.offline["loaded_from"] == str(basis_files[0])
    # with the nominal modes below the band in the basis (oracle.rom.modes_below) the spurious interior
    # Ritz value of the rigid-body calliper model is gone: most realisations are accepted again
    assert fb["n_fell_back"] <= 2, fb
    assert n_unstable >= 1


@pytest.mark.slow
def test_tiny_basis_falls_back_and_records_it(model_dir, tmp_path, capsys):
    from uqbrake.oracles.rom import rom_fallbacks

    s = study(model_dir, n=3, extra="n_train = 2\nbasis_size = 6")
    run_study(s, tmp_path / "tiny", progress=False)
    recs = _records(tmp_path / "tiny")
    fb = rom_fallbacks(recs)
    assert fb["n_rom"] == 3 and fb["n_fell_back"] == 3, fb
    for r, row in zip(recs, fb["fell_back"], strict=True):
        assert r.method == "full" and r.diagnostics["rom_basis_size"] == 6 and row["reason"]
        assert r.n_modes > 0 and len(r.diagnostics["dominant"]) == r.n_modes
    # uqbrake status shows the count
    import json

    from uqbrake.cli import main

    main(["status", str(tmp_path / "tiny"), "--json"])
    st = json.loads(capsys.readouterr().out)
    assert st["rom"]["n_fell_back"] == 3 and st["rom"]["n_rom"] == 3


def test_reduced_energy_fractions_equal_lifted_ones():
    from oracle.fe.model import build_model
    from oracle.fe.realisation import energy_fractions
    from oracle.fe.spec import load_spec

    from uqbrake.oracles.rom import energy_forms, reduced_energy_fractions

    model = build_model(load_spec(level="coarse"))
    rng = np.random.default_rng(0)
    V = rng.standard_normal((model.n_dof, 12))
    Q = rng.standard_normal((12, 5)) + 1j * rng.standard_normal((12, 5))
    ref = energy_fractions(model, V @ Q)
    np.testing.assert_allclose(reduced_energy_fractions(energy_forms(model, V), Q), ref, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(ref.sum(axis=1), 1.0)


@pytest.mark.slow
def test_rom_study_with_two_workers_trains_once_and_matches_one_worker(model_dir, tmp_path):
    """A process pool of 2 (the runner's local pool, spawned workers) gives bit-identical records
    to the in-process run, and trains the basis once: one line in the training log, every record
    computed by the training worker says so, the others come from the second worker, which loaded
    the persisted basis (waiting on the file lock while it was trained) after the training ended. Coarse mesh,
    2 training points, 6 realisations, tolerances wide open (no fallback: only the ROM answers)."""
    from uqbrake.oracles.rom import training_log

    extra = "n_train = 2\ntolerance = 1.0\nreal_tolerance = 1e6"
    one = run_study(study(model_dir, n=6, extra=extra), tmp_path / "one", workers=1, progress=False)
    two = run_study(study(model_dir, n=6, extra=extra), tmp_path / "two", workers=2, progress=False)
    assert (one.n_done, two.n_done) == (6, 6) and two.backend == "process-pool(2)", (one, two)
    r1, r2 = _records(tmp_path / "one"), _records(tmp_path / "two")
    assert [r.key for r in r1] == [r.key for r in r2]
    assert [r.fingerprint() for r in r1] == [r.fingerprint() for r in r2]
    assert not any(r.diagnostics["rom_fell_back"] for r in r2)
    assert len(training_log(tmp_path / "one")) == 1
    (run,) = training_log(tmp_path / "two")
    pids = {r.timings["t_rom_pid"] for r in r2}
    assert len(pids) == 2 and run["pid"] in pids, (pids, run)
    for r in r2:
        t = r.timings
        if t["t_rom_pid"] == run["pid"]:
            assert t["t_rom_basis_trained_s"] > 0 and t["t_rom_basis_ready_unix"] >= run["end_unix"]
        else:  # waited for the lock and loaded
            assert t["t_rom_basis_trained_s"] == 0.0
            assert t["t_rom_basis_ready_unix"] >= run["end_unix"]

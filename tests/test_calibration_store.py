"""Stored model evaluations: an interrupted ``uqbrake calibrate`` resumes and gives the same report."""

import json

import numpy as np
import pytest

from uqbrake.calibration import AnnularRotorModel, StoredModel, synthesize, write_measured_uff
from uqbrake.calibration import spec as spec_module
from uqbrake.calibration.spec import load_calibration_spec, run_calibration
from uqbrake.cli import main

from test_calibration_cli import SPEC  # the annular-rotor calibration spec of the CLI tests


class Interrupt(Exception):
    """Stands for the kill of a long calibration (not a ValueError: nothing catches it)."""


class CountingModel:
    """An annular rotor counting its evaluations and raising :class:`Interrupt` after ``stop_after``."""

    def __init__(self, stop_after=None, **options):
        self.m = AnnularRotorModel(**options)
        self.parameters, self.candidates = self.m.parameters, self.m.candidates
        self.observation_points = self.m.observation_points
        self.observation_directions = getattr(self.m, "observation_directions", None)
        self.calls = 0
        self.stop_after = stop_after

    def _count(self):
        if self.stop_after is not None and self.calls >= self.stop_after:
            raise Interrupt(f"stopped after {self.calls} evaluations")
        self.calls += 1

    def __call__(self, theta=None):
        self._count()
        return self.m(theta)

    def frequency_sensitivities(self, theta, names):
        self._count()
        return self.m.frequency_sensitivities(theta, names)


@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    model = AnnularRotorModel()
    meas = synthesize(model, {"E": 1.03 * model.modulus, "lining_pressure": 3.0}, noise_rel=5e-4, seed=21)
    return write_measured_uff(meas, tmp_path_factory.mktemp("meas") / "rotor.uff")


@pytest.fixture()
def spec(tmp_path):
    path = tmp_path / "spec.toml"
    path.write_text(SPEC)
    return load_calibration_spec(path)


def _use(monkeypatch, factory):
    monkeypatch.setitem(spec_module.MODEL_KINDS, "annular_rotor", factory)


def test_interrupted_calibration_resumes_to_the_same_report(tmp_path, spec, measured, monkeypatch, capsys):
    models = []

    def factory(stop_after=None):
        def build(**options):
            models.append(CountingModel(stop_after, **options))
            return models[-1]
        return build

    # reference: no store
    _use(monkeypatch, factory())
    ref = run_calibration(spec, measured, holdout=4, store=False)
    n_total = models[-1].calls
    assert n_total > 40  # a calibration with candidates makes many evaluations

    store = tmp_path / "store"
    stop = n_total // 4  # the reference asks for some points more than once; the store computes each once
    _use(monkeypatch, factory(stop))
    with pytest.raises(Interrupt):
        run_calibration(spec, measured, holdout=4, store=store, progress=False)
    assert models[-1].calls == stop
    files = sorted(p.name for p in store.iterdir())
    assert sum(f.endswith(".npz") for f in files) == stop  # every finished evaluation is on disk
    assert not any(".tmp" in f for f in files)
    assert ".gitignore" in files and "fingerprint.json" in files

    # the rerun computes only what the first run did not reach, and reports the same
    _use(monkeypatch, factory())
    capsys.readouterr()
    rep = run_calibration(spec, measured, holdout=4, store=store, progress=False)
    resumed = models[-1].calls
    assert 0 < resumed < n_total
    assert json.dumps(rep, sort_keys=True) == json.dumps(ref, sort_keys=True)
    assert f"calibrate: {resumed} model evaluations computed" in capsys.readouterr().err

    # a third run computes nothing
    _use(monkeypatch, factory())
    assert json.dumps(run_calibration(spec, measured, holdout=4, store=store, progress=False),
                      sort_keys=True) == json.dumps(ref, sort_keys=True)
    assert models[-1].calls == 0
    # the number of distinct evaluations is what the two runs computed together
    assert sum(p.suffix == ".npz" for p in store.iterdir()) == stop + resumed < n_total


def test_stored_predictions_are_bitwise_the_models(tmp_path):
    model = AnnularRotorModel()
    theta = {"E": 1.01 * model.modulus, "added_mass": 0.02}
    first = StoredModel(model, tmp_path, progress=False)
    a = first(theta)
    S = first.frequency_sensitivities(theta, ["E", "rho"])
    assert (first.n_computed, first.n_loaded) == (2, 0)
    again = StoredModel(AnnularRotorModel(), tmp_path, progress=False)
    b = again(theta)
    S2 = again.frequency_sensitivities(theta, ["E", "rho"])
    assert (again.n_computed, again.n_loaded) == (0, 2)
    np.testing.assert_array_equal(b.freq_hz, a.freq_hz)
    assert b.labels == a.labels and b.components == a.components
    assert b.shapes.dtype == a.shapes.dtype
    np.testing.assert_array_equal(b.shapes, a.shapes)
    np.testing.assert_array_equal(S2, S)
    # another parameter order is another key; a value one ulp away is another evaluation
    again.frequency_sensitivities(theta, ["rho", "E"])
    again({**theta, "E": np.nextafter(theta["E"], np.inf)})
    assert again.n_computed == 2
    # passes the model's other attributes through
    np.testing.assert_array_equal(again.observation_points, model.observation_points)


def test_a_store_of_another_model_is_refused(tmp_path, measured, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    store = tmp_path / "store"
    assert main(["calibrate", str(spec), "--measured", str(measured), "--holdout", "4", "--candidates",
                 "lining_pressure", "--store", str(store)]) == 0
    assert "calibrate: " in capsys.readouterr().err
    spec.write_text(SPEC.replace("[calibration]", "[model.options]\nthickness = 0.014\n\n[calibration]"))
    assert main(["calibrate", str(spec), "--measured", str(measured), "--store", str(store)]) == 2
    err = capsys.readouterr().err
    assert "holds evaluations of another model" in err and "options" in err and "0.014" in err


def test_report_folder_keeps_its_evaluations_unless_told_not_to(tmp_path, measured):
    spec = tmp_path / "spec.toml"
    spec.write_text(SPEC)
    args = ["calibrate", str(spec), "--measured", str(measured), "--holdout", "4", "--candidates",
            "lining_pressure"]
    assert main(args + ["--report", str(tmp_path / "rep")]) == 0
    ev = tmp_path / "rep" / "evaluations"
    assert (ev / ".gitignore").read_text().splitlines()[-1] == "*"
    assert any(p.suffix == ".npz" for p in ev.iterdir())
    assert main(args + ["--report", str(tmp_path / "rep2"), "--no-store"]) == 0
    assert not (tmp_path / "rep2" / "evaluations").exists()


def test_progress_lines_when_stderr_is_not_a_terminal(tmp_path, capsys):
    model = StoredModel(AnnularRotorModel(), tmp_path, log_every=3)
    E = model.inner.modulus
    for k in range(7):
        model({"E": E * (1.0 + 1e-3 * k)})
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("calibrate:")]
    assert len(lines) == 2
    assert lines[1].startswith("calibrate: 6 model evaluations computed (0 read from")

"""Run-store records: round trip through the file bit for bit, validation, content keys."""

import dataclasses

import numpy as np
import pytest

from uqbrake.run.store import RealisationRecord, RunStore, record_key

KEY = "0123456789abcdef0123456789abcdef"


def record(**kw):
    base = dict(key=KEY, index=3, params={"mu": 0.25, "k22": 1.2}, seed_entropy=1, spawn_key=(3,), status="done",
                eigenvalues=[0.1 + 1j, -0.1 + 1.1j], residuals=[1e-16, 2e-16],
                mode_shapes=np.array([[1, 0.5j], [0.2, 1]]), observation_dofs=[0, 1], method="dense",
                unstable_tol=1e-8, diagnostics={"n_dof": 2}, timings={"t_solve_s": 1e-4}, oracle_version="0.1.0")
    base.update(kw)
    return RealisationRecord(**base)


def test_round_trip_is_bit_identical(tmp_path):
    rec = record()
    path = tmp_path / "r.npz"
    path.write_bytes(rec.to_bytes())
    back = RealisationRecord.from_file(path)
    assert back.fingerprint() == rec.fingerprint()
    assert back.timings == rec.timings and back.params == rec.params and back.spawn_key == (3,)
    assert list(back.unstable) == [True, False]
    # timings do not count, every other field does
    assert record(timings={"t_solve_s": 9.0}).fingerprint() == rec.fingerprint()
    assert record(eigenvalues=[0.1 + 1j, -0.1 + 1.1000000000000003j]).fingerprint() != rec.fingerprint()
    assert record(spawn_key=(4,)).fingerprint() != rec.fingerprint()


def test_record_is_frozen_and_validated():
    rec = record()
    with pytest.raises(dataclasses.FrozenInstanceError):
        rec.status = "failed"
    with pytest.raises(ValueError):
        rec.eigenvalues[0] = 0  # arrays are read-only
    with pytest.raises(ValueError, match="status must be one of"):
        record(status="running")
    with pytest.raises(ValueError, match="needs its error message"):
        record(status="failed", error=None)
    with pytest.raises(ValueError, match="residuals has 1 entries for 2 eigenvalues"):
        record(residuals=[1e-16])
    with pytest.raises(ValueError, match="key must be 32 lower-case hex digits"):
        record(key="xyz")
    with pytest.raises(ValueError, match=r"mode_shapes must have shape \(n_obs, 2\)"):
        record(mode_shapes=np.ones((2, 3)))


def test_record_key_is_exact_and_order_free():
    o = {"oracle": {"name": "hoffmann"}}
    a = record_key(o, {"mu": 0.25, "k22": 1.2})
    assert a == record_key(o, {"k22": 1.2, "mu": 0.25})
    assert a != record_key(o, {"mu": np.nextafter(0.25, 1.0), "k22": 1.2})  # one ulp
    assert a != record_key({"oracle": {"name": "matrices"}}, {"mu": 0.25, "k22": 1.2})
    assert a != record_key(o, {"mu": 0.25, "k22": 1.2}, seed=(1, (0,)))
    assert len(a) == 32


def test_a_finished_record_supersedes_a_failure(tmp_path):
    store = RunStore(tmp_path)
    store.records_dir.mkdir()
    store.write_record(record(status="failed", error="RuntimeError: boom", eigenvalues=[], residuals=[],
                              mode_shapes=np.zeros((0, 0)), observation_dofs=None))
    assert store.record_keys() == (set(), {KEY})
    assert store.read_record(KEY).error == "RuntimeError: boom"
    store.write_record(record())
    assert store.record_keys() == ({KEY}, set())
    assert store.read_record(KEY).status == "done"

"""``--mac-dofs``: which observation rows the tracker compares (rotor rows of an FE brake store)."""

import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from uqbrake.cli import main
from uqbrake.analysis.occurrence import fe_rotor_rows, store_mac_rows
from uqbrake.errors import UqbrakeError

SPEC = Path(__file__).resolve().parents[1] / "experiments" / "hoffmann_mc.toml"


def _fake_model():
    """Rotor nodes 0..3, a pad node 4, a calliper node 5 (3 DOFs each); node 0 clamped."""
    comp = np.array([0, 0, 0, 0, 1, 3])
    free = np.arange(3, 18)  # node 0's DOFs removed
    obs = np.array([2, 3, 4, 9, 10, 11, 12, 14])  # free indices: nodes 1, 2, 4, 4, 4, 5, 5
    return SimpleNamespace(node_component=comp, free=free, observation_dofs=obs)


def test_fe_rotor_rows_pick_the_rows_of_rotor_nodes():
    m = _fake_model()
    # free index 2 -> DOF 5 (node 1), 3, 4 -> DOFs 6, 7 (node 2); 9.. -> DOFs 12.. (nodes 4, 5)
    np.testing.assert_array_equal(fe_rotor_rows(m), [0, 1, 2])
    np.testing.assert_array_equal(fe_rotor_rows(m, [9, 3, 10, 0]), [1, 3])
    with pytest.raises(ValueError, match="no rotor DOF"):
        fe_rotor_rows(m, [9, 10])


@pytest.fixture(scope="module")
def store(tmp_path_factory):
    out = tmp_path_factory.mktemp("hoffmann") / "store"
    assert main(["run", str(SPEC), "--out", str(out), "--n", "20", "--no-progress"]) == 0
    return out


def test_mac_dofs_all_rows_for_a_non_fe_store_and_rotor_refused(store, capsys):
    assert store_mac_rows(store, "all") is None
    assert store_mac_rows(store, "auto") is None
    with pytest.raises(UqbrakeError, match="needs an fe_brake study"):
        store_mac_rows(store, "rotor")
    assert main(["track", str(store), "--mac-dofs", "auto", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    meta = json.loads((store / "tracking" / "tracking.json").read_text())
    assert info["n_families"] >= 1 and meta["settings"]["mac_rows"] is None

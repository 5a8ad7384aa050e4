"""Every study spec committed beside a result loads: its model and inputs files resolve from where it lies."""

from pathlib import Path

import pytest

from uqbrake.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPECS = sorted((ROOT / "experiments" / "results").rglob("spec_*.toml"))


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.relative_to(ROOT / "experiments" / "results").as_posix())
def test_a_committed_spec_loads(path):
    spec = load_spec(path)
    assert spec.n >= 1
    model = spec.oracle.options.get("model")
    if model is not None:
        assert (Path(spec.oracle.base_dir) / model).is_file()

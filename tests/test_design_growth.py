"""Designs that grow (uqbrake/inputs/design.py, uqbrake/run/growth.py): a store's design extended
to more rows keeps every record; a change that would orphan records is refused in one line, or
made with --new-design."""

import json

import numpy as np
import pytest
from scipy.stats import qmc

from uqbrake.cli import main
from uqbrake.inputs.design import augment_lhs, grown_unit_design, unit_design
from uqbrake.run.runner import run_study
from uqbrake.run.store import RunStore, StoreError
from uqbrake.study.spec import parse_spec

from test_runner import HOFFMANN

# the Hoffmann study of test_runner.py, its design method and name replaced
SPEC = HOFFMANN.replace('method = "mc"', 'method = "{method}"').replace('name = "small_hoffmann"', 'name = "grow"')


def spec(n, method="lhs"):
    return parse_spec(SPEC.format(n=n, method=method, seed=5), source="grow.toml")


def fingerprints(root):
    return {r.key: r.fingerprint() for r in RunStore.read(root).iter_records()}


def _strata_counts(U, N):
    return [np.bincount(np.minimum((U[:, j] * N).astype(int), N - 1), minlength=N) for j in range(U.shape[1])]


def test_lhs_augmentation_keeps_the_points_and_fills_the_empty_strata():
    rng = np.random.default_rng(0)
    U = unit_design("lhs", 12, 3, seed=1)
    V = augment_lhs(U, 12, rng)  # N = 2n: every old point sits in its own stratum of the finer grid
    assert V.shape == (24, 3) and np.array_equal(V[:12], U)
    assert all((c == 1).all() for c in _strata_counts(V, 24))  # a Latin hypercube of 24 points
    W = augment_lhs(U, 7, np.random.default_rng(1))  # N = 19: old points may share a stratum
    counts = _strata_counts(W, 19)
    assert all(c.max() <= 2 for c in counts)
    old = _strata_counts(U, 19)
    for c, o in zip(counts, old, strict=True):
        assert ((c - o)[o > 0] == 0).all()  # new points only where no old point was
    assert augment_lhs(U, 0, rng).shape == U.shape
    with pytest.raises(ValueError, match="must be >= 0"):
        augment_lhs(U, -1, rng)


def test_grown_designs_are_nested_and_reproducible():
    for method in ("sobol", "mc"):
        assert np.array_equal(grown_unit_design(method, (8, 20), 2, seed=3)[:8], unit_design(method, 8, 2, seed=3))
    g = grown_unit_design("lhs", (10, 25, 40), 2, seed=3)
    assert np.array_equal(g[:10], unit_design("lhs", 10, 2, seed=3))
    assert np.array_equal(g[:25], grown_unit_design("lhs", (10, 25), 2, seed=3))
    assert np.array_equal(g, grown_unit_design("lhs", (10, 25, 40), 2, seed=3))
    assert not np.array_equal(g, unit_design("lhs", 40, 2, seed=3))  # a grown LHS depends on its history
    # space filling: the grown design's discrepancy is that of an LHS, well below i.i.d. points'
    mc = np.median([qmc.discrepancy(unit_design("mc", 40, 2, seed=s)) for s in range(20)])
    assert qmc.discrepancy(g) < 0.5 * mc
    with pytest.raises(ValueError, match="cannot grow"):
        grown_unit_design("grid", (4, 9), 2, levels=(3, 3))
    with pytest.raises(ValueError, match="strictly increasing"):
        grown_unit_design("lhs", (10, 10), 2, seed=3)


@pytest.mark.parametrize("method", ["lhs", "sobol"])
def test_run_n_extends_a_store_without_recomputing_a_record(tmp_path, method):
    root = tmp_path / "s"
    first = run_study(spec(10, method), root, progress=False)
    assert first.design_sizes == (10,) and first.grown_from is None
    before = fingerprints(root)
    keys = list(RunStore.read(root).read_design()["key"])
    more = run_study(spec(10, method), root, n=25, progress=False)
    assert (more.n_computed, more.n_done, more.grown_from, more.design_sizes) == (15, 25, 10, (10, 25))
    after = fingerprints(root)
    assert len(after) == 25 and all(after[k] == v for k, v in before.items())
    man = RunStore.read(root).manifest()
    assert man["design_sizes"] == [10, 25] and man["n_design"] == 25
    # a resume without --n keeps the grown size (the spec still says 10)
    again = run_study(spec(10, method), root, progress=False)
    assert (again.n_computed, again.n_design, again.design_sizes) == (0, 25, (10, 25))
    # the grown design's first rows are the 10 earlier ones, in order
    assert list(RunStore.read(root).read_design()["key"][:10]) == keys


def test_a_design_change_that_would_orphan_records_is_refused_or_needs_new_design(tmp_path, capsys):
    root = tmp_path / "s"
    run_study(spec(20), root, progress=False)
    # a smaller LHS is another LHS: all 20 records would be orphaned
    with pytest.raises(StoreError, match=r"--n 12 is smaller than the store's design of 20 rows: 20 finished "
                                         r"records would fall outside the design; use --n 20 or more"):
        run_study(spec(20), root, n=12, progress=False)
    mc = tmp_path / "mc"
    run_study(spec(20, "mc"), mc, progress=False)
    with pytest.raises(StoreError, match="8 finished records would fall outside"):  # MC rows are nested
        run_study(spec(20, "mc"), mc, n=12, progress=False)
    assert RunStore.read(root).manifest()["n_design"] == 20  # nothing written
    path = tmp_path / "grow.toml"
    path.write_text(SPEC.format(n=20, method="lhs", seed=5))
    assert main(["run", str(path), "--out", str(root), "--n", "12", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--new-design" in err[0]
    # --new-design: a fresh LHS of 12 rows; the 20 earlier records stay on disk, unused
    assert main(["run", str(path), "--out", str(root), "--n", "12", "--new-design", "--no-progress",
                 "--json", str(tmp_path / "run.json")]) == 0
    summary = json.loads((tmp_path / "run.json").read_text())
    assert summary["n_orphaned"] == 20 and summary["design_sizes"] == [12] and summary["n_computed"] == 12
    assert "20 finished records of the earlier design fall outside" in capsys.readouterr().err
    assert len(fingerprints(root)) == 32
    # growing the new design from there is again refused for nothing: it keeps its 12 rows
    grown = run_study(spec(20), root, n=30, progress=False)
    assert (grown.n_computed, grown.grown_from, grown.n_orphaned) == (18, 12, 0)


def test_a_grown_note_on_the_command_line(tmp_path, capsys):
    path = tmp_path / "grow.toml"
    path.write_text(SPEC.format(n=8, method="lhs", seed=5))
    assert main(["run", str(path), "--out", str(tmp_path / "s"), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["run", str(path), "--out", str(tmp_path / "s"), "--n", "16", "--no-progress"]) == 0
    err = capsys.readouterr().err
    assert "design grown from 8 to 16 rows (Latin hypercube augmented" in err

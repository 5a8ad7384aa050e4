"""The FE brake's warm-up on disk (uqbrake/oracles/fe_warm.py): built once per model and setting,
loaded by a second worker and a second study with the same bits, refused when damaged, foreign or
stale, and listed and pruned by ``uqbrake cache``."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from fe_helpers import write_small_brake
from uqbrake.cli import main
from uqbrake.oracles import fe_warm
from uqbrake.run.store import RunStore

ROOT = Path(__file__).resolve().parents[1]

STUDY = """
[study]
name = "fe_warm"
seed = 3
n = 4
[design]
method = "lhs"
[oracle]
name = "fe_brake"
model = "{model}"
level = "coarse"
basis = "static"
[parameters.mu_c]
dist = "uniform"
low = 0.65
high = 0.75
[band]
fmin_hz = 500.0
fmax_hz = 4000.0
"""


@pytest.fixture(scope="module")
def cold(tmp_path_factory):
    """A two-worker study on an empty cache: (folder, cache root, store)."""
    d = tmp_path_factory.mktemp("warm")
    (d / "fe.toml").write_text(STUDY.format(model=write_small_brake(d).as_posix()))
    cache, store = d / "cache", d / "cold"
    assert main(["run", str(d / "fe.toml"), "--out", str(store), "--workers", "2", "--no-progress",
                 "--warm-cache", str(cache)]) == 0
    return d, cache, store


def _records(store):
    return sorted(RunStore.read(store).iter_records(), key=lambda r: r.index)


def test_two_workers_pay_one_warm_up(cold):
    """Of the two worker processes, one builds the entry and the other waits and loads it."""
    _, cache, store = cold
    first = {}
    for r in _records(store):
        if r.timings["t_fe_warm_origin"] != "memory":
            first[r.timings["t_fe_warm_origin"]] = r
    assert set(first) == {"built", "loaded"}
    entries = fe_warm.cache_entries(cache)
    assert sorted(e["kind"] for e in entries) == ["model", "warm"]
    assert all(not e["stale"] and not e["refused"] for e in entries)
    warm = next(e for e in entries if e["kind"] == "warm")
    assert warm["settings"] == {"method": "projection", "basis": "static", "fmax": 4000.0}


def test_a_second_study_loads_the_warm_up_and_gives_the_same_bits(cold):
    d, cache, store = cold
    again = d / "again"
    assert main(["run", str(d / "fe.toml"), "--out", str(again), "--workers", "1", "--no-progress",
                 "--warm-cache", str(cache)]) == 0
    a, b = _records(store), _records(again)
    assert [r.timings["t_fe_warm_origin"] for r in b] == ["loaded", "memory", "memory", "memory"]
    assert [r.fingerprint() for r in a] == [r.fingerprint() for r in b]


@pytest.mark.slow
def test_without_the_cache_the_same_bits(cold):
    """--warm-cache off computes the warm-up in the process (another 10 s): the same records."""
    d, cache, store = cold
    a = _records(store)
    off = d / "off"
    assert main(["run", str(d / "fe.toml"), "--out", str(off), "--workers", "1", "--no-progress",
                 "--warm-cache", "off"]) == 0
    c = _records(off)
    assert {r.timings["t_fe_warm_origin"] for r in c} == {"none"}
    assert [r.fingerprint() for r in a] == [r.fingerprint() for r in c]


def test_the_loaded_model_cache_holds_the_static_basis_memory_mapped(cold):
    from oracle.fe.service import clear_model_cache
    from uqbrake.oracles import build_oracle
    from uqbrake.study.spec import load_spec

    d, cache, _ = cold
    clear_model_cache()
    orc = build_oracle(load_spec(d / "fe.toml")).with_warm_cache(cache)
    model = orc.model(warm=True)
    slots = model.cache.slots()
    assert slots["static_bases"] == 1 and slots["rotor_schur"] == 1 and slots["mass_norm"] == 1
    (sb,) = model.cache.static_bases.values()
    assert isinstance(sb.T, np.memmap) and sb.T.shape == (model.n_dof, sb.K_fixed.shape[0])
    assert orc.model(warm=True) is model  # the process's model, warm already
    clear_model_cache()


def _entry_copy(cache: Path, dest: Path) -> tuple[Path, Path]:
    """A copy of the cache and its model entry."""
    shutil.copytree(cache, dest)
    (entry,) = list((dest / "fe").glob("*/model"))
    return dest, entry


def test_a_damaged_entry_is_refused_moved_aside_and_built_again(cold, tmp_path):
    from oracle.fe.spec import load_spec

    d, cache, _ = cold
    root, entry = _entry_copy(cache, tmp_path / "c")
    pkl = entry / "model.pkl"
    raw = bytearray(pkl.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    pkl.write_bytes(bytes(raw))
    spec = load_spec(d / "brake.toml", level="coarse")
    with pytest.warns(RuntimeWarning, match=r"refused .*model \(model.pkl SHA-256 .*expected .*built again"):
        model = fe_warm.stored_model(spec, root)
    assert model.n_dof == 6726
    refused = [e for e in fe_warm.cache_entries(root) if e["refused"]]
    assert len(refused) == 1 and refused[0]["kind"] == "model"
    assert fe_warm.stored_model(spec, root).n_dof == 6726  # the rebuilt entry passes its check


def test_a_foreign_entry_is_refused(cold, tmp_path):
    """An entry whose manifest names another model (copied in from elsewhere) is not loaded."""
    from oracle.fe.spec import load_spec

    d, cache, _ = cold
    root, entry = _entry_copy(cache, tmp_path / "c")
    man = json.loads((entry / "manifest.json").read_text())
    man["fingerprint"] = "0" * 64
    (entry / "manifest.json").write_text(json.dumps(man))
    with pytest.warns(RuntimeWarning, match="an entry of another model or setting"):
        fe_warm.stored_model(load_spec(d / "brake.toml", level="coarse"), root)


def test_the_fingerprint_follows_the_spec_content_and_the_code_not_the_path(cold, tmp_path, monkeypatch):
    from oracle.fe.spec import load_spec

    d, cache, _ = cold
    spec = load_spec(d / "brake.toml", level="coarse")
    moved = tmp_path / "elsewhere.toml"
    shutil.copy(d / "brake.toml", moved)
    fp = fe_warm.model_fingerprint(spec)
    assert fe_warm.model_fingerprint(load_spec(moved, level="coarse")) == fp
    assert fe_warm.model_fingerprint(spec.replace(values={"pads.lining.E_x": 9e9})) != fp
    assert fe_warm.model_fingerprint(load_spec(d / "brake.toml", level="default")) != fp
    monkeypatch.setattr(fe_warm, "code_digest", lambda: "other code")
    assert fe_warm.model_fingerprint(spec) != fp
    # entries written by other code are stale: listed as such and pruned
    stale = [e for e in fe_warm.cache_entries(cache) if e["stale"]]
    assert len(stale) == 2


def test_the_cache_root_defaults_and_bad_roots_in_one_line(tmp_path, capsys):
    assert fe_warm.default_cache_root({"UQBRAKE_CACHE": "off"}) is None
    assert fe_warm.default_cache_root({"UQBRAKE_CACHE": str(tmp_path)}) == tmp_path
    assert fe_warm.default_cache_root({"XDG_CACHE_HOME": "/x"}) == Path("/x/uqbrake")
    assert fe_warm.default_cache_root({}).parts[-2:] == (".cache", "uqbrake")
    f = tmp_path / "file"
    f.write_text("")
    spec = tmp_path / "fe.toml"
    spec.write_text(STUDY.format(model=(ROOT / "oracle" / "fe" / "default_brake.toml").as_posix()))
    assert main(["run", str(spec), "--out", str(tmp_path / "s"), "--warm-cache", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "expected a folder, found a file" in err[0]
    assert not (tmp_path / "s").exists()


def test_uqbrake_cache_lists_and_prunes(cold, tmp_path, capsys):
    _, cache, _ = cold
    root = tmp_path / "c"
    shutil.copytree(cache, root)
    assert main(["cache", "--root", str(root), "--json", "-"]) == 0
    listed = json.loads(capsys.readouterr().out)
    assert sorted(e["kind"] for e in listed) == ["model", "warm"]
    assert main(["cache", "--root", str(root), "--prune"]) == 0  # nothing stale
    assert "0 removed" in capsys.readouterr().out
    assert main(["cache", "--root", str(root), "--clear"]) == 0
    assert "2 removed" in capsys.readouterr().out
    assert fe_warm.cache_entries(root) == []


def test_a_process_that_cannot_use_the_cache_warms_up_in_memory(cold, tmp_path):
    """E.g. a Dask worker on a host without the folder: a warning, then the model as without cache."""
    from oracle.fe.service import clear_model_cache
    from uqbrake.oracles import build_oracle
    from uqbrake.study.spec import load_spec

    d, _, _ = cold
    f = tmp_path / "not-a-folder"
    f.write_text("")
    clear_model_cache()
    orc = build_oracle(load_spec(d / "fe.toml")).with_warm_cache(f)
    with pytest.warns(RuntimeWarning, match=r"expected a folder, found a file .*; this process warms up in memory"):
        model = orc.model(warm=True)
    assert model.n_dof == 6726 and model.cache.slots()["static_bases"] == 0
    clear_model_cache()


def test_an_out_of_core_basis_is_stored_formed_and_loads_with_the_same_bits(tmp_path, monkeypatch):
    """A basis built out of core (kept as its factors, ``oracle.fe.combined_basis``) is formed into
    its ``.npy`` file row block by row block; a second model loads it memory-mapped, equal bit for bit."""
    import oracle.fe.static_basis as SB
    from fe_helpers import small_spec
    from oracle.fe import build_model
    from oracle.fe.combined_basis import CombinedBasis

    monkeypatch.setattr(SB, "IN_RAM_BYTES", 0)
    settings = {"method": "projection", "basis": "static", "fmax": 4000.0}
    first = build_model(small_spec())
    assert fe_warm.ensure_warm(first, tmp_path, settings)["origin"] == "built"
    (built,) = first.cache.static_bases.values()
    assert isinstance(built.T, CombinedBasis) and built.diagnostics["out_of_core"]
    second = build_model(small_spec())
    assert fe_warm.ensure_warm(second, tmp_path, settings)["origin"] == "loaded"
    (loaded,) = second.cache.static_bases.values()
    assert isinstance(loaded.T, np.memmap)
    np.testing.assert_array_equal(np.asarray(loaded.T), np.asarray(built.T))
    np.testing.assert_array_equal(loaded.K_fixed, built.K_fixed)

"""The packages import in one direction: physics and regressors never import the workflow, and inside
``uqbrake/`` a layer imports only the layers before it; no import cycles; no private name taken from
another module. Every import statement counts, function-local ones included (read with :mod:`ast`)."""

from pathlib import Path

import pytest

from import_graph import cycles, read_graph

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("uqbrake", "oracle", "surrogates")

#: The layers of ``uqbrake/``, earliest first: a module may import its own layer and earlier ones.
LAYERS = (
    ("uqbrake.errors", "uqbrake.version", "uqbrake.resources", "uqbrake.files"),
    ("uqbrake.inputs",),
    ("uqbrake.oracles",),
    ("uqbrake.study",),
    ("uqbrake.run",),
    ("uqbrake.modes",),
    ("uqbrake.stats",),
    ("uqbrake.analysis",),
    ("uqbrake.calibration",),
    ("uqbrake.learn",),
    ("uqbrake.report",),
    ("uqbrake.demo",),
    ("uqbrake.cli",),
)
#: What each top-level package may import of ours (``uqbrake`` imports both others).
MAY_IMPORT = {"oracle": {"oracle"}, "surrogates": {"surrogates"}, "uqbrake": set(PACKAGES)}


def layer(module: str) -> int:
    """Index of ``module``'s layer; the package ``uqbrake`` itself (its public API) comes last."""
    if module == "uqbrake":
        return len(LAYERS)
    for i, prefixes in enumerate(LAYERS):
        if any(module == p or module.startswith(p + ".") for p in prefixes):
            return i
    raise AssertionError(f"module {module} is in no layer of tests/test_layers.py: add it to LAYERS")


def backward_arrows(graph) -> list:
    out = []
    for imp in graph.imports:
        src_pkg, dst_pkg = imp.source.split(".")[0], imp.target.split(".")[0]
        if dst_pkg not in MAY_IMPORT[src_pkg]:
            out.append(f"{imp.source}:{imp.line} imports {imp.target} ({src_pkg}/ must not import {dst_pkg}/)")
        elif src_pkg == dst_pkg == "uqbrake" and layer(imp.target) > layer(imp.source):
            out.append(f"{imp.source}:{imp.line} (layer {layer(imp.source)}) imports {imp.target} "
                       f"(layer {layer(imp.target)})")
    return out


def private_names(graph) -> list:
    def private(name):
        return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))

    out = [f"{i.source}:{i.line} imports {i.target}.{i.name}" for i in graph.imports
           if i.name is not None and private(i.name) and i.target != i.source]
    out += [f"{src}:{line} reads {tgt}.{attr}" for src, tgt, attr, line in graph.attribute_reads
            if private(attr) and tgt != src]
    return out


@pytest.fixture(scope="module")
def graph():
    return read_graph(ROOT, PACKAGES)


def test_every_uqbrake_module_has_a_layer(graph):
    for module in graph.modules:
        if module.startswith("uqbrake"):
            layer(module)


def test_no_backward_arrow(graph):
    bad = backward_arrows(graph)
    assert not bad, "backward imports:\n" + "\n".join(bad)


def test_no_import_cycle(graph):
    found = cycles(graph.edges())
    assert not found, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in found)


def test_no_private_name_from_another_module(graph):
    bad = private_names(graph)
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def test_the_checks_catch_what_they_are_for(tmp_path):
    # a cycle through a function-local import, a backward arrow, a private name and a private
    # attribute read, in a throwaway tree laid out like ours
    pkg = tmp_path / "uqbrake"
    for sub in ("inputs", "cli"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "inputs" / "a.py").write_text("def f():\n    from uqbrake.inputs import b\n    return b\n")
    (pkg / "inputs" / "b.py").write_text("from uqbrake.inputs.a import f\n_hidden = 1\n")
    (pkg / "inputs" / "c.py").write_text("from uqbrake.cli import main\nfrom uqbrake.inputs.b import _hidden\n"
                                         "from uqbrake.inputs import b\nx = b._hidden\n")
    (pkg / "cli" / "main.py").write_text("from uqbrake.inputs import a\n")
    g = read_graph(tmp_path, ("uqbrake",))
    assert cycles(g.edges()) == [["uqbrake.inputs.a", "uqbrake.inputs.b"]]
    assert [a.split(":")[0] for a in backward_arrows(g)] == ["uqbrake.inputs.c"]
    assert private_names(g) == ["uqbrake.inputs.c:2 imports uqbrake.inputs.b._hidden",
                                "uqbrake.inputs.c:4 reads uqbrake.inputs.b._hidden"]

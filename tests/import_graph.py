"""The import graph of our packages, read from the source with :mod:`ast` (nothing is imported).

Every ``import`` and ``from ... import`` statement counts, at module level or inside a function,
class or ``if`` block. An edge goes from the importing module to the module imported: for
``from a.b import c`` that is ``a.b.c`` when ``a/b/c.py`` (or the package ``a/b/c/``) exists, else
``a.b``. Used by ``tests/test_layers.py``.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Import", "ImportGraph", "read_graph", "cycles"]


@dataclass(frozen=True)
class Import:
    """One imported name: ``source`` imports ``name`` from ``target`` (``name`` None: the module)."""

    source: str
    target: str
    name: str | None
    line: int


@dataclass(frozen=True)
class ImportGraph:
    """Modules (dotted names -> file), every import between them, and module attributes read by name."""

    modules: dict
    imports: tuple
    attribute_reads: tuple = field(default=())  # (source, target module, attribute, line)

    def edges(self) -> set:
        """``(source, target)`` pairs, self-edges left out."""
        return {(i.source, i.target) for i in self.imports if i.source != i.target}


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _absolute(module: str, is_package: bool, level: int, name: str | None) -> str:
    if level == 0:
        return name or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _module_imports(module: str, path: Path, files: dict, ours: tuple) -> tuple[list, list]:
    """The imports of one module and the attributes it reads from modules it bound to a name."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    imports, aliases = [], {}  # aliases: local name -> module it is bound to
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] in ours:
                    imports.append(Import(module, a.name, None, node.lineno))
                    if a.asname:
                        aliases[a.asname] = a.name
        elif isinstance(node, ast.ImportFrom):
            target = _absolute(module, is_package, node.level, node.module)
            if target.split(".")[0] not in ours:
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in files:
                    imports.append(Import(module, sub, None, node.lineno))
                    aliases[a.asname or a.name] = sub
                else:
                    imports.append(Import(module, target, a.name, node.lineno))
    reads = [(module, aliases[node.value.id], node.attr, node.lineno) for node in ast.walk(tree)
             if isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases]
    return imports, reads


def read_graph(root, packages) -> ImportGraph:
    """The import graph of ``packages`` (top-level package names) under the folder ``root``."""
    root = Path(root)
    files = {}
    for pkg in packages:
        for path in sorted((root / pkg).rglob("*.py")):
            files[_module_name(root, path)] = path
    imports, reads = [], []
    for module, path in files.items():
        i, r = _module_imports(module, path, files, tuple(packages))
        imports += i
        reads += r
    return ImportGraph(files, tuple(imports), tuple(reads))


def cycles(edges) -> list:
    """Strongly connected components with more than one module (Tarjan), each sorted."""
    graph: dict = {}
    for a, b in edges:
        graph.setdefault(a, set()).add(b)
        graph.setdefault(b, set())
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    counter = [0]

    def visit(v):
        # iterative depth-first search (the graph is deep enough to matter for recursion limits)
        work = [(v, iter(sorted(graph[v])))]
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        while work:
            node, children = work[-1]
            advanced = False
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    advanced = True
                    break
                if w in on_stack:
                    low[node] = min(low[node], index[w])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == node:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)

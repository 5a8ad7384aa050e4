"""Package data: every file the code names is in ``uqbrake/data`` and shipped by ``pyproject.toml``'s
globs, the study specs there name only shipped files (relative to themselves), the demo's copy of
the calibration report equals its source byte for byte, and the demo specs load."""

import ast
import fnmatch
import tomllib
from pathlib import Path, PurePosixPath

import pytest

from uqbrake.resources import data_path
from uqbrake.study.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "uqbrake" / "data"
PACKAGES = ("uqbrake", "oracle", "surrogates")
SPECS = sorted((DATA / "studies").glob("*.toml"))


def package_data_globs() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]


def shipped(path: Path) -> bool:
    """Whether a non-Python file of the source tree is in a wheel: it matches a package-data glob of
    its top-level package (``*`` does not cross ``/``, as in setuptools' globs)."""
    rel = PurePosixPath(path.resolve().relative_to(ROOT).as_posix())
    package, inner = rel.parts[0], rel.parts[1:]
    for pattern in package_data_globs().get(package, ()):
        parts = PurePosixPath(pattern).parts
        if len(parts) == len(inner) and all(fnmatch.fnmatchcase(a, b) for a, b in zip(inner, parts, strict=True)):
            return True
    return False


def data_names_in_code() -> list[tuple[str, str]]:
    """``(module, name pattern)`` of every ``data_path(...)`` call in uqbrake; an f-string's
    replacement fields become ``*``."""
    found = []
    for py in sorted((ROOT / "uqbrake").rglob("*.py")):
        for node in ast.walk(ast.parse(py.read_text(), str(py))):
            if not (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "data_path" and node.args):
                continue
            arg = node.args[0]
            if isinstance(arg, ast.Constant):
                found.append((py.name, arg.value))
            elif isinstance(arg, ast.JoinedStr):
                found.append((py.name, "".join(v.value if isinstance(v, ast.Constant) else "*" for v in arg.values)))
            else:
                raise AssertionError(f"{py}: data_path() of a computed name, which this test cannot check")
    return found


def test_every_data_file_the_code_names_exists_and_is_shipped():
    names = data_names_in_code()
    assert len(names) >= 5  # demo specs, calibration report, measured squeal lines
    files = [p.relative_to(DATA).as_posix() for p in DATA.rglob("*") if p.is_file()]
    for module, pattern in names:
        matches = [f for f in files if fnmatch.fnmatchcase(f, pattern)]
        assert matches, f"{module}: data_path({pattern!r}) names no file in {DATA}"
        for f in matches:
            assert shipped(DATA / f), f"{module}: uqbrake/data/{f} is not in pyproject's package-data globs"
            assert data_path(f) == (DATA / f).resolve()


@pytest.mark.parametrize("package", PACKAGES)
def test_every_non_python_file_of_a_package_is_shipped(package):
    missing = [p.relative_to(ROOT).as_posix() for p in (ROOT / package).rglob("*")
               if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts and not shipped(p)]
    assert missing == [], f"not in pyproject's [tool.setuptools.package-data] {package!r} globs: {missing}"


def test_demo_calibration_report_is_a_byte_copy_of_the_committed_one():
    copy = data_path("calibration/table1_coarse.json").read_bytes()
    source = (ROOT / "experiments" / "results" / "calibration_table1" / "report.json").read_bytes()
    assert copy == source, "uqbrake/data/calibration/table1_coarse.json differs from its source: copy it again"


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
def test_study_specs_load_and_name_only_shipped_files_relative_to_themselves(spec):
    loaded = load_spec(spec)
    assert loaded.n >= 1 and loaded.name
    raw = tomllib.loads(spec.read_text())
    named = {"inputs.file": raw.get("inputs", {}).get("file"), "oracle.model": raw["oracle"].get("model"),
             "oracle.dir": raw["oracle"].get("dir")}
    for key, value in named.items():
        if value is None:
            continue
        target = (spec.parent / value).resolve()  # as in an installed package: no repository root to fall back on
        assert target.exists(), f"{spec.name}: {key} = {value!r} is not there relative to the spec ({target})"
        if key == "oracle.dir":  # the TU Berlin matrices: a source checkout's data/, not shipped
            assert (spec.name, target.relative_to(ROOT).as_posix()) == ("demo_tub.toml", "data/tub-brake-4669dof")
        else:
            assert shipped(target), f"{spec.name}: {key} = {value!r} names {target}, which a wheel does not ship"


def test_demo_plans_load_their_specs():
    from uqbrake.demo import demo_plan, tub_matrices

    for plan in (demo_plan(), demo_plan(tub=True), demo_plan(full=True)):
        assert all(load_spec(p).n >= 1 for p in plan.specs)
    assert tub_matrices() == (ROOT / "data" / "tub-brake-4669dof").resolve()

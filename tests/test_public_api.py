"""The package's public API: ``import uqbrake`` is light, its names are the library's own objects,
and ``uqbrake --version`` prints the version."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import uqbrake
from uqbrake.cli import main
from uqbrake.version import __version__

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numpy", "scipy", "pandas", "matplotlib", "torch", "threadpoolctl", "uqbrake.run", "uqbrake.report")


def test_import_uqbrake_imports_nothing_heavy():
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
    code = f"import sys, uqbrake; print([m for m in {HEAVY!r} if m in sys.modules])"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_public_names_are_the_defining_modules_objects():
    from uqbrake.demo import run_demo
    from uqbrake.report.build import build_report
    from uqbrake.run.runner import run_study
    from uqbrake.study.spec import load_spec

    assert uqbrake.__version__ == __version__
    assert (uqbrake.run_demo, uqbrake.build_report, uqbrake.run_study, uqbrake.load_spec) == (
        run_demo, build_report, run_study, load_spec)
    for name in uqbrake.__all__:
        obj = getattr(uqbrake, name)
        assert name == "__version__" or obj.__module__.startswith("uqbrake."), name
    assert set(uqbrake.__all__) <= set(dir(uqbrake))
    with pytest.raises(AttributeError, match="has no attribute 'run_everything'"):
        uqbrake.run_everything  # noqa: B018


def test_version_option_prints_the_version(capsys):
    with pytest.raises(SystemExit) as exit_:
        main(["--version"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out == f"uqbrake {__version__}\n"


def test_bad_thread_count_in_the_environment_is_one_line(monkeypatch, capsys):
    monkeypatch.setenv("UQBRAKE_BLAS_THREADS", "two")
    assert main(["status", "nowhere"]) == 2
    assert capsys.readouterr().err == "uqbrake: error: UQBRAKE_BLAS_THREADS='two': expected an integer >= 1\n"

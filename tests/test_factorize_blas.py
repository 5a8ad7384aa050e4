"""Which BLAS CHOLMOD computes with (oracle/factorize.py) and how ``uqbrake model info`` says it."""

import json
import sys
import types

import pytest

import oracle.factorize as F
from uqbrake.cli import main

NETLIB = "/usr/lib/x86_64-linux-gnu/blas/libblas.so.3.11.0"
OPENBLAS = "/usr/lib/x86_64-linux-gnu/openblas-pthread/libblas.so.3"


def _maps(tmp_path, lib):
    lines = ["7f00-7f10 r--p 00000000 fe:01 1 /usr/lib/x86_64-linux-gnu/libcholmod.so.3.0.14",
             f"7f10-7f20 r-xp 00000000 fe:01 2 {lib}", "7f20-7f30 rw-p 00000000 00:00 0"]
    p = tmp_path / "maps"
    p.write_text("\n".join(lines) + "\n")
    return str(p)


def test_the_reference_blas_is_told_from_openblas(tmp_path, monkeypatch):
    monkeypatch.setattr(F, "cholmod_available", lambda: True)
    for name in ("sksparse", "sksparse.cholmod"):  # as if installed, also where it is not
        monkeypatch.setitem(sys.modules, name, types.ModuleType(name))
    assert F.cholmod_blas(_maps(tmp_path, NETLIB)) == {"library": NETLIB, "reference": True}
    assert F.cholmod_blas(_maps(tmp_path, OPENBLAS)) == {"library": OPENBLAS, "reference": False}
    assert F.cholmod_blas(str(tmp_path / "missing")) is None
    monkeypatch.setattr(F, "cholmod_available", lambda: False)
    assert F.cholmod_blas(_maps(tmp_path, NETLIB)) is None


@pytest.mark.parametrize("available, lib, expect", [
    (False, None, "SuperLU (CHOLMOD is faster: apt-get install libsuitesparse-dev libopenblas-dev"),
    (True, NETLIB, f"CHOLMOD with the reference BLAS {NETLIB}: 3-6x slower than with OpenBLAS; "
                   "apt-get install libopenblas-dev"),
    (True, OPENBLAS, f"CHOLMOD with {OPENBLAS}"),
])
def test_model_info_names_the_factorisation_and_its_blas(available, lib, expect, monkeypatch, capsys):
    monkeypatch.setattr(F, "cholmod_available", lambda: available)
    monkeypatch.setattr(F, "cholmod_blas", lambda: {"library": lib, "reference": lib == NETLIB})
    assert main(["model", "info", "DEFAULT", "--set", "mesh.level=coarse"]) == 0
    out = capsys.readouterr().out
    line = [ln for ln in out.splitlines() if ln.startswith("sparse factorisation: ")]
    assert len(line) == 1 and line[0].startswith("sparse factorisation: " + expect), out
    assert main(["model", "info", "DEFAULT", "--set", "mesh.level=coarse", "--json", "-"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["factorisation"]["backend"] == ("cholmod" if available else "superlu")

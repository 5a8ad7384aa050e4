"""Data shipped inside the package (``uqbrake/data``), found by :mod:`importlib.resources`.

The same paths work in a source checkout, an editable install and a plain ``pip install .``
(``pyproject.toml`` lists the files as package data; ``tests/test_package_data.py`` checks that
every file named here and in :mod:`uqbrake.demo` is shipped):

* ``paper_inputs.toml`` — the paper's uncertain inputs as uqbrake reads them;
* ``measured/paper_dyno_squeal.csv``, ``measured/paper_table1_modes.csv`` — the paper's measured
  squeal frequencies and modal-test frequencies (sources in ``measured/README.md``);
* ``studies/*.toml`` — the study specs of ``uqbrake demo`` (``demo_fe_*``, ``demo_tub``) and of the
  paper-scale study (``paper_coulomb``, ``paper_velocity``);
* ``calibration/table1_coarse.json`` — the coarse FE brake's calibration against Table 1 that the
  demo report summarises (a copy of ``experiments/results/calibration_table1/report.json``, kept
  equal by a test).
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

__all__ = ["data_path"]


def data_path(name: str) -> Path:
    """Path of a file shipped in ``uqbrake/data``.

    Parameters
    ----------
    name : str
        Path relative to ``uqbrake/data``, with ``/`` separators, e.g. ``"measured/paper_dyno_squeal.csv"``.

    Returns
    -------
    Path
        An existing file.

    Raises
    ------
    FileNotFoundError
        When the package holds no such file (a broken install).
    """
    path = Path(str(files("uqbrake").joinpath("data", *name.split("/"))))
    if not path.is_file():
        raise FileNotFoundError(f"package data file {name!r} not found at {path} (reinstall uqbrake)")
    return path

"""The oracle a study names: a picklable callable ``oracle(params, seed=None) -> CEAResult`` per
oracle kind, and the one-shot CEA of user matrices behind ``uqbrake cea``.

* :mod:`uqbrake.oracles.registry` — the oracle kinds: ``[oracle]`` validation and :func:`build_oracle`;
* :mod:`uqbrake.oracles.base` — what the kinds share (observation DOFs, dense CEA, SI units, cache);
* :mod:`uqbrake.oracles.lumped` — ``hoffmann``, ``oscillator_grid``;
* :mod:`uqbrake.oracles.matrices` — ``matrices`` (a user's matrix files with scale expressions);
* :mod:`uqbrake.oracles.python` — ``python`` (a user's function);
* :mod:`uqbrake.oracles.fe` — ``fe_brake`` (the FE brake of :mod:`oracle.fe`);
* :mod:`uqbrake.oracles.rom` — ``fe_brake_rom`` (its reduced-order model);
* :mod:`uqbrake.oracles.external` — ``external`` (the user's solver run per realisation);
* :mod:`uqbrake.oracles.matrix_terms` — ``FILE[:SCALE]`` terms of ``uqbrake cea``;
* :mod:`uqbrake.oracles.matrix_cea` — ``uqbrake cea`` on matrix files.
"""

from uqbrake.oracles.base import OracleUnavailable, resolve_observation_dofs, si_factor
from uqbrake.oracles.external import ExternalOracle, ExternalSolverError
from uqbrake.oracles.fe import FEBrakeOracle, fe_model, pad_surface_coords
from uqbrake.oracles.lumped import HOFFMANN_PARAMETERS, HoffmannOracle, OscillatorGridOracle
from uqbrake.oracles.matrices import MatricesOracle
from uqbrake.oracles.python import PythonOracle
from uqbrake.oracles.registry import ORACLE_NAMES, ORACLES, OracleKind, build_oracle
from uqbrake.oracles.rom import FEBrakeRomOracle, rom_fallbacks

__all__ = [
    "build_oracle",
    "ORACLES",
    "ORACLE_NAMES",
    "OracleKind",
    "OracleUnavailable",
    "HoffmannOracle",
    "OscillatorGridOracle",
    "MatricesOracle",
    "PythonOracle",
    "ExternalOracle",
    "ExternalSolverError",
    "FEBrakeOracle",
    "FEBrakeRomOracle",
    "HOFFMANN_PARAMETERS",
    "fe_model",
    "pad_surface_coords",
    "resolve_observation_dofs",
    "si_factor",
    "rom_fallbacks",
]

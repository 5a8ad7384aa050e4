"""The oracle kinds a study spec may name, one entry each: what its ``[oracle]`` table may hold,
how that table is validated, and how the oracle is built.

The study spec parser (:mod:`uqbrake.study.spec`) validates ``[oracle]`` with
:func:`parse_oracle`; :func:`build_oracle` turns a validated spec into the oracle. A spec is
duck-typed here (``spec.oracle.name``, ``.options``, ``.base_dir``, ``spec.band``, ...), so this
layer does not import the spec layer.

* ``hoffmann``, ``oscillator_grid``: :mod:`uqbrake.oracles.lumped`;
* ``matrices``: :mod:`uqbrake.oracles.matrices`;
* ``fe_brake``: :mod:`uqbrake.oracles.fe`;
* ``python``: :mod:`uqbrake.oracles.python`;
* ``fe_brake_rom``: :mod:`uqbrake.oracles.rom`;
* ``external``: :mod:`uqbrake.oracles.external`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Callable, Iterable

from uqbrake.inputs.tables import TableReader
from uqbrake.oracles.base import OracleTable
from uqbrake.oracles.external import EXTERNAL_KEYS, RUN_ONLY_KEYS, build_external, parse_external
from uqbrake.oracles.fe import build_fe_brake, parse_fe_brake
from uqbrake.oracles.lumped import build_hoffmann, build_oscillator_grid, parse_hoffmann, parse_oscillator_grid
from uqbrake.oracles.dof_map_spec import DOF_MAP_KEYS
from uqbrake.oracles.matrices import MATRIX_TERMS, build_matrices, parse_matrices
from uqbrake.oracles.python import build_python, parse_python
from uqbrake.oracles.rom import build_fe_rom_oracle, parse_fe_brake_rom

__all__ = ["OracleKind", "ORACLES", "ORACLE_NAMES", "oracle_kind", "parse_oracle", "build_oracle"]


@dataclass(frozen=True)
class OracleKind:
    """One oracle kind.

    Attributes
    ----------
    name : str
        What ``[oracle] name`` says.
    keys : tuple of str
        Keys its ``[oracle]`` table may hold besides ``name``.
    parse : callable ``(OracleTable) -> (options, base_dir)``
        Validates the table into the spec's JSON-like ``options`` and the folder their relative
        paths refer to; raises :class:`~uqbrake.errors.SpecError`.
    build : callable ``(spec) -> oracle``
        The oracle of a validated spec; may raise ``SpecError`` (checks that need the whole spec)
        or :class:`~uqbrake.oracles.base.OracleUnavailable`.
    lining : bool
        Whether it has a lining surface (takes a ``[roughness]`` table).
    lugre : bool
        Whether it runs the LuGre friction law.
    run_only : tuple of str
        Keys of its options that say how to run, not what (a timeout, a scratch folder): left out
        of the record keys and the study hash (:meth:`~uqbrake.study.spec.StudySpec.oracle_dict`),
        so changing them keeps a store's finished records.
    """

    name: str
    keys: tuple
    parse: Callable[[OracleTable], tuple]
    build: Callable[[Any], Callable]
    lining: bool = False
    lugre: bool = False
    run_only: tuple = ()


#: The oracle kinds, by name, in the order messages list them.
ORACLES = MappingProxyType({k.name: k for k in (
    OracleKind("hoffmann", (), parse_hoffmann, build_hoffmann),
    OracleKind("oscillator_grid", (), parse_oscillator_grid, build_oscillator_grid),
    OracleKind("matrices", ("dir", "method", "solver", *MATRIX_TERMS, *DOF_MAP_KEYS), parse_matrices,
               build_matrices),
    OracleKind("fe_brake", ("model", "level", "method", "basis"), parse_fe_brake, build_fe_brake,
               lining=True, lugre=True),
    OracleKind("python", ("function",), parse_python, build_python, lining=True, lugre=True),
    OracleKind("fe_brake_rom", ("model", "level", "n_train", "train_seed", "tolerance", "real_tolerance",
                                "basis_size"), parse_fe_brake_rom, build_fe_rom_oracle, lining=True),
    OracleKind("external", EXTERNAL_KEYS, parse_external, build_external, run_only=RUN_ONLY_KEYS),
)})

#: Names a spec may give ``[oracle] name``.
ORACLE_NAMES = tuple(ORACLES)


def oracle_kind(name: str) -> OracleKind:
    """The entry of ``name``; ``ValueError`` listing the known names otherwise."""
    try:
        return ORACLES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown oracle {name!r}; expected one of {list(ORACLE_NAMES)}") from None


def parse_oracle(reader: TableReader, table: dict, base_dir: Path, *, names: Iterable[str] = (),
                 fixed: Iterable[str] = (), roughness=None, friction_law: str | None = None) -> tuple:
    """Validate a spec's ``[oracle]`` table.

    Parameters
    ----------
    reader : TableReader
    table : dict
        The ``[oracle]`` table.
    base_dir : Path
        The spec's folder.
    names, fixed : iterable of str
        Declared parameter names (fixed and uncertain), and the fixed ones.
    roughness : object or None
        The spec's roughness model (only whether there is one matters here).
    friction_law : str or None
        The spec's ``[friction] law``.

    Returns
    -------
    name : str
    options : dict
        JSON-like options of the kind (what the study hash covers).
    base_dir : Path
        The folder the options' relative paths refer to.

    Raises
    ------
    SpecError
        Unknown name or key, a ``[roughness]`` table for an oracle without a lining, LuGre for an
        oracle that does not run it, or whatever the kind's parser refuses.
    """
    name = reader.get(table, "name", "oracle", "str", check=lambda v: v in ORACLES,
                      expect=f"one of {list(ORACLE_NAMES)}")
    kind = ORACLES[name]
    reader.no_unknown(table, ("name", *kind.keys), "oracle")
    if roughness is not None and not kind.lining:
        raise reader.fail("roughness", "...", f"no [roughness] table: oracle {name!r} has no lining surface")
    options, folder = kind.parse(OracleTable(reader=reader, table=table, base_dir=Path(base_dir),
                                             names=frozenset(names), fixed=frozenset(fixed)))
    if friction_law == "lugre" and not kind.lugre:
        lugre = [k.name for k in ORACLES.values() if k.lugre]
        raise reader.fail("friction.law", friction_law,
                          f"'coulomb' or 'velocity' for oracle {name!r} (LuGre runs on oracles {lugre})")
    return name, options, folder


def build_oracle(spec) -> Callable:
    """The oracle of a validated study spec (:class:`~uqbrake.study.spec.StudySpec`): a picklable
    callable ``oracle(params, seed=None) -> CEAResult``.

    Raises
    ------
    OracleUnavailable
        ``fe_brake`` when ``oracle.fe`` cannot be imported, or a ``python`` function that cannot be
        imported.
    SpecError
        Parameters the oracle does not know, and other checks that need the whole spec.
    """
    return oracle_kind(spec.oracle.name).build(spec)

"""The lumped verification oracles: Hoffmann's 2-dof model (``hoffmann``) and the
friction-oscillator grid (``oscillator_grid``), both solved by the dense CEA.

``[oracle]`` takes no keys besides ``name`` for either. A Hoffmann study sets only
:data:`HOFFMANN_PARAMETERS` (``mu`` among them); an oscillator-grid study sets fields of
:class:`oracle.lumped.OscillatorGrid` and the parameters of its ``[friction] law`` (``coulomb`` or
``velocity``, :data:`oracle.friction.LAW_PARAMETERS`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from uqbrake.errors import SpecError
from uqbrake.inputs.tables import MISSING
from uqbrake.oracles.base import OracleTable, dense_cea

__all__ = ["HoffmannOracle", "OscillatorGridOracle", "HOFFMANN_PARAMETERS", "parse_hoffmann", "build_hoffmann",
           "parse_oscillator_grid", "build_oscillator_grid"]

#: Keyword arguments of ``oracle.lumped.hoffmann_qep``: the only parameters a Hoffmann study may set.
HOFFMANN_PARAMETERS = ("mu", "m", "k11", "k12", "k21", "k22", "k3", "c1", "c2")


@dataclass(frozen=True)
class HoffmannOracle:
    """Hoffmann's 2-dof model (``oracle.lumped.hoffmann_qep``) solved by the dense CEA.

    Parameters
    ----------
    band : tuple (fmin, fmax or None) [Hz]
    observation_dofs : "all", ("step", k) or tuple of int
    """

    band: tuple = (0.0, None)
    observation_dofs: Any = "all"

    def assemble(self, params: Mapping[str, float]):
        """``(M, C, K)`` of ``params`` (:func:`oracle.lumped.hoffmann_qep`)."""
        from oracle.lumped import hoffmann_qep

        p = dict(params)
        mu = p.pop("mu", None)
        if mu is None:
            raise ValueError(f"Hoffmann oracle needs parameter 'mu'; got {sorted(params)}")
        return hoffmann_qep(mu, **p)

    def __call__(self, params: Mapping[str, float], seed=None):
        return dense_cea(*self.assemble(params), self.band, self.observation_dofs)


@dataclass(frozen=True)
class OscillatorGridOracle:
    """The friction-oscillator grid (``oracle.lumped.oscillator_grid_qep``), dense CEA.

    Parameters named like :class:`oracle.lumped.OscillatorGrid` fields set the grid; the friction
    law's parameters (``mu_c``, or ``mu_s``, ``mu_k``, ``v_s``) set the law. The stiffness scatter,
    when declared, is drawn from the realisation's seed.

    Parameters
    ----------
    friction_law : {"coulomb", "velocity"}
    band : tuple (fmin, fmax or None) [Hz]
    observation_dofs : "all", ("step", k) or tuple of int
    """

    friction_law: str = "coulomb"
    band: tuple = (0.0, None)
    observation_dofs: Any = "all"

    def __call__(self, params: Mapping[str, float], seed=None):
        from oracle.friction import CoulombFriction, VelocityDependentFriction
        from oracle.lumped import OscillatorGrid, oscillator_grid_qep

        p = dict(params)
        if self.friction_law == "coulomb":
            law = CoulombFriction(p.pop("mu_c"))
        else:
            law = VelocityDependentFriction(p.pop("mu_s"), p.pop("mu_k"), p.pop("v_s"))
        for k in ("n_rows", "n_cols"):
            if k in p:
                p[k] = int(round(p[k]))
        grid = OscillatorGrid(**p)
        rng = np.random.default_rng(seed) if seed is not None else None
        M, C, K = oscillator_grid_qep(law, grid, seed=rng)
        return dense_cea(M, C, K, self.band, self.observation_dofs)


def parse_hoffmann(t: OracleTable) -> tuple[dict, Path]:
    """``[oracle]`` of ``hoffmann``: no options; every declared parameter must be a Hoffmann one."""
    for k in sorted(t.names):
        if k not in HOFFMANN_PARAMETERS:
            where = f"fixed.{k}" if k in t.fixed else f"parameters.{k}"
            raise t.reader.fail(where, k, f"a Hoffmann model parameter name, one of {list(HOFFMANN_PARAMETERS)}")
    if "mu" not in t.names:
        raise t.reader.fail("parameters.mu", MISSING, "the friction coefficient 'mu' (fixed or uncertain)")
    return {}, t.base_dir


def build_hoffmann(spec) -> HoffmannOracle:
    """The ``hoffmann`` oracle of a validated study spec."""
    return HoffmannOracle(band=tuple(spec.band), observation_dofs=spec.output.observation_dofs)


def parse_oscillator_grid(t: OracleTable) -> tuple[dict, Path]:
    """``[oracle]`` of ``oscillator_grid``: no options (its parameters are checked by
    :func:`build_oscillator_grid`, which knows the friction law)."""
    return {}, t.base_dir


def build_oscillator_grid(spec) -> OscillatorGridOracle:
    """The ``oscillator_grid`` oracle of a validated study spec.

    Raises
    ------
    SpecError
        No ``[friction] law``, or parameters that are neither grid fields nor the law's.
    """
    from dataclasses import fields

    from oracle.friction import LAW_PARAMETERS
    from oracle.lumped import OscillatorGrid

    law = spec.friction_law
    where = spec.source_path or spec.name
    if law is None:
        raise SpecError(f"{where}: friction.law: expected 'coulomb' or 'velocity' for oracle 'oscillator_grid', "
                        f"got nothing (missing)")
    allowed = {f.name for f in fields(OscillatorGrid)} | set(LAW_PARAMETERS[law])
    unknown = sorted((set(spec.parameters) | set(spec.fixed)) - allowed)
    if unknown:
        raise SpecError(f"{where}: parameters: expected names of OscillatorGrid fields or of the {law!r} law "
                        f"({sorted(allowed)}), got unknown {unknown}")
    return OscillatorGridOracle(friction_law=law, band=tuple(spec.band), observation_dofs=spec.output.observation_dofs)

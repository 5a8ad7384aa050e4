"""The oracle a study spec names, as a picklable callable ``oracle(params, seed=None) -> CEAResult``.

``params`` maps parameter names to floats (fixed and uncertain together); ``seed`` is the
realisation's :class:`numpy.random.SeedSequence` (from ``SeedSequence(study_seed).spawn(n)``), used
by oracles with randomness of their own (Arnoldi start vectors, stiffness scatter, i.i.d.
roughness), so a realisation gives the same bits on any worker.

Oracles are frozen dataclasses holding only plain data (paths, expressions, options), so they
pickle cheaply to process pools and Dask workers; matrices are read once per worker process.
"""

from __future__ import annotations

import importlib
import inspect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from .expressions import evaluate_expression, parse_expression

__all__ = [
    "OracleUnavailable",
    "HoffmannOracle",
    "OscillatorGridOracle",
    "MatricesOracle",
    "PythonOracle",
    "build_oracle",
    "resolve_observation_dofs",
]


class OracleUnavailable(RuntimeError):
    """The spec names an oracle whose implementation does not exist (yet)."""


def resolve_observation_dofs(spec_value, n_dof: int) -> np.ndarray | None:
    """Observation DOFs of an :class:`~uqbrake.spec.OutputSpec` value for a model with ``n_dof`` DOFs.

    ``"all"`` gives ``None`` (all DOFs); ``("step", k)`` every k-th DOF from 0; a tuple of
    indices is checked against ``n_dof``.
    """
    if spec_value == "all":
        return None
    if isinstance(spec_value, tuple) and len(spec_value) == 2 and spec_value[0] == "step":
        return np.arange(0, n_dof, int(spec_value[1]), dtype=np.int64)
    dofs = np.asarray(spec_value, dtype=np.int64)
    if dofs.size and (dofs.min() < 0 or dofs.max() >= n_dof):
        raise ValueError(f"observation_dofs must lie in [0, {n_dof}); got range [{dofs.min()}, {dofs.max()}]")
    return dofs


def _dense_cea(M, C, K, band, observation):
    from oracle.cea import solve_dense

    M = np.asarray(M)
    obs = resolve_observation_dofs(observation, M.shape[0])
    return solve_dense(M, C, K, fmin=band[0], fmax=band[1], observation_dofs=obs)


@dataclass(frozen=True)
class HoffmannOracle:
    """Hoffmann's 2-dof model (``oracle.lumped.hoffmann_qep``) solved by the dense CEA."""

    band: tuple = (0.0, None)
    observation_dofs: Any = "all"

    def __call__(self, params: Mapping[str, float], seed=None):
        from oracle.lumped import hoffmann_qep

        p = dict(params)
        mu = p.pop("mu", None)
        if mu is None:
            raise ValueError(f"Hoffmann oracle needs parameter 'mu'; got {sorted(params)}")
        return _dense_cea(*hoffmann_qep(mu, **p), self.band, self.observation_dofs)


@dataclass(frozen=True)
class OscillatorGridOracle:
    """The friction-oscillator grid (``oracle.lumped.oscillator_grid_qep``), dense CEA.

    Parameters named like :class:`oracle.lumped.OscillatorGrid` fields set the grid; the friction
    law's parameters (``mu_c``, or ``mu_s``, ``mu_k``, ``v_s``) set the law. The stiffness scatter,
    when declared, is drawn from the realisation's seed.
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
        return _dense_cea(M, C, K, self.band, self.observation_dofs)


_MATRIX_CACHE: dict[str, Any] = {}


def _load_matrix(path: str):
    """Read a matrix file once per process (the cache is keyed by absolute path)."""
    A = _MATRIX_CACHE.get(path)
    if A is None:
        try:
            from oracle.matrix_io import read_matrix
        except ImportError:  # pragma: no cover - matrix_io is part of the oracle package
            import scipy.io as sio
            import scipy.sparse as sp

            def read_matrix(p):
                (value,) = [v for k, v in sio.loadmat(p).items() if not k.startswith("__")]
                return sp.csr_matrix(value)

        A = read_matrix(path)
        _MATRIX_CACHE[path] = A
    return A


@dataclass(frozen=True)
class MatricesOracle:
    """Sums of scaled matrix files, ``M = sum_i s_i(params) M_i`` (likewise ``C``, ``K``), solved
    with ``oracle.cea.solve_cea(method=...)``.

    Parameters
    ----------
    terms : dict {"M", "C", "K"} -> tuple of (absolute path, scale expression)
    method : {"dense", "full", "projection"}
    solver : dict
        Extra keyword arguments of ``solve_cea`` (e.g. ``n_modes`` for projection).
    """

    terms: dict = field(default_factory=dict)
    method: str = "full"
    solver: dict = field(default_factory=dict)
    band: tuple = (0.0, None)
    observation_dofs: Any = "all"

    def assemble(self, params: Mapping[str, float]):
        """The three matrices for ``params``: ``(M, C, K)`` as scipy sparse (``C`` may be ``None``)."""
        out = []
        for name in ("M", "C", "K"):
            total = None
            for path, scale in self.terms.get(name, ()):
                s = evaluate_expression(parse_expression(scale), params)
                A = _load_matrix(path)
                total = s * A if total is None else total + s * A
            out.append(total)
        return tuple(out)

    def __call__(self, params: Mapping[str, float], seed=None):
        from oracle.cea import solve_cea

        M, C, K = self.assemble(params)
        obs = resolve_observation_dofs(self.observation_dofs, M.shape[0])
        rng = np.random.default_rng(seed) if seed is not None else 0
        return solve_cea(M, C, K, method=self.method, fmin=self.band[0], fmax=self.band[1], seed=rng,
                         observation_dofs=obs, **self.solver)


@dataclass(frozen=True)
class PythonOracle:
    """A user function ``"package.module:name"`` returning a ``CEAResult`` or ``(M, C, K)``
    (then solved by the dense CEA). It is called as ``fn(params, seed=seed)`` when it accepts
    ``seed``, else ``fn(params)``."""

    function: str
    band: tuple = (0.0, None)
    observation_dofs: Any = "all"

    def resolve(self) -> Callable:
        """Import the function; ``OracleUnavailable`` with the reason if it cannot be found."""
        module, _, attr = self.function.partition(":")
        try:
            fn = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as exc:
            raise OracleUnavailable(f"oracle function {self.function!r} cannot be imported: {exc}") from None
        if not callable(fn):
            raise OracleUnavailable(f"oracle function {self.function!r} is not callable")
        return fn

    def __call__(self, params: Mapping[str, float], seed=None):
        from oracle.cea import CEAResult

        fn = self.resolve()
        takes_seed = "seed" in inspect.signature(fn).parameters
        out = fn(dict(params), seed=seed) if takes_seed else fn(dict(params))
        if isinstance(out, CEAResult):
            return out
        M, C, K = out
        return _dense_cea(M, C, K, self.band, self.observation_dofs)


def build_oracle(spec) -> Callable:
    """The oracle of a :class:`~uqbrake.spec.StudySpec`.

    Raises
    ------
    OracleUnavailable
        ``fe_brake`` (the FE brake oracle of issue 3 does not exist yet), or a ``python``
        function that cannot be imported.
    SpecError
        Parameters the oracle does not know.
    """
    name = spec.oracle.name
    band, obs = tuple(spec.band), spec.output.observation_dofs
    if name == "hoffmann":
        return HoffmannOracle(band=band, observation_dofs=obs)
    if name == "oscillator_grid":
        from oracle.lumped import OscillatorGrid
        from dataclasses import fields

        from .spec import SpecError

        law = spec.friction_law
        where = spec.source_path or spec.name
        if law is None:
            raise SpecError(f"{where}: friction.law: expected 'coulomb' or 'velocity' for oracle 'oscillator_grid', "
                            f"got nothing (missing)")
        law_names = {"coulomb": {"mu_c"}, "velocity": {"mu_s", "mu_k", "v_s"}}[law]
        allowed = {f.name for f in fields(OscillatorGrid)} | law_names
        unknown = sorted((set(spec.parameters) | set(spec.fixed)) - allowed)
        if unknown:
            raise SpecError(f"{where}: parameters: expected names of OscillatorGrid fields or of the {law!r} law "
                            f"({sorted(allowed)}), got unknown {unknown}")
        return OscillatorGridOracle(friction_law=law, band=band, observation_dofs=obs)
    if name == "matrices":
        root = Path(spec.oracle.base_dir)
        terms = {t: tuple((str((root / e["file"]).resolve()), e["scale"]) for e in spec.oracle.options.get(t, ()))
                 for t in ("M", "C", "K")}
        return MatricesOracle(terms=terms, method=spec.oracle.options["method"],
                              solver=dict(spec.oracle.options.get("solver", {})), band=band, observation_dofs=obs)
    if name == "python":
        oracle = PythonOracle(function=spec.oracle.options["function"], band=band, observation_dofs=obs)
        oracle.resolve()
        return oracle
    if name == "fe_brake":
        raise OracleUnavailable(
            "oracle 'fe_brake' is not available yet: the FE brake oracle (mesh, assembly, rough-lining "
            "contact) is issue 3 and has not landed; run a 'hoffmann', 'oscillator_grid' or 'matrices' study"
        )
    raise ValueError(f"unknown oracle {name!r}")  # pragma: no cover - the spec validator refuses it

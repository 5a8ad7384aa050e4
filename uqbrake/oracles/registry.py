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

from uqbrake.inputs.expressions import evaluate_expression, parse_expression

__all__ = [
    "OracleUnavailable",
    "HoffmannOracle",
    "OscillatorGridOracle",
    "MatricesOracle",
    "PythonOracle",
    "FEBrakeOracle",
    "build_oracle",
    "si_factor",
    "pad_surface_coords",
    "resolve_observation_dofs",
]


class OracleUnavailable(RuntimeError):
    """The spec names an oracle whose implementation does not exist (yet)."""


def resolve_observation_dofs(spec_value, n_dof: int) -> np.ndarray | None:
    """Observation DOFs of an :class:`~uqbrake.study.spec.OutputSpec` value for a model with ``n_dof`` DOFs.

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


_FE_MODELS: dict[str, Any] = {}


def fe_model(path: str, level: str | None = None):
    """Build the FE brake model of a model spec once per process (keyed by path and mesh level)."""
    model = _FE_MODELS.get((path, level))
    if model is None:
        from oracle.fe.model import build_model
        from oracle.fe.spec import load_spec as load_brake_spec

        model = build_model(load_brake_spec(path, level=level))
        _FE_MODELS[(path, level)] = model
    return model


_DIMENSIONLESS = ("", "-", "1")


def si_factor(unit: str) -> float:
    """Factor from ``unit`` to SI (``oracle.fe.units.UNITS``); 1 for dimensionless ``""``, ``"-"``, ``"1"``."""
    if unit in _DIMENSIONLESS:
        return 1.0
    from oracle.fe.units import UNITS

    if unit not in UNITS:
        raise ValueError(f"unknown unit {unit!r}; expected one of {sorted(UNITS)} or '-' (dimensionless)")
    return float(UNITS[unit][0])


def pad_surface_coords(pairs) -> np.ndarray:
    """In-plane coordinates ``(r cos theta, r sin theta)`` of the lining-surface nodes, shape
    (n_pairs, 2) [m]."""
    r, th = np.asarray(pairs.radius, float), np.asarray(pairs.theta, float)
    return np.column_stack([r * np.cos(th), r * np.sin(th)])


@dataclass(frozen=True)
class FEBrakeOracle:
    """The FE brake of issue 3 (``oracle.fe``): ``evaluate(model, params_SI, roughness_m)``.

    Parameters are converted to SI from their declared units; ``rough_*`` latents (KL field, one
    independent field per pad, the latents split evenly between pads; ``corr_length`` in metres,
    the unit of the model's coordinates) or the realisation's seed (i.i.d.) give one roughness height
    per contact pair, converted to metres. Mode shapes are kept at the model's own observation DOFs
    (``[output] observation_dofs`` does not apply). The model is built once per worker process.

    Parameters
    ----------
    model_path : str
        Absolute path of the brake model spec (TOML).
    units : dict
        Unit of each parameter as declared in the study spec.
    roughness : RoughnessSpec or None
        ``None``: flat linings.
    method : {"projection", "full"}
    level : {"coarse", "default", "fine"} or None
        Mesh level instead of the model spec's own.
    basis : {"realisation", "nominal", "static", "static2"}
        Projection basis (:func:`oracle.fe.realisation.evaluate`).
    """

    model_path: str
    units: dict = field(default_factory=dict)
    roughness: Any = None
    method: str = "projection"
    band: tuple = (0.0, None)
    level: str | None = None
    basis: str = "realisation"

    def heights(self, model, params: Mapping[str, float], rng) -> np.ndarray | None:
        """Roughness heights per contact pair [m] (``None`` without a roughness model)."""
        r = self.roughness
        if r is None:
            return None
        from uqbrake.inputs.roughness import iid_heights, kl_basis, kl_heights, latent_values

        factor = si_factor(r.unit)
        if r.model == "iid":
            return factor * iid_heights(model.pairs.n, r.marginal, rng)
        # one independent field per pad (the pads face each other at the same (x, y)): the
        # latents are split evenly, rough_1..rough_k/2 inboard, the rest outboard
        pad = np.asarray(model.pairs.pad)
        pads = np.unique(pad)
        if r.n_terms % pads.size:
            raise ValueError(f"roughness.n_terms = {r.n_terms} must be a multiple of the number of pads ({pads.size}): "
                             f"each pad gets its own field with n_terms / {pads.size} latents")
        k = r.n_terms // pads.size
        xi = latent_values(params, r.n_terms)
        coords = pad_surface_coords(model.pairs)
        h = np.empty(pad.size)
        for j, p in enumerate(pads):
            sel = pad == p
            basis = _kl_cache((self.model_path, int(p)), coords[sel], r.corr_length, k, r.kernel, kl_basis)
            h[sel] = kl_heights(basis, xi[j * k:(j + 1) * k], r.marginal)
        return factor * h

    def __call__(self, params: Mapping[str, float], seed=None):
        from dataclasses import replace

        from oracle.fe.realisation import evaluate

        model = fe_model(self.model_path, self.level)
        rng = np.random.default_rng(seed)
        heights = self.heights(model, params, rng)
        si = {k: float(v) * si_factor(self.units.get(k, "")) for k, v in params.items() if not k.startswith("rough_")}
        res, extras = evaluate(model, si, heights, method=self.method, fmin=self.band[0], fmax=self.band[1],
                               seed=int(rng.integers(2**31 - 1)), basis=self.basis)
        diag = {"dominant": [str(d) for d in extras.get("dominant", [])]}
        if "energy_groups" in extras and "energy_fractions" in extras:
            diag["energy_groups"] = [str(g) for g in extras["energy_groups"]]
            diag["energy_fractions"] = np.asarray(extras["energy_fractions"], float).tolist()
        for k, v in dict(extras.get("timings", {})).items():
            diag[f"t_fe_{k}"] = v
        return replace(res, diagnostics={**res.diagnostics, **diag})


_KL_BASES: dict = {}


def _kl_cache(model_path, coords, corr_length, n_terms, kernel, kl_basis):
    key = (model_path, float(corr_length), int(n_terms), kernel)
    if key not in _KL_BASES:
        _KL_BASES[key] = kl_basis(coords, corr_length, n_terms, kernel)
    return _KL_BASES[key]


def build_oracle(spec) -> Callable:
    """The oracle of a :class:`~uqbrake.study.spec.StudySpec`.

    Raises
    ------
    OracleUnavailable
        ``fe_brake`` when ``oracle.fe.realisation`` (issue 3) cannot be imported, or a ``python``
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

        from uqbrake.study.spec import SpecError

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
        try:
            import oracle.fe.realisation  # noqa: F401
            import oracle.fe.model  # noqa: F401
        except ImportError as exc:
            raise OracleUnavailable(
                "oracle 'fe_brake' is not available yet: the FE brake oracle (mesh, assembly, rough-lining "
                f"contact) is issue 3 and has not landed ({exc}); run a 'hoffmann', 'oscillator_grid' or "
                "'matrices' study"
            ) from None
        from uqbrake.study.spec import SpecError

        model = spec.oracle.options.get("model")
        if not isinstance(model, str):
            raise SpecError(f"{spec.source_path or spec.name}: oracle.model: expected a brake model spec file, "
                            f"got {model!r}")
        for k, u in spec.units.items():
            try:
                si_factor(u)
            except ValueError as exc:
                raise SpecError(f"{spec.source_path or spec.name}: unit of {k}: {exc}") from None
        r = spec.roughness
        if r is not None and r.model == "kl" and r.n_terms % 2:
            raise SpecError(f"{spec.source_path or spec.name}: roughness.n_terms: expected an even number "
                            f"(one field per pad, latents split between the two pads), got {r.n_terms}")
        return FEBrakeOracle(model_path=str(Path(spec.oracle.base_dir) / model), units=dict(spec.units),
                             roughness=spec.roughness, band=band, method=spec.oracle.options.get("method", "projection"),
                             level=spec.oracle.options.get("level"),
                             basis=spec.oracle.options.get("basis", "realisation"))
    if name == "fe_brake_rom":
        from uqbrake.oracles.rom import build_fe_rom_oracle

        return build_fe_rom_oracle(spec)
    raise ValueError(f"unknown oracle {name!r}")  # pragma: no cover - the spec validator refuses it

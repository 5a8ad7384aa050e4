"""Study specs: a TOML file declaring oracle, fixed and uncertain parameters, design, seed and
outputs, validated completely on load so that nothing runs on a bad spec.

Layout (every table but ``[study]``, ``[design]`` and ``[oracle]`` is optional)::

    [study]      name (str), seed (int >= 0), n (int >= 1; grid: optional), description (str)
    [design]     method ("lhs" | "sobol" | "mc" | "grid"), optimization ("random-cd" | "lloyd" |
                 "none"; lhs only), levels (list of int; grid only)
    [oracle]     name ("hoffmann" | "oscillator_grid" | "matrices" | "fe_brake" | "fe_brake_rom" | "python" |
                 "external") and the oracle's own keys (one entry per kind in uqbrake.oracles.registry.ORACLES)
    [fixed]      name = number, or name = {value = number, unit = "MPa"}, ...
    [parameters.NAME]  dist = "...", its parameters (see uqbrake.inputs.distributions), unit (str)
    [inputs]     file (path to a parameter file such as uqbrake/data/paper_inputs.toml), reading (str),
                 use (list of names)
    [roughness]  model ("iid" | "kl"), marginal (table, or taken from [inputs]),
                 corr_length, n_terms, kernel, unit
    [friction]   law ("coulomb" | "velocity" | "lugre"; lugre on oracles fe_brake and python only)
    [band]       fmin_hz, fmax_hz
    [output]     observation_dofs ("all" | list of int | {step = k}), mode_shapes (bool)
    [run]        retries, chunk_size, workers, scheduler

Every error is a :class:`SpecError` whose message names the file, the key, the value found and
what was expected.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from oracle.friction import LAW_PARAMETERS
from uqbrake.errors import SpecError
from uqbrake.inputs.distributions import Marginal, Normal, distribution_fields, make_distribution, DISTRIBUTIONS
from uqbrake.inputs.design import DESIGN_METHODS, grid_size
from uqbrake.inputs.tables import MISSING, TableReader
from uqbrake.oracles.registry import ORACLE_NAMES, oracle_kind, parse_oracle

__all__ = [
    "SpecError",
    "StudySpec",
    "DesignSpec",
    "OracleSpec",
    "RoughnessSpec",
    "OutputSpec",
    "RunOptions",
    "ORACLE_NAMES",
    "load_spec",
    "parse_spec",
    "load_parameter_file",
]

_ROUGHNESS_MODELS = ("iid", "kl")
_KL_KERNELS = ("squared_exponential", "exponential")


# --------------------------------------------------------------------------------------------
# records of a validated spec
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DesignSpec:
    """``method`` in DESIGN_METHODS; ``optimization`` (lhs); ``levels`` (grid)."""

    method: str
    optimization: str | None = "random-cd"
    levels: tuple[int, ...] | None = None

    def __post_init__(self):
        if self.method not in DESIGN_METHODS:
            raise ValueError(f"design method must be one of {list(DESIGN_METHODS)}, got {self.method!r}")


@dataclass(frozen=True)
class OracleSpec:
    """The oracle's name, its own options (JSON-like) and the folder relative paths refer to."""

    name: str
    options: dict = field(default_factory=dict)
    base_dir: str = "."

    def __post_init__(self):
        if self.name not in ORACLE_NAMES:
            raise ValueError(f"oracle name must be one of {list(ORACLE_NAMES)}, got {self.name!r}")


@dataclass(frozen=True)
class RoughnessSpec:
    """Lining roughness model: ``iid`` heights per node, or a ``kl`` random field with
    ``n_terms`` standard-normal latent inputs ``rough_1..rough_k``."""

    model: str
    marginal: Marginal
    corr_length: float | None = None
    n_terms: int | None = None
    kernel: str = "squared_exponential"
    unit: str = ""

    def __post_init__(self):
        if self.model not in _ROUGHNESS_MODELS:
            raise ValueError(f"roughness model must be one of {list(_ROUGHNESS_MODELS)}, got {self.model!r}")
        if self.model == "kl" and (self.corr_length is None or self.n_terms is None):
            raise ValueError("roughness model 'kl' needs corr_length and n_terms")

    @property
    def latent_names(self) -> tuple[str, ...]:
        """Names of the latent design inputs (empty for ``iid``)."""
        return tuple(f"rough_{j + 1}" for j in range(self.n_terms or 0)) if self.model == "kl" else ()


@dataclass(frozen=True)
class OutputSpec:
    """Observation DOFs kept in mode shapes: ``"all"``, a tuple of DOF indices, or
    ``("step", k)`` for every k-th DOF; ``mode_shapes`` False stores no shapes at all."""

    observation_dofs: Any = "all"
    mode_shapes: bool = True


@dataclass(frozen=True)
class RunOptions:
    """Defaults of the runner (command-line options override them)."""

    retries: int = 0
    chunk_size: int = 0
    workers: int = 1
    scheduler: str | None = None


@dataclass(frozen=True)
class StudySpec:
    """A validated study.

    Attributes
    ----------
    parameters : dict[str, Marginal]
        Uncertain inputs in design-column order (KL roughness latents appended last).
    fixed : dict[str, float]
        Fixed parameters passed to the oracle with every realisation.
    band : tuple (fmin_hz, fmax_hz or None) [Hz]
    source_text : str
        The TOML text as read (copied into run stores).
    """

    name: str
    seed: int
    n: int
    design: DesignSpec
    oracle: OracleSpec
    fixed: dict
    parameters: dict
    units: dict = field(default_factory=dict)
    friction_law: str | None = None
    roughness: RoughnessSpec | None = None
    band: tuple = (0.0, None)
    output: OutputSpec = field(default_factory=OutputSpec)
    run: RunOptions = field(default_factory=RunOptions)
    description: str = ""
    source_text: str = ""
    source_path: str | None = None

    def __post_init__(self):
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an int >= 0, got {self.seed!r}")
        if not isinstance(self.n, int) or self.n < 1:
            raise ValueError(f"n must be an int >= 1, got {self.n!r}")
        overlap = sorted(set(self.fixed) & set(self.parameters))
        if overlap:
            raise ValueError(f"parameters {overlap} are declared both fixed and uncertain")

    @property
    def parameter_names(self) -> tuple[str, ...]:
        """Design columns, in order."""
        return tuple(self.parameters)

    def parameter_groups(self) -> dict:
        """Groups of design columns for grouped sensitivity indices: the KL roughness latents
        ``rough_1..rough_k`` form one group ``"roughness"``, every other parameter its own."""
        latents = set(self.roughness.latent_names) if self.roughness is not None else set()
        groups = {k: [k] for k in self.parameters if k not in latents}
        if latents:
            groups["roughness"] = [k for k in self.parameters if k in latents]
        return groups

    def medians(self) -> dict:
        """Fixed parameters plus the median of every uncertain one: the paper's deterministic
        baselines ("deterministic smooth/rough") use the medians of all distributions."""
        return {**self.fixed, **{k: m.median() for k, m in self.parameters.items()}}

    def with_n(self, n: int) -> "StudySpec":
        """Copy with another sample size (refused for grids, whose size is fixed by levels)."""
        if self.design.method == "grid" and int(n) != self.n:
            raise SpecError(f"a grid design has n = prod(levels) = {self.n}; --n {n} cannot change it")
        return replace(self, n=int(n))

    def oracle_dict(self) -> dict:
        """Everything that decides one realisation's result apart from its parameters: the part
        of the record key that is not the parameters (see :mod:`uqbrake.run.store`). The oracle's
        run-only options (:attr:`~uqbrake.oracles.registry.OracleKind.run_only`: a timeout, a
        scratch folder) are left out."""
        run_only = oracle_kind(self.oracle.name).run_only
        options = {k: v for k, v in self.oracle.options.items() if k not in run_only}
        return {
            "oracle": {"name": self.oracle.name, **_canonical(options)},
            "fixed": dict(sorted(self.fixed.items())),
            "units": dict(sorted((k, v) for k, v in self.units.items() if v)),
            "friction_law": self.friction_law,
            "roughness": None if self.roughness is None else _roughness_dict(self.roughness),
            "band": list(self.band),
            "output": {"observation_dofs": _jsonable(self.output.observation_dofs),
                       "mode_shapes": self.output.mode_shapes},
        }

    def to_dict(self) -> dict:
        """Canonical, JSON-ready form of the validated spec (what :attr:`hash` digests)."""
        return {
            "name": self.name,
            "seed": self.seed,
            "n": self.n,
            "design": {"method": self.design.method, "optimization": self.design.optimization,
                       "levels": None if self.design.levels is None else list(self.design.levels)},
            "parameters": {k: m.to_dict() for k, m in self.parameters.items()},
            **self.oracle_dict(),
        }

    @property
    def hash(self) -> str:
        """SHA-256 (hex) of :meth:`to_dict` as canonical JSON; comments and key order do not count."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()


def _roughness_dict(r: RoughnessSpec) -> dict:
    return {"model": r.model, "marginal": r.marginal.to_dict(), "corr_length": r.corr_length,
            "n_terms": r.n_terms, "kernel": r.kernel}


def _jsonable(v):
    if isinstance(v, tuple):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    return v


def _canonical(options: Mapping) -> dict:
    return json.loads(json.dumps(_jsonable(dict(options)), sort_keys=True))


# --------------------------------------------------------------------------------------------
# parsing
# --------------------------------------------------------------------------------------------
_TOP_KEYS = ("study", "design", "oracle", "fixed", "parameters", "inputs", "roughness", "friction",
             "band", "output", "run")


def load_spec(path: str | Path) -> StudySpec:
    """Read and validate a study spec file; relative paths inside it are resolved against its folder.

    Raises
    ------
    SpecError
        On any invalid content (message names key, value, expectation), or a file that cannot be
        read as text (a folder, no permission, not UTF-8); ``FileNotFoundError`` if ``path``
        does not exist.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) else f"not UTF-8 text: {exc.reason}"
        raise SpecError(f"{path}: cannot be read ({reason}); expected a study spec (TOML text)") from None
    return parse_spec(text, source=str(path), base_dir=path.resolve().parent)


def parse_spec(text: str, *, source: str = "<spec>", base_dir: str | Path = ".") -> StudySpec:
    """Validate TOML ``text`` (see module docstring) into a :class:`StudySpec`.

    The tables are read in a fixed order ([study], [design], [fixed], [inputs], [parameters],
    [roughness], [friction], [band], [output], [run], [oracle]), so the first invalid entry in that
    order is the one reported.
    """
    ctx = TableReader(source)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{source}: not valid TOML: {exc}") from None
    ctx.no_unknown(raw, _TOP_KEYS, "")
    base_dir = Path(base_dir)

    study = ctx.table(raw, "study", "study", required=True)
    ctx.no_unknown(study, ("name", "seed", "n", "description"), "study")
    name = ctx.get(study, "name", "study", "str", check=bool, expect="a non-empty string")
    seed = ctx.get(study, "seed", "study", "int", check=lambda v: v >= 0, expect="an integer >= 0")
    description = ctx.get(study, "description", "study", "str", default="")
    design = _parse_design(ctx, ctx.table(raw, "design", "design", required=True))
    n = _parse_n(ctx, study, design)

    fixed, fixed_units = _parse_fixed(ctx, ctx.table(raw, "fixed", "fixed", required=False))
    parameters, units, roughness = _parse_uncertain(ctx, raw, base_dir, fixed_units)
    _check_names(ctx, fixed, parameters, design)
    friction_law = _parse_friction(ctx, ctx.table(raw, "friction", "friction", required=False), parameters, fixed)
    band = _parse_band(ctx, ctx.table(raw, "band", "band", required=False))
    output = _parse_output(ctx, ctx.table(raw, "output", "output", required=False))
    run = _parse_run(ctx, ctx.table(raw, "run", "run", required=False))
    oracle_name, oracle_options, oracle_dir = parse_oracle(
        ctx, ctx.table(raw, "oracle", "oracle", required=True), base_dir, names=set(parameters) | set(fixed),
        fixed=set(fixed), roughness=roughness, friction_law=friction_law)
    oracle = OracleSpec(name=oracle_name, options=oracle_options, base_dir=str(oracle_dir))
    try:
        return StudySpec(name=name, seed=seed, n=n, design=design, oracle=oracle, fixed=fixed,
                         parameters=parameters, units=units, friction_law=friction_law,
                         roughness=roughness, band=band, output=output, run=run,
                         description=description, source_text=text, source_path=source)
    except ValueError as exc:  # cross-field checks of the dataclass
        raise SpecError(f"{source}: {exc}") from None


def _parse_n(ctx: TableReader, study: dict, design: DesignSpec) -> int:
    """``study.n``: required, except for a grid, whose size it must equal when given."""
    if design.method == "grid":
        n_default = grid_size(design.levels)
        return ctx.get(study, "n", "study", "int", default=n_default,
                       check=lambda v: v == n_default, expect=f"prod(design.levels) = {n_default} for a grid")
    return ctx.get(study, "n", "study", "int", check=lambda v: v >= 1, expect="an integer >= 1")


def _parse_fixed(ctx: TableReader, t: dict) -> tuple[dict, dict]:
    """``[fixed]``: name -> value, and name -> unit for the ``{value, unit}`` entries."""
    fixed, units = {}, {}
    for k, v in t.items():
        if isinstance(v, dict):  # {value = 1.0, unit = "MPa"}
            ctx.no_unknown(v, ("value", "unit"), f"fixed.{k}")
            fixed[k] = ctx.get(v, "value", f"fixed.{k}", "number", expect="a finite number")
            units[k] = ctx.get(v, "unit", f"fixed.{k}", "str", default="")
        else:
            fixed[k] = ctx.get(t, k, "fixed", "number", expect="a finite number (or {value, unit})")
    return fixed, units


def _parse_uncertain(ctx: TableReader, raw: dict, base_dir: Path,
                     fixed_units: dict) -> tuple[dict, dict, RoughnessSpec | None]:
    """The uncertain parameters of ``[inputs]`` and ``[parameters]``, the units of all parameters
    (``[inputs]``, then ``fixed_units``, then ``[parameters]``: the order of the spec's ``units``), and
    the roughness model of ``[roughness]`` with its KL latents added as standard normal parameters."""
    parameters, units = _parse_inputs(ctx, ctx.table(raw, "inputs", "inputs", required=False), base_dir)
    units.update(fixed_units)
    params_t = ctx.table(raw, "parameters", "parameters", required=False)
    for pname, ptable in params_t.items():
        if pname in parameters:
            raise ctx.fail(f"parameters.{pname}", ptable, "a name not already taken from [inputs].use")
        parameters[pname], units[pname] = _parse_marginal(ctx, ptable, f"parameters.{pname}")
    roughness = None
    rough_t = ctx.table(raw, "roughness", "roughness", required=False)
    if rough_t:
        roughness = _parse_roughness(ctx, rough_t, raw.get("inputs"), base_dir)
        for latent in roughness.latent_names:
            if latent in parameters:
                raise ctx.fail(f"parameters.{latent}", latent, "no parameter named like a KL roughness latent")
            parameters[latent] = Normal(0.0, 1.0)
            units[latent] = "-"
    return parameters, units, roughness


def _check_names(ctx: TableReader, fixed: dict, parameters: dict, design: DesignSpec) -> None:
    """Fixed and uncertain names apart, at least one uncertain parameter, one grid level count each."""
    for k in fixed:
        if k in parameters:
            raise ctx.fail(f"fixed.{k}", fixed[k], f"a name not also declared uncertain ([parameters.{k}])")
    if not parameters:
        raise ctx.fail("parameters", MISSING, "at least one uncertain parameter")
    if design.method == "grid" and len(design.levels) != len(parameters):
        raise ctx.fail("design.levels", list(design.levels),
                       f"one level count per uncertain parameter ({len(parameters)}: {list(parameters)})")


def _parse_friction(ctx: TableReader, t: dict, parameters: dict, fixed: dict) -> str | None:
    """``[friction] law``, with every parameter the law needs declared fixed or uncertain."""
    if not t:
        return None
    ctx.no_unknown(t, ("law",), "friction")
    law = ctx.get(t, "law", "friction", "str", check=lambda v: v in LAW_PARAMETERS,
                  expect=f"one of {sorted(LAW_PARAMETERS)}")
    for need in LAW_PARAMETERS[law]:
        if need not in parameters and need not in fixed:
            raise ctx.fail(f"parameters.{need}", MISSING,
                           f"a fixed or uncertain {need!r}: friction law {law!r} needs {list(LAW_PARAMETERS[law])}")
    return law


def _parse_band(ctx: TableReader, t: dict) -> tuple:
    """``[band]``: ``(fmin_hz, fmax_hz)`` [Hz], ``fmax_hz`` ``None`` when not given."""
    ctx.no_unknown(t, ("fmin_hz", "fmax_hz"), "band")
    fmin = ctx.get(t, "fmin_hz", "band", "number", default=0.0, check=lambda v: v >= 0,
                   expect="a number >= 0 [Hz]")
    fmax = ctx.get(t, "fmax_hz", "band", "number", default=None, check=lambda v: v > fmin,
                   expect=f"a number > fmin_hz = {fmin!r} [Hz]")
    return (fmin, fmax)


def _parse_design(ctx: TableReader, t: dict) -> DesignSpec:
    ctx.no_unknown(t, ("method", "optimization", "levels"), "design")
    method = ctx.get(t, "method", "design", "str", check=lambda v: v in DESIGN_METHODS,
                     expect=f"one of {list(DESIGN_METHODS)}")
    opt = None
    if method == "lhs":
        opt = ctx.get(t, "optimization", "design", "str", default="random-cd",
                      check=lambda v: v in ("random-cd", "lloyd", "none"), expect="'random-cd', 'lloyd' or 'none'")
        opt = None if opt == "none" else opt
    elif "optimization" in t:
        raise ctx.fail("design.optimization", t["optimization"], "no optimization key (only lhs designs take one)")
    levels = None
    if method == "grid":
        levels = tuple(ctx.get(t, "levels", "design", "list",
                               check=lambda v: bool(v) and all(isinstance(k, int) and not isinstance(k, bool)
                                                               and k >= 1 for k in v),
                               expect="a non-empty list of integers >= 1"))
    elif "levels" in t:
        raise ctx.fail("design.levels", t["levels"], "no levels key (only grid designs take one)")
    return DesignSpec(method=method, optimization=opt, levels=levels)


def _parse_marginal(ctx: TableReader, t: Any, path: str) -> tuple[Marginal, str]:
    if not isinstance(t, dict):
        raise ctx.fail(path, t, "a table with dist = ... and its parameters")
    kind = ctx.get(t, "dist", path, "str", check=lambda v: v in DISTRIBUTIONS,
                   expect=f"one of {sorted(DISTRIBUTIONS)}")
    unit = ctx.get(t, "unit", path, "str", default="")
    required, optional = distribution_fields(kind)
    params = {}
    for k, v in t.items():
        if k in ("dist", "unit"):
            continue
        if k not in required and k not in optional:
            raise SpecError(f"{ctx.source}: {path}.{k}: unknown key (value {v!r}) for dist {kind!r}; "
                            f"expected one of {sorted(required + optional + ('dist', 'unit'))}")
        params[k] = ctx.get(t, k, path, "number", expect="a finite number")
    for k in required:
        if k not in params:
            raise ctx.fail(f"{path}.{k}", MISSING, f"a number (dist {kind!r} needs {list(required)})")
    try:
        return make_distribution(kind, **params), unit
    except (ValueError, TypeError) as exc:
        shown = {k: params[k] for k in params}
        raise SpecError(f"{ctx.source}: {path}: {exc} (dist {kind!r} with {shown})") from None


def load_parameter_file(path: str | Path, reading: str | None = None) -> tuple[str, dict, dict, Marginal | None]:
    """Read a parameter file such as ``uqbrake/data/paper_inputs.toml``.

    Its layout is ``reading = "<default>"``, then ``[<reading>.parameters.NAME]`` marginal tables
    and an optional ``[<reading>.roughness]`` marginal for each reading.

    Returns
    -------
    reading : str
        The reading used (``reading`` or the file's default).
    marginals : dict[str, Marginal]
    units : dict[str, str]
    roughness : Marginal or None
    """
    path = Path(path)
    ctx = TableReader(str(path))
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    readings = [k for k, v in raw.items() if isinstance(v, dict)]
    default = ctx.get(raw, "reading", "", "str", check=lambda v: v in readings,
                      expect=f"one of the readings {readings}")
    reading = default if reading is None else reading
    if reading not in readings:
        raise ctx.fail("reading", reading, f"one of the readings {readings}")
    body = raw[reading]
    ctx.no_unknown(body, ("parameters", "roughness"), reading)
    marginals, units = {}, {}
    for name, t in ctx.table(body, "parameters", f"{reading}.parameters", required=True).items():
        marginals[name], units[name] = _parse_marginal(ctx, t, f"{reading}.parameters.{name}")
    rough = None
    if "roughness" in body:
        rough, units["roughness"] = _parse_marginal(ctx, body["roughness"], f"{reading}.roughness")
    return reading, marginals, units, rough


def _parse_inputs(ctx: TableReader, t: dict, base_dir: Path) -> tuple[dict, dict]:
    if not t:
        return {}, {}
    ctx.no_unknown(t, ("file", "reading", "use"), "inputs")
    fname = ctx.get(t, "file", "inputs", "str", expect="a path to a parameter file")
    path = ctx.resolve_path("inputs.file", fname, base_dir, want_dir=False)
    reading = ctx.get(t, "reading", "inputs", "str", default=None)
    _, marginals, units, _ = load_parameter_file(path, reading)
    use = ctx.get(t, "use", "inputs", "list", check=lambda v: all(isinstance(x, str) for x in v),
                  expect="a list of parameter names")
    out, out_units = {}, {}
    for name in use:
        if name not in marginals:
            raise ctx.fail("inputs.use", name, f"a parameter of {fname} ({sorted(marginals)})")
        out[name], out_units[name] = marginals[name], units.get(name, "")
    return out, out_units


def _parse_roughness(ctx: TableReader, t: dict, inputs_t, base_dir: Path) -> RoughnessSpec:
    ctx.no_unknown(t, ("model", "marginal", "corr_length", "n_terms", "kernel", "unit"), "roughness")
    model = ctx.get(t, "model", "roughness", "str", check=lambda v: v in _ROUGHNESS_MODELS,
                    expect=f"one of {list(_ROUGHNESS_MODELS)}")
    unit = ctx.get(t, "unit", "roughness", "str", default="")
    if "marginal" in t:
        marginal, unit2 = _parse_marginal(ctx, t["marginal"], "roughness.marginal")
        unit = unit or unit2
    else:
        if not isinstance(inputs_t, dict) or "file" not in inputs_t:
            raise ctx.fail("roughness.marginal", MISSING, "a marginal table (or an [inputs] file with one)")
        path = ctx.resolve_path("inputs.file", inputs_t["file"], base_dir, want_dir=False)
        _, _, units, marginal = load_parameter_file(path, inputs_t.get("reading"))
        if marginal is None:
            raise ctx.fail("roughness.marginal", MISSING, f"a marginal: {path} declares no roughness")
        unit = unit or units.get("roughness", "")
    corr = n_terms = None
    kernel = "squared_exponential"
    if model == "kl":
        corr = ctx.get(t, "corr_length", "roughness", "number", check=lambda v: v > 0,
                       expect="a correlation length > 0 (node-coordinate units)")
        n_terms = ctx.get(t, "n_terms", "roughness", "int", check=lambda v: 1 <= v <= 200,
                          expect="an integer in [1, 200]")
        kernel = ctx.get(t, "kernel", "roughness", "str", default=kernel,
                         check=lambda v: v in _KL_KERNELS, expect=f"one of {list(_KL_KERNELS)}")
    else:
        for k in ("corr_length", "n_terms", "kernel"):
            if k in t:
                raise ctx.fail(f"roughness.{k}", t[k], "no such key for model 'iid' (only 'kl' takes it)")
    return RoughnessSpec(model=model, marginal=marginal, corr_length=corr, n_terms=n_terms,
                         kernel=kernel, unit=unit)


def _parse_output(ctx: TableReader, t: dict) -> OutputSpec:
    ctx.no_unknown(t, ("observation_dofs", "mode_shapes"), "output")
    obs = t.get("observation_dofs", "all")
    if obs == "all":
        pass
    elif isinstance(obs, list) and obs and all(isinstance(k, int) and not isinstance(k, bool) and k >= 0
                                                for k in obs):
        obs = tuple(obs)
    elif isinstance(obs, dict) and set(obs) == {"step"} and isinstance(obs["step"], int) and obs["step"] >= 1:
        obs = ("step", obs["step"])
    else:
        raise ctx.fail("output.observation_dofs", obs,
                       "'all', a non-empty list of DOF indices >= 0, or {step = k} with k >= 1")
    shapes = ctx.get(t, "mode_shapes", "output", "bool", default=True)
    return OutputSpec(observation_dofs=obs, mode_shapes=shapes)


def _parse_run(ctx: TableReader, t: dict) -> RunOptions:
    ctx.no_unknown(t, ("retries", "chunk_size", "workers", "scheduler"), "run")
    return RunOptions(
        retries=ctx.get(t, "retries", "run", "int", default=0, check=lambda v: v >= 0, expect="an integer >= 0"),
        chunk_size=ctx.get(t, "chunk_size", "run", "int", default=0, check=lambda v: v >= 0,
                           expect="an integer >= 0 (0: automatic)"),
        workers=ctx.get(t, "workers", "run", "int", default=1, check=lambda v: v >= 1, expect="an integer >= 1"),
        scheduler=ctx.get(t, "scheduler", "run", "str", default=None, check=bool,
                          expect="a scheduler address such as 'tcp://host:8786'"),
    )

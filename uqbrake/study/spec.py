"""Study specs: a TOML file declaring oracle, fixed and uncertain parameters, design, seed and
outputs, validated completely on load so that nothing runs on a bad spec.

Layout (every table but ``[study]``, ``[design]`` and ``[oracle]`` is optional)::

    [study]      name (str), seed (int >= 0), n (int >= 1; grid: optional), description (str)
    [design]     method ("lhs" | "sobol" | "mc" | "grid"), optimization ("random-cd" | "lloyd" |
                 "none"; lhs only), levels (list of int; grid only)
    [oracle]     name ("hoffmann" | "oscillator_grid" | "matrices" | "fe_brake" | "fe_brake_rom" | "python") and the
                 oracle's own keys (see ORACLE_KEYS)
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
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

from uqbrake.errors import UqbrakeError
from uqbrake.inputs.distributions import Marginal, Normal, distribution_fields, make_distribution, DISTRIBUTIONS
from uqbrake.inputs.design import DESIGN_METHODS, grid_size
from uqbrake.inputs.expressions import expression_names, parse_expression

__all__ = [
    "SpecError",
    "StudySpec",
    "DesignSpec",
    "OracleSpec",
    "RoughnessSpec",
    "OutputSpec",
    "RunOptions",
    "ORACLE_NAMES",
    "HOFFMANN_PARAMETERS",
    "load_spec",
    "parse_spec",
    "load_parameter_file",
]

#: Oracles a spec may name.
ORACLE_NAMES = ("hoffmann", "oscillator_grid", "matrices", "fe_brake", "python", "fe_brake_rom")

#: Keyword arguments of ``oracle.lumped.hoffmann_qep``: the only parameters a Hoffmann study may set.
HOFFMANN_PARAMETERS = ("mu", "m", "k11", "k12", "k21", "k22", "k3", "c1", "c2")

_CEA_METHODS = ("dense", "full", "projection")
_FRICTION_LAWS = {"coulomb": ("mu_c",), "velocity": ("mu_s", "mu_k", "v_s"), "lugre": ("mu_c", "mu_s", "v_s", "sigma0")}
#: oracles that take the LuGre law (its parameters passed through to them)
_LUGRE_ORACLES = ("fe_brake", "python")
_ROUGHNESS_MODELS = ("iid", "kl")
_KL_KERNELS = ("squared_exponential", "exponential")


class SpecError(UqbrakeError):
    """A study spec is invalid; the message names the key, the value and the expectation."""


# --------------------------------------------------------------------------------------------
# small typed accessors
# --------------------------------------------------------------------------------------------
class _Ctx:
    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, value: Any, expected: str) -> SpecError:
        shown = "nothing (missing)" if value is _MISSING else f"{value!r}"
        return SpecError(f"{self.source}: {key}: expected {expected}, got {shown}")


_MISSING = object()


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _table(ctx: _Ctx, parent: Mapping, key: str, path: str, *, required: bool) -> dict:
    v = parent.get(key, _MISSING)
    if v is _MISSING:
        if required:
            raise ctx.fail(path, v, "a table")
        return {}
    if not isinstance(v, dict):
        raise ctx.fail(path, v, "a table")
    return v


def _no_unknown(ctx: _Ctx, table: Mapping, allowed, path: str) -> None:
    for k in table:
        if k not in allowed:
            key = f"{path}.{k}" if path else k
            raise SpecError(f"{ctx.source}: {key}: unknown key (value {table[k]!r}); "
                            f"expected one of {sorted(allowed)}")


def _get(ctx: _Ctx, table: Mapping, key: str, path: str, kind: str, default=_MISSING, check=None, expect=""):
    v = table.get(key, _MISSING)
    full = f"{path}.{key}"
    if v is _MISSING:
        if default is _MISSING:
            raise ctx.fail(full, v, expect or kind)
        return default
    ok = {
        "str": isinstance(v, str),
        "int": isinstance(v, int) and not isinstance(v, bool),
        "number": _is_num(v) and math.isfinite(float(v)),
        "bool": isinstance(v, bool),
        "list": isinstance(v, list),
    }[kind]
    if not ok or (check is not None and not check(v)):
        raise ctx.fail(full, v, expect or kind)
    return float(v) if kind == "number" else v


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
        of the record key that is not the parameters (see :mod:`uqbrake.run.store`)."""
        return {
            "oracle": {"name": self.oracle.name, **_canonical(self.oracle.options)},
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
        On any invalid content (message names key, value, expectation); ``FileNotFoundError`` if
        ``path`` does not exist.
    """
    path = Path(path)
    text = path.read_text()
    return parse_spec(text, source=str(path), base_dir=path.resolve().parent)


def parse_spec(text: str, *, source: str = "<spec>", base_dir: str | Path = ".") -> StudySpec:
    """Validate TOML ``text`` (see module docstring) into a :class:`StudySpec`."""
    ctx = _Ctx(source)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{source}: not valid TOML: {exc}") from None
    _no_unknown(ctx, raw, _TOP_KEYS, "")
    base_dir = Path(base_dir)

    study = _table(ctx, raw, "study", "study", required=True)
    _no_unknown(ctx, study, ("name", "seed", "n", "description"), "study")
    name = _get(ctx, study, "name", "study", "str", check=bool, expect="a non-empty string")
    seed = _get(ctx, study, "seed", "study", "int", check=lambda v: v >= 0, expect="an integer >= 0")
    description = _get(ctx, study, "description", "study", "str", default="")

    design = _parse_design(ctx, _table(ctx, raw, "design", "design", required=True))
    if design.method == "grid":
        n_default = grid_size(design.levels)
        n = _get(ctx, study, "n", "study", "int", default=n_default,
                 check=lambda v: v == n_default, expect=f"prod(design.levels) = {n_default} for a grid")
    else:
        n = _get(ctx, study, "n", "study", "int", check=lambda v: v >= 1, expect="an integer >= 1")

    fixed_t = _table(ctx, raw, "fixed", "fixed", required=False)
    fixed, fixed_units = {}, {}
    for k, v in fixed_t.items():
        if isinstance(v, dict):  # {value = 1.0, unit = "MPa"}
            _no_unknown(ctx, v, ("value", "unit"), f"fixed.{k}")
            fixed[k] = _get(ctx, v, "value", f"fixed.{k}", "number", expect="a finite number")
            fixed_units[k] = _get(ctx, v, "unit", f"fixed.{k}", "str", default="")
        else:
            fixed[k] = _get(ctx, fixed_t, k, "fixed", "number", expect="a finite number (or {value, unit})")

    parameters, units = _parse_inputs(ctx, _table(ctx, raw, "inputs", "inputs", required=False), base_dir)
    units.update(fixed_units)
    params_t = _table(ctx, raw, "parameters", "parameters", required=False)
    for pname, ptable in params_t.items():
        if pname in parameters:
            raise ctx.fail(f"parameters.{pname}", ptable, "a name not already taken from [inputs].use")
        parameters[pname], units[pname] = _parse_marginal(ctx, ptable, f"parameters.{pname}")

    roughness = None
    rough_t = _table(ctx, raw, "roughness", "roughness", required=False)
    if rough_t:
        roughness = _parse_roughness(ctx, rough_t, raw.get("inputs"), base_dir)
        for latent in roughness.latent_names:
            if latent in parameters:
                raise ctx.fail(f"parameters.{latent}", latent, "no parameter named like a KL roughness latent")
            parameters[latent] = Normal(0.0, 1.0)
            units[latent] = "-"
    for k in fixed:
        if k in parameters:
            raise ctx.fail(f"fixed.{k}", fixed[k], f"a name not also declared uncertain ([parameters.{k}])")
    if not parameters:
        raise ctx.fail("parameters", _MISSING, "at least one uncertain parameter")
    if design.method == "grid" and len(design.levels) != len(parameters):
        raise ctx.fail("design.levels", list(design.levels),
                       f"one level count per uncertain parameter ({len(parameters)}: {list(parameters)})")

    friction_law = None
    fric_t = _table(ctx, raw, "friction", "friction", required=False)
    if fric_t:
        _no_unknown(ctx, fric_t, ("law",), "friction")
        friction_law = _get(ctx, fric_t, "law", "friction", "str", check=lambda v: v in _FRICTION_LAWS,
                            expect=f"one of {sorted(_FRICTION_LAWS)}")
        for need in _FRICTION_LAWS[friction_law]:
            if need not in parameters and need not in fixed:
                raise ctx.fail(f"parameters.{need}", _MISSING,
                               f"a fixed or uncertain {need!r}: friction law {friction_law!r} needs "
                               f"{list(_FRICTION_LAWS[friction_law])}")

    band_t = _table(ctx, raw, "band", "band", required=False)
    _no_unknown(ctx, band_t, ("fmin_hz", "fmax_hz"), "band")
    fmin = _get(ctx, band_t, "fmin_hz", "band", "number", default=0.0, check=lambda v: v >= 0,
                expect="a number >= 0 [Hz]")
    fmax = _get(ctx, band_t, "fmax_hz", "band", "number", default=None, check=lambda v: v > fmin,
                expect=f"a number > fmin_hz = {fmin!r} [Hz]")

    output = _parse_output(ctx, _table(ctx, raw, "output", "output", required=False))
    run = _parse_run(ctx, _table(ctx, raw, "run", "run", required=False))
    oracle = _parse_oracle(ctx, _table(ctx, raw, "oracle", "oracle", required=True), base_dir,
                           set(parameters) | set(fixed), roughness, set(fixed))
    if friction_law == "lugre" and oracle.name not in _LUGRE_ORACLES:
        raise ctx.fail("friction.law", friction_law, f"'coulomb' or 'velocity' for oracle {oracle.name!r} "
                                                    f"(LuGre runs on oracles {list(_LUGRE_ORACLES)})")
    try:
        return StudySpec(name=name, seed=seed, n=n, design=design, oracle=oracle, fixed=fixed,
                         parameters=parameters, units=units, friction_law=friction_law,
                         roughness=roughness, band=(fmin, fmax), output=output, run=run,
                         description=description, source_text=text, source_path=source)
    except ValueError as exc:  # cross-field checks of the dataclass
        raise SpecError(f"{source}: {exc}") from None


def _parse_design(ctx: _Ctx, t: dict) -> DesignSpec:
    _no_unknown(ctx, t, ("method", "optimization", "levels"), "design")
    method = _get(ctx, t, "method", "design", "str", check=lambda v: v in DESIGN_METHODS,
                  expect=f"one of {list(DESIGN_METHODS)}")
    opt = None
    if method == "lhs":
        opt = _get(ctx, t, "optimization", "design", "str", default="random-cd",
                   check=lambda v: v in ("random-cd", "lloyd", "none"), expect="'random-cd', 'lloyd' or 'none'")
        opt = None if opt == "none" else opt
    elif "optimization" in t:
        raise ctx.fail("design.optimization", t["optimization"], "no optimization key (only lhs designs take one)")
    levels = None
    if method == "grid":
        levels = tuple(_get(ctx, t, "levels", "design", "list",
                            check=lambda v: bool(v) and all(isinstance(k, int) and not isinstance(k, bool)
                                                            and k >= 1 for k in v),
                            expect="a non-empty list of integers >= 1"))
    elif "levels" in t:
        raise ctx.fail("design.levels", t["levels"], "no levels key (only grid designs take one)")
    return DesignSpec(method=method, optimization=opt, levels=levels)


def _parse_marginal(ctx: _Ctx, t: Any, path: str) -> tuple[Marginal, str]:
    if not isinstance(t, dict):
        raise ctx.fail(path, t, "a table with dist = ... and its parameters")
    kind = _get(ctx, t, "dist", path, "str", check=lambda v: v in DISTRIBUTIONS,
                expect=f"one of {sorted(DISTRIBUTIONS)}")
    unit = _get(ctx, t, "unit", path, "str", default="")
    required, optional = distribution_fields(kind)
    params = {}
    for k, v in t.items():
        if k in ("dist", "unit"):
            continue
        if k not in required and k not in optional:
            raise SpecError(f"{ctx.source}: {path}.{k}: unknown key (value {v!r}) for dist {kind!r}; "
                            f"expected one of {sorted(required + optional + ('dist', 'unit'))}")
        params[k] = _get(ctx, t, k, path, "number", expect="a finite number")
    for k in required:
        if k not in params:
            raise ctx.fail(f"{path}.{k}", _MISSING, f"a number (dist {kind!r} needs {list(required)})")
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
    ctx = _Ctx(str(path))
    try:
        raw = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{path}: not valid TOML: {exc}") from None
    readings = [k for k, v in raw.items() if isinstance(v, dict)]
    default = _get(ctx, raw, "reading", "", "str", check=lambda v: v in readings,
                   expect=f"one of the readings {readings}")
    reading = default if reading is None else reading
    if reading not in readings:
        raise ctx.fail("reading", reading, f"one of the readings {readings}")
    body = raw[reading]
    _no_unknown(ctx, body, ("parameters", "roughness"), reading)
    marginals, units = {}, {}
    for name, t in _table(ctx, body, "parameters", f"{reading}.parameters", required=True).items():
        marginals[name], units[name] = _parse_marginal(ctx, t, f"{reading}.parameters.{name}")
    rough = None
    if "roughness" in body:
        rough, units["roughness"] = _parse_marginal(ctx, body["roughness"], f"{reading}.roughness")
    return reading, marginals, units, rough


def _resolve_path(ctx: _Ctx, key: str, value: str, base_dir: Path, *, want_dir: bool) -> Path:
    """``value`` relative to the spec's folder, else to the repository root above it."""
    tried = []
    candidates = [base_dir / value]
    for parent in [base_dir, *base_dir.parents]:
        if (parent / "pyproject.toml").exists():
            candidates.append(parent / value)
            break
    for c in candidates:
        c = c.resolve()
        tried.append(str(c))
        if (c.is_dir() if want_dir else c.is_file()):
            return c
    raise ctx.fail(key, value, f"an existing {'folder' if want_dir else 'file'} (tried {tried})")


def _parse_inputs(ctx: _Ctx, t: dict, base_dir: Path) -> tuple[dict, dict]:
    if not t:
        return {}, {}
    _no_unknown(ctx, t, ("file", "reading", "use"), "inputs")
    fname = _get(ctx, t, "file", "inputs", "str", expect="a path to a parameter file")
    path = _resolve_path(ctx, "inputs.file", fname, base_dir, want_dir=False)
    reading = _get(ctx, t, "reading", "inputs", "str", default=None)
    _, marginals, units, _ = load_parameter_file(path, reading)
    use = _get(ctx, t, "use", "inputs", "list", check=lambda v: all(isinstance(x, str) for x in v),
               expect="a list of parameter names")
    out, out_units = {}, {}
    for name in use:
        if name not in marginals:
            raise ctx.fail("inputs.use", name, f"a parameter of {fname} ({sorted(marginals)})")
        out[name], out_units[name] = marginals[name], units.get(name, "")
    return out, out_units


def _parse_roughness(ctx: _Ctx, t: dict, inputs_t, base_dir: Path) -> RoughnessSpec:
    _no_unknown(ctx, t, ("model", "marginal", "corr_length", "n_terms", "kernel", "unit"), "roughness")
    model = _get(ctx, t, "model", "roughness", "str", check=lambda v: v in _ROUGHNESS_MODELS,
                 expect=f"one of {list(_ROUGHNESS_MODELS)}")
    unit = _get(ctx, t, "unit", "roughness", "str", default="")
    if "marginal" in t:
        marginal, unit2 = _parse_marginal(ctx, t["marginal"], "roughness.marginal")
        unit = unit or unit2
    else:
        if not isinstance(inputs_t, dict) or "file" not in inputs_t:
            raise ctx.fail("roughness.marginal", _MISSING, "a marginal table (or an [inputs] file with one)")
        path = _resolve_path(ctx, "inputs.file", inputs_t["file"], base_dir, want_dir=False)
        _, _, units, marginal = load_parameter_file(path, inputs_t.get("reading"))
        if marginal is None:
            raise ctx.fail("roughness.marginal", _MISSING, f"a marginal: {path} declares no roughness")
        unit = unit or units.get("roughness", "")
    corr = n_terms = None
    kernel = "squared_exponential"
    if model == "kl":
        corr = _get(ctx, t, "corr_length", "roughness", "number", check=lambda v: v > 0,
                    expect="a correlation length > 0 (node-coordinate units)")
        n_terms = _get(ctx, t, "n_terms", "roughness", "int", check=lambda v: 1 <= v <= 200,
                       expect="an integer in [1, 200]")
        kernel = _get(ctx, t, "kernel", "roughness", "str", default=kernel,
                      check=lambda v: v in _KL_KERNELS, expect=f"one of {list(_KL_KERNELS)}")
    else:
        for k in ("corr_length", "n_terms", "kernel"):
            if k in t:
                raise ctx.fail(f"roughness.{k}", t[k], "no such key for model 'iid' (only 'kl' takes it)")
    return RoughnessSpec(model=model, marginal=marginal, corr_length=corr, n_terms=n_terms,
                         kernel=kernel, unit=unit)


def _parse_output(ctx: _Ctx, t: dict) -> OutputSpec:
    _no_unknown(ctx, t, ("observation_dofs", "mode_shapes"), "output")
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
    shapes = _get(ctx, t, "mode_shapes", "output", "bool", default=True)
    return OutputSpec(observation_dofs=obs, mode_shapes=shapes)


def _parse_run(ctx: _Ctx, t: dict) -> RunOptions:
    _no_unknown(ctx, t, ("retries", "chunk_size", "workers", "scheduler"), "run")
    return RunOptions(
        retries=_get(ctx, t, "retries", "run", "int", default=0, check=lambda v: v >= 0, expect="an integer >= 0"),
        chunk_size=_get(ctx, t, "chunk_size", "run", "int", default=0, check=lambda v: v >= 0,
                        expect="an integer >= 0 (0: automatic)"),
        workers=_get(ctx, t, "workers", "run", "int", default=1, check=lambda v: v >= 1, expect="an integer >= 1"),
        scheduler=_get(ctx, t, "scheduler", "run", "str", default=None, check=bool,
                       expect="a scheduler address such as 'tcp://host:8786'"),
    )


_MATRIX_TERMS = ("M", "C", "K")

#: Keys each oracle accepts in ``[oracle]`` besides ``name``.
ORACLE_KEYS = {
    "hoffmann": (),
    "oscillator_grid": (),
    "matrices": ("dir", "method", "solver", *_MATRIX_TERMS),
    "fe_brake": ("model", "level", "method", "basis"),
    "fe_brake_rom": ("model", "level", "n_train", "train_seed", "tolerance", "real_tolerance", "basis_size"),
    "python": ("function",),
}


def _parse_oracle(ctx: _Ctx, t: dict, base_dir: Path, names: set, roughness, fixed_names=()) -> OracleSpec:
    name = _get(ctx, t, "name", "oracle", "str", check=lambda v: v in ORACLE_NAMES,
                expect=f"one of {list(ORACLE_NAMES)}")
    _no_unknown(ctx, t, ("name", *ORACLE_KEYS[name]), "oracle")
    options: dict = {}
    if roughness is not None and name not in ("fe_brake", "fe_brake_rom", "python"):
        raise ctx.fail("roughness", "...", f"no [roughness] table: oracle {name!r} has no lining surface")
    if name == "hoffmann":
        for k in sorted(names):
            if k not in HOFFMANN_PARAMETERS:
                where = f"fixed.{k}" if k in fixed_names else f"parameters.{k}"
                raise ctx.fail(where, k, f"a Hoffmann model parameter name, one of {list(HOFFMANN_PARAMETERS)}")
        if "mu" not in names:
            raise ctx.fail("parameters.mu", _MISSING, "the friction coefficient 'mu' (fixed or uncertain)")
    elif name in ("fe_brake", "fe_brake_rom"):
        model = t.get("model")
        if model is not None:
            if not isinstance(model, (str, dict)):
                raise ctx.fail("oracle.model", model, "a model spec path (str) or table")
            if isinstance(model, str):
                path = _resolve_path(ctx, "oracle.model", model, base_dir, want_dir=False)
                options["model_sha256"] = _file_sha256(path)
                base_dir = path.parent
                options["model"] = path.name
            else:
                options["model"] = model
        else:
            raise ctx.fail("oracle.model", _MISSING, "the FE model spec (a path or a table)")
        if "level" in t:
            options["level"] = _get(ctx, t, "level", "oracle", "str", check=lambda v: v in ("coarse", "default", "fine"),
                                    expect="a mesh level: 'coarse', 'default' or 'fine'")
        if name == "fe_brake_rom":
            options.update(_parse_rom_options(ctx, t))
        else:
            options["method"] = _get(ctx, t, "method", "oracle", "str", default="projection",
                                     check=lambda v: v in ("projection", "full"), expect="'projection' or 'full'")
            options["basis"] = _get(ctx, t, "basis", "oracle", "str", default="realisation",
                                    check=lambda v: v in ("realisation", "nominal", "static", "static2"),
                                    expect="'realisation' (real modes per realisation), 'nominal' (nominal modes "
                                           "corrected per realisation, much faster), 'static' (one fixed basis of "
                                           "nominal and static modes per model, the fastest) or 'static2' (that "
                                           "basis with second-order contact terms)")
    elif name == "python":
        fn = _get(ctx, t, "function", "oracle", "str",
                  check=lambda v: v.count(":") == 1 and all(p.strip() for p in v.split(":")),
                  expect="'package.module:callable'")
        options["function"] = fn
    elif name == "matrices":
        folder = _get(ctx, t, "dir", "oracle", "str", expect="the folder holding the matrix files")
        root = _resolve_path(ctx, "oracle.dir", folder, base_dir, want_dir=True)
        options["dir"] = folder
        options["method"] = _get(ctx, t, "method", "oracle", "str", default="full",
                                 check=lambda v: v in _CEA_METHODS, expect=f"one of {list(_CEA_METHODS)}")
        solver = _table(ctx, t, "solver", "oracle.solver", required=False)
        options["solver"] = dict(solver)
        used: set = set()
        files = {}
        for term in _MATRIX_TERMS:
            entries = t.get(term, _MISSING)
            if entries is _MISSING:
                if term == "C":
                    options[term] = []
                    continue
                raise ctx.fail(f"oracle.{term}", entries, "a list of {file = ..., scale = ...} tables")
            if not isinstance(entries, list) or not entries:
                raise ctx.fail(f"oracle.{term}", entries, "a non-empty list of {file = ..., scale = ...} tables")
            clean = []
            for i, e in enumerate(entries):
                where = f"oracle.{term}[{i}]"
                if not isinstance(e, dict):
                    raise ctx.fail(where, e, "a table {file = ..., scale = ...}")
                _no_unknown(ctx, e, ("file", "scale"), where)
                fname = _get(ctx, e, "file", where, "str", expect="a matrix file name")
                fpath = (root / fname).resolve()
                if not fpath.is_file():
                    raise ctx.fail(f"{where}.file", fname, f"an existing matrix file in {root}")
                scale = e.get("scale", "1")
                if _is_num(scale):
                    scale = repr(float(scale))
                if not isinstance(scale, str):
                    raise ctx.fail(f"{where}.scale", scale, "a number or an expression string such as 'Wref / W'")
                try:
                    tree = parse_expression(scale)
                except ValueError as exc:
                    raise ctx.fail(f"{where}.scale", scale, f"an arithmetic expression ({exc})") from None
                unknown = sorted(expression_names(tree) - names)
                if unknown:
                    raise ctx.fail(f"{where}.scale", scale,
                                   f"names among the declared parameters {sorted(names)}; unknown {unknown}")
                used |= expression_names(tree)
                if str(fpath) not in files:
                    files[str(fpath)] = _file_sha256(fpath)
                clean.append({"file": fname, "scale": scale, "sha256": files[str(fpath)]})
            options[term] = clean
        unused = sorted(names - used)
        if unused:
            raise ctx.fail("parameters", unused, "every declared parameter to appear in some oracle.M/C/K scale")
        base_dir = root
    return OracleSpec(name=name, options=options, base_dir=str(base_dir))


def _parse_rom_options(ctx: _Ctx, t: dict) -> dict:
    """Options of ``fe_brake_rom`` (:mod:`uqbrake.oracles.rom`): training size and seed, the error
    indicator's tolerance and the real-part tolerance (``None``: the oracle's defaults), basis size cap."""
    out = {"n_train": _get(ctx, t, "n_train", "oracle", "int", default=8, check=lambda v: v >= 2,
                           expect="an integer >= 2 (training realisations of the reduced basis)"),
           "train_seed": _get(ctx, t, "train_seed", "oracle", "int", default=0, check=lambda v: v >= 0,
                              expect="an integer >= 0 (seed of the training design)")}
    for key, what in (("tolerance", "backward-error tolerance of the error indicator"),
                      ("real_tolerance", "relative real-part tolerance of unstable or marginal modes")):
        v = _get(ctx, t, key, "oracle", "number", default=None, check=lambda v: v > 0, expect=f"a number > 0 ({what})")
        if v is not None:
            out[key] = v
    v = _get(ctx, t, "basis_size", "oracle", "int", default=None, check=lambda v: v >= 1,
             expect="an integer >= 1 (largest reduced basis kept by the POD)")
    if v is not None:
        out["basis_size"] = v
    return out


def _file_sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()

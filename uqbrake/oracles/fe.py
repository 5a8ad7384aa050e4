"""The ``fe_brake`` oracle: the FE brake of :mod:`oracle.fe`, one CEA per realisation.

``[oracle]`` keys::

    name = "fe_brake"
    model = "../oracle/fe/default_brake.toml"   # the brake model spec (relative to the study spec)
    level = "coarse"                            # mesh level instead of the model spec's own (optional)
    method = "projection"                       # or "full"
    basis = "realisation"                       # or "nominal", "static", "static2" (projection basis)

The spec keeps the model file's SHA-256 (``model_sha256``), so a changed model changes the study
hash. Parameters are converted to SI from their declared units; roughness comes from the
``[roughness]`` table (i.i.d. heights from the realisation's seed, or a KL field of the ``rough_*``
latents). FE models are built once per process (:func:`fe_model`), KL bases likewise
(:func:`pad_kl_basis`); both caches are bounded. The model and its warm-up (nominal modes, static
basis) are also kept on disk, once per model and setting, for every later process
(:mod:`uqbrake.oracles.fe_warm`; the oracle's ``warm_dir``).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from uqbrake.errors import SpecError
from uqbrake.inputs.tables import MISSING, file_sha256
from uqbrake.oracles.base import LRUCache, OracleTable, OracleUnavailable, si_factor

__all__ = ["FEBrakeOracle", "fe_model", "pad_surface_coords", "pad_kl_basis", "parse_model_options",
           "parse_fe_brake", "fe_brake_oracle", "build_fe_brake", "MESH_LEVELS", "FE_METHODS", "FE_BASES",
           "KL_CACHE_SIZE"]

#: Mesh levels a spec may choose instead of the model spec's own.
MESH_LEVELS = ("coarse", "default", "fine")

#: ``method`` values of ``fe_brake``.
FE_METHODS = ("projection", "full")

#: Projection bases (:func:`oracle.fe.realisation.evaluate`).
FE_BASES = ("realisation", "nominal", "static", "static2")

#: KL bases kept per process (least recently used dropped first), see :func:`pad_kl_basis`.
KL_CACHE_SIZE = 8

_KL_BASES = LRUCache(KL_CACHE_SIZE)


def fe_model(path: str, level: str | None = None, warm_dir: str | None = None):
    """The FE brake model of a model spec file at a mesh level (``None``: the file's own).

    The model comes from the one per-process FE model cache, :func:`oracle.fe.service.load_model`
    (keyed by the spec's path and content, the mesh level included, and bounded); on a miss it is
    built, or loaded from the on-disk cache at ``warm_dir`` when given
    (:func:`uqbrake.oracles.fe_warm.stored_model`, which stores it there after building).

    Returns
    -------
    oracle.fe.model.BrakeModel
    """
    from oracle.fe.service import load_model
    from oracle.fe.spec import load_spec as load_brake_spec

    spec = load_brake_spec(path, level=level)
    if warm_dir is None:
        return load_model(spec)
    from uqbrake.oracles.fe_warm import stored_model

    return load_model(spec, builder=lambda s: stored_model(s, warm_dir))


def pad_surface_coords(pairs) -> np.ndarray:
    """In-plane coordinates ``(r cos theta, r sin theta)`` of the lining-surface nodes, shape
    (n_pairs, 2) [m]."""
    r, th = np.asarray(pairs.radius, float), np.asarray(pairs.theta, float)
    return np.column_stack([r * np.cos(th), r * np.sin(th)])


def pad_kl_basis(coords: np.ndarray, corr_length: float, n_terms: int, kernel: str):
    """:func:`uqbrake.inputs.roughness.kl_basis` of one pad's lining-surface points, once per process.

    The cache is keyed by the points (shape and SHA-256 of their bytes), ``corr_length``,
    ``n_terms`` and ``kernel``, and holds at most :data:`KL_CACHE_SIZE` bases; callers must not
    modify the returned basis.

    Parameters
    ----------
    coords : ndarray of float, shape (n_points, 2) [m]
    corr_length : float [m]
    n_terms : int
    kernel : str

    Returns
    -------
    uqbrake.inputs.roughness.KLBasis
    """
    coords = np.ascontiguousarray(coords, dtype=float)
    key = (coords.shape, hashlib.sha256(coords.tobytes()).hexdigest(), float(corr_length), int(n_terms), str(kernel))
    basis = _KL_BASES.get(key)
    if basis is None:
        from uqbrake.inputs.roughness import kl_basis

        basis = kl_basis(coords, corr_length, n_terms, kernel)
        _KL_BASES[key] = basis
    return basis


@dataclass(frozen=True)
class FEBrakeOracle:
    """The FE brake (``oracle.fe``): ``evaluate(model, params_SI, roughness_m)``.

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
    band : tuple (fmin, fmax or None) [Hz]
    level : {"coarse", "default", "fine"} or None
        Mesh level instead of the model spec's own.
    basis : {"realisation", "nominal", "static", "static2"}
        Projection basis (:func:`oracle.fe.realisation.evaluate`).
    warm_dir : str or None
        Root of the on-disk warm cache (:mod:`uqbrake.oracles.fe_warm`; ``None``: none). Not part
        of a record's key: a warm-up loaded from disk gives the same bits as one computed here.
    """

    model_path: str
    units: dict = field(default_factory=dict)
    roughness: Any = None
    method: str = "projection"
    band: tuple = (0.0, None)
    level: str | None = None
    basis: str = "realisation"
    warm_dir: str | None = None

    def with_warm_cache(self, root) -> "FEBrakeOracle":
        """This oracle with the warm cache at ``root`` (``None``: without one)."""
        from dataclasses import replace

        return replace(self, warm_dir=None if root is None else str(root))

    def warm_settings(self) -> dict:
        """The settings of this oracle's warm-up: ``method``, ``basis``, ``fmax`` [Hz] (band top)."""
        return {"method": self.method, "basis": self.basis, "fmax": self.band[1]}

    def model(self, warm: bool = False):
        """The brake model of this oracle (:func:`fe_model`), with its warm-up in ``model.cache``
        when ``warm`` and the oracle has a usable ``warm_dir`` (from memory, or from the warm cache,
        or computed and stored there: :func:`uqbrake.oracles.fe_warm.ensure_warm`); otherwise the
        first realisation or reduced model computes it in memory."""
        root = self._warm_root()
        model = fe_model(self.model_path, self.level, root)
        if warm:
            self._warm(model, root)
        return model

    def _warm_root(self) -> str | None:
        """``warm_dir`` when this process can use it; ``None`` (with a warning) where it cannot, e.g.
        a Dask worker on a host that does not see the folder: that worker warms up in memory."""
        if self.warm_dir is None:
            return None
        import warnings

        from uqbrake.oracles.fe_warm import WarmCacheError, check_cache_root

        try:
            check_cache_root(self.warm_dir)
        except WarmCacheError as exc:
            warnings.warn(f"{exc}; this process warms up in memory", RuntimeWarning, stacklevel=3)
            return None
        return self.warm_dir

    def _warm(self, model, root) -> dict:
        if root is None:
            return {"origin": "none", "seconds": 0.0, "lock_wait_s": 0.0}
        from uqbrake.oracles.fe_warm import ensure_warm

        return ensure_warm(model, root, self.warm_settings())

    def heights(self, model, params: Mapping[str, float], rng) -> np.ndarray | None:
        """Roughness heights per contact pair, shape (n_pairs,) [m] (``None`` without a roughness model)."""
        r = self.roughness
        if r is None:
            return None
        from uqbrake.inputs.roughness import iid_heights, kl_heights, latent_values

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
            basis = pad_kl_basis(coords[sel], r.corr_length, k, r.kernel)
            h[sel] = kl_heights(basis, xi[j * k:(j + 1) * k], r.marginal)
        return factor * h

    def __call__(self, params: Mapping[str, float], seed=None):
        from dataclasses import replace

        from oracle.fe.realisation import evaluate

        import time

        t0 = time.perf_counter()
        root = self._warm_root()
        model = fe_model(self.model_path, self.level, root)
        warm = self._warm(model, root)
        t_warm = time.perf_counter() - t0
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
        diag["t_fe_warm_s"] = t_warm  # model and warm-up in this call (0 once the process holds them)
        diag["t_fe_warm_origin"] = warm["origin"]
        return replace(res, diagnostics={**res.diagnostics, **diag})


def parse_model_options(t: OracleTable) -> tuple[dict, Path]:
    """The keys ``model`` and ``level`` (``fe_brake`` and ``fe_brake_rom``) -> options ``model``
    (file name, or a table), ``model_sha256`` and ``level``; paths then refer to the model's folder."""
    r, tab = t.reader, t.table
    options: dict = {}
    base_dir = t.base_dir
    model = tab.get("model")
    if model is None:
        raise r.fail("oracle.model", MISSING, "the FE model spec (a path or a table)")
    if not isinstance(model, (str, dict)):
        raise r.fail("oracle.model", model, "a model spec path (str) or table")
    if isinstance(model, str):
        path = r.resolve_path("oracle.model", model, base_dir, want_dir=False)
        options["model_sha256"] = file_sha256(path)
        base_dir = path.parent
        options["model"] = path.name
    else:
        options["model"] = model
    if "level" in tab:
        options["level"] = r.get(tab, "level", "oracle", "str", check=lambda v: v in MESH_LEVELS,
                                 expect="a mesh level: 'coarse', 'default' or 'fine'")
    return options, base_dir


def parse_fe_brake(t: OracleTable) -> tuple[dict, Path]:
    """``[oracle]`` of ``fe_brake`` (module docstring) -> options ``model``, ``model_sha256``,
    ``level``, ``method``, ``basis``."""
    options, base_dir = parse_model_options(t)
    r, tab = t.reader, t.table
    options["method"] = r.get(tab, "method", "oracle", "str", default="projection",
                              check=lambda v: v in FE_METHODS, expect="'projection' or 'full'")
    options["basis"] = r.get(tab, "basis", "oracle", "str", default="realisation",
                             check=lambda v: v in FE_BASES,
                             expect="'realisation' (real modes per realisation), 'nominal' (nominal modes "
                                    "corrected per realisation, much faster), 'static' (one fixed basis of "
                                    "nominal and static modes per model, the fastest) or 'static2' (that "
                                    "basis with second-order contact terms)")
    return options, base_dir


def fe_brake_oracle(spec, options: Mapping, base_dir: str) -> FEBrakeOracle:
    """The FE brake oracle of a validated study spec with ``fe_brake`` ``options`` whose paths
    refer to ``base_dir`` (also the full-space part of ``fe_brake_rom``).

    Raises
    ------
    OracleUnavailable
        The FE brake (``oracle.fe``) cannot be imported.
    SpecError
        The model is not a file, a unit is unknown, or a KL roughness has an odd ``n_terms``.
    """
    try:
        import oracle.fe.model  # noqa: F401
        import oracle.fe.realisation  # noqa: F401
    except ImportError as exc:
        raise OracleUnavailable(
            f"oracle 'fe_brake' is not available: the FE brake (oracle.fe) cannot be imported ({exc}); "
            "run a 'hoffmann', 'oscillator_grid' or 'matrices' study"
        ) from None
    where = spec.source_path or spec.name
    model = options.get("model")
    if not isinstance(model, str):
        raise SpecError(f"{where}: oracle.model: expected a brake model spec file, got {model!r}")
    for k, u in spec.units.items():
        try:
            si_factor(u)
        except ValueError as exc:
            raise SpecError(f"{where}: unit of {k}: {exc}") from None
    r = spec.roughness
    if r is not None and r.model == "kl" and r.n_terms % 2:
        raise SpecError(f"{where}: roughness.n_terms: expected an even number "
                        f"(one field per pad, latents split between the two pads), got {r.n_terms}")
    from uqbrake.oracles.fe_warm import default_cache_root

    root = default_cache_root()
    return FEBrakeOracle(model_path=str(Path(base_dir) / model), units=dict(spec.units), roughness=spec.roughness,
                         band=tuple(spec.band), method=options.get("method", "projection"),
                         level=options.get("level"), basis=options.get("basis", "realisation"),
                         warm_dir=None if root is None else str(root))


def build_fe_brake(spec) -> FEBrakeOracle:
    """The ``fe_brake`` oracle of a validated study spec (see :func:`fe_brake_oracle`)."""
    return fe_brake_oracle(spec, spec.oracle.options, spec.oracle.base_dir)

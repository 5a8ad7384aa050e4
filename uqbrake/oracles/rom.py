"""The ``fe_brake_rom`` study oracle: the FE brake through a parametric reduced-order model.

A spec with ``[oracle] name = "fe_brake_rom"`` takes the ``fe_brake`` keys ``model`` and ``level``
(the brake model must have Coulomb friction and Rayleigh or no damping: the affine decomposition of
:func:`oracle.rom.fe.fe_parametric_qep`) and

* ``n_train`` (default 8), ``train_seed`` (default 0): the offline training design, a seeded Latin
  hypercube on the 2 %..98 % quantile box of the study's uncertain inputs (fixed parameters as in
  every realisation; i.i.d. roughness drawn from ``SeedSequence(train_seed).spawn(n_train)``);
* ``tolerance``: the backward-error tolerance of the error indicator (default 10 x the basis'
  residual floor at its training points, :class:`oracle.rom.RomOracle`);
* ``real_tolerance``: relative real-part tolerance of modes that may be unstable (default 0.05,
  :class:`oracle.rom.RomOracle` ``rtol_real``): their second-order error estimate (the scaled
  two-sided residual measure, :func:`oracle.rom.second_order_measure`), whose effectivity is
  calibrated by leave-one-out over the training points (safety factor 2), must stay within it times
  ``max(|Re|, 1e-4 |lambda|)``;
* ``basis_size``: a cap on the POD rank.

Per realisation: the reduced solve and its error control; a realisation the control rejects is
computed by the ``fe_brake`` oracle with ``method = "full"`` (the full-space solver the basis was
trained on), so its record is exactly that oracle's record plus ``rom_fell_back = true``. Accepted
realisations give records of the same form (eigenvalues, residuals = backward errors, mode shapes at
the model's observation DOFs, energy fractions and dominant component per mode). Every record's
diagnostics carry ``rom`` (true), ``rom_fell_back``, ``rom_reason``, ``rom_indicator_max`` (largest
backward error of the ROM modes), ``rom_indicator_tol``, ``rom_max_error_estimate`` [1/s],
``rom_n_rejected``, ``rom_basis_size``; :func:`rom_fallbacks` counts them in a store (shown by
``uqbrake status``). No enrichment: a realisation's result must not depend on which realisations a
worker ran before it.

Offline training runs once per worker process (a cache of at most :data:`ROM_CACHE_SIZE` trained
oracles, keyed by the training key, the store's basis folder and the acceptance tolerances) and,
when the runner binds the oracle to its store (:meth:`FEBrakeRomOracle.bind_store`), once per
store: the basis is written to
``STORE/rom/basis-KEY.npz`` (``KEY``: hash of everything the training depends on,
:func:`training_key`) under an exclusive file lock, so resumed runs and other workers load it;
each training run appends a line to ``STORE/rom/basis-KEY.log`` (:func:`training_log`), and every
record's timings say which process answered it and whether that process trained or loaded
(``t_rom_pid``, ``t_rom_basis_trained_s``, ``t_rom_basis_wait_s``, ``t_rom_basis_ready_unix``; not in
the record fingerprint). The error indicator's residuals come from the offline reduced forms of the
basis (:mod:`oracle.rom.residual`, recomputed per process), shapes and energy fractions from the
reduced vectors (:func:`energy_forms`): no full-size work per accepted realisation.
"""

from __future__ import annotations

import fcntl
import hashlib
import io
import json
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from uqbrake.files import atomic_write
from uqbrake.oracles.base import LRUCache, OracleTable, si_factor
from uqbrake.oracles.fe import fe_brake_oracle, fe_model, parse_model_options

__all__ = ["FEBrakeRomOracle", "parse_fe_brake_rom", "build_fe_rom_oracle", "training_key", "training_design",
           "rom_fallbacks", "energy_forms", "reduced_energy_fractions", "training_log", "TRAIN_QUANTILES",
           "ROM_CACHE_SIZE"]

#: quantile box of the training design (keeps the design off the tails of unbounded marginals)
TRAIN_QUANTILES = (0.02, 0.98)

#: 2: the basis holds the nominal frictionless real modes below the training band (oracle.rom.modes_below);
#: 3: its stored effectivity is that of the scaled two-sided estimator (oracle.rom.second_order_measure)
_BASIS_FORMAT = 3


def training_key(spec) -> str:
    """SHA-256 (first 24 hex digits) of what the trained basis depends on: the oracle spec without
    its acceptance tolerances, the uncertain inputs' marginals, fixed parameters, units, roughness, band."""
    od = spec.oracle_dict()
    od["oracle"] = {k: v for k, v in od["oracle"].items() if k not in ("tolerance", "real_tolerance")}
    od.pop("output", None)
    payload = {"format": _BASIS_FORMAT, **od, "parameters": {k: m.to_dict() for k, m in spec.parameters.items()}}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:24]


def training_design(spec, n_train: int, seed: int) -> tuple:
    """Training parameter sets (study units, fixed ones included): a seeded Latin hypercube on the
    :data:`TRAIN_QUANTILES` box of the uncertain inputs, mapped by their quantile functions.

    Returns
    -------
    tuple of dict, length ``n_train``
    """
    from scipy.stats import qmc

    from uqbrake.inputs.design import map_to_inputs

    names = list(spec.parameters)
    lo, hi = TRAIN_QUANTILES
    U = lo + (hi - lo) * qmc.LatinHypercube(d=len(names), seed=int(seed)).random(int(n_train))
    X = map_to_inputs(U, spec.parameters)
    return tuple({**spec.fixed, **{k: float(X[i, j]) for j, k in enumerate(names)}} for i in range(int(n_train)))


#: Trained reduced-order oracles kept per process (least recently used dropped first).
ROM_CACHE_SIZE = 2

_ROMS = LRUCache(ROM_CACHE_SIZE)


@dataclass(frozen=True)
class FEBrakeRomOracle:
    """ROM of the FE brake with fallback to the full ``fe_brake`` oracle (module docstring).

    Parameters
    ----------
    full : FEBrakeOracle
        The ``fe_brake`` oracle with ``method="full"``: parameter conversion, roughness, fallback.
    training_points : tuple of dict
        Training parameter sets in study units (:func:`training_design`).
    train_seed : int
        Seeds of the training realisations' own randomness (i.i.d. roughness).
    key : str
        :func:`training_key`; names the cached basis.
    tolerance, real_tolerance : float or None
        Acceptance tolerances (``None``: :class:`oracle.rom.RomOracle` defaults).
    basis_size : int or None
        Cap on the POD rank.
    train_margin : float
        Training band = study band widened by this fraction on both sides (see
        :func:`oracle.rom.train_basis`).
    cache_dir : str or None
        Folder of the persisted basis (set by :meth:`bind_store`); ``None``: in memory only.
    """

    full: Any
    training_points: tuple
    train_seed: int = 0
    key: str = ""
    tolerance: float | None = None
    real_tolerance: float | None = None
    basis_size: int | None = None
    train_margin: float = 0.05
    cache_dir: str | None = None

    # --- set-up --------------------------------------------------------------------------------
    def bind_store(self, root) -> "FEBrakeRomOracle":
        """Copy that keeps its trained basis in ``root/rom`` (called by the runner)."""
        return replace(self, cache_dir=str(Path(root) / "rom"))

    @property
    def basis_path(self) -> Path | None:
        """``cache_dir/basis-KEY.npz``, or ``None`` without a cache folder."""
        return None if self.cache_dir is None else Path(self.cache_dir) / f"basis-{self.key}.npz"

    def _model(self):
        return fe_model(self.full.model_path, self.full.level)

    def _problem(self, model):
        from oracle.rom.fe import fe_parametric_qep

        return fe_parametric_qep(model)

    def _rom_params(self, model, params: Mapping[str, float], seed):
        """``(ROM parameters in SI with optional "roughness" [m], the realisation's Generator)``, drawn as
        :class:`~uqbrake.oracles.fe.FEBrakeOracle` draws them (same roughness bits)."""
        from oracle.rom.fe import FE_AFFINE_PARAMETERS

        rng = np.random.default_rng(seed)
        heights = self.full.heights(model, params, rng)
        si = {k: float(v) * si_factor(self.full.units.get(k, "")) for k, v in params.items()
              if not k.startswith("rough_")}
        si.pop("speed", None)  # Coulomb friction: the sliding speed does not enter the matrices
        bad = sorted(set(si) - set(FE_AFFINE_PARAMETERS))
        if bad:
            raise ValueError(f"fe_brake_rom: parameters {bad} are not affine in the FE brake's matrices; expected "
                             f"names among {list(FE_AFFINE_PARAMETERS)} (+ 'speed', roughness)")
        if heights is not None:
            si["roughness"] = heights
        return si, rng

    def _train(self, model, problem):
        """Offline stage: full solves (right and left vectors) at the training points, POD, floor."""
        from oracle.rom import LOO_KEYS, RomOracle, RomSettings, modes_below, train_basis

        fmin, fmax = self.full.band
        seeds = np.random.SeedSequence(int(self.train_seed)).spawn(len(self.training_points))
        pts = [self._rom_params(model, p, s)[0] for p, s in zip(self.training_points, seeds, strict=True)]
        t0 = time.perf_counter()
        # the spectrum below the band in the basis too: without it the projected problem carried
        # spurious interior Ritz values in the band (see modes_below)
        low = modes_below(problem, {"mu_c": 0.0}, fmin * (1 - self.train_margin))
        basis = train_basis(problem, pts, left=True, fmin=fmin * (1 - self.train_margin),
                            fmax=fmax * (1 + self.train_margin), max_rank=self.basis_size, loo_band=(fmin, fmax),
                            extra_vectors=low)
        rom = RomOracle(problem, basis, RomSettings(fmin=fmin, fmax=fmax, fallback=False, enrich=False))
        return {"V": basis.V, "singular_values": basis.singular_values, "training_floor": rom.training_floor,
                "min_modes": rom.min_modes, "effectivity": basis.diagnostics.get(LOO_KEYS[rom.estimator]),
                "t_train_s": time.perf_counter() - t0,
                "diagnostics": {k: v for k, v in basis.diagnostics.items() if not k.startswith("t_")}}

    def _load_or_train(self, model, problem) -> dict:
        """The offline data, trained here or loaded; ``origin`` ("trained"/"loaded"), ``pid``,
        ``lock_wait_s`` (seconds spent waiting for the lock) and ``ready_unix`` (time.time() when
        the basis was ready in this process) say which."""
        t_ask = time.time()
        d = self._load_or_train_locked(model, problem)
        now = time.time()
        d.setdefault("lock_wait_s", 0.0)
        return {**d, "pid": os.getpid(), "ready_unix": now, "asked_unix": t_ask}

    @property
    def training_log_path(self) -> Path | None:
        """``cache_dir/basis-KEY.log``: one JSON line per training run (pid, start/end time.time())."""
        return None if self.cache_dir is None else Path(self.cache_dir) / f"basis-{self.key}.log"

    def _load_or_train_locked(self, model, problem) -> dict:
        path = self.basis_path
        if path is None:
            return {**self._train(model, problem), "origin": "trained"}
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path.with_suffix(".lock"), "w") as lock:
            t0 = time.time()
            fcntl.flock(lock, fcntl.LOCK_EX)  # one process trains, the others wait and load
            wait = time.time() - t0
            try:
                if path.is_file():
                    with np.load(path, allow_pickle=False) as z:
                        meta = json.loads(str(z["meta"]))
                        if meta.get("key") != self.key or z["V"].shape[0] != problem.n:
                            raise ValueError(f"{path}: basis of key {meta.get('key')!r} with {z['V'].shape[0]} "
                                             f"rows, expected key {self.key!r} and {problem.n} DOFs")
                        return {"V": z["V"], "singular_values": z["singular_values"], **meta["stats"],
                                "loaded_from": str(path), "origin": "loaded", "lock_wait_s": wait}
                start = time.time()
                d = self._train(model, problem)
                with open(self.training_log_path, "a") as log:
                    log.write(json.dumps({"pid": os.getpid(), "start_unix": start, "end_unix": time.time(),
                                          "t_train_s": d["t_train_s"]}) + "\n")
                d = {**d, "origin": "trained", "lock_wait_s": wait}
                meta = {"key": self.key, "stats": {k: d[k] for k in ("training_floor", "min_modes", "effectivity",
                                                                      "t_train_s", "diagnostics")}}
                buf = io.BytesIO()
                np.savez(buf, V=d["V"], singular_values=d["singular_values"], meta=np.array(json.dumps(meta)))
                atomic_write(path, buf.getvalue())
                return d
            finally:
                fcntl.flock(lock, fcntl.LOCK_UN)

    def rom(self):
        """The :class:`oracle.rom.RomOracle` of this oracle (trained or loaded once per process)."""
        from oracle.rom import RomOracle, RomSettings

        ck = (self.key, self.cache_dir, self.tolerance, self.real_tolerance)
        rom = _ROMS.get(ck)
        if rom is None:
            model = self._model()
            problem = self._problem(model)
            d = self._load_or_train(model, problem)
            tol = self.tolerance if self.tolerance is not None else 10.0 * d["training_floor"]
            # floor 0: the basis reproduced no mode of its own training points; accept nothing
            tol = max(tol, np.finfo(float).tiny)
            kw = {} if self.real_tolerance is None else {"rtol_real": self.real_tolerance}
            fmin, fmax = self.full.band
            rom = RomOracle(problem, d["V"], RomSettings(fmin=fmin, fmax=fmax, fallback=False, enrich=False,
                                                         indicator_tol=tol, min_modes=d["min_modes"],
                                                         effectivity=d["effectivity"], **kw),
                            observation_dofs=model.observation_dofs)
            rom.training_floor = float(d["training_floor"])
            rom.offline = d
            rom.energy_forms = energy_forms(model, rom.V)
            _ROMS[ck] = rom
        return rom

    # --- one realisation -----------------------------------------------------------------------
    def __call__(self, params: Mapping[str, float], seed=None):
        from dataclasses import replace as dc_replace

        from oracle.cea import CEAResult
        from oracle.fe.model import ENERGY_GROUPS

        t0 = time.perf_counter()
        rom = self.rom()
        t_setup = time.perf_counter() - t0
        model = self._model()
        rp, _ = self._rom_params(model, params, seed)
        t1 = time.perf_counter()
        rs = rom.rom_solve(rp)
        reason = rom.rejection(rs)
        t_rom = time.perf_counter() - t1
        facts = {"rom": True, "rom_fell_back": bool(reason), "rom_reason": reason,
                 "rom_indicator_max": float(np.max(rs.backward_error, initial=0.0)),
                 "rom_indicator_tol": float(rom.indicator_tol), "rom_n_rejected": int(np.sum(~rs.accepted)),
                 "rom_max_error_estimate": float(np.max(rs.estimate, initial=0.0)),
                 "rom_basis_size": rom.basis_size}
        off = rom.offline
        # per-process provenance of the basis: "t_" keys are timings, kept out of the record fingerprint
        timings = {"t_rom_s": t_rom, "t_rom_setup_s": t_setup, "t_rom_pid": off["pid"],
                   "t_rom_basis_ready_unix": off["ready_unix"], "t_rom_basis_wait_s": off["lock_wait_s"],
                   "t_rom_basis_trained_s": off["t_train_s"] if off["origin"] == "trained" else 0.0}
        if reason:
            res = self.full(params, seed=seed)
            return dc_replace(res, diagnostics={**res.diagnostics, **facts, **timings})
        obs = model.observation_dofs
        ef = (reduced_energy_fractions(rom.energy_forms, rs.coordinates) if rs.coordinates.shape[1]
              else np.zeros((0, len(ENERGY_GROUPS))))
        diag = {"n_dof": model.n_dof, "fmin_hz": rom.fmin, "fmax_hz": rom.fmax,
                "rom_error_bound": rs.bound.tolist(), "rom_error_estimate": rs.estimate.tolist(),
                "dominant": [str(ENERGY_GROUPS[i]) for i in np.argmax(ef, axis=1)] if ef.size else [],
                "energy_groups": [str(g) for g in ENERGY_GROUPS], "energy_fractions": ef.tolist(),
                **facts, **timings}
        return CEAResult(eigenvalues=rs.eigenvalues, mode_shapes=rs.shapes, residuals=rs.backward_error,
                         method="projection", observation_dofs=obs, diagnostics=diag)


def energy_forms(model, V: np.ndarray) -> np.ndarray:
    """Reduced kinetic-energy forms :math:`V_g^T (MV)_g` per energy group, shape (n_groups, r, r).

    :math:`\\mathrm{Re}(q^H F_g q)` is the group's share :math:`\\mathrm{Re}(x_g^H (Mx)_g)` of
    :func:`oracle.fe.realisation.energy_fractions` for :math:`x = Vq`, without lifting ``x``.
    """
    from oracle.fe.model import ENERGY_GROUPS

    MV = model.M @ V
    out = np.zeros((len(ENERGY_GROUPS), V.shape[1], V.shape[1]))
    for g in range(len(ENERGY_GROUPS)):
        idx = np.flatnonzero(model.dof_group == g)
        out[g] = V[idx].T @ MV[idx]
    return out


def reduced_energy_fractions(forms: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """Energy fractions of the modes :math:`Vq` (columns of ``Q``, shape (r, k)) from
    :func:`energy_forms`; shape (k, n_groups), rows sum to 1."""
    E = np.real(np.einsum("ik,gij,jk->kg", np.conj(Q), forms, Q))
    return E / E.sum(axis=1, keepdims=True)


def training_log(path) -> list:
    """The training runs recorded in a store's ``rom`` folder (or a ``basis-KEY.log`` file): list of
    ``{pid, start_unix, end_unix, t_train_s, key}`` sorted by start."""
    path = Path(path)
    files = [path] if path.is_file() else sorted((path / "rom").glob("basis-*.log"))
    rows = []
    for f in files:
        key = f.stem[len("basis-"):]
        rows += [{**json.loads(line), "key": key} for line in f.read_text().splitlines() if line.strip()]
    return sorted(rows, key=lambda r: r["start_unix"])


def parse_fe_brake_rom(t: OracleTable) -> tuple[dict, Path]:
    """``[oracle]`` of ``fe_brake_rom`` (module docstring) -> options ``model``, ``model_sha256``,
    ``level``, ``n_train``, ``train_seed`` and, when given, ``tolerance``, ``real_tolerance``,
    ``basis_size``; paths then refer to the model's folder."""
    options, base_dir = parse_model_options(t)
    r, tab = t.reader, t.table
    options["n_train"] = r.get(tab, "n_train", "oracle", "int", default=8, check=lambda v: v >= 2,
                               expect="an integer >= 2 (training realisations of the reduced basis)")
    options["train_seed"] = r.get(tab, "train_seed", "oracle", "int", default=0, check=lambda v: v >= 0,
                                  expect="an integer >= 0 (seed of the training design)")
    for key, what in (("tolerance", "backward-error tolerance of the error indicator"),
                      ("real_tolerance", "relative real-part tolerance of unstable or marginal modes")):
        v = r.get(tab, key, "oracle", "number", default=None, check=lambda v: v > 0, expect=f"a number > 0 ({what})")
        if v is not None:
            options[key] = v
    v = r.get(tab, "basis_size", "oracle", "int", default=None, check=lambda v: v >= 1,
              expect="an integer >= 1 (largest reduced basis kept by the POD)")
    if v is not None:
        options["basis_size"] = v
    return options, base_dir


def build_fe_rom_oracle(spec) -> FEBrakeRomOracle:
    """The ``fe_brake_rom`` oracle of a validated spec; its full-space part is the ``fe_brake``
    oracle with ``method = "full"`` (checked as :func:`uqbrake.oracles.fe.fe_brake_oracle` checks it)."""
    o = {"n_train": 8, "train_seed": 0, **spec.oracle.options}
    fe_opts = {"model": o["model"], "method": "full", "basis": "realisation"}
    for k in ("model_sha256", "level"):
        if k in o:
            fe_opts[k] = o[k]
    full = fe_brake_oracle(spec, fe_opts, spec.oracle.base_dir)
    return FEBrakeRomOracle(full=full, training_points=training_design(spec, o["n_train"], o["train_seed"]),
                            train_seed=int(o["train_seed"]), key=training_key(spec), tolerance=o.get("tolerance"),
                            real_tolerance=o.get("real_tolerance"), basis_size=o.get("basis_size"))


def rom_fallbacks(records) -> dict:
    """Fallback count of ``fe_brake_rom`` records: ``n_rom`` (records with ROM facts), ``n_fell_back``,
    ``fell_back`` [{index, indicator_max, reason}] sorted by index, ``max_indicator`` of accepted ones."""
    rows, acc = [], []
    for rec in records:
        d = getattr(rec, "diagnostics", {}) or {}
        if getattr(rec, "status", "done") != "done" or not d.get("rom"):
            continue
        if d.get("rom_fell_back"):
            rows.append({"index": int(rec.index), "indicator_max": d.get("rom_indicator_max"),
                         "reason": d.get("rom_reason", "")})
        else:
            acc.append(float(d.get("rom_indicator_max", 0.0)))
    rows.sort(key=lambda r: r["index"])
    return {"n_rom": len(rows) + len(acc), "n_fell_back": len(rows), "fell_back": rows,
            "max_indicator_accepted": max(acc, default=None)}

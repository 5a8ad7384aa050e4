"""One CEA per realisation of the FE brake: parameters + roughness -> CEAResult and extras.

``evaluate(model, params, roughness)``:

1. lining stiffness from ``E_x, E_z, G_xz`` (a linear combination of precomputed matrices);
2. static contact under ``pressure`` with the roughness heights (:mod:`oracle.fe.contact`);
3. contact stiffness, friction stiffness ``K_f`` and damping ``C_f`` from the friction law at each
   pair's sliding speed (:mod:`oracle.fe.coupling`, laws from :mod:`oracle.friction`);
4. CEA of :math:`M\\ddot x + (C + C_f)\\dot x + (K + K_c + K_f)x = 0`: by projection on real modes of
   the symmetric part up to ``cutoff_factor * fmax`` (default), or the full-space solver. The real
   modes come from the realisation itself (``basis="realisation"``), from the nominal modes with
   block-Krylov static corrections (``"nominal"``, :mod:`oracle.fe.ritz`) or from Rayleigh-Ritz
   on one fixed basis per model (``"static"``, :mod:`oracle.fe.static_basis`, the cheapest;
   ``"static2"`` adds second-order terms of the contact-pair responses, more accurate).

Parameter names (SI units): ``mu_c`` (Coulomb) or ``mu_s, mu_k, v_s`` (velocity-dependent law,
``v_s`` in m/s) or any of ``sigma0`` [1/m], ``sigma1``, ``sigma2`` [s/m] with ``mu_c, mu_s, v_s``
(LuGre, :mod:`oracle.fe.lugre`), ``E_x, E_z, G_xz`` [Pa], ``pressure`` [Pa], ``speed`` (vehicle
speed) [m/s]. Missing ones take the spec's nominal values. Same inputs give the same bits.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from oracle import friction as fr
from oracle.cea import CEAResult, solve_full, solve_projection
from oracle.cea.dense import dense_eigenpairs
from oracle.cea.qep import band_mask, normalize_shapes
from oracle.cea.block_modes import modes_below
from oracle.cea.realmodes import ModalBasis, real_modes, shifted_factor

from oracle.fe.contact import ContactState, solve_contact
from oracle.fe.coupling import contact_stiffness, friction_matrices, sliding_speed
from oracle.fe.damping import modal_damping_ratios, rayleigh_damping
from oracle.fe.lugre import LuGreTerms, lugre_terms, refine_modes
from oracle.fe.model import ENERGY_GROUPS, BrakeModel
from oracle.fe.model_cache import BasisKey, NominalSolve, StaticBasisKey
from oracle.fe.ritz import NominalModes, RitzSpace, projected_cea, ritz_space
from oracle.fe.static_basis import (ENRICH, ENRICH_SECOND, RANK_TOL, StaticBasis, build_static_basis, reduced_stiffness,
                           static_cea, static_dofs)
from oracle.linalg import real_times_complex, sparse_times_dense

__all__ = ["evaluate", "warm_up", "realisation_matrices", "energy_fractions", "PARAMETERS", "ReducedQEP",
           "resolve_parameters",
           "static_reduced_qep", "static_design_terms"]

#: static-correction blocks of the nominal basis (measured on the coarse mesh: tests/test_fe_static_basis.py)
NOMINAL_DEPTH = 3

#: real-mode bases of the projection CEA
BASES = ("realisation", "nominal", "static", "static2")

#: parameter names a realisation accepts
PARAMETERS = ("mu_c", "mu_s", "mu_k", "v_s", "sigma0", "sigma1", "sigma2", "E_x", "E_z", "G_xz", "pressure", "speed")
#: friction parameter names of each law: :data:`oracle.friction.LAW_PARAMETERS`, with LuGre's
#: optional damping coefficients ``sigma1``, ``sigma2`` (default 0) completed here
FRICTION_LAWS = MappingProxyType({**fr.LAW_PARAMETERS, "lugre": (*fr.LAW_PARAMETERS["lugre"], "sigma1", "sigma2")})


def resolve_parameters(model: BrakeModel, params: Mapping[str, float] | None) -> dict:
    """Complete ``params`` with the spec's nominal values and pick the friction law.

    The law follows from the friction names passed: any of ``sigma0, sigma1, sigma2`` is LuGre
    (with ``mu_c, mu_s, v_s``; ``mu_k`` is refused), else ``mu_c`` is Coulomb and any of
    ``mu_s, mu_k, v_s`` the velocity-dependent law; no friction name takes the spec's
    ``friction.law``.

    Returns
    -------
    dict
        All of :data:`PARAMETERS` that apply, plus ``"law"`` (a key of :data:`FRICTION_LAWS`).
    """
    params = dict(params or {})
    unknown = sorted(set(params) - set(PARAMETERS))
    if unknown:
        raise ValueError(f"unknown FE-brake parameter(s) {unknown}; expected names from {list(PARAMETERS)}")
    for k, v in params.items():
        if not np.isfinite(float(v)):
            raise ValueError(f"parameter {k} = {v!r} is not finite")
    s = model.spec
    has_l = bool({"sigma0", "sigma1", "sigma2"} & set(params))
    has_c = "mu_c" in params
    has_v = bool({"mu_s", "mu_k", "v_s"} & set(params))
    if has_l:
        if "mu_k" in params:
            raise ValueError("mu_k belongs to the velocity-dependent law; LuGre (sigma0, sigma1, sigma2 given) takes "
                             f"{list(FRICTION_LAWS['lugre'])}, its Coulomb level being mu_c")
        law = "lugre"
    elif has_c and has_v:
        raise ValueError("give either mu_c (Coulomb) or mu_s/mu_k/v_s (velocity-dependent law), not both "
                         "(or add sigma0/sigma1/sigma2 for LuGre, which takes mu_c, mu_s, v_s)")
    else:
        law = "coulomb" if has_c else "velocity" if has_v else s.choice("friction.law")
    out = {"law": law}
    for k in FRICTION_LAWS[law]:
        out[k] = float(params.get(k, s[f"friction.{k}"]))
    out["E_x"] = float(params.get("E_x", s["pads.lining.E_x"]))
    out["E_z"] = float(params.get("E_z", s["pads.lining.E_z"]))
    out["G_xz"] = float(params.get("G_xz", s["pads.lining.G_xz"]))
    out["pressure"] = float(params.get("pressure", s["operating.pressure"]))
    out["speed"] = float(params.get("speed", s["operating.vehicle_speed"]))
    return out


def _friction_law(p: dict):
    if p["law"] == "coulomb":
        return fr.CoulombFriction(mu_c=p["mu_c"])
    if p["law"] == "velocity":
        return fr.VelocityDependentFriction(mu_s=p["mu_s"], mu_k=p["mu_k"], v_s=p["v_s"])
    if p["law"] == "lugre":
        return fr.LuGreFriction(mu_c=p["mu_c"], mu_s=p["mu_s"], v_s=p["v_s"], sigma0=p["sigma0"],
                                sigma1=p["sigma1"], sigma2=p["sigma2"])
    raise ValueError(f"friction law must be one of {sorted(FRICTION_LAWS)}, got {p['law']!r}")


def realisation_matrices(model: BrakeModel, params: Mapping[str, float] | None = None, roughness=None, *,
                         on_dofs: np.ndarray | None = None) -> dict:
    """The matrices of one realisation (free DOFs).

    Parameters
    ----------
    model : BrakeModel
    params : mapping, optional
    roughness : array_like, optional
    on_dofs : ndarray of int, optional
        The DOFs outside which no realisation changes the stiffness (a static basis's ``P``): the
        stiffness is then formed on them only (``K_PP``, the rows and columns ``on_dofs`` of ``K``)
        and ``K`` and ``C`` are ``None``, which saves the full-size sums (18.7 s of the fine mesh's
        74 s). Not with Rayleigh damping (its ``C`` is full-size).

    Returns
    -------
    dict
        ``M`` [kg], ``K`` (elastic + springs + contact, symmetric) [N/m], ``K_f`` [N/m], ``C_f``
        [N s/m], ``C`` (Rayleigh or zero; modal damping is applied through the basis) [N s/m],
        ``contact`` (:class:`~oracle.fe.contact.ContactState`), ``params`` (resolved), ``timings`` [s],
        ``lugre`` (:class:`~oracle.fe.lugre.LuGreTerms`, or ``None`` for the other laws), ``K_PP``
        and ``on_dofs`` (``None`` without ``on_dofs``). For LuGre ``C_f`` is the friction damping of
        the steady characteristic's slope, :math:`C_f(0)`; the frequency-dependent rest enters per
        mode (:func:`oracle.fe.lugre.refine_modes`).
    """
    t0 = time.perf_counter()
    p = resolve_parameters(model, params)
    dm = model.spec.choice("damping.model")
    if on_dofs is not None and dm == "rayleigh":
        raise ValueError("on_dofs: Rayleigh damping's C is full-size; form the full matrices (on_dofs=None)")
    K_lin = model.lining_stiffness(p["E_x"], p["E_z"], p["G_xz"])
    K_el = (model.K_fixed + K_lin).tocsr() if on_dofs is None else None
    t1 = time.perf_counter()
    state: ContactState = solve_contact(model, lining=K_lin, pressure=p["pressure"], roughness=roughness)
    t2 = time.perf_counter()
    law = _friction_law(p)
    v = sliding_speed(model.pairs.radius, p["speed"], model.spec["operating.rolling_radius"])
    K_c = contact_stiffness(model, state)
    dmu = law.dmu_dv(v) if p["law"] in ("velocity", "lugre") else None
    K_f, C_f = friction_matrices(model, state, law.mu(v), dmu)
    lugre = lugre_terms(model, state, law, v) if p["law"] == "lugre" else None
    K = C = K_PP = None
    if on_dofs is None:
        K = (K_el + K_c).tocsr()
        if dm == "rayleigh":
            C = rayleigh_damping(model.M, K, model.spec["damping.rayleigh_alpha"], model.spec["damping.rayleigh_beta"])
        else:
            C = sp.csr_matrix(K.shape)
    else:
        P = np.asarray(on_dofs)
        K_PP = ((model.K_fixed[P][:, P] + K_lin[P][:, P]) + K_c[P][:, P]).tocsr()
    t3 = time.perf_counter()
    return {
        "M": model.M, "K": K, "K_f": K_f, "C_f": C_f, "C": C, "contact": state, "params": p,
        "sliding_speed": v, "lugre": lugre, "K_PP": K_PP, "on_dofs": on_dofs,
        "timings": {"assembly_s": (t1 - t0) + (t3 - t2), "contact_s": t2 - t1},
    }


def energy_fractions(model: BrakeModel, X: np.ndarray) -> np.ndarray:
    """Kinetic-energy share of each :data:`~oracle.fe.model.ENERGY_GROUPS` group per mode.

    Parameters
    ----------
    X : ndarray of complex, shape (n_free, k)
        Full mode shapes.

    Returns
    -------
    ndarray, shape (k, n_groups) [-]
        :math:`\\mathrm{Re}(x_g^H (Mx)_g) / x^H M x`; rows sum to 1.
    """
    MX = model.M @ X
    e = np.real(np.conj(X) * MX)
    G = sp.coo_matrix((np.ones(model.n_dof), (model.dof_group, np.arange(model.n_dof))),
                      shape=(len(ENERGY_GROUPS), model.n_dof)).tocsr()
    Eg = (G @ e).T
    return Eg / Eg.sum(axis=1, keepdims=True)


def _grow_basis(model: BrakeModel, K, fcut: float, shift_hz: float, n: int):
    """Real modes, requesting ``n`` and growing by 1.5x until the last one is above ``fcut``.

    One factorisation of :math:`K_s - sM` serves every request.

    Returns
    -------
    basis : ModalBasis
    factor : oracle.factorize.Factor
    """
    factor = shifted_factor(K, model.M, shift_hz)
    while True:
        n = min(n, model.n_dof - 2)
        basis = real_modes(K, model.M, n, shift_hz=shift_hz, factor=factor)
        if basis.frequency_hz[-1] >= fcut or n >= model.n_dof - 2:
            return basis, factor
        n = int(1.5 * n) + 8


def _start_size(model: BrakeModel, fcut: float, shift_hz: float) -> int:
    """Modes to request first: 1.25 x the nominal model's count below ``fcut``, plus 8.

    Computed once per model and cut-off from the *nominal* realisation (flat lining, nominal
    parameters), so it does not depend on which realisations ran before: the same inputs give the
    same ARPACK request and the same bits. The nominal modes themselves come from block
    shift-invert Lanczos (:func:`oracle.cea.block_modes.modes_below`: every mode below ``fcut``
    and the first above, no request to guess; on the fine mesh ARPACK's 270 modes took about
    12 min of the warm-up).
    """
    key = BasisKey.of(fcut, shift_hz)
    cache = model.cache
    if key not in cache.start_size:
        mats = realisation_matrices(model, {}, None)
        factor = shifted_factor(mats["K"], model.M, shift_hz)
        basis = modes_below(mats["K"], model.M, fcut, shift_hz=shift_hz, factor=factor)
        cache.start_size[key] = int(1.25 * np.sum(basis.frequency_hz <= fcut)) + 8
        # reused by the nominal basis; the factor is of sym(K0) - sM (K0 is symmetric to round-off)
        cache.nominal_solve[key] = NominalSolve(K0=mats["K"], modes=basis, factor=factor)
    return cache.start_size[key]


def _modal_basis(model: BrakeModel, K, fcut: float, shift_hz: float) -> ModalBasis:
    basis, _factor = _grow_basis(model, K, fcut, shift_hz, _start_size(model, fcut, shift_hz))
    keep = basis.frequency_hz <= fcut
    return ModalBasis(vectors=basis.vectors[:, keep], omega2=basis.omega2[keep],
                      diagnostics={**basis.diagnostics, "requested": basis.n_modes, "cutoff_hz": fcut})


def _nominal_modes(model: BrakeModel, fcut: float, shift_hz: float) -> NominalModes:
    """The nominal realisation's modes below ``fcut`` and the factor of ``K0 - sM`` (once per model)."""
    key = BasisKey.of(fcut, shift_hz)
    cache = model.cache
    if key not in cache.nominal_modes:
        _start_size(model, fcut, shift_hz)  # computes the nominal modes once (or has already)
        nominal = cache.nominal_solve[key]
        K0, grown, F = nominal.K0, nominal.modes, nominal.factor
        if F is None:  # a cache restored from disk holds no factor
            F = shifted_factor(K0, model.M, shift_hz)
        keep = grown.frequency_hz <= fcut
        Phi = np.ascontiguousarray(grown.vectors[:, keep])
        s = -((2 * np.pi * shift_hz) ** 2)
        cache.nominal_modes[key] = NominalModes(K0=K0, Phi=Phi, omega2=grown.omega2[keep],
                                                MPhi=sparse_times_dense(model.M, Phi), factor=F, s=s)
    return cache.nominal_modes[key]


def _nominal_ritz(model, mats, fcut, shift_hz) -> RitzSpace:
    """This realisation's Ritz space: the nominal modes below ``fcut``, all of them starting the
    ``NOMINAL_DEPTH`` correction blocks (a start block of the modes up to 1.25 fmax only measured
    5-10x larger growth-rate errors on the coarse mesh)."""
    return ritz_space(_nominal_modes(model, fcut, shift_hz), mats["K"], model.M, fcut_hz=fcut, start_hz=fcut,
                      depth=NOMINAL_DEPTH)


def _projection_nominal(model, mats, fmin, fmax, fcut, shift_hz, obs, ratios_table, rayleigh):
    """Projection CEA on the nominal modes + static corrections (:mod:`oracle.fe.ritz`)."""
    t0 = time.perf_counter()
    nom = _nominal_modes(model, fcut, shift_hz)
    depth = NOMINAL_DEPTH
    rs = _nominal_ritz(model, mats, fcut, shift_hz)
    t_basis = time.perf_counter() - t0
    w = np.sqrt(np.clip(rs.omega2, 0, None))
    zeta = None
    if ratios_table is not None:
        zeta = modal_damping_ratios(w / (2 * np.pi), *ratios_table)
    Cs = mats["C"] + mats["C_f"]
    norms = {"M": _mass_norm(model), "K_tot": float(sp.linalg.norm(mats["K"] + mats["K_f"])),
             "C_sparse": float(sp.linalg.norm(Cs)) if Cs.nnz else 0.0}
    out = projected_cea(rs, K_f=mats["K_f"], C_f=mats["C_f"], fmin=fmin, fmax=fmax, modal_zeta=zeta,
                        rayleigh=rayleigh, norms=norms)
    X = out["X"]
    result = CEAResult(
        eigenvalues=out["eigenvalues"], mode_shapes=X[obs], residuals=out["residuals"], method="projection",
        observation_dofs=obs,
        diagnostics={"n_dof": model.n_dof, "fmin_hz": fmin, "fmax_hz": fmax, "basis_size": int(rs.Z.shape[1]),
                     "n_real_modes": int(rs.Z.shape[1]),
                     "basis": {"basis": "nominal+static correction", "ritz_space": rs.size,
                               "krylov_start": rs.n_start, "depth": depth, "cutoff_hz": fcut,
                               "n_nominal": int(nom.Phi.shape[1])},
                     "damping": "modal_table" if ratios_table is not None else ("rayleigh" if rayleigh else "none"),
                     "t_basis_s": t_basis, "t_solve_s": time.perf_counter() - t0},
    )
    return result, X


def static_basis(model: BrakeModel, fcut: float | None = None, shift_hz: float | None = None,
                 rank_tol: float = RANK_TOL, enrich: tuple = ENRICH) -> StaticBasis:
    """The model's fixed static basis (:mod:`oracle.fe.static_basis`), built once and cached.

    ``fcut`` [Hz] and ``shift_hz`` [Hz] default to the spec's ``cea.cutoff_factor * cea.fmax`` and
    ``cea.shift``.
    """
    s = model.spec
    fcut = s["cea.cutoff_factor"] * s["cea.fmax"] if fcut is None else float(fcut)
    shift_hz = s["cea.shift"] if shift_hz is None else float(shift_hz)
    key = StaticBasisKey(BasisKey.of(fcut, shift_hz), float(rank_tol), tuple(enrich))
    bases = model.cache.static_bases
    if key not in bases:
        nom = _nominal_modes(model, fcut, shift_hz)
        bases[key] = build_static_basis(model, nom, fcut_hz=fcut, rank_tol=rank_tol, enrich=tuple(enrich))
    return bases[key]


def _reduced_stiffness_of(model: BrakeModel, sb: StaticBasis, mats: dict) -> np.ndarray:
    """:math:`T^TKT` of a realisation's matrices (:func:`realisation_matrices`): its lining moduli
    and closed contact pairs on the static basis."""
    p = mats["params"]
    state = mats["contact"]
    k = np.where(state.active, state.stiffness, 0.0)
    return reduced_stiffness(sb, model.lining_coefficients(p["E_x"], p["E_z"], p["G_xz"]), k)


def _change_on_basis_dofs(sb: StaticBasis, mats: dict) -> tuple[sp.csr_matrix, float]:
    """The realisation's stiffness change on the basis DOFs, :math:`(K - K_0)_{PP}`, and
    :math:`\\|K + K_f\\|_F` from the blocks alone: with :math:`E = (K - K_0 + K_f)_{PP}` (zero
    outside ``P``, as ``static_dofs`` holds every lining row and pair DOF),
    :math:`\\|K_0 + E\\|^2 = \\|K_0\\|^2 + 2\\langle K_{0,PP}, E\\rangle + \\|E\\|^2`."""
    P = sb.P
    if not np.array_equal(mats["on_dofs"], P):
        raise ValueError("the realisation's stiffness was formed on other DOFs than the static basis's P")
    K_f = sp.csr_matrix(mats["K_f"])
    outside = np.setdiff1d(np.flatnonzero(np.diff(K_f.indptr)), P)
    if outside.size:
        raise RuntimeError(f"basis='static': friction on {outside.size} DOFs outside the lining and contact DOFs "
                           "the static basis was built for (expected none)")
    K0 = sb.K0_sparse
    K0_PP = K0[P][:, P]
    dK_PP = (mats["K_PP"] - K0_PP).tocsr()
    dK_PP.eliminate_zeros()
    E = (dK_PP + K_f[P][:, P]).tocsr()
    k2 = float(np.dot(K0.data, K0.data)) + 2.0 * float(K0_PP.multiply(E).sum()) + float(np.dot(E.data, E.data))
    return dK_PP, float(np.sqrt(max(k2, 0.0)))


def _projection_static(model, mats, fmin, fmax, fcut, shift_hz, obs, ratios_table, rayleigh, full_shapes,
                       enrich=ENRICH):
    """Projection CEA on the fixed static basis (:mod:`oracle.fe.static_basis`): no size-n work
    unless full shapes are asked for (or LuGre refines the modes)."""
    t0 = time.perf_counter()
    sb = static_basis(model, fcut, shift_hz, enrich=enrich)
    t_basis = time.perf_counter() - t0
    Kr = _reduced_stiffness_of(model, sb, mats)
    if mats["K"] is not None:
        dK = (mats["K"] - sb.K0_sparse).tocsr()
        dK.eliminate_zeros()
        outside = np.setdiff1d(np.flatnonzero(np.diff(dK.indptr)), sb.P)
        if outside.size:
            raise RuntimeError(f"basis='static': the realisation changes the stiffness on {outside.size} DOFs outside "
                               "the lining and contact DOFs the static basis was built for (expected none)")
        dK_PP = dK[sb.P][:, sb.P]
        Cs = mats["C"] + mats["C_f"]
        norms = {"M": _mass_norm(model), "K_tot": float(sp.linalg.norm(mats["K"] + mats["K_f"])),
                 "C_sparse": float(sp.linalg.norm(Cs)) if Cs.nnz else 0.0}
    else:  # the stiffness on the basis DOFs only (realisation_matrices(on_dofs=P))
        dK_PP, k_norm = _change_on_basis_dofs(sb, mats)
        Cs = sp.csr_matrix(mats["C_f"])
        norms = {"M": _mass_norm(model), "K_tot": k_norm, "C_sparse": float(sp.linalg.norm(Cs)) if Cs.nnz else 0.0}
    zeta = None
    if ratios_table is not None:
        def zeta(f):
            return modal_damping_ratios(f, *ratios_table)
    out = static_cea(sb, Kr, dK_PP=dK_PP, K_f=mats["K_f"], C_f=mats["C_f"], fmin=fmin, fmax=fmax,
                     fcut_hz=fcut, modal_zeta=zeta, rayleigh=rayleigh, norms=norms)
    lam, a = out.eigenvalues, out.coefficients
    X = real_times_complex(sb.T, a) if (full_shapes or mats["lugre"] is not None) else None  # T read once
    result = CEAResult(
        eigenvalues=lam, mode_shapes=sb.T_obs @ a.real + 1j * (sb.T_obs @ a.imag),
        residuals=out.residuals, method="projection", observation_dofs=obs,
        diagnostics={"n_dof": model.n_dof, "fmin_hz": fmin, "fmax_hz": fmax, "basis_size": int(out.Z.shape[1]),
                     "n_real_modes": int(out.Z.shape[1]),
                     "basis": {"basis": "nominal+static modes", "static_basis": sb.size,
                               "n_nominal": sb.n_nominal, "n_attachment": sb.diagnostics["n_attachment"],
                               "cutoff_hz": fcut},
                     "damping": "modal_table" if ratios_table is not None else ("rayleigh" if rayleigh else "none"),
                     "t_basis_s": t_basis, "t_solve_s": time.perf_counter() - t0},
    )
    return result, X, out


@dataclass(frozen=True)
class ReducedQEP:
    """One realisation's QEP on the fixed static basis, in real coordinates ``T Z``.

    :math:`(\\lambda^2 M + \\lambda C + K) q = 0` with ``M = I`` (``Z`` orthonormal, :math:`T^TMT = I`);
    the CEA of ``basis="static"`` solves this problem on the span of the realisation's Ritz modes
    up to the cut-off (:func:`oracle.fe.static_basis.static_cea`).

    Attributes
    ----------
    M, C, K : ndarray, shape (q, q) [kg, N s/m, N/m per unit coordinate]
    Z : ndarray, shape (N, q)
        The coordinates: an orthonormal basis of the Ritz span, in static-basis coordinates.
    eigenvalues : ndarray of complex, shape (k,)
        In the CEA band, by increasing frequency.
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    Z: np.ndarray
    eigenvalues: np.ndarray


def static_reduced_qep(model: BrakeModel, params: Mapping[str, float] | None = None, roughness=None, *,
                       align_to: np.ndarray | None = None, fmin: float | None = None,
                       fmax: float | None = None, design: Mapping[str, float] | None = None,
                       design_terms: dict | None = None) -> ReducedQEP:
    """The realisation's QEP on the model's static basis (:func:`static_basis`), as dense matrices.

    The CEA of ``basis = "static"`` solves this QEP on the span of the realisation's Ritz modes
    below the cut-off; its eigenvalues are those of :func:`evaluate`, whatever basis of that span
    the matrices are written in.

    Parameters
    ----------
    model : BrakeModel
    params : mapping, optional
        SI parameters (:data:`PARAMETERS`); missing ones nominal.
    roughness : ndarray, shape (n_pairs,) [m], optional
    align_to : ndarray, shape (N, q), optional
        Write the QEP in the basis of the realisation's Ritz span closest to these columns (the
        orthogonal Procrustes rotation of the Ritz modes onto them), e.g. the ``Z`` of a nearby
        realisation: matrices of nearby parameters are then smooth in the parameters and
        comparable entry by entry, also across (near-)degenerate doublets, so their differences
        are the derivatives of the oracle's QEP. Default: the Ritz modes themselves (diagonal
        stiffness).
    fmin, fmax : float, optional [Hz]
        Band of ``eigenvalues`` (default the spec's ``cea.fmin``, ``cea.fmax``); the Ritz cut-off is
        ``cea.cutoff_factor * fmax``, as in :func:`evaluate`.
    design : mapping of str to float, optional
        Scales of :data:`oracle.fe.design.DESIGN_PARAMETERS` (missing ones 1): the parts they
        multiply enter the reduced stiffness and mass (Rayleigh-Ritz on the fixed static basis,
        the contact state of the realisation held), ``modal_damping`` the damping. With all scales
        at 1 the QEP is the oracle's.
    design_terms : dict, optional
        :func:`oracle.fe.design.reduced_design_terms` on this model's static basis for the names
        in ``design`` (computed here when not given).

    Raises
    ------
    ValueError
        The LuGre law (it refines its modes beyond this QEP), or ``align_to`` whose shape is not
        (N, q) for this realisation's q Ritz modes (the parameters moved a mode across the cut-off),
        or a design scale that is not positive.

    Notes
    -----
    The modal damping (``damping.model = "modal_table"``) is :math:`2\\zeta_j\\omega_j` of each Ritz
    mode; Rayleigh damping :math:`\\alpha I + \\beta K_r`.
    """
    s = model.spec
    fmin = s["cea.fmin"] if fmin is None else float(fmin)
    fmax = s["cea.fmax"] if fmax is None else float(fmax)
    fcut = s["cea.cutoff_factor"] * fmax  # as evaluate(): the cut-off follows the band's top
    mats = realisation_matrices(model, params, roughness)
    if mats["lugre"] is not None:
        raise ValueError("static_reduced_qep: the LuGre law refines its modes beyond the reduced QEP; expected the "
                         "coulomb or velocity law")
    sb = static_basis(model, fcut, s["cea.shift"])
    Kr = _reduced_stiffness_of(model, sb, mats)
    Mr, c_scale = _design_terms(model, sb, Kr, design, design_terms)
    om2, Zr = sla.eigh(Kr, Mr, subset_by_value=(-np.inf, (2 * np.pi * fcut) ** 2))
    q = Zr.shape[1]
    w = np.sqrt(np.clip(om2, 0, None))
    R = np.eye(q)
    if align_to is not None:
        Z0 = np.asarray(align_to, float)
        if Z0.shape != Zr.shape:
            raise ValueError(f"align_to must have shape {Zr.shape} (the realisation's {q} Ritz modes below "
                             f"{fcut:.6g} Hz), got {Z0.shape}")
        U, _, Vt = np.linalg.svd(Zr.T @ (Z0 if Mr is None else Mr @ Z0))
        R = U @ Vt
    Z = Zr @ R
    P = sb.P
    ZP = sb.T_P @ Z
    Kf = sp.csr_matrix(mats["K_f"])[P][:, P]
    Cf = sp.csr_matrix(mats["C_f"])[P][:, P]
    K = (R.T * om2[None, :]) @ R + ZP.T @ (Kf @ ZP)
    C = ZP.T @ (Cf @ ZP) if Cf.nnz else np.zeros((q, q))
    dm = s.choice("damping.model")
    if dm == "modal_table":
        cm = 2.0 * c_scale * modal_damping_ratios(w / (2 * np.pi), s.table("damping.table_frequency"),
                                                  s.table("damping.table_ratio")) * w
        C = C + (R.T * cm[None, :]) @ R
    elif dm == "rayleigh":
        C = C + c_scale * (s["damping.rayleigh_alpha"] * np.eye(q)
                           + s["damping.rayleigh_beta"] * ((R.T * om2[None, :]) @ R))
    M = np.eye(q)
    lam, _ = dense_eigenpairs(M, C, K)
    scale = max(1.0, float(np.max(np.abs(lam), initial=1.0)))
    lam = lam[band_mask(lam, fmin, fmax, imag_tol=1e-10 * scale)]
    return ReducedQEP(M=M, C=C, K=K, Z=Z, eigenvalues=lam[np.argsort(lam.imag, kind="stable")])


def static_design_terms(model: BrakeModel, names, fmax: float | None = None) -> dict:
    """:func:`oracle.fe.design.reduced_design_terms` of ``names`` on the static basis
    :func:`static_reduced_qep` uses for the band top ``fmax`` [Hz] (default the spec's ``cea.fmax``):
    computed once, passed as its ``design_terms``."""
    from oracle.fe.design import reduced_design_terms

    s = model.spec
    fmax = s["cea.fmax"] if fmax is None else float(fmax)
    return reduced_design_terms(model, static_basis(model, s["cea.cutoff_factor"] * fmax, s["cea.shift"]).T, names)


def _design_terms(model: BrakeModel, sb: StaticBasis, Kr: np.ndarray, design, terms):
    """Add the design scales' stiffness parts to ``Kr`` (in place); the reduced mass (``None``:
    the identity) and the damping scale."""
    from oracle.fe.design import reduced_design_terms

    design = {k: float(v) for k, v in (design or {}).items()}
    bad = {k: v for k, v in design.items() if not v > 0}
    if bad:
        raise ValueError(f"design scales must be positive (nominal 1), got {bad}")
    moved = [k for k, v in design.items() if k != "modal_damping" and v != 1.0]
    if terms is None or any(k not in terms for k in moved):
        terms = {**(terms or {}), **reduced_design_terms(model, sb.T, [k for k in moved if k not in (terms or {})])}
    Mr = None
    for k in moved:
        dM, dK = terms[k]
        if dK is not None:
            Kr += (design[k] - 1.0) * dK
        if dM is not None:
            Mr = (np.eye(Kr.shape[0]) if Mr is None else Mr) + (design[k] - 1.0) * dM
    return Mr, design.get("modal_damping", 1.0)


def _mass_norm(model: BrakeModel) -> float:
    """Frobenius norm of the model's mass matrix [kg] (cached: no realisation changes it)."""
    if model.cache.mass_norm is None:
        model.cache.mass_norm = float(sp.linalg.norm(model.M))
    return model.cache.mass_norm


def _basis_for(model, K, fcut, shift_hz, basis: str) -> ModalBasis:
    if basis == "realisation":
        return _modal_basis(model, K, fcut, shift_hz)
    raise ValueError(f"basis must be 'realisation' or 'nominal', got {basis!r}")


def _projection_modal(model, mats, fmin, fmax, fcut, shift_hz, obs, ratios_table, basis_kind="realisation"):
    """Projection CEA with modal damping applied in modal coordinates."""
    t0 = time.perf_counter()
    K_tot = (mats["K"] + mats["K_f"]).tocsr()
    # real modes of the frictionless system (elastic + springs + contact), as commercial CEA does:
    # the symmetric part of K_f is indefinite where mu k_n exceeds the pads' tangential stiffness,
    # and its modes then represent the complex modes badly (measured: 8 % frequency errors)
    basis = _basis_for(model, mats["K"], fcut, shift_hz, basis_kind)
    t_basis = time.perf_counter() - t0
    V = basis.vectors
    w = np.sqrt(np.clip(basis.omega2, 0, None))
    zeta = modal_damping_ratios(w / (2 * np.pi), *ratios_table) if ratios_table is not None else np.zeros(w.size)
    Cm = np.diag(2 * zeta * w)
    Kr = V.T @ (K_tot @ V)
    Cr = Cm + V.T @ ((mats["C"] + mats["C_f"]) @ V)
    Mr = V.T @ (model.M @ V)
    lam, Q = dense_eigenpairs(Mr, Cr, Kr)
    X = V @ Q
    scale = max(1.0, float(np.max(np.abs(lam), initial=1.0)))
    keep = band_mask(lam, fmin, fmax, imag_tol=1e-10 * scale)
    lam, X = lam[keep], X[:, keep]
    order = np.argsort(lam.imag, kind="stable")
    lam, X = lam[order], normalize_shapes(X[:, order])
    # full-space backward errors with the low-rank modal damping C_m = M V diag(2 zeta w) V^T M
    MX = model.M @ X
    Cs = mats["C"] + mats["C_f"]
    MV = model.M @ V
    CX = Cs @ X + MV @ (Cm @ (V.T @ MX))
    R = (lam**2)[None, :] * MX + lam[None, :] * CX + K_tot @ X
    nM = sp.linalg.norm(model.M)
    nK = sp.linalg.norm(K_tot)
    # ||Cs + MV Cm MV^T||_F from m x m products (the low-rank term is never formed)
    G = MV.T @ MV
    cross = np.sum((MV.T @ (Cs @ MV)) * Cm)
    nC2 = (sp.linalg.norm(Cs) ** 2 if Cs.nnz else 0.0) + 2 * cross + np.trace(Cm @ G @ Cm @ G)
    nC = float(np.sqrt(max(nC2, 0.0)))
    res = np.linalg.norm(R, axis=0) / ((np.abs(lam) ** 2 * nM + np.abs(lam) * nC + nK) * np.linalg.norm(X, axis=0))
    result = CEAResult(
        eigenvalues=lam, mode_shapes=X[obs], residuals=res, method="projection", observation_dofs=obs,
        diagnostics={"n_dof": model.n_dof, "fmin_hz": fmin, "fmax_hz": fmax, "basis_size": int(V.shape[1]),
                     "n_real_modes": basis.n_modes, "basis": dict(basis.diagnostics), "damping": "modal_table",
                     "t_basis_s": t_basis, "t_solve_s": time.perf_counter() - t0},
    )
    return result, X, basis


def _rc(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` for real dense ``A`` and complex ``B`` without casting ``A`` to complex."""
    return A @ B.real + 1j * (A @ B.imag)


def _projection_space(model, mats, fmax, fcut, shift_hz, basis_kind, given=None):
    """The real-mode space of the projection CEA and its modal damping, for the LuGre refinement.

    Returns ``V`` (n, q), M-orthonormal modes of the frictionless stiffness, and ``cm`` (q,)
    = :math:`2\\zeta\\omega` of the modal damping table (zeros for Rayleigh or no damping, which
    are in ``mats["C"]``). Mirrors the bases of :func:`_projection_modal` (``given``) and
    :func:`_projection_nominal` (recomputed: the same inputs give the same space);
    :func:`_lugre_result` checks that the slope-law modes lie in it.
    """
    s = model.spec
    if given is not None:
        V, w2 = given.vectors, given.omega2
    elif basis_kind == "nominal":
        rs = _nominal_ritz(model, mats, fcut, shift_hz)
        V, w2 = rs.W @ rs.Z, rs.omega2
    elif basis_kind in ("static", "static2"):
        sb = static_basis(model, fcut, shift_hz, enrich=ENRICH_SECOND if basis_kind == "static2" else ENRICH)
        p = mats["params"]
        k = np.where(mats["contact"].active, mats["contact"].stiffness, 0.0)
        w2, Z = sla.eigh(reduced_stiffness(sb, model.lining_coefficients(p["E_x"], p["E_z"], p["G_xz"]), k),
                         subset_by_value=(-np.inf, (2 * np.pi * fcut) ** 2))
        V = sb.T @ Z
    else:
        b = _modal_basis(model, mats["K"], fcut, shift_hz)
        V, w2 = b.vectors, b.omega2
    w = np.sqrt(np.clip(w2, 0, None))
    if s.choice("damping.model") == "modal_table":
        cm = 2 * modal_damping_ratios(w / (2 * np.pi), s.table("damping.table_frequency"),
                                      s.table("damping.table_ratio")) * w
    else:
        cm = np.zeros(w.size)
    return V, cm


def _lugre_result(model, mats, res: CEAResult, X, fmin, fmax, fcut, shift_hz, method, basis_kind, given):
    """Replace the slope-law modes of a LuGre realisation by the LuGre ones (:mod:`oracle.fe.lugre`).

    Projection (``method="projection"``): on the projection's space (checked to hold the CEA's own
    modes), the slope-law QEP with :math:`C_f(0)` (the steady characteristic's slope) is solved
    again here, so the start pairs are exact for this space, and each of its modes up to 10 %
    outside the band starts a Newton solve of the nonlinear eigenproblem with :math:`C_f(\\lambda)`
    on the reduced matrices. Full space (``"full"``): the CEA's modes start Newton on the sparse
    matrices. The LuGre modes inside the band are returned.
    """
    t0 = time.perf_counter()
    terms: LuGreTerms = mats["lugre"]
    K_tot = (mats["K"] + mats["K_f"]).tocsr()
    Cs = (mats["C"] + mats["C_f"]).tocsr()
    M = model.M
    lam0 = res.eigenvalues
    mismatch = 0.0
    if method == "full":
        V = None
        cm = np.zeros(0)
        modes = refine_modes(M, Cs, K_tot, terms, lam0, X)
        Xn = modes.vectors
    else:
        V, cm = _projection_space(model, mats, fmax, fcut, shift_hz, basis_kind, given)
        MV = np.asarray(M @ V)
        Mr = V.T @ MV
        Kr = V.T @ (K_tot @ V)
        Cr = V.T @ (Cs @ V) + np.diag(cm)
        if lam0.size:
            Q = np.linalg.solve(Mr, _rc(MV.T, X))
            lost = np.linalg.norm(X - _rc(V, Q), axis=0) / np.linalg.norm(X, axis=0)
            if lost.max() > 1e-6:
                raise RuntimeError(f"LuGre refinement: the CEA's modes are not in the projection space rebuilt here "
                                   f"(largest part outside it {lost.max():.2e}, expected <= 1e-6): the projection's "
                                   "basis changed")
        lam_all, Q_all = dense_eigenpairs(Mr, Cr, Kr)
        scale = max(1.0, float(np.max(np.abs(lam_all), initial=1.0)))
        sel = band_mask(lam_all, 0.9 * fmin, None if fmax is None else 1.1 * fmax, imag_tol=1e-10 * scale)
        lam_s, Q_s = lam_all[sel], Q_all[:, sel]
        inband = band_mask(lam_s, fmin, fmax)
        if lam0.size and inband.any():  # how far the CEA's own slope-law modes are from those solved here
            mismatch = float(np.max(np.min(np.abs(lam_s[inband][:, None] - lam0[None, :]), axis=1)))
        modes = refine_modes(Mr, Cr, Kr, terms.reduce(V), lam_s, Q_s)
        Xn = _rc(V, modes.vectors)
    lam = modes.eigenvalues
    keep = band_mask(lam, fmin, fmax)
    order = np.argsort(lam[keep].imag, kind="stable")
    idx = np.nonzero(keep)[0][order]
    lam, Xn, its, start = lam[idx], normalize_shapes(Xn[:, idx]), modes.iterations[idx], modes.start[idx]
    # full-space backward errors of T(lambda) x, ||C(lambda)|| bounded by the triangle inequality
    # (the LuGre groups have disjoint DOFs: ||sum_g w_g C_g||_F^2 = sum_g |w_g|^2 ||C_g||_F^2)
    nM = float(sp.linalg.norm(M))
    nK = float(sp.linalg.norm(K_tot))
    nC = np.full(lam.size, float(sp.linalg.norm(Cs)) if Cs.nnz else 0.0)
    R = (M @ Xn) * lam**2 + (Cs @ Xn) * lam + K_tot @ Xn
    if V is not None and np.any(cm):
        G = MV.T @ MV
        nC += float(np.sqrt(max(np.trace((cm[:, None] * G) @ (cm[:, None] * G)), 0.0)))
        R += _rc(MV, cm[:, None] * _rc(MV.T, Xn)) * lam
    if terms.n_groups and lam.size:
        W = np.array([terms.delta_slope(lj) for lj in lam])  # (k, n_groups)
        for g, Cg in enumerate(terms.matrices):
            R += (Cg @ Xn) * (lam * W[:, g])
        nC += np.sqrt(np.abs(W) ** 2 @ terms.norms() ** 2)
    resid = np.linalg.norm(R, axis=0) / ((np.abs(lam) ** 2 * nM + np.abs(lam) * nC + nK) * np.linalg.norm(Xn, axis=0))
    diag = {**res.diagnostics, "lugre": {
        "groups": terms.n_groups, "speeds_m_s": terms.speeds.tolist(),
        "newton_iterations": its.tolist(), "max_shift_per_s": float(np.max(np.abs(lam - start), initial=0.0)),
        "n_refined": int(modes.eigenvalues.size), "slope_law_mismatch_per_s": mismatch,
        "t_s": time.perf_counter() - t0}}
    out = CEAResult(eigenvalues=lam, mode_shapes=Xn[res.observation_dofs], residuals=resid, method=res.method,
                    observation_dofs=res.observation_dofs, diagnostics=diag, unstable_tol=res.unstable_tol)
    return out, Xn


def warm_up(model: BrakeModel, *, method: str = "projection", basis: str = "realisation",
            fmax: float | None = None) -> dict:
    """Compute what every realisation of these settings reuses, into ``model.cache``; no CEA is solved.

    The rotor's condensed contact stiffness and ``|M|_F`` for every setting; for ``method =
    "projection"`` also the nominal modes and start size (``basis = "realisation"`` or
    ``"nominal"``) or the fixed static basis (``"static"``, ``"static2"``). These are what a
    study's first realisation would compute on its way (the same calls, so the same bits), and what
    ``uqbrake`` persists on disk per model and setting.

    Parameters
    ----------
    model : BrakeModel
    method : {"projection", "full"}
    basis : {"realisation", "nominal", "static", "static2"}
    fmax : float [Hz], optional
        Top of the band (default the spec's ``cea.fmax``); the cut-off is ``cea.cutoff_factor * fmax``.

    Returns
    -------
    dict
        Seconds per step: ``contact_s``, ``basis_s``.
    """
    if basis not in BASES:
        raise ValueError(f"basis must be one of {list(BASES)}, got {basis!r}")
    if method not in ("projection", "full"):
        raise ValueError(f"method must be 'projection' or 'full', got {method!r}")
    s = model.spec
    fmax = s["cea.fmax"] if fmax is None else float(fmax)
    fcut = s["cea.cutoff_factor"] * fmax
    shift_hz = s["cea.shift"]
    t0 = time.perf_counter()
    realisation_matrices(model, {}, None)  # the nominal contact solve condenses the rotor once
    _mass_norm(model)
    t1 = time.perf_counter()
    if method == "projection" and basis in ("static", "static2"):
        static_basis(model, fcut, shift_hz, enrich=ENRICH_SECOND if basis == "static2" else ENRICH)
    elif method == "projection":
        _start_size(model, fcut, shift_hz)
    return {"contact_s": t1 - t0, "basis_s": time.perf_counter() - t1}


def evaluate(
    model: BrakeModel,
    params: Mapping[str, float] | None = None,
    roughness=None,
    *,
    method: str = "projection",
    fmin: float | None = None,
    fmax: float | None = None,
    full_shapes: bool = False,
    seed: int = 0,
    basis: str = "realisation",
) -> tuple[CEAResult, dict]:
    """CEA of one realisation of the brake.

    Parameters
    ----------
    model : BrakeModel
    params : mapping of str -> float, optional
        Names from :data:`PARAMETERS` in SI units; missing ones take the spec's nominal values.
    roughness : None or array_like, shape (model.pairs.n,) [m]
        Lining-surface heights in ``model.pairs`` order (inboard pad first); ``None``: flat.
    method : {"projection", "full"}
        ``"full"`` needs Rayleigh or no damping (modal damping exists only in a modal basis).
    fmin, fmax : float [Hz], optional
        Band of returned modes (default the spec's ``cea.fmin``, ``cea.fmax``).
    full_shapes : bool
        Also return complex shapes on all free DOFs in ``extras["mode_shapes_full"]``.
    seed : int
        Start vectors of the full-space solver.
    basis : {"realisation", "nominal", "static", "static2"}
        Real-mode basis of the projection: recomputed for this realisation's stiffness, or the
        nominal realisation's modes (computed once per model) corrected statically for this
        realisation's lining and contact change and re-solved by Rayleigh-Ritz
        (:mod:`oracle.fe.ritz`; much cheaper per realisation), or one fixed basis of the nominal
        modes and the static modes of the lining and contact DOFs built once per model
        (:mod:`oracle.fe.static_basis`; no work of size n per realisation, the cheapest), or that
        basis with second-order terms of the contact-pair responses (``"static2"``: closer to the
        per-realisation basis, ~1.7x the basis size).

    Returns
    -------
    result : CEAResult
        Modes in the band, shapes at ``model.observation_dofs``.
    extras : dict
        ``contact`` (ContactState), ``energy_fractions`` (n_modes, n_groups), ``energy_groups``,
        ``dominant`` (group label per mode), ``params``, ``timings`` [s] (assembly, contact,
        eigen, total), ``n_dof``, optionally ``mode_shapes_full``.
    """
    t0 = time.perf_counter()
    s = model.spec
    fmin = s["cea.fmin"] if fmin is None else float(fmin)
    fmax = s["cea.fmax"] if fmax is None else float(fmax)
    fcut = s["cea.cutoff_factor"] * fmax
    shift_hz = s["cea.shift"]
    dm = s.choice("damping.model")
    # the static bases need the stiffness on their DOFs only (not with Rayleigh's full-size C, nor
    # for LuGre, which refines its modes in the full space)
    blocks = (method == "projection" and basis in ("static", "static2") and dm != "rayleigh"
              and resolve_parameters(model, params)["law"] != "lugre")
    mats = realisation_matrices(model, params, roughness, on_dofs=static_dofs(model) if blocks else None)
    obs = model.observation_dofs
    t1 = time.perf_counter()
    space = rb = None
    if basis not in BASES:
        raise ValueError(f"basis must be one of {list(BASES)}, got {basis!r}")
    ef = None
    if method == "projection" and basis in ("static", "static2"):
        table = (s.table("damping.table_frequency"), s.table("damping.table_ratio")) if dm == "modal_table" else None
        ray = (s["damping.rayleigh_alpha"], s["damping.rayleigh_beta"]) if dm == "rayleigh" else None
        enrich = ENRICH_SECOND if basis == "static2" else ENRICH
        res, X, st = _projection_static(model, mats, fmin, fmax, fcut, shift_hz, obs, table, ray, full_shapes,
                                        enrich=enrich)
        ef = st.energy
    elif method == "projection" and basis == "nominal":
        table = (s.table("damping.table_frequency"), s.table("damping.table_ratio")) if dm == "modal_table" else None
        ray = (s["damping.rayleigh_alpha"], s["damping.rayleigh_beta"]) if dm == "rayleigh" else None
        res, X = _projection_nominal(model, mats, fmin, fmax, fcut, shift_hz, obs, table, ray)
    elif method == "projection" and dm == "modal_table":
        table = (s.table("damping.table_frequency"), s.table("damping.table_ratio"))
        res, X, space = _projection_modal(model, mats, fmin, fmax, fcut, shift_hz, obs, table, basis)
    elif method == "projection":
        # sparse damping (Rayleigh or none): the generic projection solver on our basis
        K_tot = (mats["K"] + mats["K_f"]).tocsr()
        rb = _basis_for(model, mats["K"], fcut, shift_hz, basis)
        full = solve_projection(model.M, mats["C"] + mats["C_f"], K_tot, basis=rb, fmin=fmin, fmax=fmax)
        X = full.mode_shapes
        res = CEAResult(eigenvalues=full.eigenvalues, mode_shapes=X[obs], residuals=full.residuals,
                        method="projection", observation_dofs=obs,
                        diagnostics={**full.diagnostics, "damping": dm}, unstable_tol=full.unstable_tol)
    elif method == "full":
        if dm == "modal_table":
            raise ValueError("method='full' needs damping.model = 'rayleigh' or 'none'; modal damping exists only "
                             "in a modal basis (use method='projection')")
        K_tot = (mats["K"] + mats["K_f"]).tocsr()
        full = solve_full(model.M, mats["C"] + mats["C_f"], K_tot, fmin=fmin, fmax=fmax, seed=seed)
        X = full.mode_shapes
        res = CEAResult(eigenvalues=full.eigenvalues, mode_shapes=X[obs], residuals=full.residuals, method="full",
                        observation_dofs=obs, diagnostics=dict(full.diagnostics), unstable_tol=full.unstable_tol)
    else:
        raise ValueError(f"method must be 'projection' or 'full', got {method!r}")
    if mats["lugre"] is not None:
        given = space if space is not None else rb  # the realisation basis the projection used, if any
        res, X = _lugre_result(model, mats, res, X, fmin, fmax, fcut, shift_hz, method, basis, given)
        ef = None
    t2 = time.perf_counter()
    if ef is None:
        ef = energy_fractions(model, X) if X.shape[1] else np.zeros((0, len(ENERGY_GROUPS)))
    state = mats["contact"]
    res.diagnostics.update({
        "contact_fraction": state.contact_fraction, "contact_iterations": state.iterations,
        "equilibrium_error": float(state.equilibrium_error.max()), "friction_law": mats["params"]["law"],
    })
    timings = dict(mats["timings"])
    timings.update({"eigen_s": t2 - t1, "total_s": time.perf_counter() - t0})
    extras = {
        "contact": state,
        "energy_fractions": ef,
        "energy_groups": ENERGY_GROUPS,
        "dominant": [ENERGY_GROUPS[i] for i in np.argmax(ef, axis=1)] if ef.size else [],
        "params": mats["params"],
        "timings": timings,
        "n_dof": model.n_dof,
    }
    if full_shapes:
        extras["mode_shapes_full"] = X
    return res, extras

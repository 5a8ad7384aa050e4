"""Adapter: the FE brake (:mod:`oracle.fe`) as a :class:`~oracle.rom.parametric.ParametricQEP`.

Affine terms (Coulomb friction, Rayleigh or no damping):

* ``M``;
* ``K = K_fixed + sum_k c_k(E_x, E_z, G_xz) K_lining[k] + K_c0 + mu_c K_f0``, with the five lining
  Voigt coefficients :math:`c_k` (non-linear in the moduli, the matrices linear in them), the contact
  stiffness ``K_c0`` and the friction stiffness per unit friction coefficient ``K_f0`` of the
  *nominal* contact state (flat lining, nominal pressure);
* ``C = alpha M + beta (K_fixed + sum_k c_k K_lining[k] + K_c0)`` (Rayleigh on the frictionless
  stiffness, as :func:`oracle.fe.realisation.realisation_matrices` does).

Remainder: with a ``"roughness"`` entry (array, shape (n_pairs,) [m]) in the parameters the static
contact is solved for that realisation and
:math:`\\Delta K = (K_c - K_{c0}) + \\mu_c(K_{f} - K_{f0})`, :math:`\\Delta C = \\beta(K_c - K_{c0})` are
projected directly; it is zero outside the rows and columns of the contact-pair DOFs (pad and rotor
normal and tangential DOFs: ``remainder_dofs``). Without roughness the contact state of the flat
lining is the nominal one (on the coarse mesh all 90 pairs closed with the same penalty stiffness
for any lining moduli and pressure; ``tests/test_rom.py`` checks the assembled matrices against
``realisation_matrices``).
The velocity-dependent law and modal-table damping are not affine and are refused.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from oracle.fe.contact import solve_contact
from oracle.fe.coupling import contact_stiffness, friction_matrices
from oracle.fe.materials import voigt_coefficients
from oracle.fe.model import BrakeModel, lining_D
from oracle.fe.realisation import resolve_parameters

from oracle.rom.parametric import AffineTerm, ParametricQEP

__all__ = ["fe_parametric_qep", "FE_AFFINE_PARAMETERS"]

#: parameters the FE adapter accepts (plus an optional ``"roughness"`` array)
FE_AFFINE_PARAMETERS = ("mu_c", "E_x", "E_z", "G_xz", "pressure")


def _split(params: Mapping):
    params = dict(params or {})
    rough = params.pop("roughness", None)
    bad = sorted(set(params) - set(FE_AFFINE_PARAMETERS))
    if bad:
        raise ValueError(f"FE ROM parameters must be among {list(FE_AFFINE_PARAMETERS)} (+ 'roughness'), got {bad}")
    return params, rough


def fe_parametric_qep(model: BrakeModel) -> ParametricQEP:
    """The FE brake's affine decomposition (module docstring).

    Parameters
    ----------
    model : BrakeModel
        With ``friction.law = "coulomb"`` and ``damping.model`` ``"rayleigh"`` or ``"none"``.

    Returns
    -------
    ParametricQEP
        Parameters: ``mu_c`` [-], ``E_x, E_z, G_xz, pressure`` [Pa], optional ``roughness`` [m].
    """
    s = model.spec
    dm = s.choice("damping.model")
    if dm not in ("rayleigh", "none"):
        raise ValueError(f"the FE ROM needs damping.model 'rayleigh' or 'none' (affine), got {dm!r}")
    if s.choice("friction.law") != "coulomb":
        raise ValueError(f"the FE ROM needs friction.law 'coulomb' (K_f linear in mu), "
                         f"got {s.choice('friction.law')!r}")
    alpha = s["damping.rayleigh_alpha"] if dm == "rayleigh" else 0.0
    beta = s["damping.rayleigh_beta"] if dm == "rayleigh" else 0.0
    p0 = resolve_parameters(model, {})
    K_lin0 = model.lining_stiffness(p0["E_x"], p0["E_z"], p0["G_xz"])
    state0 = solve_contact(model, (model.K_static_fixed + K_lin0).tocsr(), pressure=p0["pressure"], roughness=None)
    K_c0 = contact_stiffness(model, state0)
    K_f0 = friction_matrices(model, state0, 1.0)[0]
    terms = [AffineTerm("mass", "M", model.M), AffineTerm("K_fixed", "K", model.K_fixed),
             AffineTerm("K_contact", "K", K_c0), AffineTerm("K_friction", "K", K_f0)]
    terms += [AffineTerm(f"K_lining_{k}", "K", A) for k, A in enumerate(model.K_lining)]
    if dm == "rayleigh":
        terms += [AffineTerm("C_mass", "C", model.M), AffineTerm("C_fixed", "C", model.K_fixed),
                  AffineTerm("C_contact", "C", K_c0)]
        terms += [AffineTerm(f"C_lining_{k}", "C", A) for k, A in enumerate(model.K_lining)]

    def coefficients(params):
        q, _ = _split(params)
        p = resolve_parameters(model, {"mu_c": p0["mu_c"], **q})
        c = voigt_coefficients(lining_D(p["E_x"], p["E_z"], p["G_xz"], s["pads.lining.nu_xy"], s["pads.lining.nu_zx"]))
        th = {"mass": 1.0, "K_fixed": 1.0, "K_contact": 1.0, "K_friction": p["mu_c"]}
        th.update({f"K_lining_{k}": float(ck) for k, ck in enumerate(c)})
        if dm == "rayleigh":
            th.update({"C_mass": alpha, "C_fixed": beta, "C_contact": beta})
            th.update({f"C_lining_{k}": beta * float(ck) for k, ck in enumerate(c)})
        return th

    def remainder(params):
        q, rough = _split(params)
        if rough is None:
            return None
        p = resolve_parameters(model, {"mu_c": p0["mu_c"], **q})
        K_lin = model.lining_stiffness(p["E_x"], p["E_z"], p["G_xz"])
        state = solve_contact(model, (model.K_static_fixed + K_lin).tocsr(), pressure=p["pressure"],
                              roughness=np.asarray(rough, float))
        if np.array_equal(state.active, state0.active) and np.array_equal(state.stiffness, state0.stiffness):
            return None
        dKc = (contact_stiffness(model, state) - K_c0).tocsr()
        dKf = (friction_matrices(model, state, 1.0)[0] - K_f0).tocsr()
        out = {"K": (dKc + p["mu_c"] * dKf).tocsr()}
        if beta:
            out["C"] = (beta * dKc).tocsr()
        return out

    p_ = model.pairs
    pair_dofs = np.concatenate([p_.pad_dof, p_.rotor_dof, np.ravel(p_.pad_xy), np.ravel(p_.rotor_xy)])
    return ParametricQEP(terms=tuple(terms), coefficients=coefficients, remainder=remainder,
                         remainder_dofs=pair_dofs)

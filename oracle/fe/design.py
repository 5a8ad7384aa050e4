"""Design parameters of the FE brake: scales of its parts' stiffness, mass and damping.

A design parameter is a dimensionless scale :math:`s` (nominal 1) of one part of the brake's
matrices, :math:`K(s) = K + (s - 1) K_j`, :math:`M(s) = M + (s - 1) M_j`: the matrices that scale
are the parts of ``BrakeModel.K_fixed`` and ``BrakeModel.M`` that only that part fills (the same
split :mod:`oracle.fe.effects` uses for the calibration's candidate effects). Scaling a Young's
modulus, a density, a lumped mass or a spring family's stiffness in the brake spec changes the
model exactly so, the mesh being the same. :data:`DESIGN_PARAMETERS` lists them; ``modal_damping``
scales the modal damping ratios (or Rayleigh's alpha and beta), which live in the projection
basis and have no full-space matrix here.

What the scales do *not* change is the static preload: :func:`design_matrices` gives the dynamic
matrices' parts only, and the reduced QEP of :func:`oracle.fe.realisation.static_reduced_qep` keeps
the realisation's contact state (active pairs, penalty springs, friction matrices) as it is. A
stiffer backplate or rotor also redistributes the contact pressure; the tests measure that part
by rebuilding the model from a changed spec.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np
import scipy.sparse as sp

__all__ = ["DESIGN_PARAMETERS", "SPEC_KEYS", "design_matrices", "design_spec", "reduced_design_terms"]

#: design parameter -> what it scales (each a dimensionless scale, nominal 1)
DESIGN_PARAMETERS = MappingProxyType({
    "rotor_stiffness": "the rotor's elastic moduli (ring, cheeks, hat)",
    "rotor_mass": "the rotor's densities",
    "backplate_stiffness": "both backplates' Young's modulus",
    "pad_mass": "both pads' densities (lining and backplate)",
    "calliper_mass": "the calliper's mass and rotary inertia (FE calliper: its density)",
    "bracket_mass": "the bracket's mass and rotary inertia (FE bracket: its density)",
    "calliper_stiffness": "the FE calliper's Young's modulus (no part of a rigid calliper)",
    "bracket_stiffness": "the FE bracket's Young's modulus (no part of a rigid bracket)",
    "abutment_stiffness": "the abutment clips' stiffness",
    "shim_stiffness": "the piston and finger springs to the backplates (what a shim softens)",
    "pin_stiffness": "the guide pins' stiffness",
    "mount_stiffness": "the bracket's mount to the knuckle",
    "modal_damping": "the modal damping ratios (Rayleigh: alpha and beta)",
})


_RING_MODULI = tuple(f"rotor.ring_material.{k}" for k in ("E_in_plane", "E_normal", "G_transverse", "G_radial_axial",
                                                          "E_circumferential", "G_in_plane"))

#: design parameter -> the brake-spec quantities it scales (``modal_damping`` also the table of ratios)
SPEC_KEYS = MappingProxyType({
    "rotor_stiffness": (*_RING_MODULI, "rotor.hat_material.E"),
    "rotor_mass": ("rotor.ring_material.density", "rotor.hat_material.density"),
    "backplate_stiffness": ("pads.backplate.E",),
    "pad_mass": ("pads.lining.density", "pads.backplate.density"),
    "calliper_mass": ("calliper.mass", "housing.calliper_material.density"),
    "bracket_mass": ("bracket.mass", "housing.bracket_material.density"),
    "calliper_stiffness": ("housing.calliper_material.E",),
    "bracket_stiffness": ("housing.bracket_material.E",),
    "abutment_stiffness": ("abutment.tangential_stiffness", "abutment.radial_stiffness", "abutment.axial_stiffness"),
    "shim_stiffness": ("calliper.piston_stiffness", "calliper.finger_stiffness"),
    "pin_stiffness": ("calliper.pin_stiffness", "calliper.pin_axial_stiffness"),
    "mount_stiffness": ("bracket.mount_stiffness",),
    "modal_damping": ("damping.rayleigh_alpha", "damping.rayleigh_beta"),
})


def design_spec(spec, scales):
    """The brake spec with the design ``scales`` applied to its quantities (:data:`SPEC_KEYS`).

    Building a model from it is the rebuilt-model counterpart of the scales' matrix parts: the same
    mesh, the scaled moduli, densities, masses, springs and damping, *and* the static preload that
    follows from them.

    Parameters
    ----------
    spec : oracle.fe.BrakeSpec
    scales : mapping of str to float
        Positive scales of :data:`DESIGN_PARAMETERS`.

    Returns
    -------
    oracle.fe.BrakeSpec
    """
    from oracle.fe.spec import BrakeSpec

    scales = {k: float(v) for k, v in scales.items()}
    _check(scales)
    bad = {k: v for k, v in scales.items() if not v > 0}
    if bad:
        raise ValueError(f"design scales must be positive (nominal 1), got {bad}")
    values = {key: spec[key] * s for name, s in scales.items() for key in SPEC_KEYS[name]}
    out = spec.replace(values=values)
    if "modal_damping" in scales:
        ratios = scales["modal_damping"] * out.table("damping.table_ratio")
        tables = {**out.tables, "damping.table_ratio": tuple(ratios)}
        out = BrakeSpec(values=out.values, choices=out.choices, tables=tables, source=out.source, raw=out.raw)
    return out


def _check(names) -> list:
    names = list(names)
    bad = [n for n in names if n not in DESIGN_PARAMETERS]
    if bad:
        raise ValueError(f"unknown design parameter(s) {bad}; expected names from {list(DESIGN_PARAMETERS)}")
    return names


def design_matrices(model, names=None) -> dict:
    """The full-space parts ``{name: (M_j, K_j)}`` each design scale multiplies (free DOFs).

    Parameters
    ----------
    model : oracle.fe.BrakeModel
    names : sequence of str, optional
        Keys of :data:`DESIGN_PARAMETERS` (default all); ``modal_damping`` has no full-space part
        and is left out.

    Returns
    -------
    dict of str -> (csr_matrix or None, csr_matrix or None), each (n_free, n_free)
        :math:`dM/ds` [kg] and :math:`dK/ds` [N/m] at any :math:`s` (the parts are linear in it);
        ``None`` where the scale leaves that matrix alone. A part the model does not have (the
        mount of a free bracket) is a zero matrix.
    """
    from oracle.fe.effects import body_mass, component_block
    from oracle.fe.model import COMPONENTS

    names = _check(DESIGN_PARAMETERS if names is None else names)
    springs = dict(getattr(model, "springs", {}) or {})
    K_el = None
    out = {}
    for name in names:
        if name == "modal_damping":
            continue
        elastic = ("rotor_stiffness", "backplate_stiffness", "calliper_stiffness", "bracket_stiffness")
        if name in elastic and K_el is None:
            K_el = (model.K_fixed - sum(springs.values(), sp.csr_matrix(model.K_fixed.shape))).tocsr()
        if name == "rotor_stiffness":
            out[name] = (None, component_block(model, K_el, COMPONENTS.index("rotor")))
        elif name == "backplate_stiffness":  # the pads' elastic parts are their backplates (linings apart)
            out[name] = (None, (component_block(model, K_el, COMPONENTS.index("inner_pad"))
                                + component_block(model, K_el, COMPONENTS.index("outer_pad"))).tocsr())
        elif name == "rotor_mass":
            out[name] = (component_block(model, model.M, COMPONENTS.index("rotor")), None)
        elif name == "pad_mass":
            out[name] = ((component_block(model, model.M, COMPONENTS.index("inner_pad"))
                          + component_block(model, model.M, COMPONENTS.index("outer_pad"))).tocsr(), None)
        elif name in ("calliper_mass", "bracket_mass"):
            body = name.split("_")[0]
            out[name] = (body_mass(model, body), None)
        elif name in ("calliper_stiffness", "bracket_stiffness"):  # zero for a rigid body (no elastic part)
            out[name] = (None, component_block(model, K_el, COMPONENTS.index(name.split("_")[0])))
        else:
            family = {"abutment_stiffness": "abutment", "shim_stiffness": "piston_finger",
                      "pin_stiffness": "pins", "mount_stiffness": "mount"}[name]
            out[name] = (None, sp.csr_matrix(springs.get(family, sp.csr_matrix(model.K_fixed.shape))))
    return out


def _project(T, A, block: int = 256) -> np.ndarray:
    """:math:`T^T A T` of a sparse ``A``, through the rows ``A`` touches only, ``block`` columns of
    ``T`` at a time (an out-of-core basis is read once, in its rows that matter)."""
    A = sp.csr_matrix(A)
    rows = np.flatnonzero(np.diff(A.indptr))
    N = T.shape[1]
    out = np.zeros((N, N))
    if not rows.size:
        return out
    Tr = np.asarray(T[rows])
    B = A[rows][:, rows]
    for a in range(0, N, block):
        out[:, a:a + block] = Tr.T @ (B @ Tr[:, a:a + block])
    return 0.5 * (out + out.T)


def reduced_design_terms(model, T, names) -> dict:
    """``{name: (M_j, K_j)}`` of :func:`design_matrices` on the basis ``T`` (dense, ``T^T A T``).

    Parameters
    ----------
    model : oracle.fe.BrakeModel
    T : ndarray, shape (n_free, N)
        The static basis (``StaticBasis.T``).
    names : sequence of str

    Returns
    -------
    dict of str -> (ndarray or None, ndarray or None), each (N, N)
    """
    return {name: tuple(None if A is None else _project(T, A) for A in parts)
            for name, parts in design_matrices(model, names).items()}

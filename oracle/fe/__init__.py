"""The FE disc-brake oracle: swept-hex model from a spec, rough-lining contact, friction CEA.

Pipeline, one module per step:

* :mod:`~oracle.fe.spec` / :mod:`~oracle.fe.units` — the model spec (TOML with units; the default
  ``default_brake.toml`` beside this file);
* :mod:`~oracle.fe.mesh` / :mod:`~oracle.fe.geometry` — structured swept 27-node hexahedra of
  rotor (ring, hat, flange) and pads (lining, backplate), conforming at the contact faces;
* :mod:`~oracle.fe.materials` / :mod:`~oracle.fe.assembly` — Voigt matrices and the vectorised
  stiffness/mass kernel;
* :mod:`~oracle.fe.model` — the fixed-topology model (DOF map, springs, pairs, lining parts);
* :mod:`~oracle.fe.contact` — static penalty contact with roughness gaps;
* :mod:`~oracle.fe.coupling` / :mod:`~oracle.fe.damping` — ``K_c``, ``K_f``, ``C_f``, damping;
* :mod:`~oracle.fe.realisation` — one CEA per realisation (:func:`evaluate`);
* :mod:`~oracle.fe.service` — spec-level entry points (:func:`model_cea`, :func:`model_info`).
"""

from oracle.fe.contact import ContactNotConverged, ContactState, solve_contact
from oracle.fe.model import COMPONENTS, ENERGY_GROUPS, BrakeModel, build_model
from oracle.fe.realisation import PARAMETERS, evaluate, realisation_matrices
from oracle.fe.service import export_model, export_modes_vtu, model_cea, model_info
from oracle.fe.spec import BrakeSpec, default_spec_path, load_spec

__all__ = [
    "BrakeSpec",
    "load_spec",
    "default_spec_path",
    "BrakeModel",
    "build_model",
    "COMPONENTS",
    "ENERGY_GROUPS",
    "ContactState",
    "ContactNotConverged",
    "solve_contact",
    "PARAMETERS",
    "evaluate",
    "realisation_matrices",
    "model_cea",
    "model_info",
    "export_model",
    "export_modes_vtu",
]

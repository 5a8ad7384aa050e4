"""Lumped verification models that go through the same CEA code as the FE oracle.

* :mod:`.hoffmann` — Hoffmann's 2-dof mode-coupling model and its closed-form onsets;
* :mod:`.oscillator_grid` — a grid of friction oscillators on a sliding plate (after Zhang et al.);
* :mod:`.onset` — critical friction coefficient of any such model by bisection with the dense CEA;
* :mod:`.annular_plate` — a Kirchhoff annular rotor plate on a spring hat with one pad (Ritz
  matrices, effect matrices, modes and harmonic labels), the cheap test model of calibration.
"""

from oracle.lumped.annular_plate import (
    AnnularPlate,
    PlateCondition,
    PlateMatrices,
    harmonic_labels,
    plate_matrices,
    plate_modes,
    sector_stiffness,
    stiffness_and_mass,
)
from oracle.lumped.hoffmann import (
    hoffmann_char_poly,
    hoffmann_onset,
    hoffmann_onset_equal_damping,
    hoffmann_onset_undamped,
    hoffmann_qep,
)
from oracle.lumped.onset import ONSET_UNSTABLE_TOL, critical_friction_by_cea, is_unstable
from oracle.lumped.oscillator_grid import (
    OscillatorGrid,
    grid_dofs,
    grid_hoffmann_blocks,
    grid_laplacian,
    oscillator_grid_qep,
)

__all__ = [
    "hoffmann_qep",
    "hoffmann_char_poly",
    "hoffmann_onset",
    "hoffmann_onset_undamped",
    "hoffmann_onset_equal_damping",
    "critical_friction_by_cea",
    "is_unstable",
    "ONSET_UNSTABLE_TOL",
    "OscillatorGrid",
    "oscillator_grid_qep",
    "grid_laplacian",
    "grid_hoffmann_blocks",
    "grid_dofs",
    "AnnularPlate",
    "PlateCondition",
    "PlateMatrices",
    "plate_matrices",
    "stiffness_and_mass",
    "plate_modes",
    "harmonic_labels",
    "sector_stiffness",
]

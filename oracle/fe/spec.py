"""Brake model specs: a TOML file of quantities with units, read into SI floats.

The schema (:data:`SCHEMA`) names every field of every section with its SI dimension; unknown or
missing fields are errors. Choices (strings) and tables (arrays) have their own small schemas. The
default spec, ``default_brake.toml`` beside this module, documents every dimension.

A :class:`BrakeSpec` is flat and frozen: ``spec["rotor.outer_radius"]`` is a float in metres,
``spec.choice("rotor.mounting")`` a string, ``spec.table("damping.table_frequency")`` an array.
"""

from __future__ import annotations

import hashlib
import json
import re
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Mapping

import numpy as np

from oracle.fe.units import quantity

__all__ = ["BrakeSpec", "load_spec", "default_spec_path", "SCHEMA", "LEVELS", "CHOICES", "OPTIONAL_CHOICES",
           "HOUSING_DEFAULTS", "HOUSING_MATERIAL_NAMES", "HOUSING_PRESETS", "set_toml_key"]

LEVELS = ("coarse", "default", "fine")

#: the FE calliper's and bracket's material presets (``calliper.material``, ``bracket.material``):
#: typical handbook values [kg/m^3, Pa, -] of ductile cast iron EN-GJS-450 (calliper housings and
#: brackets of passenger cars and SUVs) and the cast aluminium alloy A356-T6 (light callipers).
#: A preset fills ``housing.<part>_material.density``, ``.E`` and ``.nu`` where the spec does not
#: give them (so a spec may name a preset and change one value).
HOUSING_PRESETS: dict[str, dict[str, float]] = {
    "cast_iron": {"density": 7100.0, "E": 169e9, "nu": 0.275},
    "aluminium": {"density": 2685.0, "E": 72.4e9, "nu": 0.33},
}
HOUSING_MATERIAL_NAMES = tuple(HOUSING_PRESETS)
#: the FE parts whose material a preset fills
HOUSING_PARTS = ("calliper", "bracket")


def _housing_material_keys(part: str) -> tuple:
    return tuple(f"housing.{part}_material.{q}" for q in ("density", "E", "nu"))

#: the FE calliper's and bracket's dimensions [m] (``[housing]``, used when ``calliper.model = "fe"``)
#: and their defaults; :class:`oracle.fe.housing.HousingDims` documents each. They fix the mesh, so
#: they are part of :meth:`BrakeSpec.topology_key`.
HOUSING_DEFAULTS: dict[str, float] = {
    "radial_clearance": 0.003, "bridge_thickness": 0.014, "housing_thickness": 0.028, "finger_thickness": 0.014,
    "finger_inner_radius": 0.125, "side_arc": 0.025, "tie_bar_depth": 0.014,
}

#: section -> field -> SI dimension
SCHEMA: dict[str, dict[str, str]] = {
    "rotor": {
        "outer_radius": "m", "ring_inner_radius": "m", "ring_thickness": "m",
        "hat_wall_thickness": "m", "hat_height": "m", "flange_thickness": "m",
        "hub_radius": "m", "bolt_circle_radius": "m", "hub_stiffness": "N/m",
    },
    "rotor.ring_material": {
        "density": "kg/m^3", "E_in_plane": "Pa", "E_normal": "Pa", "G_transverse": "Pa",
        "nu_in_plane": "1", "nu_normal": "1",
    },
    "rotor.hat_material": {"density": "kg/m^3", "E": "Pa", "nu": "1"},
    "pads": {
        "inner_radius": "m", "outer_radius": "m", "arc": "rad", "centre_angle": "rad",
        "ear_arc": "rad", "lining_thickness": "m", "backplate_thickness": "m",
    },
    "pads.lining": {"density": "kg/m^3", "E_x": "Pa", "E_z": "Pa", "G_xz": "Pa", "nu_xy": "1", "nu_zx": "1"},
    "pads.backplate": {"density": "kg/m^3", "E": "Pa", "nu": "1"},
    "abutment": {"tangential_stiffness": "N/m", "radial_stiffness": "N/m", "axial_stiffness": "N/m"},
    # lumped rigid bodies (6 DOFs each, see oracle.fe.model): mass, radii of gyration about the
    # body's reference point along the radial / tangential / axial axes at the pads' centre angle
    # (rotary inertia = mass * radius^2), and where their springs attach
    "calliper": {"mass": "kg", "gyration_radius_radial": "m", "gyration_radius_tangential": "m",
                 "gyration_radius_axial": "m", "piston_stiffness": "N/m", "finger_stiffness": "N/m",
                 "pin_stiffness": "N/m", "pin_axial_stiffness": "N/m", "pin_spacing": "m"},
    "bracket": {"mass": "kg", "gyration_radius_radial": "m", "gyration_radius_tangential": "m",
                "gyration_radius_axial": "m", "mount_stiffness": "N/m", "mount_lever": "m"},
    "contact": {"stiffness_per_area": "N/m^3", "max_iterations": "1"},
    "operating": {"pressure": "Pa", "vehicle_speed": "m/s", "rolling_radius": "m", "rotation_sign": "1"},
    "friction": {"mu_c": "1", "mu_s": "1", "mu_k": "1", "v_s": "m/s",
                 "sigma0": "1/m", "sigma1": "s/m", "sigma2": "s/m"},
    "damping": {"rayleigh_alpha": "1/s", "rayleigh_beta": "s"},
    "cea": {"fmin": "Hz", "fmax": "Hz", "cutoff_factor": "1", "shift": "Hz"},
    "mesh.coarse": {"n_theta": "1", "h_radial": "m", "h_axial": "m"},
    "mesh.default": {"n_theta": "1", "h_radial": "m", "h_axial": "m"},
    "mesh.fine": {"n_theta": "1", "h_radial": "m", "h_axial": "m"},
}

#: string fields and their allowed values
CHOICES: dict[str, tuple[str, ...]] = {
    "mesh.level": LEVELS,
    "rotor.mounting": ("bolt_circle", "hub_spring", "free"),
    "bracket.mounting": ("grounded", "free"),
    "friction.law": ("coulomb", "velocity", "lugre"),
    "damping.model": ("modal_table", "rayleigh", "none"),
    "calliper.model": ("rigid", "fe"),
    "calliper.material": HOUSING_MATERIAL_NAMES,
    "bracket.material": HOUSING_MATERIAL_NAMES,
}

#: optional string fields and their defaults. ``calliper.model``: ``"rigid"`` (the calliper and the
#: bracket are the lumped rigid bodies of :mod:`oracle.fe.model`, 6 DOFs each) or ``"fe"`` (both are
#: finite-element parts, :mod:`oracle.fe.housing`, of ``calliper.material`` and ``bracket.material``
#: with the dimensions of ``[housing]``; the rigid bodies' masses and radii of gyration are then
#: unused). The choices are part of :meth:`BrakeSpec.topology_key`.
OPTIONAL_CHOICES: dict[str, str] = {"calliper.model": "rigid", "calliper.material": "cast_iron",
                                    "bracket.material": "cast_iron"}

#: optional fields and their defaults (SI); the unit of each is in :data:`OPTIONAL_UNITS`.
#: ``mesh.<level>.start_modes``: was the first ARPACK request of the nominal real-mode growth; the
#: nominal modes now come from block Lanczos (:mod:`oracle.cea.block_modes`), which needs no
#: request, so it is read (specs that set it stay valid) and ignored. A solver setting: it is not
#: part of :meth:`BrakeSpec.topology_key`.
#: ``rotor.cheek_thickness``: thickness of each solid cheek of a ventilated friction ring. At 0
#: (the default) the ring is one homogenised solid of ``rotor.ring_material``; above 0 the ring is
#: three layers through its thickness: two cheeks of ``rotor.hat_material`` (the rotor is one
#: casting) on the two friction faces and, between them, the vane layer of ``rotor.ring_material``.
#: It fixes the mesh, so unlike ``start_modes`` it is part of the topology key.
#: ``rotor.ring_material.E_circumferential``, ``.G_radial_axial``, ``.G_in_plane``: with all three at
#: 0 (the default) ``ring_material`` is transversely isotropic about the rotor axis (``E_in_plane``
#: radially and circumferentially, ``G_transverse`` in both the r-z and theta-z planes). Any of them
#: above 0 makes it orthotropic in (r, theta, z), as radial vanes are: ``E_in_plane`` is then the
#: radial modulus, ``E_circumferential`` the circumferential one, ``G_transverse`` the theta-z shear
#: (across the vanes), ``G_radial_axial`` the r-z shear (in the vanes' plane), ``G_in_plane`` the
#: r-theta shear; one left at 0 takes its transversely isotropic value. Material values are not
#: part of the topology key.
RING_ORTHOTROPY = ("rotor.ring_material.E_circumferential", "rotor.ring_material.G_radial_axial",
                   "rotor.ring_material.G_in_plane")
OPTIONAL: dict[str, float] = {**{f"mesh.{lv}.start_modes": 40.0 for lv in LEVELS}, "rotor.cheek_thickness": 0.0,
                              **{k: 0.0 for k in RING_ORTHOTROPY},
                              **{f"housing.{k}": v for k, v in HOUSING_DEFAULTS.items()}}
OPTIONAL_UNITS: dict[str, str] = {**{f"mesh.{lv}.start_modes": "1" for lv in LEVELS}, "rotor.cheek_thickness": "m",
                                  **{k: "Pa" for k in RING_ORTHOTROPY},
                                  **{f"housing.{k}": "m" for k in HOUSING_DEFAULTS},
                                  **{k: u for p in HOUSING_PARTS
                                     for k, u in zip(_housing_material_keys(p), ("kg/m^3", "Pa", "1"), strict=True)}}
#: optional solver settings: left out of the topology key
SOLVER_SETTINGS = frozenset(f"mesh.{lv}.start_modes" for lv in LEVELS)

#: array fields and their SI dimension
TABLES: dict[str, str] = {"damping.table_frequency": "Hz", "damping.table_ratio": "1"}


def default_spec_path() -> Path:
    """Path of the default spec shipped with the package (``oracle/fe/default_brake.toml``)."""
    return Path(str(resources.files("oracle.fe").joinpath("default_brake.toml")))


def _flatten(doc: Mapping, prefix: str = "") -> dict:
    out = {}
    for k, v in doc.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


@dataclass(frozen=True)
class BrakeSpec:
    """A validated brake model spec in SI units.

    Attributes
    ----------
    values : dict of str -> float
        ``"section.field"`` -> SI value, for every field of :data:`SCHEMA`.
    choices : dict of str -> str
        The string fields of :data:`CHOICES`.
    tables : dict of str -> tuple of float
        The array fields of :data:`TABLES`, SI.
    source : str
        Where the spec came from (path or ``"<dict>"``).
    """

    values: Mapping[str, float]
    choices: Mapping[str, str]
    tables: Mapping[str, tuple]
    source: str = "<dict>"
    raw: Mapping = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        expected = {f"{s}.{f}" for s, fields in SCHEMA.items() for f in fields}
        missing = sorted(expected - set(self.values))
        if missing:
            raise ValueError(f"spec {self.source} lacks fields: {', '.join(missing)}")
        for key in RING_ORTHOTROPY:
            if self.values.get(key, 0.0) < 0:
                raise ValueError(f"spec {self.source}: {key} must be at least 0 Pa (0: the transversely isotropic "
                                 f"value), got {self.values[key]:g} Pa")
        object.__setattr__(self, "choices", {**OPTIONAL_CHOICES, **dict(self.choices)})
        if all(self.choices.get(f"{p}.material") in HOUSING_PRESETS for p in HOUSING_PARTS):
            vals = dict(self.values)
            for part in HOUSING_PARTS:
                preset = HOUSING_PRESETS[self.choices[f"{part}.material"]]
                for key in _housing_material_keys(part):
                    vals.setdefault(key, preset[key.rsplit(".", 1)[1]])
            object.__setattr__(self, "values", vals)
        for key, allowed in CHOICES.items():
            if self.choices.get(key) not in allowed:
                raise ValueError(f"spec {self.source}: {key} must be one of {allowed}, got {self.choices.get(key)!r}")
        for key in TABLES:
            if key not in self.tables:
                raise ValueError(f"spec {self.source} lacks the table {key}")
        object.__setattr__(self, "values", dict(self.values))
        object.__setattr__(self, "choices", dict(self.choices))
        object.__setattr__(self, "tables", {k: tuple(float(x) for x in v) for k, v in self.tables.items()})

    def __getitem__(self, key: str) -> float:
        try:
            return self.values[key]
        except KeyError:
            raise KeyError(f"no quantity {key!r} in the spec; known: {', '.join(sorted(self.values))}") from None

    def choice(self, key: str) -> str:
        return self.choices[key]

    def table(self, key: str) -> np.ndarray:
        return np.asarray(self.tables[key], float)

    @property
    def level(self) -> str:
        """Mesh refinement level, one of :data:`LEVELS`."""
        return self.choices["mesh.level"]

    def mesh_params(self) -> dict:
        """``n_theta``, ``h_radial`` [m], ``h_axial`` [m] and ``start_modes`` of the current level."""
        lv = self.level
        return {
            "start_modes": int(round(self[f"mesh.{lv}.start_modes"])),
            "n_theta": int(round(self[f"mesh.{lv}.n_theta"])),
            "h_radial": self[f"mesh.{lv}.h_radial"],
            "h_axial": self[f"mesh.{lv}.h_axial"],
        }

    def replace(self, *, level: str | None = None, values: Mapping[str, float] | None = None,
                choices: Mapping[str, str] | None = None) -> "BrakeSpec":
        """Copy with some SI values, choices or the mesh level replaced (keys must exist)."""
        vals = dict(self.values)
        for k, v in (values or {}).items():
            if k not in vals:
                raise KeyError(f"cannot set unknown quantity {k!r}")
            vals[k] = float(v)
        ch = dict(self.choices)
        for k, v in (choices or {}).items():
            if k not in ch:
                raise KeyError(f"cannot set unknown choice {k!r}")
            ch[k] = v
        for part in HOUSING_PARTS:  # a new preset refills its part's material, unless given here
            if ch[f"{part}.material"] != self.choices[f"{part}.material"]:
                for key in _housing_material_keys(part):
                    if key not in (values or {}):
                        vals.pop(key, None)
        if level is not None:
            ch["mesh.level"] = level
        return BrakeSpec(values=vals, choices=ch, tables=self.tables, source=self.source, raw=self.raw)

    def topology_key(self) -> str:
        """Hash of everything that fixes the mesh and DOFs (geometry, mesh level, the choices but the
        materials, and with ``calliper.model = "fe"`` the ``[housing]`` dimensions)."""
        parts = ("rotor.", "pads.", "mesh.", "housing.") if self.choices["calliper.model"] == "fe" else (
            "rotor.", "pads.", "mesh.")
        keys = sorted(k for k in self.values
                      if k.startswith(parts) and "material" not in k
                      and not k.startswith("pads.lining") and not k.startswith("pads.backplate")
                      and k not in SOLVER_SETTINGS)
        choices = {k: v for k, v in self.choices.items() if not k.endswith(".material")}
        payload = json.dumps({"v": [(k, self.values[k]) for k in keys], "c": choices}, sort_keys=True)
        return hashlib.sha256(payload.encode()).hexdigest()[:16]


def _from_document(doc: Mapping, source: str) -> BrakeSpec:
    flat = _flatten(doc)
    values, choices, tables = {}, {}, {}
    known = {f"{s}.{f}": d for s, fields in SCHEMA.items() for f, d in fields.items()}
    known.update(OPTIONAL_UNITS)
    for key, v in flat.items():
        if key in known:
            values[key] = quantity(v, known[key], key)
        elif key in CHOICES:
            choices[key] = v
        elif key in TABLES:
            if not isinstance(v, list):
                raise ValueError(f"{key} must be an array, got {v!r}")
            tables[key] = [quantity(x, TABLES[key], key) for x in v]
        else:
            raise ValueError(f"spec {source}: unknown field {key!r}")
    for key, default in OPTIONAL.items():
        values.setdefault(key, default)
    for key in SOLVER_SETTINGS:
        if values[key] < 1:
            raise ValueError(f"spec {source}: {key} must be at least 1, got {values[key]:g}")
    if values["rotor.cheek_thickness"] < 0:
        raise ValueError(f"spec {source}: rotor.cheek_thickness must be at least 0 m, "
                         f"got {values['rotor.cheek_thickness']:g} m")
    return BrakeSpec(values=values, choices=choices, tables=tables, source=source, raw=doc)


def set_toml_key(text: str, section: str, key: str, value: str) -> str:
    """``key = value`` in ``[section]`` of a brake spec's TOML text (the line's trailing comment kept),
    for the shipped variants generated from ``default_brake.toml``.

    Raises
    ------
    ValueError
        Where the section or the key is not in the text.
    """
    m = re.search(rf"^\[{re.escape(section)}\][^\n]*$(.*?)(?=^\[|\Z)", text, flags=re.M | re.S)
    if m is None:
        raise ValueError(f"no [{section}] section in the brake spec")
    body, n = re.subn(rf"^({re.escape(key)}\s*=\s*)(\"[^\"]*\"|[^#\n]*?)(\s*(#.*)?)$",
                      lambda g: g.group(1) + value + g.group(3), m.group(1), count=1, flags=re.M)
    if n != 1:
        raise ValueError(f"no {key} in [{section}] of the brake spec")
    return text[:m.start(1)] + body + text[m.end(1):]


def load_spec(path=None, *, level: str | None = None) -> BrakeSpec:
    """Read a brake spec.

    Parameters
    ----------
    path : str or Path, optional
        TOML file; default :func:`default_spec_path`.
    level : {"coarse", "default", "fine"}, optional
        Override the mesh level of the file.

    Returns
    -------
    BrakeSpec
    """
    p = Path(path) if path is not None else default_spec_path()
    if not p.is_file():
        raise FileNotFoundError(f"brake spec {p} does not exist")
    with open(p, "rb") as fh:
        doc = tomllib.load(fh)
    spec = _from_document(doc, str(p))
    return spec if level is None else spec.replace(level=level)

"""The FE brake's unknown geometry and component moduli as declared calibration parameters.

The paper does not publish its brake's dimensions; ``oracle/fe/default_brake.toml`` holds ours, a
choice sized from catalogue-type dimensions of a mid-size SUV front brake. This module makes the
quantities that decide the rotor modes declared parameters with bounds taken from typical
passenger-car and SUV ventilated front discs, and maps a parameter point onto a
:class:`~oracle.fe.spec.BrakeSpec` (each point is a new mesh: geometry cannot be a matrix
modification, so a calibration over it goes through a surrogate of DOE runs,
:mod:`uqbrake.calibration.surrogate_model`).

==========================  ================================  =====================================
parameter                   spec quantities set               bounds and why
==========================  ================================  =====================================
``ring_outer_radius``       ``rotor.outer_radius``;           150-172 mm: 300-344 mm discs, the
                            ``pads.outer_radius`` keeps its   span of mid-size SUV front discs
                            nominal 4 mm inset
``ring_inner_radius``       ``rotor.ring_inner_radius``;      92-108 mm: friction-ring widths of
                            ``pads.inner_radius`` keeps its   45-80 mm
                            nominal 6 mm offset
``cheek_thickness``         ``rotor.cheek_thickness``         6-11 mm: cast cheeks of vented discs
``vane_height``             ``rotor.ring_thickness`` =        8-16 mm: vane channels of 22-38 mm
                            2 cheeks + vane height            thick discs
``hat_offset``              ``rotor.hat_height`` =            12-32 mm: hat height above the
                            ring thickness + offset           outboard friction face
``hat_wall_thickness``      ``rotor.hat_wall_thickness``      4-9 mm: cast hat walls
``clamp_radius``            ``rotor.bolt_circle_radius``      60-80 mm: the clamped circle of the
                                                              hat flange, between the hub face's
                                                              edge and the 69.85 mm wheel-bolt circle
``iron_modulus``            ``rotor.hat_material.E``; the     90-135 GPa: grey cast irons of brake
                            vane layer's moduli in            grades (EN-GJL-150 to -250, high-carbon)
                            proportion
``vane_stiffness_scale``    every modulus of the vane layer   0.5-2: the layer's homogenised moduli
                            (factor)                          are estimates (solidity, vane bending)
``E_z``                     ``pads.lining.E_z``               1.5-6 GPa about the paper's 2.99 GPa
==========================  ================================  =====================================

Iron density is not a parameter: grey iron's density is known to about 2 % while its modulus
spans 30 %, and the rotor frequencies depend on their ratio.
"""

from __future__ import annotations

from typing import Mapping

from uqbrake.calibration.model import Parameter

__all__ = ["geometry_parameters", "geometry_spec", "design_points", "labelled_modes", "brake_toml", "calibrated_values",
           "VANE_MODULI"]

#: moduli of the vane layer (``rotor.ring_material``) that scale with the iron modulus and the vane factor
VANE_MODULI = ("E_in_plane", "E_normal", "G_transverse", "G_radial_axial", "E_circumferential", "G_in_plane")

_PAD_OUTER_INSET = 0.004  # [m] rotor outer radius - pad outer radius (nominal spec)
_PAD_INNER_OFFSET = 0.006  # [m] pad inner radius - ring inner radius (nominal spec)


def geometry_parameters(spec) -> tuple:
    """The declared parameters (module table) with the spec's values as nominal, tuple of :class:`Parameter`.

    Parameters
    ----------
    spec : BrakeSpec
        The nominal brake (its values must lie inside the bounds).
    """
    s = spec
    t_c = s["rotor.cheek_thickness"]
    vane = s["rotor.ring_thickness"] - 2.0 * t_c
    offset = s["rotor.hat_height"] - s["rotor.ring_thickness"]
    return (
        Parameter("ring_outer_radius", s["rotor.outer_radius"], 0.150, 0.172, "linear", "m",
                  "friction-ring outer radius"),
        Parameter("ring_inner_radius", s["rotor.ring_inner_radius"], 0.092, 0.108, "linear", "m",
                  "friction-ring inner radius"),
        Parameter("cheek_thickness", t_c, 0.006, 0.011, "linear", "m", "each cheek of the ventilated ring"),
        Parameter("vane_height", vane, 0.008, 0.016, "linear", "m", "vane layer between the cheeks"),
        Parameter("hat_offset", offset, 0.012, 0.032, "linear", "m", "hat height above the outboard friction face"),
        Parameter("hat_wall_thickness", s["rotor.hat_wall_thickness"], 0.004, 0.009, "linear", "m", "hat wall"),
        Parameter("clamp_radius", s["rotor.bolt_circle_radius"], 0.060, 0.080, "linear", "m",
                  "radius of the clamped circle on the hat flange"),
        Parameter("iron_modulus", s["rotor.hat_material.E"], 90e9, 135e9, "log", "Pa", "grey cast iron modulus"),
        Parameter("vane_stiffness_scale", 1.0, 0.5, 2.0, "log", "-", "factor on the vane layer's moduli"),
        Parameter("E_z", s["pads.lining.E_z"], 1.5e9, 6.0e9, "log", "Pa", "lining normal modulus"),
    )


def geometry_spec(spec, theta: Mapping[str, float]):
    """The brake of ``spec`` with the parameters of ``theta`` set (others nominal), a new BrakeSpec.

    Parameters
    ----------
    spec : BrakeSpec
        The nominal brake.
    theta : mapping of str to float
        Any subset of :func:`geometry_parameters`' names, in their units.

    Returns
    -------
    BrakeSpec
    """
    params = {p.name: p for p in geometry_parameters(spec)}
    unknown = sorted(set(theta) - set(params))
    if unknown:
        raise KeyError(f"unknown geometry parameter(s) {unknown}; known: {sorted(params)}")
    t = {name: float(theta.get(name, p.nominal)) for name, p in params.items()}
    ring = 2.0 * t["cheek_thickness"] + t["vane_height"]
    E0 = spec["rotor.hat_material.E"]
    vane_factor = t["iron_modulus"] / E0 * t["vane_stiffness_scale"]
    values = {
        "rotor.outer_radius": t["ring_outer_radius"],
        "pads.outer_radius": t["ring_outer_radius"] - _PAD_OUTER_INSET,
        "rotor.ring_inner_radius": t["ring_inner_radius"],
        "pads.inner_radius": t["ring_inner_radius"] + _PAD_INNER_OFFSET,
        "rotor.cheek_thickness": t["cheek_thickness"],
        "rotor.ring_thickness": ring,
        "rotor.hat_height": ring + t["hat_offset"],
        "rotor.hat_wall_thickness": t["hat_wall_thickness"],
        "rotor.bolt_circle_radius": t["clamp_radius"],
        "rotor.hat_material.E": t["iron_modulus"],
        "pads.lining.E_z": t["E_z"],
    }
    for k in VANE_MODULI:
        values[f"rotor.ring_material.{k}"] = spec[f"rotor.ring_material.{k}"] * vane_factor
    return spec.replace(values=values)


def design_points(parameters, n: int, rng) -> list:
    """A Latin hypercube of ``n`` points over the parameters' bounds (log-uniform on log scales).

    Parameters
    ----------
    parameters : sequence of Parameter
    n : int
        Number of points.
    rng : numpy.random.Generator

    Returns
    -------
    list of dict
        ``{name: value}`` per point, in the parameters' units.
    """
    import numpy as np
    from scipy.stats import qmc

    if n < 1:
        raise ValueError(f"need at least one design point, got n = {n}")
    U = qmc.LatinHypercube(d=len(parameters), optimization="random-cd", rng=rng).random(n)
    out = []
    for u in U:
        point = {}
        for p, ui in zip(parameters, u, strict=True):
            if p.scale == "log":
                point[p.name] = float(np.exp(np.log(p.lower) + ui * (np.log(p.upper) - np.log(p.lower))))
            else:
                point[p.name] = float(p.lower + ui * (p.upper - p.lower))
        out.append(point)
    return out


def labelled_modes(spec, *, n_modes: int = 90, fmax_hz: float = 10_500.0) -> dict:
    """Real modes of the assembled brake at rest with their labels (one mesh, one sparse eigensolve).

    Parameters
    ----------
    spec : BrakeSpec
        The brake, mesh level included.
    n_modes : int
        Real modes computed.
    fmax_hz : float [Hz]
        Modes above are dropped.

    Returns
    -------
    dict
        ``freq_hz`` (list of float, ascending [Hz]), ``labels`` (``"(m,n)"`` for rotor modes, the
        dominant group's name and rank otherwise), ``components``, ``n_dof``.
    """
    from uqbrake.calibration.fe_adapter import FEBrakeCalibrationModel

    model = FEBrakeCalibrationModel(spec, level=None, n_modes=n_modes, fmax_hz=fmax_hz, basis="full")
    pred = model({})
    return {"freq_hz": [float(f) for f in pred.freq_hz], "labels": list(pred.labels),
            "components": list(pred.components), "n_dof": int(model.model.n_dof)}


def calibrated_values(spec, theta: Mapping[str, float]) -> dict:
    """The spec quantities (dotted keys, SI) that :func:`geometry_spec` changes at ``theta``, dict."""
    new = geometry_spec(spec, theta)
    return {k: new[k] for k in new.values if new[k] != spec[k]}


def brake_toml(text: str, values: Mapping[str, float]) -> str:
    """A brake spec document with some quantities replaced, comments and layout kept.

    Parameters
    ----------
    text : str
        A brake spec TOML document (``oracle/fe/default_brake.toml``).
    values : mapping of str to float
        Dotted keys (``"rotor.outer_radius"``) and their SI values; lengths are written in mm and
        moduli in GPa (6 significant digits), every key must be set in ``text``.

    Returns
    -------
    str
    """
    import re

    from oracle.fe.units import quantity

    left = dict(values)
    out, section = [], ""
    for line in text.splitlines(keepends=True):
        head = re.match(r"\s*\[([A-Za-z0-9_.]+)\]", line)
        if head:
            section = head.group(1)
        m = re.match(r'(\s*)([A-Za-z0-9_]+)(\s*=\s*)("[^"]*"|[-+0-9.eE]+)(.*)', line, flags=re.S)
        key = f"{section}.{m.group(2)}" if m else None
        if key in left:
            old = m.group(4).strip('"')
            unit = old.split()[-1] if " " in old else ""
            v = left.pop(key)
            if unit in ("mm", "m", "cm"):
                new = f'"{v * 1e3:.6g} mm"'
            elif unit in ("Pa", "kPa", "MPa", "GPa"):
                new = f'"{v / 1e9:.6g} GPa"'
            else:
                raise ValueError(f"{key} = {m.group(4)}: expected a length or a modulus with its unit")
            quantity(new.strip('"'), "m" if unit.endswith("m") and unit != "Pa" else "Pa", key)
            line = f"{m.group(1)}{m.group(2)}{m.group(3)}{new}{m.group(5)}"
        out.append(line)
    if left:
        raise KeyError(f"quantities {sorted(left)} are not set in the document")
    return "".join(out)

"""Quantities with units in model specs: ``"161 mm"``, ``"2.99 GPa"``, ``"10 km/h"``.

A spec value is either a plain number (dimensionless only) or a string ``"<number> <unit>"``.
:func:`quantity` converts it to SI and checks that its dimension is the one the field expects,
so ``ring_thickness = "30 MPa"`` fails with a message naming the field.
"""

from __future__ import annotations

import math

__all__ = ["quantity", "UNITS"]

#: unit -> (factor to SI, SI dimension)
UNITS: dict[str, tuple[float, str]] = {
    "m": (1.0, "m"),
    "mm": (1e-3, "m"),
    "cm": (1e-2, "m"),
    "um": (1e-6, "m"),
    "Pa": (1.0, "Pa"),
    "kPa": (1e3, "Pa"),
    "MPa": (1e6, "Pa"),
    "GPa": (1e9, "Pa"),
    "bar": (1e5, "Pa"),
    "kg/m^3": (1.0, "kg/m^3"),
    "g/cm^3": (1e3, "kg/m^3"),
    "kg": (1.0, "kg"),
    "g": (1e-3, "kg"),
    "N/m": (1.0, "N/m"),
    "N/mm": (1e3, "N/m"),
    "kN/mm": (1e6, "N/m"),
    "N/m^3": (1.0, "N/m^3"),
    "N/mm^3": (1e9, "N/m^3"),
    "m/s": (1.0, "m/s"),
    "km/h": (1.0 / 3.6, "m/s"),
    "Hz": (1.0, "Hz"),
    "kHz": (1e3, "Hz"),
    "rad": (1.0, "rad"),
    "deg": (math.pi / 180.0, "rad"),
    "1/s": (1.0, "1/s"),
    "1/m": (1.0, "1/m"),
    "1/mm": (1e3, "1/m"),
    "1/um": (1e6, "1/m"),
    "s/m": (1.0, "s/m"),
    "s": (1.0, "s"),
}


def quantity(value, dimension: str, name: str = "value") -> float:
    """SI value of a spec entry.

    Parameters
    ----------
    value : float, int or str
        A number (only for ``dimension == "1"``) or ``"<number> <unit>"`` with a unit of
        :data:`UNITS`.
    dimension : str
        Expected SI dimension, e.g. ``"m"``, ``"Pa"``, ``"1"`` (dimensionless).
    name : str
        Field name used in error messages.

    Returns
    -------
    float
        The value in SI units.
    """
    if isinstance(value, bool):
        raise TypeError(f"{name}: expected a quantity, got the boolean {value!r}")
    if isinstance(value, (int, float)):
        if dimension != "1":
            raise ValueError(f"{name}: {value!r} has no unit; expected a string like '{value} <unit>' in {dimension}")
        return float(value)
    if not isinstance(value, str):
        raise TypeError(f"{name}: expected a number or a '<number> <unit>' string, got {type(value).__name__}")
    parts = value.split()
    if len(parts) != 2:
        raise ValueError(f"{name}: cannot read {value!r}; expected '<number> <unit>', e.g. '30 mm'")
    try:
        number = float(parts[0])
    except ValueError:
        raise ValueError(f"{name}: {parts[0]!r} in {value!r} is not a number") from None
    unit = parts[1]
    if unit not in UNITS:
        raise ValueError(f"{name}: unknown unit {unit!r} in {value!r}; known units: {', '.join(UNITS)}")
    factor, dim = UNITS[unit]
    if dim != dimension:
        raise ValueError(f"{name}: {value!r} is in {dim}, expected a quantity in {dimension}")
    return number * factor

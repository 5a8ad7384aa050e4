"""Hoffmann's 2-dof mode-coupling model and its closed-form flutter onsets.

.. math::

    m\\ddot x + c_1\\dot x + k_{11} x + (k_{12} - \\mu k_3)\\,y = 0, \\qquad
    m\\ddot y + c_2\\dot y + k_{21} x + k_{22} y = 0

(Hoffmann, Fischer, Sinou, Gaul, Zeitler 2002, doi:10.1016/S0022-460X(02)01130-0; Hoffmann & Gaul
2003, doi:10.1002/zamm.200310052). ``x`` is tangential, ``y`` normal; :math:`\\mu k_3 y` is the
friction force of a normal contact spring :math:`k_3`. With ``x(t) ~ exp(lambda t)``
the characteristic polynomial is the quartic

.. math::

    \\det(m\\lambda^2 I + \\lambda C + K) = a_4\\lambda^4 + a_3\\lambda^3 + a_2\\lambda^2 + a_1\\lambda + a_0,

    a_4 = m^2,\\; a_3 = m(c_1 + c_2),\\; a_2 = m(k_{11} + k_{22}) + c_1 c_2,\\;
    a_1 = c_1 k_{22} + c_2 k_{11},\\; a_0 = k_{11}k_{22} - k_{21}(k_{12} - \\mu k_3).

*Undamped*: the two frequencies merge and split into :math:`\\sigma \\pm i\\omega` (flutter) where
the discriminant of :math:`m\\lambda^2` vanishes,

.. math:: \\mu_c = \\frac{(k_{11} - k_{22})^2 + 4 k_{12} k_{21}}{4 k_{21} k_3};

just above it :math:`\\sigma \\approx \\sqrt{k_{21}k_3(\\mu - \\mu_c)} / (2\\sqrt{m(k_{11}+k_{22})/2})`,
a square-root growth.

*Damped* (:math:`c_1 + c_2 > 0`): Routh–Hurwitz; ``a_0`` is the only coefficient that depends on
:math:`\\mu` (linearly, increasing when :math:`k_{21}k_3 > 0`), every other Hurwitz condition holds
for positive parameters, and the last Hurwitz determinant
:math:`H_3 = a_3 a_2 a_1 - a_4 a_1^2 - a_3^2 a_0` changes sign at

.. math:: a_0^* = \\frac{a_1 (a_3 a_2 - a_4 a_1)}{a_3^2}, \\qquad
          \\mu^* = \\frac{a_0^* - k_{11}k_{22} + k_{12}k_{21}}{k_{21} k_3}.

Equal damping :math:`c_1 = c_2 = c` gives :math:`\\mu^* = \\mu_c + c^2(k_{11} + k_{22})/(2 m k_{21} k_3)`
(the onset moves up). Unequal damping in the limit :math:`c \\to 0` at fixed ratio gives
:math:`a_0^* \\to r(k_{11} + k_{22} - r)` with :math:`r = (c_1 k_{22} + c_2 k_{11})/(c_1 + c_2)`,
which is below its equal-damping value :math:`(k_{11}+k_{22})^2/4` unless :math:`r` is the mean:
the onset moves *down*, by a finite amount however small the damping (destabilisation paradox).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "hoffmann_qep",
    "hoffmann_char_poly",
    "hoffmann_onset_undamped",
    "hoffmann_onset_equal_damping",
    "hoffmann_onset",
]


def _check(m, k21, k3, c1, c2):
    for name, val in (("m", m), ("k21", k21), ("k3", k3), ("c1", c1), ("c2", c2)):
        if not math.isfinite(val):
            raise ValueError(f"{name} must be finite, got {val}")
    if m <= 0:
        raise ValueError(f"mass m must be > 0, got {m}")
    if c1 < 0 or c2 < 0:
        raise ValueError(f"damping must be >= 0, got c1 = {c1}, c2 = {c2}")
    if k21 * k3 <= 0:
        raise ValueError(
            f"friction destabilises only for k21 * k3 > 0, got k21 = {k21}, k3 = {k3} (product {k21 * k3})"
        )


def hoffmann_qep(
    mu: float,
    *,
    m: float = 1.0,
    k11: float = 1.0,
    k12: float = 0.1,
    k21: float = 0.1,
    k22: float = 1.2,
    k3: float = 1.0,
    c1: float = 0.0,
    c2: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass, damping and stiffness of Hoffmann's model at friction coefficient ``mu``.

    Parameters
    ----------
    mu : float [-]
        Coefficient of friction.
    m : float [kg]
    k11, k12, k21, k22, k3 : float [N/m]
        Structural stiffness entries and contact stiffness.
    c1, c2 : float [N s/m]
        Viscous damping of the ``x`` and ``y`` DOFs.

    Returns
    -------
    M, C, K : ndarray of float, shape (2, 2)
        DOF order ``(x, y)``; ``K = [[k11, k12 - mu k3], [k21, k22]]`` (non-symmetric).
    """
    M = m * np.eye(2)
    C = np.diag([float(c1), float(c2)])
    K = np.array([[k11, k12 - mu * k3], [k21, k22]], dtype=float)
    return M, C, K


def hoffmann_char_poly(mu, *, m=1.0, k11=1.0, k12=0.1, k21=0.1, k22=1.2, k3=1.0, c1=0.0, c2=0.0):
    """Coefficients ``(a4, a3, a2, a1, a0)`` of :math:`\\det(m\\lambda^2 I + \\lambda C + K)` (highest first)."""
    return (
        m * m,
        m * (c1 + c2),
        m * (k11 + k22) + c1 * c2,
        c1 * k22 + c2 * k11,
        k11 * k22 - k21 * (k12 - mu * k3),
    )


def hoffmann_onset_undamped(*, k11=1.0, k12=0.1, k21=0.1, k22=1.2, k3=1.0) -> float:
    """Undamped flutter onset :math:`\\mu_c = ((k_{11}-k_{22})^2 + 4k_{12}k_{21})/(4k_{21}k_3)` [-]."""
    _check(1.0, k21, k3, 0.0, 0.0)
    return ((k11 - k22) ** 2 + 4 * k12 * k21) / (4 * k21 * k3)


def hoffmann_onset_equal_damping(c: float, *, m=1.0, k11=1.0, k12=0.1, k21=0.1, k22=1.2, k3=1.0) -> float:
    """Onset with :math:`C = cI`: :math:`\\mu_c + c^2(k_{11}+k_{22})/(2 m k_{21} k_3)` [-]."""
    _check(m, k21, k3, c, c)
    return hoffmann_onset_undamped(k11=k11, k12=k12, k21=k21, k22=k22, k3=k3) + c * c * (k11 + k22) / (
        2 * m * k21 * k3
    )


def hoffmann_onset(*, m=1.0, k11=1.0, k12=0.1, k21=0.1, k22=1.2, k3=1.0, c1=0.0, c2=0.0) -> float:
    """Flutter onset :math:`\\mu^*` for diagonal damping ``diag(c1, c2)`` (Routh–Hurwitz) [-].

    Stable for :math:`\\mu < \\mu^*`, unstable above (for positive stiffnesses and ``k21 k3 > 0``).
    ``c1 = c2 = 0`` returns the undamped :func:`hoffmann_onset_undamped`; note that the damped value
    does not tend to it as unequal damping tends to zero (destabilisation paradox).
    """
    _check(m, k21, k3, c1, c2)
    if c1 + c2 == 0:
        return hoffmann_onset_undamped(k11=k11, k12=k12, k21=k21, k22=k22, k3=k3)
    a4, a3, a2, a1, _ = hoffmann_char_poly(0.0, m=m, k11=k11, k12=k12, k21=k21, k22=k22, k3=k3, c1=c1, c2=c2)
    a0_star = a1 * (a3 * a2 - a4 * a1) / a3**2
    return (a0_star - k11 * k22 + k12 * k21) / (k21 * k3)

"""Friction laws for CEA: coefficient of friction versus sliding speed, with derivatives.

Three laws, each a pure function pair ``mu(v)``, ``dmu/dv(v)`` and a small frozen dataclass that
validates its parameters:

* :class:`CoulombFriction` — Amontons–Coulomb, :math:`\\mu = \\mu_c`, slope 0;
* :class:`VelocityDependentFriction` — the paper's eq. (2),
  :math:`\\mu(v) = \\mu_k + (\\mu_s - \\mu_k)\\exp(-(v/v_s)^2)`;
* :class:`LuGreFriction` — the LuGre bristle model (Canudas de Wit et al. 1995,
  doi:10.1109/9.376053), with its steady-state characteristic and its linearisation about steady
  sliding, which adds one first-order state per contact (:class:`LuGreLinearization`).

``v`` is the *relative sliding speed* [m/s] (any speed unit, used consistently with ``v_s`` and
the LuGre ``sigma`` units). The Coulomb and velocity-dependent laws are even in ``v``; LuGre is
written for forward sliding ``v >= 0`` (the direction of the force is the model's business).

How a slope law enters a CEA
----------------------------
With normal force :math:`N = N_0 + \\delta N` and relative speed :math:`v = v_0 + \\delta v`,
the friction force :math:`F = \\mu(v) N` linearises to

.. math:: \\delta F = \\mu(v_0)\\,\\delta N + N_0\\,\\mu'(v_0)\\,\\delta v,

the first term giving the non-symmetric friction stiffness, the second a friction damping
:math:`N_0 \\mu'(v_0)` (negative where friction falls with speed, since :math:`\\delta v = -\\dot x`
when the body moves with the sliding surface).

LuGre and its linearisation
---------------------------
Bristle deflection :math:`z` [m], Stribeck curve :math:`g(v) = \\mu_c + (\\mu_s - \\mu_c)
\\exp(-(v/v_s)^2)` [-], and (all normalised by the normal force)

.. math::

    \\dot z = v - \\frac{\\sigma_0 |v|}{g(v)} z, \\qquad
    \\mu = \\sigma_0 z + \\sigma_1 \\dot z + \\sigma_2 v,

with :math:`\\sigma_0` [1/m], :math:`\\sigma_1, \\sigma_2` [s/m]. Steady sliding at :math:`v > 0`
has :math:`z_{ss} = g(v)/\\sigma_0` and :math:`\\mu_{ss}(v) = g(v) + \\sigma_2 v`.
For :math:`v > 0` write :math:`f(v, z) = v - \\sigma_0 v z / g(v)`; at :math:`(v_0, z_{ss})`

.. math::

    \\partial_v f = 1 - \\sigma_0 z_{ss}\\Big(\\frac{1}{g} - \\frac{v_0 g'}{g^2}\\Big)
                  = \\frac{v_0\\,g'(v_0)}{g(v_0)} =: a, \\qquad
    \\partial_z f = -\\frac{\\sigma_0 v_0}{g(v_0)} =: -b,

so the perturbations obey

.. math::

    \\delta\\dot z = a\\,\\delta v - b\\,\\delta z, \\qquad
    \\delta\\mu = \\sigma_0\\,\\delta z + \\sigma_1\\,\\delta\\dot z + \\sigma_2\\,\\delta v,

:math:`a` [-] and :math:`b` [1/s] (the bristle relaxation rate). With :math:`\\delta v \\propto
e^{st}` the transfer function from :math:`\\delta v` to :math:`\\delta\\mu` is

.. math::

    H(s) = \\frac{a(\\sigma_0 + \\sigma_1 s)}{s + b} + \\sigma_2 \\quad [s/m],

whose DC value :math:`H(0) = \\sigma_0 a / b + \\sigma_2 = g'(v_0) + \\sigma_2 = \\mu_{ss}'(v_0)` is the
slope law, and whose high-frequency limit is :math:`H(\\infty) = \\sigma_1 a + \\sigma_2`. Unlike a slope
law, :math:`H` depends on frequency, which is why LuGre needs its extra state in a CEA.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = [
    "coulomb_mu",
    "velocity_mu",
    "velocity_dmu_dv",
    "stribeck_g",
    "stribeck_dg_dv",
    "CoulombFriction",
    "VelocityDependentFriction",
    "LuGreFriction",
    "LuGreLinearization",
    "LAW_PARAMETERS",
]

#: Parameters each law needs, in the order its dataclass takes them: ``coulomb``
#: (:class:`CoulombFriction`), ``velocity`` (:class:`VelocityDependentFriction`), ``lugre``
#: (:class:`LuGreFriction`, whose ``sigma1`` and ``sigma2`` default to 0).
LAW_PARAMETERS = {"coulomb": ("mu_c",), "velocity": ("mu_s", "mu_k", "v_s"), "lugre": ("mu_c", "mu_s", "v_s", "sigma0")}


# --- pure functions -------------------------------------------------------------------------
def coulomb_mu(v, mu_c: float) -> np.ndarray:
    """Amontons–Coulomb coefficient :math:`\\mu = \\mu_c`, broadcast to the shape of ``v`` [-]."""
    return np.full(np.shape(v), float(mu_c))


def velocity_mu(v, mu_s: float, mu_k: float, v_s: float) -> np.ndarray:
    """Paper eq. (2): :math:`\\mu(v) = \\mu_k + (\\mu_s - \\mu_k)\\exp(-(v/v_s)^2)` [-].

    Parameters
    ----------
    v : array_like of float [m/s]
        Relative sliding speed.
    mu_s, mu_k : float [-]
        Static (``v = 0``) and kinetic (``v -> inf``) coefficients.
    v_s : float [m/s]
        Stribeck speed, the speed scale of the transition.
    """
    v = np.asarray(v, dtype=float)
    return mu_k + (mu_s - mu_k) * np.exp(-((v / v_s) ** 2))


def velocity_dmu_dv(v, mu_s: float, mu_k: float, v_s: float) -> np.ndarray:
    """Slope of eq. (2): :math:`\\mu'(v) = -2 v/v_s^2\\,(\\mu_s - \\mu_k)\\exp(-(v/v_s)^2)` [s/m]."""
    v = np.asarray(v, dtype=float)
    return -2.0 * v / v_s**2 * (mu_s - mu_k) * np.exp(-((v / v_s) ** 2))


def stribeck_g(v, mu_c: float, mu_s: float, v_s: float) -> np.ndarray:
    """LuGre Stribeck curve :math:`g(v) = \\mu_c + (\\mu_s - \\mu_c)\\exp(-(v/v_s)^2)` [-]."""
    return velocity_mu(v, mu_s, mu_c, v_s)


def stribeck_dg_dv(v, mu_c: float, mu_s: float, v_s: float) -> np.ndarray:
    """Slope :math:`g'(v)` of the Stribeck curve [s/m]."""
    return velocity_dmu_dv(v, mu_s, mu_c, v_s)


# --- validation helpers ---------------------------------------------------------------------
def _finite(name: str, value) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def _nonneg(name: str, value) -> float:
    x = _finite(name, value)
    if x < 0:
        raise ValueError(f"{name} must be >= 0, got {x}")
    return x


def _positive(name: str, value) -> float:
    x = _finite(name, value)
    if x <= 0:
        raise ValueError(f"{name} must be > 0, got {x}")
    return x


def _set(obj, **values):
    for k, v in values.items():
        object.__setattr__(obj, k, v)


# --- the laws as records --------------------------------------------------------------------
@dataclass(frozen=True)
class CoulombFriction:
    """Amontons–Coulomb friction, :math:`\\mu(v) = \\mu_c`.

    Parameters
    ----------
    mu_c : float [-]
        Coefficient of friction, ``>= 0``.
    """

    mu_c: float

    def __post_init__(self):
        _set(self, mu_c=_nonneg("mu_c", self.mu_c))

    def mu(self, v) -> np.ndarray:
        """Coefficient of friction at sliding speed ``v`` [m/s], same shape as ``v`` [-]."""
        return coulomb_mu(v, self.mu_c)

    def dmu_dv(self, v) -> np.ndarray:
        """Slope :math:`d\\mu/dv = 0` [s/m], same shape as ``v``."""
        return np.zeros(np.shape(v))


@dataclass(frozen=True)
class VelocityDependentFriction:
    """The paper's velocity-dependent law, eq. (2).

    .. math:: \\mu(v) = \\mu_k + (\\mu_s - \\mu_k)\\exp(-(v/v_s)^2)

    Parameters
    ----------
    mu_s : float [-]
        Static coefficient (value at ``v = 0``), ``>= mu_k``.
    mu_k : float [-]
        Kinetic coefficient (limit at large speed), ``>= 0``.
    v_s : float [m/s]
        Stribeck speed, ``> 0``.
    """

    mu_s: float
    mu_k: float
    v_s: float

    def __post_init__(self):
        mu_s, mu_k = _nonneg("mu_s", self.mu_s), _nonneg("mu_k", self.mu_k)
        if mu_s < mu_k:
            raise ValueError(
                f"static coefficient mu_s = {mu_s} must be >= kinetic coefficient mu_k = {mu_k}"
            )
        _set(self, mu_s=mu_s, mu_k=mu_k, v_s=_positive("v_s", self.v_s))

    def mu(self, v) -> np.ndarray:
        """Coefficient of friction at sliding speed ``v`` [m/s] [-]."""
        return velocity_mu(v, self.mu_s, self.mu_k, self.v_s)

    def dmu_dv(self, v) -> np.ndarray:
        """Slope :math:`d\\mu/dv` [s/m] (negative for ``v > 0``: falling friction)."""
        return velocity_dmu_dv(v, self.mu_s, self.mu_k, self.v_s)


@dataclass(frozen=True)
class LuGreLinearization:
    """LuGre linearised about steady sliding at ``v0 > 0`` (see the module docstring).

    .. math::

        \\delta\\dot z = a\\,\\delta v - b\\,\\delta z, \\qquad
        \\delta\\mu = \\sigma_0\\,\\delta z + \\sigma_1\\,\\delta\\dot z + \\sigma_2\\,\\delta v

    Parameters
    ----------
    v0 : float [m/s]
        Steady sliding speed.
    mu0 : float [-]
        Steady-state coefficient :math:`\\mu_{ss}(v_0)`.
    a : float [-]
        :math:`v_0 g'(v_0)/g(v_0)`, input gain of the bristle state.
    b : float [1/s]
        :math:`\\sigma_0 v_0 / g(v_0)`, bristle relaxation rate (``> 0``).
    sigma0 : float [1/m]
    sigma1, sigma2 : float [s/m]
    """

    v0: float
    mu0: float
    a: float
    b: float
    sigma0: float
    sigma1: float
    sigma2: float

    def __post_init__(self):
        _positive("v0", self.v0)
        _positive("b", self.b)

    def state_space(self) -> tuple[float, float, float, float]:
        """Scalar state-space form :math:`\\delta\\dot z = A\\delta z + B\\delta v`,
        :math:`\\delta\\mu = C\\delta z + D\\delta v`.

        Returns
        -------
        A : float [1/s]
            ``-b``.
        B : float [-]
            ``a``.
        C : float [1/m]
            ``sigma0 - sigma1 b``.
        D : float [s/m]
            ``sigma1 a + sigma2``.
        """
        return -self.b, self.a, self.sigma0 - self.sigma1 * self.b, self.sigma1 * self.a + self.sigma2

    def transfer(self, s) -> np.ndarray:
        """Transfer function :math:`H(s) = \\delta\\mu/\\delta v` at Laplace variable(s) ``s`` [1/s]; [s/m]."""
        s = np.asarray(s, dtype=complex)
        return self.a * (self.sigma0 + self.sigma1 * s) / (s + self.b) + self.sigma2

    def frequency_response(self, omega) -> np.ndarray:
        """:math:`H(i\\omega)` at circular frequencies ``omega`` [rad/s]; complex [s/m]."""
        return self.transfer(1j * np.asarray(omega, dtype=float))

    @property
    def dc_gain(self) -> float:
        """:math:`H(0) = \\sigma_0 a/b + \\sigma_2`, equal to the slope :math:`\\mu_{ss}'(v_0)` [s/m]."""
        return self.sigma0 * self.a / self.b + self.sigma2

    @property
    def high_frequency_gain(self) -> float:
        """:math:`H(\\infty) = \\sigma_1 a + \\sigma_2` [s/m]."""
        return self.sigma1 * self.a + self.sigma2


@dataclass(frozen=True)
class LuGreFriction:
    """LuGre friction (normalised by the normal force), for forward sliding ``v >= 0``.

    Parameters
    ----------
    mu_c : float [-]
        Coulomb level of the Stribeck curve, ``> 0``.
    mu_s : float [-]
        Static level, ``>= mu_c``.
    v_s : float [m/s]
        Stribeck speed, ``> 0``.
    sigma0 : float [1/m]
        Bristle stiffness per unit normal force, ``> 0``.
    sigma1 : float [s/m]
        Bristle damping per unit normal force, ``>= 0``.
    sigma2 : float [s/m]
        Viscous friction per unit normal force, ``>= 0``.

    Notes
    -----
    :meth:`mu` and :meth:`dmu_dv` are the steady-state characteristic :math:`\\mu_{ss}(v) = g(v) +
    \\sigma_2 v` and its slope; the dynamics about steady sliding come from :meth:`linearize`.
    """

    mu_c: float
    mu_s: float
    v_s: float
    sigma0: float
    sigma1: float = 0.0
    sigma2: float = 0.0

    def __post_init__(self):
        mu_c, mu_s = _positive("mu_c", self.mu_c), _nonneg("mu_s", self.mu_s)
        if mu_s < mu_c:
            raise ValueError(f"static level mu_s = {mu_s} must be >= Coulomb level mu_c = {mu_c}")
        _set(
            self,
            mu_c=mu_c,
            mu_s=mu_s,
            v_s=_positive("v_s", self.v_s),
            sigma0=_positive("sigma0", self.sigma0),
            sigma1=_nonneg("sigma1", self.sigma1),
            sigma2=_nonneg("sigma2", self.sigma2),
        )

    @staticmethod
    def _forward(v) -> np.ndarray:
        v = np.asarray(v, dtype=float)
        if np.any(v < 0):
            raise ValueError(
                f"LuGre is written for forward sliding v >= 0, got min v = {float(np.min(v))}"
            )
        return v

    def g(self, v) -> np.ndarray:
        """Stribeck curve :math:`g(v)` [-]."""
        return stribeck_g(self._forward(v), self.mu_c, self.mu_s, self.v_s)

    def dg_dv(self, v) -> np.ndarray:
        """Slope :math:`g'(v)` [s/m]."""
        return stribeck_dg_dv(self._forward(v), self.mu_c, self.mu_s, self.v_s)

    def z_ss(self, v) -> np.ndarray:
        """Steady-state bristle deflection :math:`g(v)/\\sigma_0` [m]."""
        return self.g(v) / self.sigma0

    def mu(self, v) -> np.ndarray:
        """Steady-state coefficient :math:`\\mu_{ss}(v) = g(v) + \\sigma_2 v` [-]."""
        return self.g(v) + self.sigma2 * np.asarray(v, dtype=float)

    def dmu_dv(self, v) -> np.ndarray:
        """Slope of the steady-state characteristic :math:`g'(v) + \\sigma_2` [s/m]."""
        return self.dg_dv(v) + self.sigma2

    def linearize(self, v0: float) -> LuGreLinearization:
        """Coefficients of the linearisation about steady sliding at ``v0 > 0`` [m/s]."""
        v0 = _positive("v0 (LuGre linearisation needs steady sliding)", v0)
        g0 = float(self.g(v0))
        return LuGreLinearization(
            v0=v0,
            mu0=float(self.mu(v0)),
            a=v0 * float(self.dg_dv(v0)) / g0,
            b=self.sigma0 * v0 / g0,
            sigma0=self.sigma0,
            sigma1=self.sigma1,
            sigma2=self.sigma2,
        )

    def frequency_response(self, v0: float, omega) -> np.ndarray:
        """:math:`\\delta\\mu/\\delta v\\,(i\\omega)` about steady sliding at ``v0`` [m/s], for ``omega``
        [rad/s]; [s/m]."""
        return self.linearize(v0).frequency_response(omega)

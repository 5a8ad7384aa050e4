"""Contact stiffness, friction stiffness ``K_f`` and friction damping ``C_f`` of a contact state.

For an active pair ``i`` with penalty stiffness :math:`k_i`, normal :math:`s_i e_z` (pad towards
rotor) and normal-displacement row :math:`b_i^T u = s_i (u^{pad}_z - u^{rot}_z)`:

* contact stiffness :math:`k_i b_i b_i^T` (symmetric);
* the rotor surface slides past the pad along :math:`t_i = \\pm e_\\theta(\\theta_i)` (sign of the
  rotation) at :math:`v_i = \\Omega r_i`, :math:`\\Omega = V / R` (vehicle speed over rolling
  radius), so friction drags the pad along :math:`+t_i` and the rotor along :math:`-t_i` with
  :math:`F = \\mu(v) N`. Linearising :math:`\\delta N_i = k_i b_i^T \\delta u` and moving the force
  to the left-hand side of :math:`M\\ddot u + C\\dot u + K u = f` gives the non-symmetric

  .. math:: K_f = -\\mu_i k_i\\,(T_i^{pad} - T_i^{rot})\\, b_i^T,

  with :math:`T^{pad}_i, T^{rot}_i` the tangent :math:`t_i` placed on the pad and rotor x, y DOFs;
* the relative speed :math:`v = \\Omega r_i + t_i\\cdot(\\dot u^{rot} - \\dot u^{pad})` changes the
  friction force by :math:`N_i \\mu'(v_i)\\,\\delta v`, which gives the symmetric friction damping

  .. math:: C_f = \\mu'(v_i) N_i\\,(T^{pad}_i - T^{rot}_i)(T^{pad}_i - T^{rot}_i)^T,

  negative where friction falls with speed. For LuGre friction :math:`\\mu'(v_i)` becomes the
  bristle model's transfer function :math:`H_i(\\lambda)`; :func:`friction_damping` gives the
  share of any set of pairs and :mod:`oracle.fe.lugre` combines them per mode.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from oracle.fe.contact import ContactState
from oracle.fe.model import BrakeModel

__all__ = ["contact_stiffness", "friction_matrices", "friction_damping", "sliding_speed"]


def sliding_speed(radius, vehicle_speed: float, rolling_radius: float) -> np.ndarray:
    """Sliding speed of the rotor surface past the pad, :math:`v = V r / R` [m/s].

    Parameters
    ----------
    radius : array_like [m]
        Radius of the contact node.
    vehicle_speed : float [m/s]
    rolling_radius : float [m]
        Loaded tyre radius.
    """
    if not rolling_radius > 0:
        raise ValueError(f"rolling radius must be positive [m], got {rolling_radius}")
    if vehicle_speed < 0:
        raise ValueError(f"vehicle speed must be non-negative [m/s], got {vehicle_speed}")
    return vehicle_speed / rolling_radius * np.asarray(radius, float)


def contact_stiffness(model: BrakeModel, state: ContactState) -> sp.csr_matrix:
    """:math:`\\sum_{i \\in A} k_i b_i b_i^T`, shape (n_free, n_free) [N/m]."""
    p = model.pairs
    a = np.nonzero(state.active)[0]
    k = state.stiffness[a]
    P, R = p.pad_dof[a], p.rotor_dof[a]
    rows = np.concatenate([P, P, R, R])
    cols = np.concatenate([P, R, P, R])
    vals = np.concatenate([k, -k, -k, k])  # s_i^2 = 1
    n = model.n_dof
    return sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()


def friction_matrices(model: BrakeModel, state: ContactState, mu, dmu_dv=None) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """Friction stiffness :math:`K_f` and damping :math:`C_f` of the active pairs.

    Parameters
    ----------
    model : BrakeModel
    state : ContactState
    mu : float or ndarray, shape (n_pairs,) [-]
        Friction coefficient at each pair's sliding speed.
    dmu_dv : None, float or ndarray, shape (n_pairs,) [s/m]
        Slope of the friction law at each pair's sliding speed (``None``: no ``C_f``).

    Returns
    -------
    K_f, C_f : csr_matrix, shape (n_free, n_free) [N/m], [N s/m]
    """
    p = model.pairs
    n = model.n_dof
    a = np.nonzero(state.active)[0]
    mu = np.broadcast_to(np.asarray(mu, float), (p.n,))[a]
    if np.any(mu < 0):
        raise ValueError(f"friction coefficients must be non-negative, got min {mu.min()}")
    t = _tangents(model, a)  # (na, 2) x, y components
    k, s = state.stiffness[a], p.sign[a]
    # K_f: rows tangential DOFs of pad (+) and rotor (-), columns the normal DOFs (b_i)
    rows, cols, vals = [], [], []
    for xy in (0, 1):
        for trow, rsign in ((p.pad_xy[a, xy], 1.0), (p.rotor_xy[a, xy], -1.0)):
            for ccol, csign in ((p.pad_dof[a], 1.0), (p.rotor_dof[a], -1.0)):
                rows.append(trow)
                cols.append(ccol)
                vals.append(-mu * k * t[:, xy] * rsign * s * csign)
    K_f = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
    if dmu_dv is None:
        return K_f, sp.csr_matrix((n, n))
    return K_f, friction_damping(model, state, dmu_dv)


def _tangents(model: BrakeModel, active: np.ndarray) -> np.ndarray:
    """Unit sliding directions :math:`t_i` of the pairs ``active``, x and y components, (na, 2)."""
    th = model.pairs.theta[active]
    return model.spec["operating.rotation_sign"] * np.column_stack([-np.sin(th), np.cos(th)])


def friction_damping(model: BrakeModel, state: ContactState, dmu_dv) -> sp.csr_matrix:
    """Friction damping :math:`C_f = \\sum_{i \\in A} \\mu'_i N_i\\, g_i g_i^T`, :math:`g_i = T^{pad}_i - T^{rot}_i`.

    Linear in ``dmu_dv``: an indicator of some pairs gives their share, which is how the LuGre
    treatment (:mod:`oracle.fe.lugre`) weights pairs by a frequency-dependent slope.

    Parameters
    ----------
    model : BrakeModel
    state : ContactState
    dmu_dv : float or ndarray, shape (n_pairs,) [s/m]
        Slope of the friction law (or any per-pair weight) at each pair's sliding speed.

    Returns
    -------
    csr_matrix, shape (n_free, n_free) [N s/m]
        Symmetric.
    """
    p = model.pairs
    n = model.n_dof
    a = np.nonzero(state.active)[0]
    t = _tangents(model, a)
    d = np.broadcast_to(np.asarray(dmu_dv, float), (p.n,))[a] * state.normal_force[a]
    rows, cols, vals = [], [], []
    for xa in (0, 1):
        for xb in (0, 1):
            for ra, sa in ((p.pad_xy[a, xa], 1.0), (p.rotor_xy[a, xa], -1.0)):
                for cb, sb in ((p.pad_xy[a, xb], 1.0), (p.rotor_xy[a, xb], -1.0)):
                    rows.append(ra)
                    cols.append(cb)
                    vals.append(d * t[:, xa] * t[:, xb] * sa * sb)
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()

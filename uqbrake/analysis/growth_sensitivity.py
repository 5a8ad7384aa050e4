"""Growth-rate sensitivities of unstable modes and the changes that would stabilise them.

Given a model's assembly ``assemble(params) -> (M, C, K)`` (the ``matrices`` oracle's
:meth:`~uqbrake.oracles.matrices.MatricesOracle.assemble`, :func:`oracle.lumped.hoffmann_qep`, the
FE brake's realisation matrices), each named parameter's matrix derivatives are central
differences of the assembly, exact for matrices that are sums of scaled terms up to the curvature
of the scale expressions (:func:`matrix_derivatives`); the eigenvalue derivatives then follow from
left and right eigenvectors (:func:`oracle.cea.sensitivity.eigenvalue_derivatives`).

:func:`stabilising_changes` turns them into statements an engineer can act on: to bring mode
:math:`k` to :math:`\\sigma = 0`, change :math:`p` by about :math:`\\Delta p = -\\sigma_k /
(d\\sigma_k/dp)` (first order). Each statement carries its own check when an oracle is given: the CEA
rerun at :math:`p + \\Delta p`, and the growth rate it finds for the mode (followed by MAC and
eigenvalue), so the reader sees whether the linear step holds over that range.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from oracle.cea.sensitivity import EigenvalueSensitivity, eigenvalue_derivatives

__all__ = ["matrix_derivatives", "growth_rate_sensitivities", "fe_design_terms", "fe_reduced_assembly",
           "StabilisingChange",
           "stabilising_changes"]


def matrix_derivatives(assemble: Callable, params: Mapping[str, float], names: Sequence[str], *,
                       rel_step: float = 1e-6) -> dict:
    """``{name: (dM, dC, dK)}`` by central differences of ``assemble`` (``None`` for a matrix that is ``None``).

    Parameters
    ----------
    assemble : callable ``params -> (M, C, K)``
    params : mapping of str to float
    names : sequence of str
        Parameters to differentiate (each must be in ``params``).
    rel_step : float
        Step relative to ``max(|p|, 1)``.
    """
    out = {}
    for name in names:
        if name not in params:
            raise KeyError(f"parameter {name!r} is not among {sorted(params)}")
        h = rel_step * max(abs(float(params[name])), 1.0)
        up = assemble({**params, name: float(params[name]) + h})
        dn = assemble({**params, name: float(params[name]) - h})
        out[name] = tuple(None if (a is None or b is None) else (a - b) / (2.0 * h)
                          for a, b in zip(up, dn, strict=True))
    return out


def growth_rate_sensitivities(assemble: Callable, params: Mapping[str, float], lam, names: Sequence[str], *,
                              rel_step: float = 1e-6, rng: np.random.Generator | None = None) -> EigenvalueSensitivity:
    """:math:`d\\lambda/dp` of the eigenvalues ``lam`` of ``assemble(params)`` for each of ``names``.

    Parameters
    ----------
    assemble : callable ``params -> (M, C, K)``
    params : mapping of str to float
    lam : array_like of complex, shape (k,)
        Eigenvalues of the model at ``params`` (from any CEA); right eigenvectors are recomputed
        on the whole model from them.
    names : sequence of str
    rel_step : float
        Of :func:`matrix_derivatives`.
    rng : numpy.random.Generator, optional

    Returns
    -------
    EigenvalueSensitivity
    """
    M, C, K = assemble(params)
    return eigenvalue_derivatives(M, C, K, lam, None, matrix_derivatives(assemble, params, names, rel_step=rel_step),
                                  rng=rng)


def fe_design_terms(oracle, design: Sequence[str]) -> dict:
    """The design scales' reduced parts on the study oracle's static basis
    (:func:`oracle.fe.realisation.static_design_terms`), for :func:`fe_reduced_assembly` of many
    realisations of one study."""
    from oracle.fe.realisation import static_design_terms

    return static_design_terms(oracle.model(warm=True), [str(d) for d in design], oracle.band[1])


def fe_reduced_assembly(oracle, params: Mapping[str, float], seed=None, design: Sequence[str] = (),
                        design_terms: dict | None = None):
    """The FE brake's realisation as an assembly ``params -> (M, C, K)`` of its reduced QEP.

    The modal damping of the FE brake lives in its projection basis, so the eigenvalue derivatives
    are taken on the reduced QEP the ``basis = "static"`` CEA solves
    (:func:`oracle.fe.realisation.static_reduced_qep`), written in the fixed coordinates of the
    realisation at ``params``: the matrices of nearby parameters are then comparable entry by entry.
    The roughness is the realisation's (drawn from ``seed`` as the oracle draws it) and stays fixed.

    Parameters
    ----------
    oracle : :class:`uqbrake.oracles.fe.FEBrakeOracle`
        With ``basis = "static"`` and the projection method.
    params : mapping of str to float
        The study's parameters in its units (as passed to the oracle).
    seed : optional
        The realisation's seed.
    design : sequence of str
        Design scales (:data:`oracle.fe.design.DESIGN_PARAMETERS`, nominal 1) the assembly also
        takes: Rayleigh-Ritz on the oracle's static basis with the realisation's contact state held
        (:func:`oracle.fe.realisation.static_reduced_qep`).
    design_terms : dict, optional
        :func:`fe_design_terms` of ``design`` (computed here when not given).

    Returns
    -------
    assemble : callable ``(params, aligned=True) -> (M, C, K)``
        Parameters in the study's units, design scales among them (missing ones 1); ``aligned=False``
        writes the QEP in its own Ritz modes (for eigenvalues far from ``params``, where a mode may
        have crossed the cut-off).
    lam : ndarray of complex, shape (k,)
        The eigenvalues at ``params`` in the oracle's band (equal to the oracle's).

    Raises
    ------
    ValueError
        Another basis or method, or latent roughness parameters (``rough_*``) among the derivatives
        (the KL field's latents change the contact, not the reduced QEP's coordinates; they may
        still be held fixed).
    """
    from oracle.fe.design import DESIGN_PARAMETERS
    from oracle.fe.realisation import static_design_terms, static_reduced_qep
    from uqbrake.oracles.base import si_factor

    if getattr(oracle, "basis", None) != "static" or getattr(oracle, "method", "projection") != "projection":
        raise ValueError(f"FE sensitivities need the oracle's basis = 'static' and method = 'projection' (the reduced "
                         f"QEP they differentiate), got basis = {getattr(oracle, 'basis', None)!r}, method = "
                         f"{getattr(oracle, 'method', None)!r}")
    model = oracle.model(warm=True)  # the study's warm-up, from the warm cache when it holds it
    heights = oracle.heights(model, params, np.random.default_rng(seed))
    fmin, fmax = oracle.band[0], oracle.band[1]

    def si(p):
        return {k: float(v) * si_factor(oracle.units.get(k, "")) for k, v in p.items() if not k.startswith("rough_")}

    terms = design_terms
    if terms is None and design:
        terms = static_design_terms(model, [str(d) for d in design], fmax)  # refuses unknown names

    def split(p):
        study = si({k: v for k, v in p.items() if k not in DESIGN_PARAMETERS})
        return study, {k: float(v) for k, v in p.items() if k in DESIGN_PARAMETERS}

    study0, scales0 = split(params)
    red = static_reduced_qep(model, study0, heights, fmin=fmin, fmax=fmax, design=scales0, design_terms=terms)

    def assemble(p, aligned=True):
        study, scales = split(p)
        r = static_reduced_qep(model, study, heights, align_to=red.Z if aligned else None, fmin=fmin, fmax=fmax,
                               design=scales, design_terms=terms)
        return r.M, r.C, r.K

    return assemble, red.eigenvalues


@dataclass(frozen=True)
class StabilisingChange:
    """A first-order change of one parameter that brings one mode to zero growth rate.

    Attributes
    ----------
    mode : int
        Index into the eigenvalues given.
    freq_hz : float [Hz]
    sigma : float [1/s]
    name : str
    value : float
        The parameter's current value.
    dsigma : float [(1/s) per unit]
    delta : float
        :math:`-\\sigma / (d\\sigma/dp)`, in the parameter's unit.
    checked_sigma : float or None [1/s]
        The mode's growth rate from a CEA rerun at ``value + delta`` (None if not checked).
    unchecked : str
        Why a check was asked for but not made (the oracle refused the changed value), else "".
    checked_by : str
        What gave ``checked_sigma`` (in the statement's text).
    """

    mode: int
    freq_hz: float
    sigma: float
    name: str
    value: float
    dsigma: float
    delta: float
    checked_sigma: float | None = None
    unchecked: str = ""
    checked_by: str = "a CEA"

    @property
    def relative(self) -> float:
        """``delta / |value|`` (inf for a parameter at 0)."""
        return self.delta / abs(self.value) if self.value else float("inf")

    def text(self, unit: str = "") -> str:
        u = f" {unit}" if unit and unit not in ("-", "1") else ""
        rel = f" ({100 * self.relative:+.3g} %)" if np.isfinite(self.relative) else ""
        out = (f"to stabilise the {self.freq_hz:.5g} Hz mode (sigma {self.sigma:.4g} 1/s), change {self.name} by "
               f"about {self.delta:+.4g}{u}{rel}")
        if self.checked_sigma is not None:
            holds = "holds" if self.checked_sigma <= 0.5 * self.sigma else "does not hold over that range"
            out += f"; {self.checked_by} there gives sigma {self.checked_sigma:.4g} 1/s (the linear step {holds})"
        elif self.unchecked:
            out += f" (not checked: {self.unchecked})"
        return out


def stabilising_changes(sens: EigenvalueSensitivity, params: Mapping[str, float], names: Sequence[str] | None = None,
                        *, oracle: Callable | None = None, max_relative: float | None = None,
                        limit: int | None = None) -> list:
    """First-order stabilising change of every parameter for every unstable eigenvalue, smallest first.

    Parameters
    ----------
    sens : EigenvalueSensitivity
    params : mapping of str to float
        Current values.
    names : sequence of str, optional
        Parameters considered (default all in ``sens``).
    oracle : callable ``params -> CEAResult``, optional
        Reruns the CEA at each changed value to check the statement (a change the oracle refuses
        with ``ValueError``, outside the model's range, stays unchecked).
    max_relative : float, optional
        Drop changes larger than this fraction of the parameter's value.
    limit : int, optional
        Keep the ``limit`` smallest changes per mode (before checking them).

    Returns
    -------
    list of StabilisingChange
        Per unstable mode, sorted by ``|relative|``.
    """
    names = list(sens.dlam) if names is None else list(names)
    out = []
    for k, lk in enumerate(sens.lam):
        if not lk.real > 0:
            continue
        rows = []
        for name in names:
            ds = float(sens.dsigma(name)[k])
            if ds == 0.0:
                continue
            delta = -float(lk.real) / ds
            ch = StabilisingChange(k, float(lk.imag / (2 * np.pi)), float(lk.real), name, float(params[name]), ds,
                                   delta)
            if max_relative is not None and abs(ch.relative) > max_relative:
                continue
            rows.append(ch)
        rows.sort(key=lambda c: abs(c.relative) if np.isfinite(c.relative) else abs(c.delta))
        rows = rows[:limit] if limit is not None else rows
        if oracle is not None:
            rows = [_checked(c, lk, params, oracle) for c in rows]
        out += rows
    return out


def _checked(ch: StabilisingChange, lam0: complex, params, oracle) -> StabilisingChange:
    from dataclasses import replace

    try:
        res = oracle({**params, ch.name: ch.value + ch.delta})
    except ValueError as exc:  # the change leaves the model's range (e.g. mu_s below mu_k): no check
        return replace(ch, unchecked=f"the oracle refuses {ch.name} = {ch.value + ch.delta:.4g}: {exc}")
    lam = np.asarray(res.eigenvalues)
    if not lam.size:
        return ch
    k = int(np.argmin(np.abs(lam - lam0)))
    return replace(ch, checked_sigma=float(lam[k].real))

"""Why a family squeals: its critical friction and coupling partner in every realisation where it is unstable.

For each realisation of a run store in which the tracked family is unstable, the realisation is
rerun (same parameters, same seed, so the same roughness) with the friction parameter swept from
0 (or ``start``) to its sampled value (:func:`uqbrake.analysis.sweep.sweep`), the modes followed
as branches, and the branch that ends at the family's mode (nearest eigenvalue and MAC at the
sampled value) read off: its critical value (first crossing of zero growth, bisected) and its coupling
partner (:func:`uqbrake.analysis.sweep.onsets`). The partner's mode at the sampled value is the
mode of the stored realisation it matches, so the partner is named as a tracked *family*.

The result is the distribution of the critical friction over the family's unstable realisations
and how often each partner family appears: "family 48 (4.4 kHz) goes unstable at mu = 0.31
(median; 0.27-0.36) by coupling with family 47 in 11 of 12 realisations".

The velocity-dependent law has no single coefficient to sweep from 0: its friction *level* is
swept instead, ``friction_scale`` (:data:`FRICTION_SCALE`) from 0 to 1 multiplying ``mu_s`` and
``mu_k`` together (the curve's shape, and with it the negative slope's share, kept). Its critical
value times the sampled ``mu_k`` is the kinetic friction at which the family goes unstable.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Callable

import numpy as np

from uqbrake.analysis.sweep import onsets, sweep, track_branches
from uqbrake.modes.mac import mac_matrix

__all__ = ["FRICTION_PARAMS", "FRICTION_SCALE", "SCALED_FRICTION", "RealisationOnset", "FamilyOnsets", "family_onsets",
           "study_onsets"]

#: The pseudo-parameter that scales the velocity law's coefficients together (nominal 1).
FRICTION_SCALE = "friction_scale"
#: The coefficients :data:`FRICTION_SCALE` multiplies.
SCALED_FRICTION = ("mu_s", "mu_k")


def _scaled_friction(oracle: Callable, names) -> Callable:
    """``oracle`` taking :data:`FRICTION_SCALE` in place of a common factor of ``names``."""
    def call(params, seed=None):
        k = float(params[FRICTION_SCALE])
        return oracle({n: (float(v) * k if n in names else v) for n, v in params.items() if n != FRICTION_SCALE},
                      seed=seed)
    return call


@dataclass(frozen=True)
class RealisationOnset:
    """The family's onset in one realisation.

    Attributes
    ----------
    realisation : str
        Realisation id.
    value : float
        The friction parameter's sampled value.
    critical : float
        Its critical value (nan where the followed branch was not found unstable in the sweep).
    sigma : float [1/s]
        The family's growth rate in the stored realisation.
    partner_family : int or None
        Tracked family of the coupling partner's mode at the sampled value (None: no partner, or
        the partner's mode matches no stored mode). The tracker merges a coalescing pair into one
        family, so the partner may be the family itself, as its other member.
    partner_member : int or None
        The partner mode's member family (the family before coupling merges).
    partner_freq_hz : float or None [Hz]
    member : int
        The unstable mode's own member family.
    """

    realisation: str
    value: float
    critical: float
    sigma: float
    partner_family: int | None
    partner_member: int | None
    partner_freq_hz: float | None
    member: int


@dataclass(frozen=True)
class FamilyOnsets:
    """Onsets of one family over its unstable realisations.

    Attributes
    ----------
    family : int
    param : str
    rows : tuple of RealisationOnset
    """

    family: int
    param: str
    rows: tuple

    @property
    def critical(self) -> np.ndarray:
        """Critical values found, shape (k,) (nan dropped)."""
        c = np.array([r.critical for r in self.rows], float)
        return c[np.isfinite(c)]

    def partners(self) -> list:
        """``((family, member) or None, count)`` of the coupling partners, most frequent first."""
        return Counter(None if r.partner_family is None else (r.partner_family, r.partner_member)
                       for r in self.rows).most_common()

    def text(self) -> str:
        c = self.critical
        if not c.size:
            return f"family {self.family}: no onset found in {len(self.rows)} realisation(s)"
        q = np.quantile(c, [0.1, 0.5, 0.9])
        part = ", ".join(("alone" if f is None else f"family {f[0]} (member {f[1]})") + f" {k}/{len(self.rows)}"
                         for f, k in self.partners())
        return (f"family {self.family}: unstable from {self.param} = {q[1]:.4g} "
                f"(median; 10-90 % {q[0]:.4g}-{q[2]:.4g}) in {c.size} of {len(self.rows)} realisations; "
                f"coupling partner: {part}")


def family_onsets(oracle: Callable, study, tracking, family: int, param: str, *, start: float = 0.0,
                  n_steps: int = 16, refine: int = 8, max_realisations: int | None = None,
                  rel_tol: float = 1e-6, progress=None) -> FamilyOnsets:
    """The family's critical ``param`` and coupling partner in each realisation where it is unstable.

    Parameters
    ----------
    oracle : callable ``(params, seed=None) -> CEAResult``
        The study's oracle.
    study : uqbrake.analysis.occurrence.StudyRealisations
    tracking : uqbrake.modes.tracking_result.TrackingResult
        A tracking that contains ``study``'s realisations.
    family : int
    param : str
        The friction parameter to sweep (``mu_c``; ``mu`` for Hoffmann; :data:`FRICTION_SCALE` for
        the velocity-dependent law's ``mu_s`` and ``mu_k`` together, swept to 1).
    start : float
        First value of each sweep.
    n_steps : int
        Sweep steps from ``start`` to the sampled value.
    refine : int
        Bisection steps of each onset.
    max_realisations : int, optional
        At most this many (the first in design order).
    rel_tol : float
        Growth rates up to ``rel_tol |lambda|`` count as stable.
    progress : callable, optional
        ``progress(iterable) -> iterable``.

    Returns
    -------
    FamilyOnsets
    """
    modes = tracking.modes
    rows = modes[(modes["family"] == family) & modes["unstable"].astype(bool)]
    by_id = dict(zip(study.ids, study.records, strict=True))
    rows = rows[rows["realisation"].isin(by_id)]
    if rows.empty:
        raise ValueError(f"family {family} is unstable in no realisation of {study.root}")
    if max_realisations is not None:
        rows = rows.iloc[: int(max_realisations)]
    out = []
    it = list(rows.itertuples(index=False))
    for row in (progress(it) if progress is not None else it):
        rec = by_id[row.realisation]
        params, call = dict(rec.params), oracle
        if param == FRICTION_SCALE:
            scaled = [n for n in SCALED_FRICTION if n in params]
            if not scaled:
                raise ValueError(f"{FRICTION_SCALE} scales {list(SCALED_FRICTION)}, none of which is a parameter of "
                                 f"the study; its parameters: {sorted(rec.params)}")
            params[FRICTION_SCALE] = 1.0
            call = _scaled_friction(oracle, scaled)
        if param not in params:
            raise ValueError(f"{param!r} is not a parameter of the study; its parameters: {sorted(rec.params)}")
        value = float(params[param])
        if not value > start:
            continue
        seed = np.random.SeedSequence(rec.seed_entropy, spawn_key=tuple(rec.spawn_key))
        values = np.linspace(start, value, n_steps)
        results = sweep(call, params, param, values, seed=seed)
        br = track_branches(values, results)
        again = (lambda v, p=params, s=seed, o=call: o({**p, param: float(v)}, seed=s)) if refine else None
        found = onsets(br, rel_tol=rel_tol, refine=again, refine_steps=refine)
        lam_f = rec.eigenvalues[int(row.mode)]
        last = results[-1]
        mine = _branch_at_end(br, last, lam_f, rec.mode_shapes[:, int(row.mode)])
        hit = next((o for o in found if o.branch == mine), None)
        pf, pm, pfreq = None, None, None
        if hit is not None and hit.partner is not None:
            j = br.mode_index[-1, hit.partner]
            if j >= 0:
                pfreq = float(last.eigenvalues[j].imag / (2 * np.pi))
                pf, pm = _family_of(modes, row.realisation, rec, last.eigenvalues[j], last.mode_shapes[:, j])
        out.append(RealisationOnset(row.realisation, value, float("nan") if hit is None else hit.value,
                                    float(row.real_part), pf, pm, pfreq, int(row.member)))
    return FamilyOnsets(int(family), param, tuple(out))


def _branch_at_end(br, last, lam, shape) -> int:
    """Branch whose mode at the last step best matches ``lam`` and ``shape`` (MAC + relative distance)."""
    lam_last = np.asarray(last.eigenvalues)
    score = np.abs(lam_last - lam) / abs(lam)
    if shape.size and last.mode_shapes.size:
        score = score + (1.0 - mac_matrix(shape[:, None], last.mode_shapes)[0])
    j = int(np.argmin(score))
    return int(np.flatnonzero(br.mode_index[-1] == j)[0])


def _family_of(modes, rid, rec, lam, shape) -> tuple:
    """(family, member) of the stored mode of realisation ``rid`` that matches ``lam``/``shape``,
    (None, None) if none matches."""
    lam_s = np.asarray(rec.eigenvalues)
    score = np.abs(lam_s - lam) / abs(lam)
    if shape.size and rec.mode_shapes.size:
        score = score + (1.0 - mac_matrix(shape[:, None], rec.mode_shapes)[0])
    j = int(np.argmin(score))
    if score[j] > 0.2:
        return None, None
    hit = modes[(modes["realisation"] == rid) & (modes["mode"] == j)]
    return (None, None) if hit.empty else (int(hit["family"].iloc[0]), int(hit["member"].iloc[0]))


#: Friction parameters :func:`study_onsets` sweeps when none is named, first found first.
FRICTION_PARAMS = ("mu_c", "mu")


def study_onsets(analysis, families, *, param: str | None = None, max_realisations: int = 2,
                 progress=None, **options) -> tuple[dict, list]:
    """:func:`family_onsets` of ``families`` in every store of a
    :class:`~uqbrake.analysis.study.StudyAnalysis`, each on its study's oracle.

    Parameters
    ----------
    analysis : StudyAnalysis
    families : sequence of int
    param : str, optional
        The swept parameter; default the first of :data:`FRICTION_PARAMS` among the study's inputs.
    max_realisations : int
        Unstable realisations per family and law (the first in tracking order); each costs
        ``n_steps + refine`` oracle runs.
    progress, **options
        Of :func:`family_onsets` (``start``, ``n_steps``, ``refine``, ``rel_tol``).

    Returns
    -------
    onsets : dict family -> {law: FamilyOnsets}
    notes : list of str
        Laws or families skipped, and why.
    """
    from uqbrake.oracles import build_oracle

    out: dict = {}
    notes = []
    modes = analysis.tracking.modes
    for st in analysis.studies:
        spec = analysis.specs.get(st.law)
        if spec is None:
            notes.append(f"{st.law}: study spec not available, no onsets")
            continue
        if param is not None and param != FRICTION_SCALE and param not in st.param_names:
            raise ValueError(f"onset parameter {param!r} is not an uncertain parameter of {st.law}; its parameters: "
                             f"{', '.join(st.param_names)}")
        name = param or next((p for p in FRICTION_PARAMS if p in st.param_names), None)
        if name is None and any(p in st.param_names for p in SCALED_FRICTION):
            name = FRICTION_SCALE  # the velocity law: its friction level
        if name is None:
            notes.append(f"{st.law}: no uncertain friction parameter among {list(st.param_names)} "
                         f"(expected one of {list(FRICTION_PARAMS)} or {list(SCALED_FRICTION)}, or name one), "
                         "no onsets")
            continue
        oracle = build_oracle(spec)
        ids = set(st.ids)
        for fam in (int(f) for f in families):
            hit = modes[(modes["family"] == fam) & modes["unstable"].astype(bool) & modes["realisation"].isin(ids)]
            if hit.empty:
                continue
            out.setdefault(fam, {})[st.law] = family_onsets(oracle, st, analysis.tracking, fam, name,
                                                            max_realisations=max_realisations, progress=progress,
                                                            **options)
    return out, notes

"""What a squealing family is made of: its growth-rate distribution and the energy of its unstable mode.

Read from the run stores alone (no oracle run): per tracked family and law, the growth rates
:math:`\\sigma = \\operatorname{Re}\\lambda` [1/s] of the realisations where it is present and of
those where it is unstable, their quantiles, the unstable modes' frequencies; per family (both laws
together), the mean kinetic-energy share of each component in its *unstable* modes
(:func:`uqbrake.analysis.occurrence.family_energy_shares`): which parts of the brake move when it
squeals (the FE brake's energy groups, or a user model's DOF-map component sets).
"""

from __future__ import annotations

import numpy as np

__all__ = ["family_profiles", "growth_rates", "share_inputs_of", "QUANTILES"]

#: Quantiles of the growth-rate distributions.
QUANTILES = (0.1, 0.5, 0.9)


def growth_rates(rows, study, family: int) -> tuple[np.ndarray, np.ndarray]:
    """Growth rates [1/s] of ``family`` in ``study``'s realisations where it is present, and the CEA
    flags, design order; shapes (n_present,). ``rows``: the tracking's ``family_rows()``."""
    pos = {rid: i for i, rid in enumerate(study.ids)}
    g = rows[(rows["family"] == family) & rows["realisation"].isin(pos)]
    order = np.argsort([pos[r] for r in g["realisation"]], kind="stable")
    return g["real_part"].to_numpy(float)[order], g["unstable"].to_numpy(bool)[order]


def _quantiles(v) -> dict | None:
    v = np.asarray(v, float)
    if not v.size:
        return None
    q = np.quantile(v, QUANTILES)
    return {"q10": float(q[0]), "median": float(q[1]), "q90": float(q[2]), "max": float(v.max()),
            "min": float(v.min())}


def share_inputs_of(analysis) -> dict | None:
    """``components, mass, codes`` of a store with a DOF map (a user's model: the map's component
    tags, the mass of its matrices), for :func:`family_profiles`; ``None`` where the records'
    own energy diagnostics apply (the FE brake) or there are no tags."""
    from uqbrake.analysis.dof_labels import store_dof_map_settings, store_label_inputs

    st = analysis.studies[0]
    spec = analysis.specs.get(st.law)
    if (spec is not None and spec.oracle.name == "fe_brake") or store_dof_map_settings(st.root) is None:
        return None
    inp = store_label_inputs(st.root, st.records[0].observation_dofs, spec=spec, rotor_mn=False)
    if inp.components is None:
        return None
    return {"components": inp.components, "mass": inp.mass, "codes": inp.codes or None}


def family_profiles(analysis, families, *, share_inputs: dict | None = None) -> list:
    """Growth-rate distribution and energy shares of each of ``families``.

    Parameters
    ----------
    analysis : :class:`uqbrake.analysis.study.StudyAnalysis`
    families : sequence of int
    share_inputs : dict, optional
        ``components``, ``mass``, ``codes`` of :func:`~uqbrake.analysis.occurrence.family_energy_shares`
        (a user model's DOF-map tags, :func:`share_inputs_of`); default the records' energy diagnostics.

    Returns
    -------
    list of dict
        Per family: ``family``, ``laws`` {law: ``n, n_present, n_unstable, sigma_present`` and
        ``sigma_unstable`` (quantile dicts ``q10, median, q90, min, max`` [1/s], ``None`` when
        empty), ``freq_hz_unstable`` (median [Hz] or ``None``)}, ``energy_codes`` and
        ``energy_unstable`` ({code: mean share} over the unstable modes of every law, ``None``
        without energy data).
    """
    from uqbrake.analysis.occurrence import family_energy_shares

    reals = {rid: rec for st in analysis.studies for rid, rec in zip(st.ids, st.records, strict=True)}
    codes, shares = family_energy_shares(analysis.tracking, reals, unstable_only=True, **(share_inputs or {}))
    rows = analysis.tracking.family_rows()
    out = []
    for fam in (int(f) for f in families):
        laws = {}
        for st in analysis.studies:
            sigma, unstable = growth_rates(rows, st, fam)
            pos = set(st.ids)
            g = rows[(rows["family"] == fam) & rows["realisation"].isin(pos) & rows["unstable"].astype(bool)]
            laws[st.law] = {"n": int(st.n), "n_present": int(sigma.size), "n_unstable": int(unstable.sum()),
                            "sigma_present": _quantiles(sigma), "sigma_unstable": _quantiles(sigma[unstable]),
                            "freq_hz_unstable": float(g["frequency_hz"].median()) if len(g) else None}
        sh = shares.get(fam)
        out.append({"family": fam, "laws": laws, "energy_codes": list(codes),
                    "energy_unstable": None if sh is None else {c: float(v) for c, v in zip(codes, sh, strict=True)}})
    return out

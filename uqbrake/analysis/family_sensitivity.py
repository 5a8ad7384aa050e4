"""What to change to stabilise a family: growth-rate sensitivities at its median unstable realisation.

For each family and law, the realisation whose frequency is the median of the family's unstable
ones (:func:`uqbrake.analysis.family_vtu.median_family_rows`) is assembled again (same parameters,
same seed, so the same roughness) and the derivatives :math:`d\\sigma/dp` of the family's
eigenvalue come from left and right eigenvectors
(:func:`uqbrake.analysis.growth_sensitivity.growth_rate_sensitivities`):

* ``matrices`` studies: the oracle's own assembly of its scaled matrix files;
* ``fe_brake`` studies with ``basis = "static"``: the reduced QEP the oracle solves
  (:func:`uqbrake.analysis.growth_sensitivity.fe_reduced_assembly`), and with it the brake's design
  parameters (:data:`oracle.fe.design.DESIGN_PARAMETERS`: scales of the rotor's, backplates' and
  mounts' stiffness, of the masses, the shim and the modal damping), which no study samples.

Parameters are ranked by the growth-rate change per 1 % change of each,
:math:`0.01\\,|p|\\,d\\sigma/dp` [1/s]; the first-order change that brings the mode to zero growth
rate (:func:`~uqbrake.analysis.growth_sensitivity.stabilising_changes`) is checked by rerunning the
oracle there, so each statement carries its validity ("the linear step holds" or not). A design
change is checked on the reduced model at the changed scale (Rayleigh-Ritz on the study's static
basis, the realisation's contact state held; the tests compare its derivatives with rebuilt models).
"""

from __future__ import annotations

import numpy as np

__all__ = ["family_sensitivities", "realisation_assembly"]


def realisation_assembly(oracle, params, seed, design=(), design_terms=None):
    """``(assemble, eigenvalues or None)`` of one realisation, or a string saying why there is none.

    ``assemble(params) -> (M, C, K)``; the eigenvalues are the assembly's own where they differ in
    representation from the stored ones (the FE brake's reduced QEP). ``design``: the FE brake's
    design scales the assembly also takes (``design_terms``: their reduced parts, computed once per
    study by :func:`uqbrake.analysis.growth_sensitivity.fe_design_terms`)."""
    from uqbrake.analysis.growth_sensitivity import fe_reduced_assembly

    if hasattr(oracle, "heights") and hasattr(oracle, "model_path"):  # the FE brake
        try:
            return fe_reduced_assembly(oracle, params, seed, design=design, design_terms=design_terms)
        except ValueError as exc:
            return str(exc)
    if callable(getattr(oracle, "assemble", None)):
        return oracle.assemble, None
    return (f"the {type(oracle).__name__} oracle exposes no assembly (matrices studies and the FE brake with "
            "basis = 'static' do)")


def _is_fe(oracle) -> bool:
    return hasattr(oracle, "heights") and hasattr(oracle, "model_path")


class _Eigenvalues:
    """What a stabilising change's check reads of a CEA: its ``eigenvalues``."""

    def __init__(self, M, C, K):
        from oracle.cea.dense import dense_eigenpairs

        self.eigenvalues = dense_eigenpairs(M, C, K)[0]


def family_sensitivities(analysis, families, *, names=None, design=True, check: bool = True, max_changes: int = 3,
                         max_relative: float = 0.5, rel_step: float = 1e-5) -> tuple[dict, list]:
    """Growth-rate sensitivities and checked stabilising changes of ``families`` (module docstring).

    Parameters
    ----------
    analysis : :class:`uqbrake.analysis.study.StudyAnalysis`
    families : sequence of int
    names : sequence of str, optional
        Parameters to differentiate (default every parameter of the realisation but ``rough_*``).
    design : bool or sequence of str
        FE brake design scales to differentiate as well (True: all of
        :data:`oracle.fe.design.DESIGN_PARAMETERS`; ignored for other oracles).
    check : bool
        Rerun the oracle at each stabilising change (``max_changes`` per family and law).
    max_changes : int
        The smallest stabilising changes kept per family and law (relative to each value).
    max_relative : float
        Changes beyond this fraction of the parameter's value are dropped (a first-order step
        that far is no statement about the model).
    rel_step : float
        Relative step of the matrix differences.

    Returns
    -------
    out : dict family -> {law: dict}
        ``realisation, freq_hz, sigma`` [1/s], ``dsigma`` {name: [1/s per unit]}, ``per_percent``
        {name: [1/s per 1 % of the value]}, ``ranked`` (the study's parameters, largest
        ``|per_percent|`` first), ``design_ranked`` (the design scales, likewise; empty but for the
        FE brake), ``changes`` (list of ``name, value, delta, relative, checked_sigma, checked_by,
        design, text``: up to ``max_changes`` of the parameters, then as many of the design).
    notes : list of str
    """
    from oracle.fe.design import DESIGN_PARAMETERS
    from uqbrake.analysis.family_vtu import median_family_rows
    from uqbrake.analysis.growth_sensitivity import fe_design_terms, growth_rate_sensitivities, stabilising_changes
    from uqbrake.oracles import build_oracle

    design_all = list(DESIGN_PARAMETERS) if design is True else list(design or ())

    out: dict = {}
    notes: list = []
    rows = analysis.tracking.family_rows()
    wanted = {int(f) for f in families}
    for st in analysis.studies:
        spec = analysis.specs.get(st.law)
        if spec is None:
            notes.append(f"{st.law}: study spec not available, no sensitivities")
            continue
        oracle = build_oracle(spec)
        dnames = design_all if _is_fe(oracle) else []
        terms = None  # the design parts on the study's basis, once per study
        by_id = dict(zip(st.ids, st.records, strict=True))
        for fam, rid, mode, _freq, _real in median_family_rows(analysis.tracking, st.ids, rows):
            if fam not in wanted:
                continue
            rec = by_id[rid]
            seed = np.random.SeedSequence(rec.seed_entropy, spawn_key=tuple(rec.spawn_key))
            params = {k: float(v) for k, v in rec.params.items()}
            if dnames and terms is None and getattr(oracle, "basis", None) == "static":
                terms = fe_design_terms(oracle, dnames)
            got = realisation_assembly(oracle, params, seed, design=dnames, design_terms=terms)
            if isinstance(got, str):
                notes.append(f"family {fam}, {st.law}: no sensitivities ({got})")
                continue
            assemble, lam_all = got
            lam0 = complex(rec.eigenvalues[mode])
            lam = lam0 if lam_all is None or not len(lam_all) else complex(lam_all[np.argmin(np.abs(lam_all - lam0))])
            use = [n for n in (names or params) if not str(n).startswith("rough_") and n in params]
            every = {**params, **{d: 1.0 for d in dnames}}
            sens = growth_rate_sensitivities(assemble, every, [lam], use + dnames, rel_step=rel_step)
            ds = {n: float(sens.dsigma(n)[0]) for n in use + dnames}
            pp = {n: 0.01 * abs(every[n]) * ds[n] for n in use + dnames}
            ranked = sorted(use, key=lambda n: -abs(pp[n]))
            design_ranked = sorted(dnames, key=lambda n: -abs(pp[n]))

            def rerun(p, s=seed, orc=oracle, asm=assemble, dn=tuple(dnames)):
                if any(p.get(d, 1.0) != 1.0 for d in dn):  # a design change: the reduced model there
                    return _Eigenvalues(*asm(p, aligned=False))
                return orc({k: v for k, v in p.items() if k not in dn}, seed=s)

            chs = [c for group in (ranked, design_ranked) if group
                   for c in stabilising_changes(sens, every, group, oracle=rerun if check else None,
                                                max_relative=max_relative, limit=max_changes)]
            out.setdefault(fam, {})[st.law] = {
                "realisation": str(rid), "freq_hz": lam.imag / (2 * np.pi), "sigma": lam.real, "dsigma": ds,
                "per_percent": pp, "ranked": ranked, "design_ranked": design_ranked,
                "changes": [_change_row(c, c.name in dnames, spec.units.get(c.name, "")) for c in chs]}
    return out, notes


def _change_row(c, design: bool, unit: str) -> dict:
    from dataclasses import replace

    by = "the reduced model (static basis, preload held)" if design else "a CEA"
    c = replace(c, checked_by=by)
    return {"name": c.name, "value": c.value, "delta": c.delta, "relative": c.relative,
            "checked_sigma": c.checked_sigma, "checked_by": by if c.checked_sigma is not None else "",
            "unchecked": c.unchecked, "design": design, "text": c.text(unit)}

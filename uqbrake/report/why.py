"""The report's "why it squeals and what to change" section, per family of the robust-mode table.

:func:`collect_why` composes, for each family and law:

* the surrogate that validates (:func:`uqbrake.analysis.surrogate_choice.choose_family_surrogate`,
  ``surrogate = "auto"`` by default: PCE, then GP, then the classifier, each with its own check);
* the Sobol indices of the instability *indicator* from that surrogate, with intervals; for the
  classifier they are scaled by the share of the indicator's variance the declared inputs explain
  (:func:`uqbrake.analysis.family_fit.explained_share`), the rest shown as "not an input", and
  shown only where its held-out Brier skill is positive (:func:`input_skill`: otherwise its
  dependence on the inputs does not carry over to realisations it has not seen);
* what moving each input does to P[unstable] (:func:`uqbrake.analysis.family_fit.input_effects`);
* the growth-rate distribution and the unstable mode's energy shares
  (:mod:`uqbrake.analysis.family_profile`);
* critical friction and coupling partner when they were computed
  (:mod:`uqbrake.analysis.family_onsets`, given as ``onsets``);
* growth-rate sensitivities and checked stabilising changes when they were computed
  (:mod:`uqbrake.analysis.family_sensitivity`, given as ``sensitivities``).

and the figures of :mod:`uqbrake.report.why_figures`, the whole brake's mode shape of each family
(its median unstable realisation, :func:`uqbrake.analysis.family_vtu.median_family_rows`) and,
where the store's shapes have a DOF map, one VTU per family for ParaView.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType

import numpy as np

from uqbrake.modes.labels import COMPONENTS

__all__ = ["collect_why", "indicator_indices", "input_skill", "why_sentences", "COMPONENT_LEGEND"]


#: Component codes and what each tags (the report's legend).
COMPONENT_LEGEND = MappingProxyType(dict(COMPONENTS))


def indicator_indices(entry: Mapping) -> dict | None:
    """Sobol indices of the instability indicator from a surrogate entry, as the bars show them.

    Returns ``names, S1, ST, S1_conf, ST_conf`` (lists) and ``unexplained``; for the classifier the
    indices of :math:`p(x)` times the explained share (and ``unexplained = 1 -`` that share), for the
    regressions the indices of :math:`1[\\hat\\sigma > 0]` (``unexplained = None``). ``None`` when the
    entry has no indicator indices (constant indicator).
    """
    ind = (entry.get("sobol") or {}).get("indicator") or {}
    if "S1" not in ind:
        return None
    names = list(ind["S1"])
    share = entry.get("explained_share") if entry.get("kind") == "classified" else None
    f = 1.0 if share is None or not np.isfinite(share) else float(share)
    out = {"names": names, "unexplained": None if share is None or not np.isfinite(share) else 1.0 - f}
    for key in ("S1", "ST", "S1_conf", "ST_conf"):
        out[key] = [f * float(ind.get(key, {}).get(n, np.nan)) for n in names]
    return out


def input_skill(choice: Mapping) -> float | None:
    """Held-out Brier skill of a kept classifier (``None`` for the regressions, whose Q² check
    already says their inputs explain the growth rate): above 0, its inputs tell which realisations
    go unstable, and its input ranking is shown."""
    if choice.get("kind") != "classified":
        return None
    c = next((c for c in choice["checks"] if c["kind"] == "classified" and "brier_skill" in c), None)
    return None if c is None else float(c["brier_skill"])


def _pct(v) -> str:
    return f"{100 * v:.0f} %" if v >= 0.1 else f"{100 * v:.1f} %"


def _profile_sentences(prof: Mapping, laws: Sequence[str]) -> list:
    out = []
    occ = ", ".join(f"{prof['laws'][lw]['n_unstable']}/{prof['laws'][lw]['n']} ({lw})" for lw in laws
                    if lw in prof["laws"])
    out.append(f"Unstable in {occ} realisations.")
    for lw in laws:
        s = prof["laws"].get(lw, {}).get("sigma_unstable")
        if s:
            out.append(f"Growth rate where unstable ({lw}): median {s['median']:.3g} 1/s, 10-90 % "
                       f"{s['q10']:.3g}-{s['q90']:.3g}, largest {s['max']:.3g} 1/s.")
    en = prof.get("energy_unstable")
    if en:
        top = sorted(en.items(), key=lambda kv: -kv[1])
        big = [(c, v) for c, v in top if v >= 0.05]
        parts = ", ".join(f"{c} {_pct(v)}" for c, v in big)
        names = ", ".join(f"{c} = {COMPONENT_LEGEND.get(c, c)}" for c, _ in big)
        out.append(f"Energy of the unstable mode: {parts} ({names}).")
    return out


def _change_sentence(lw: str, e: Mapping) -> str:
    ind = indicator_indices(e)
    eff = e.get("input_effects") or {}
    if ind is None:
        return f"{lw}: the instability indicator is constant over the inputs: no input ranking."
    ranked = sorted(zip(ind["names"], ind["ST"], strict=True), key=lambda kv: -np.nan_to_num(kv[1]))
    change = []
    for nm, st in ranked[:3]:
        if not np.isfinite(st) or st < 0.02 or nm not in eff:
            continue
        ef = eff[nm]
        lo_r, hi_r = ef["low_range"], ef["high_range"]
        change.append(f"{nm} (total index {st:.2f}): P[unstable] {_pct(ef['low'])} with {nm} in "
                      f"[{lo_r[0]:.4g}, {lo_r[1]:.4g}], {_pct(ef['high'])} in [{hi_r[0]:.4g}, {hi_r[1]:.4g}]")
    if change:
        return f"{lw}: what to change: " + "; ".join(change) + "."
    return f"{lw}: no declared input has a total index of 0.02 or more on the indicator."


def _surrogate_sentences(lw: str, ch: Mapping) -> list:
    from uqbrake.analysis.surrogate_choice import check_text

    checks = "; ".join(check_text(c["kind"], c) for c in ch["checks"])
    if ch["kind"] is None:
        return [f"{lw}: no surrogate passes its check ({checks}); the direct MC occurrence is the estimate "
                "and no input ranking is given."]
    e = ch["entry"]
    out = [f"{lw}: surrogate {ch['kind']} ({checks})."]
    skill = input_skill(ch)
    if skill is not None and not skill > 0:
        return out + [f"{lw}: the classifier predicts held-out realisations no better than their base rate (Brier "
                      f"skill {skill:.2f}): its probability is the estimate, but it does not tell which inputs "
                      "decide, so no input ranking is given."]
    share = e.get("explained_share")
    if share is not None and np.isfinite(share):
        out.append(f"{lw}: the declared inputs explain {_pct(share)} of the variance of whether a realisation "
                   f"is unstable; {_pct(1 - share)} comes from randomness that is not an input (e.g. the "
                   "lining roughness drawn per realisation).")
    return out + [_change_sentence(lw, e)]


def why_sentences(fam: Mapping, laws: Sequence[str]) -> list:
    """The family's numbers as sentences ("why" and "what to change"), from :func:`collect_why`'s entry."""
    out = _profile_sentences(fam["profile"], laws)
    for lw in laws:
        ch = fam["surrogates"].get(lw)
        if ch is not None:
            out += _surrogate_sentences(lw, ch)
    for lw, o in (fam.get("onsets") or {}).items():
        out.append(f"{lw}: {o['text']}.")
    for lw, sv in (fam.get("sensitivities") or {}).items():
        top = ", ".join(f"{n} {sv['per_percent'][n]:+.3g}" for n in sv["ranked"][:4] if sv["per_percent"][n] != 0)
        out.append(f"{lw}: growth-rate sensitivities at realisation {sv['realisation']} ({sv['freq_hz']:.5g} Hz, "
                   f"sigma {sv['sigma']:.3g} 1/s), change of sigma per 1 % increase [1/s]: {top or 'all zero'}.")
        design = [n for n in sv.get("design_ranked", ())[:4] if sv["per_percent"][n] != 0]
        if design:
            out.append(f"{lw}: per 1 % more of the brake's design (scales no study samples) [1/s]: "
                       + ", ".join(f"{n} {sv['per_percent'][n]:+.3g}" for n in design) + ".")
        out += [f"{lw}: {c['text']}." for c in sv["changes"]]
    return out


def _shape_entry(reals, fam, rid, mode, freq, real, shape_map, label):
    dm, comps = shape_map
    rec = reals[rid]
    obs = rec.observation_dofs
    sub = dm if obs is None else dm.subset(np.asarray(obs))  # None: the shapes keep every row
    T = sub.translations()
    keep = (T >= 0).any(axis=1)
    x = np.asarray(rec.mode_shapes)[:, int(mode)]
    u = np.zeros((int(keep.sum()), 3), complex)
    for j in range(3):
        r = T[keep, j]
        u[r >= 0, j] = x[r[r >= 0]]
    names = sub.component_names(comps) if comps else np.array(["model"] * sub.n_dof, dtype=object)
    first = np.where(T[keep] >= 0, T[keep], np.iinfo(np.int64).max).min(axis=1)
    return {"title": f"family {fam}{', ' + label if label else ''}\n{freq:.0f} Hz, Re λ = {real:.3g} 1/s",
            "xyz": sub.xyz[keep], "u": u, "component": [str(c) for c in names[first]]}


def collect_why(analysis, families: Sequence[int], folder, *, surrogate: str = "auto",
                surrogate_options: Mapping | None = None, onsets: Mapping | None = None,
                sensitivities: Mapping | None = None, vtu_folder=None) -> tuple[list, dict, dict]:
    """The why-section's content of ``families``, its figures written into ``folder``.

    Parameters
    ----------
    analysis : :class:`uqbrake.analysis.study.StudyAnalysis`
    families : sequence of int
    folder : path
        Figures.
    surrogate : {"auto", "pce", "gp", "classified"}
    surrogate_options : dict, optional
        Of :func:`~uqbrake.analysis.surrogate_choice.choose_family_surrogate` (``seed``, ``n_mc``,
        ``folds``, ``max_degree``, ...).
    onsets : dict family -> {law: :class:`~uqbrake.analysis.family_onsets.FamilyOnsets`}, optional
    sensitivities : dict family -> {law: dict}, optional
        :func:`uqbrake.analysis.family_sensitivity.family_sensitivities` (computed beforehand: oracle runs).
    vtu_folder : path, optional
        Where each family's VTU goes (none written without it, or without a DOF map).

    Returns
    -------
    entries : list of dict
        Per family: ``family, label, freq_hz, profile`` (:func:`~uqbrake.analysis.family_profile.family_profiles`),
        ``surrogates`` {law: choice}, ``indicator`` {law: :func:`indicator_indices`}, ``onsets``
        {law: {``text, critical`` (list), ``partners``}}, ``sensitivities`` {law: dict},
        ``sentences`` (:func:`why_sentences`), ``vtu``.
    figures : dict name -> PNG path
    timings : dict stage -> seconds
    """
    from uqbrake.analysis.family_profile import family_profiles, growth_rates, share_inputs_of
    from uqbrake.analysis.family_vtu import median_family_rows, store_shape_map, write_family_vtus
    from uqbrake.analysis.surrogate_choice import choose_family_surrogate
    from uqbrake.report import why_figures as wf

    t0 = time.perf_counter()
    folder = Path(folder)
    families = [int(f) for f in families]
    laws = analysis.laws
    rows = analysis.tracking.family_rows()
    freq = {f["family"]: f["freq_hz_median"] for f in analysis.summary["families"]}
    label = {f: lb.text for f, lb in analysis.labels.items()}
    titles = {f: f"family {f}" + (f", {label[f]}" if label.get(f) else "") + f", {freq.get(f, float('nan')):.0f} Hz"
              for f in families}
    timings: dict = {}
    profiles = {p["family"]: p for p in family_profiles(analysis, families, share_inputs=share_inputs_of(analysis))}
    timings["why: profiles"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    entries, figures, checks = [], {}, []
    for fam in families:
        sur, ind = {}, {}
        for st in analysis.studies:
            spec = analysis.specs.get(st.law)
            if spec is None:
                continue
            ch = choose_family_surrogate(st, rows, spec, fam, surrogate, **dict(surrogate_options or {}))
            sur[st.law] = ch
            e = ch["entry"]
            if e is not None:
                ii = indicator_indices(e)
                skill = input_skill(ch)
                if ii is not None and ch["kind"] is not None and (skill is None or skill > 0):
                    ind[st.law] = ii
                    figures[f"indicator:{fam}:{st.law}"] = wf.indicator_sobol_bars(
                        ii, f"{titles[fam]} ({st.law}): instability indicator, {ch['kind']}", folder,
                        f"indicator_{fam}_{st.law}")
                lo, hi = e["p_ci_surrogate"]
                counts = profiles[fam]["laws"][st.law]
                checks.append({"label": f"{fam} {st.law} ({e['kind']})", "p_direct": e["p_unstable"],
                               "p_direct_ci": _cp(counts["n_unstable"], counts["n"]),
                               "p_surrogate": e["p_unstable_surrogate"], "p_surrogate_ci": [lo, hi],
                               "passes": ch["kind"] is not None})
        ons = {}
        for lw, o in (onsets or {}).get(fam, {}).items():
            ons[lw] = {"text": o.text(), "critical": o.critical.tolist(), "param": o.param,
                       "partners": [[None if p is None else list(p), k] for p, k in o.partners()],
                       "realisations": [{"realisation": r.realisation, "value": r.value, "critical": r.critical,
                                         "partner_family": r.partner_family, "partner_member": r.partner_member}
                                        for r in o.rows]}
        entry = {"family": fam, "label": label.get(fam, ""), "freq_hz": freq.get(fam), "profile": profiles[fam],
                 "surrogates": sur, "indicator": ind, "onsets": ons,
                 "sensitivities": dict((sensitivities or {}).get(fam, {})), "vtu": None}
        entry["sentences"] = why_sentences(entry, laws)
        entries.append(entry)
    timings["why: surrogates and checks"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    sigma = {}
    for fam in families:
        sigma[fam] = {st.law: growth_rates(rows, st, fam) for st in analysis.studies}
    for name, path in (("growth_rates", wf.growth_rate_figure(sigma, laws, folder, titles=titles)),
                       ("energy_shares", wf.energy_share_figure(
                           {f: profiles[f]["energy_unstable"] for f in families},
                           profiles[families[0]]["energy_codes"] if families else [],
                           {**{c: c for p in profiles.values() for c in p["energy_codes"]}, **COMPONENT_LEGEND}, folder,
                           titles=titles)),
                       ("surrogate_check", wf.surrogate_check_figure(checks, folder))):
        if path is not None:
            figures[name] = path
    shape_map = None
    try:
        shape_map = store_shape_map(analysis.studies[0].root, analysis.specs.get(analysis.studies[0].law))
    except (ImportError, ValueError, FileNotFoundError, KeyError):
        shape_map = None
    if shape_map is not None:
        reals = {rid: rec for st in analysis.studies for rid, rec in zip(st.ids, st.records, strict=True)}
        med = {r[0]: r for r in median_family_rows(analysis.tracking, rows=rows)}
        shapes = [_shape_entry(reals, f, *med[f][1:], shape_map, label.get(f, "")) for f in families if f in med]
        p = wf.whole_shape_figure(shapes, folder)
        if p is not None:
            figures["whole_shapes"] = p
        if vtu_folder is not None:
            paths = write_family_vtus(vtu_folder, analysis.tracking, reals, shape_map[0], components=shape_map[1],
                                      families=set(families))
            by_fam = {int(Path(p).stem.split("_")[-1]): p for p in paths}
            for e in entries:
                v = by_fam.get(e["family"])
                e["vtu"] = None if v is None else str(Path(v).name)
    timings["why: figures, shapes, VTU"] = time.perf_counter() - t0
    return entries, figures, timings


def _cp(k: int, n: int) -> list:
    """Clopper-Pearson interval of ``k`` unstable in ``n`` realisations (the surrogate check's)."""
    from uqbrake.stats.probability import count_probability

    est = count_probability(int(k), int(n), method="clopper-pearson")
    return [float(est.low[0]), float(est.high[0])]

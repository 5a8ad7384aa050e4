"""From run stores to ``report.html``, ``report.md`` and ``report.json``.

:func:`build_report` = :func:`~uqbrake.analysis.study.analyze_stores` (tracking and direct MC
statistics), :func:`~uqbrake.analysis.family_pce.fit_family_surrogates` (PCE, Sobol, surrogate
probability of the table's families), the figures, and the renderings.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from uqbrake.analysis.occurrence import NO_SQUEAL_LINES
from uqbrake.analysis.study import StudyAnalysis, analyze_stores, select_report_families
from uqbrake.report.figures import (
    mode_shape_figure,
    occurrence_figure,
    sobol_figures,
    validation_figure,
)
from uqbrake.report.render import ReportContent, render_html, render_markdown

__all__ = ["ReportFiles", "build_report", "collect_report", "fe_components", "package_versions", "write_report"]

_PACKAGES = ("uqbrake", "numpy", "scipy", "pandas", "pyarrow", "scikit-learn", "matplotlib", "scikit-fem",
             "chaospy", "SALib", "scikit-sparse")


@dataclass(frozen=True)
class ReportFiles:
    """Paths of a written report: ``html``, ``md``, ``json`` and the ``figures`` folder's PNGs."""

    html: Path
    md: Path
    json: Path
    figures: tuple

    def __post_init__(self):
        for p in (self.html, self.md, self.json, *self.figures):
            if not Path(p).is_file():
                raise ValueError(f"report file {p} was not written")


def package_versions(names: Sequence[str] = _PACKAGES) -> dict:
    """Installed version of each distribution (``"not installed"`` where absent), plus Python."""
    import platform
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for nm in names:
        try:
            out[nm] = version(nm)
        except PackageNotFoundError:
            out[nm] = "not installed"
    return out


def calibration_summary(path) -> dict:
    """What the report shows of a ``uqbrake calibrate`` JSON report: source, model, measured data,
    pairing, errors before/after/held out [%], verdict and calibrated parameters (value, std).

    Raises
    ------
    FileNotFoundError, ValueError
        No such file, or not a calibration report (keys missing).
    """
    path = Path(path)
    d = json.loads(path.read_text())
    need = ("model", "measured", "n_paired", "pairing", "holdout", "verdict", "summary", "final")
    missing = [k for k in need if k not in d]
    if missing:
        raise ValueError(f"{path} is not a 'uqbrake calibrate' report: keys {missing} missing")
    try:  # a path inside the working folder is shown relative to it (no machine's absolute paths)
        source = str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        source = str(path)
    return {"source": source, "model": d["model"], "measured": d["measured"], "n_paired": d["n_paired"],
            "pairing": d["pairing"], "holdout": d["holdout"], "verdict": d["verdict"], "summary": d["summary"],
            "parameters": d["final"].get("parameters", {})}


def _dist_text(m) -> str:
    d = m.to_dict()
    kind = d.pop("dist")
    return f"{kind}(" + ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in d.items()) + ")"


def fe_components(spec) -> str | None:
    """One line on an ``fe_brake`` study's model (elements per component, contact pairs, masses)
    from :func:`oracle.fe.service.model_info`; ``None`` for other oracles or when it cannot be built."""
    if spec is None or spec.oracle.name != "fe_brake":
        return None
    try:
        from oracle.fe.service import model_info

        level = spec.oracle.options.get("level")
        info = model_info(str(Path(spec.oracle.base_dir) / spec.oracle.options["model"]),
                          {"mesh.level": level} if level else None)
    except (ImportError, ValueError, FileNotFoundError, KeyError) as exc:
        return f"model not available ({exc})"
    el = ", ".join(f"{k} {v}" for k, v in info["elements"].items())
    mass = ", ".join(f"{k} {v:.2f}" for k, v in info["masses_kg"].items())
    return (f"{info['element_type']}: {el} elements; {info['contact_pairs']} contact pairs; "
            f"masses [kg]: {mass}")


def _model_entry(st, spec, manifest) -> dict:
    n_dof = sorted({int(r.diagnostics["n_dof"]) for r in st.records if "n_dof" in r.diagnostics})
    n_modes = [r.n_modes for r in st.records]
    params = []
    for nm in st.param_names:
        mg = spec.parameters.get(nm) if spec is not None else None
        params.append({"name": nm, "distribution": _dist_text(mg) if mg is not None else "(spec not available)",
                       "unit": (spec.units.get(nm, "") if spec is not None else ""),
                       "median": (float(mg.median()) if mg is not None
                                  else float(np.median(st.params[:, st.param_names.index(nm)])))})
    opts = {}
    rough = None
    band = None
    fixed = {}
    law = None
    desc = ""
    if spec is not None:
        keep = ("model", "level", "method", "dir")
        opts = {k: (Path(v).name if k in ("model", "dir") else v) for k, v in spec.oracle.options.items() if k in keep}
        if spec.roughness is not None:
            r = spec.roughness
            rough = f"{r.model}, heights {_dist_text(r.marginal)} [{r.unit}]"
        band = [float(spec.band[0]), None if spec.band[1] is None else float(spec.band[1])]
        fixed = {(f"{k} [{spec.units[k]}]" if spec.units.get(k) else k): float(v) for k, v in spec.fixed.items()}
        law = spec.friction_law
        desc = spec.description
    return {"law": st.law, "study": str(manifest.get("study")), "description": desc,
            "oracle": str(manifest.get("oracle")), "oracle_options": opts,
            "n_dof": n_dof, "n_realisations": st.n,
            "modes_per_realisation": float(np.median(n_modes)) if n_modes else 0.0, "band_hz": band,
            "friction_law": law, "roughness": rough, "fixed": fixed, "parameters": params,
            "components": fe_components(spec)}


def _provenance(analysis: StudyAnalysis, timings: dict) -> dict:
    studies = []
    for st in analysis.studies:
        man = analysis.manifests[st.law]
        t = np.array([float(r.timings.get("t_realisation_s", np.nan)) for r in st.records])
        t = t[np.isfinite(t)]
        studies.append({"law": st.law, "store": str(st.root), "study": str(man.get("study")),
                        "spec_hash": str(man.get("spec_hash")), "study_hash": str(man.get("study_hash")),
                        "seed": man.get("seed"), "n": st.n, "n_design": man.get("n_design"),
                        "created_utc": str(man.get("created_utc")), "updated_utc": str(man.get("updated_utc")),
                        "oracle_s_total": float(t.sum()) if t.size else 0.0,
                        "oracle_s_median": float(np.median(t)) if t.size else 0.0})
    return {"generated_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"), "studies": studies,
            "tracker": analysis.summary["tracker"], "timings_s": dict(timings), "versions": package_versions()}


def collect_report(analysis: StudyAnalysis, folder, *, title: str | None = None, max_rows: int = 8,
                   max_surrogates: int = 4, surrogate_options: dict | None = None, notes: Sequence[str] = (),
                   calibration=None, surrogate: str = "auto", onsets=None, sensitivities=None,
                   vtu_folder=None) -> ReportContent:
    """Compute the report's content and write its figures into ``folder``.

    Parameters
    ----------
    analysis : StudyAnalysis
    folder : path
        Where the PNG/SVG figures go.
    max_rows : int
        Rows of the robust-mode table (robust families first, then the most unstable).
    max_surrogates : int
        Families of the table (from the top) that get a PCE, Sobol chart and validation.
    surrogate_options : dict, optional
        Passed to :func:`uqbrake.analysis.family_pce.fit_family_surrogate` (``max_degree``,
        ``n_bootstrap``, ``n_mc``, ``seed``).
    notes : sequence of str
    calibration : path, optional
        A ``uqbrake calibrate`` JSON report summarised in the model section.
    surrogate : {"auto", "pce", "gp", "classified"}
        The surrogate of the why-section (:mod:`uqbrake.report.why`): ``auto`` keeps the first of
        PCE, GP, classifier whose check passes.
    onsets : dict family -> {law: FamilyOnsets}, optional
        Critical friction and coupling partners computed beforehand (oracle runs).
    sensitivities : dict family -> {law: dict}, optional
        :func:`uqbrake.analysis.family_sensitivity.family_sensitivities` computed beforehand.
    vtu_folder : path, optional
        Where the table families' mode shapes go as VTU (stores with a DOF map or of the FE brake).
    """
    from uqbrake.report.why import collect_why

    from uqbrake.analysis.family_pce import fit_family_surrogates

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    summary = analysis.summary
    laws = analysis.laws
    timings = {f"analysis: {k}": v for k, v in analysis.timings.items()}
    chosen = select_report_families(summary, max_rows=max_rows)
    by_law = {(r["law"], int(r["family"])): r for _, r in analysis.stats.iterrows()}
    table = []
    for f in chosen:
        k = {lw: int(by_law[(lw, f["family"])]["k_unstable"]) if (lw, f["family"]) in by_law else 0 for lw in laws}
        table.append({"family": int(f["family"]), "freq_hz": f["freq_hz_median"], "label": f["label"],
                      "p": dict(f["p_unstable"]), "k": k, "n": dict(summary["n_realisations"]),
                      "ci": {lw: list(f["p_ci"][lw]) for lw in laws}, "robust": f["robust_all"],
                      "nearest_squeal_hz": f["nearest_squeal_hz"], "squeal_distance_hz": f["squeal_distance_hz"],
                      "hit": f["near_squeal"]})
    t0 = time.perf_counter()
    fitted, skipped = fit_family_surrogates(analysis, [r["family"] for r in table[:max_surrogates]],
                                            **(surrogate_options or {}))
    timings["surrogates (PCE, Sobol, P)"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    figures = {"occurrence": occurrence_figure(analysis, folder)}
    for (fam, lw), p in sobol_figures([s for s in fitted if s.usable], folder).items():  # unusable: no chart
        figures[f"sobol:{fam}:{lw}"] = p
    shp = mode_shape_figure(analysis, [r["family"] for r in table[:max_surrogates]], folder)
    if shp is not None:
        figures["mode_shapes"] = shp
    val = validation_figure(fitted, folder)
    if val is not None:
        figures["validation"] = val
    timings["figures"] = time.perf_counter() - t0
    why_opts = {k: v for k, v in (surrogate_options or {}).items() if k in ("seed", "n_mc", "max_degree")}
    why, why_figs, why_t = collect_why(analysis, [r["family"] for r in table[:max_surrogates]], folder,
                                       surrogate=surrogate, surrogate_options=why_opts, onsets=onsets,
                                       sensitivities=sensitivities, vtu_folder=vtu_folder)
    figures.update(why_figs)
    timings.update(why_t)
    thr = min(summary["thresholds"]) if summary["thresholds"] else float("nan")
    fams = {"n_families": int(analysis.tracking.n_families),
            "n_unstable": sum(1 for f in summary["families"] if any(p > 0 for p in f["p_unstable"].values())),
            "n_robust": sum(1 for r in table if r["robust"]), "laws": laws, "threshold": thr,
            "thresholds": summary["thresholds"], "confidence": summary["confidence"],
            "interval": summary["interval"], "reference": summary["tracker"]["reference"],
            "squeal_lines_hz": summary.get("measured_hz"),
            "squeal_comparison": summary.get("squeal_comparison", NO_SQUEAL_LINES)}
    base = {rid: b["unstable_freq_hz"] for rid, b in summary["baselines"].items()}
    model = [_model_entry(st, analysis.specs[st.law], analysis.manifests[st.law]) for st in analysis.studies]
    title = title or f"Stochastic CEA report: {' vs '.join(laws)}"
    return ReportContent(title=title, model=model, families=fams, table=table, baselines=base,
                         surrogates=[s.to_dict() for s in fitted], skipped_surrogates=[list(s) for s in skipped],
                         provenance=_provenance(analysis, timings), figures=figures, notes=list(notes),
                         calibration=None if calibration is None else calibration_summary(calibration),
                         why=why, surrogate=surrogate)


def write_report(content: ReportContent, out) -> ReportFiles:
    """Write ``report.html``, ``report.md`` and ``report.json`` into ``out`` (figures must lie under it)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    html_p, md_p, js_p = out / "report.html", out / "report.md", out / "report.json"
    html_p.write_text(render_html(content), encoding="utf-8")
    md_p.write_text(render_markdown(content, out), encoding="utf-8")
    js_p.write_text(json.dumps(content.to_dict(), indent=2, default=float) + "\n", encoding="utf-8")
    return ReportFiles(html_p, md_p, js_p, tuple(Path(p) for p in content.figures.values()))


def build_report(dirs: Sequence, out, *, laws: Sequence[str] | None = None, baselines: bool = False,
                 measured_hz=None, title: str | None = None, notes: Sequence[str] = (), max_rows: int = 8,
                 max_surrogates: int = 4, surrogate_options: dict | None = None, analysis_options: dict | None = None,
                 calibration=None, surrogate: str = "auto", onsets=None, sensitivities: bool = False,
                 vtu: bool = True) -> ReportFiles:
    """Analyse the stores and write the report into ``out`` (figures in ``out/figures``).

    ``analysis_options`` go to :func:`~uqbrake.analysis.study.analyze_stores` (``thresholds``,
    ``confidence``, ``method``, ``rtol``, ``tol_hz``, ``settings``, ``reference``, ``rotor_mn``);
    ``calibration`` is a ``uqbrake calibrate`` JSON report to summarise; ``surrogate``: of
    :func:`collect_report`; ``onsets``: ``{"max_realisations": N, "param": NAME or None}`` computes
    the why-section families' critical friction and partners on the studies' oracles
    (:func:`uqbrake.analysis.family_onsets.study_onsets`), or precomputed onsets as in
    :func:`collect_report`; ``sensitivities`` computes the why-section families' growth-rate
    sensitivities and checked stabilising changes on the studies' oracles
    (:func:`uqbrake.analysis.family_sensitivity.family_sensitivities`); ``vtu`` writes the table
    families' shapes into ``out/vtu``.
    """
    t0 = time.perf_counter()
    analysis = analyze_stores(dirs, laws, baselines=baselines, measured_hz=measured_hz, **(analysis_options or {}))
    # the why-section's families (collect_report picks the same ones)
    why_fams = [f["family"] for f in select_report_families(analysis.summary, max_rows=max_rows)][:max_surrogates]
    notes = list(notes)
    if isinstance(onsets, dict) and "max_realisations" in onsets:  # a request, not computed onsets
        from uqbrake.analysis.family_onsets import study_onsets

        onsets, more = study_onsets(analysis, why_fams, param=onsets.get("param"),
                                    max_realisations=int(onsets.get("max_realisations", 2)))
        notes += more
    sens = None
    if sensitivities:
        from uqbrake.analysis.family_sensitivity import family_sensitivities

        sens, more = family_sensitivities(analysis, why_fams)
        notes += more
    content = collect_report(analysis, Path(out) / "figures", title=title, max_rows=max_rows,
                             max_surrogates=max_surrogates, surrogate_options=surrogate_options, notes=notes,
                             calibration=calibration, surrogate=surrogate, onsets=onsets, sensitivities=sens,
                             vtu_folder=Path(out) / "vtu" if vtu else None)
    content.provenance["timings_s"]["report total"] = time.perf_counter() - t0
    return write_report(content, out)

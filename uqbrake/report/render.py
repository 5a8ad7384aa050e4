"""Report content as plain data (:class:`ReportContent`) and its HTML / Markdown renderings.

The HTML is self-contained (PNG figures embedded as base64 ``data:`` URIs, inline CSS); the
Markdown links the same PNGs in the figures folder next to it. Every number in either comes from
the :class:`ReportContent`, which :func:`uqbrake.report.build.collect_report` computes from the stores.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["ReportContent", "format_hz", "format_percent_ci", "has_squeal_lines", "render_html", "render_markdown",
           "squeal_sentence"]


@dataclass(frozen=True)
class ReportContent:
    """Everything a report shows, as JSON-ready data plus figure paths.

    Attributes
    ----------
    title : str
    model : list of dict
        One per law: ``law, study, description, oracle, oracle_options`` {name: value}, ``n_dof``
        (list of int: the DOF counts recorded, empty when none), ``n_realisations,
        modes_per_realisation`` (median, float), ``band_hz`` ([low, high or None], or None),
        ``friction_law, roughness, fixed, parameters`` (list of ``{name, distribution, unit,
        median}``), ``components`` (FE models, else ``None``). Numbers are numbers; the renderings
        format them.
    families : dict
        ``n_families, n_unstable, n_robust, laws, thresholds, confidence, interval, reference,
        squeal_lines_hz`` (measured squeal frequencies [Hz], or None when none were given) and
        ``squeal_comparison`` (a sentence; "no squeal lines given" when none were given).
    table : list of dict
        Robust-mode table rows: ``family, freq_hz, label, p {law: p}, k {law: k}, n {law: n},
        ci {law: [lo, hi]}, robust, nearest_squeal_hz, squeal_distance_hz, hit`` (True/False/None).
    baselines : dict
        ``{baseline id: unstable frequencies [Hz]}``.
    surrogates : list of dict
        :meth:`uqbrake.analysis.family_pce.FamilySurrogate.to_dict` per fitted surrogate.
    skipped_surrogates : list of [family, law, reason]
    provenance : dict
    figures : dict name -> Path
        ``"occurrence"``, ``"validation"``, ``"mode_shapes"``, ``"sobol:FAMILY:LAW"`` PNGs.
    notes : list of str
        Sentences shown under the title (e.g. what a demo ran).
    calibration : dict or None
        :func:`uqbrake.report.build.calibration_summary` of a ``uqbrake calibrate`` report.
    why : list of dict
        :func:`uqbrake.report.why.collect_why` entries (why each table family squeals, what to change).
    surrogate : str
        The why-section's surrogate choice (``auto`` or a kind).
    """

    title: str
    model: list
    families: dict
    table: list
    baselines: dict
    surrogates: list
    skipped_surrogates: list
    provenance: dict
    figures: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)
    calibration: dict | None = None
    why: list = field(default_factory=list)
    surrogate: str = "auto"

    def __post_init__(self):
        missing = [k for k, p in self.figures.items() if not Path(p).is_file()]
        if missing:
            raise ValueError(f"figures {missing} do not exist: {[str(self.figures[k]) for k in missing]}")

    def to_dict(self) -> dict:
        """JSON-ready (figure paths as strings)."""
        return {"title": self.title, "notes": list(self.notes), "model": self.model, "families": self.families,
                "table": self.table, "baselines": self.baselines, "surrogates": self.surrogates,
                "skipped_surrogates": self.skipped_surrogates, "provenance": self.provenance,
                "figures": {k: str(v) for k, v in self.figures.items()}, "calibration": self.calibration,
                "surrogate": self.surrogate, "why": _json_why(self.why)}


def _json_why(why) -> list:
    """The why entries with arrays as lists (JSON-ready)."""
    import numpy as np

    def conv(v):
        if isinstance(v, dict):
            return {str(k): conv(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [conv(x) for x in v]
        if isinstance(v, np.ndarray):
            return conv(v.tolist())
        if isinstance(v, (np.floating, np.integer, np.bool_)):
            return v.item()
        return v

    return conv(list(why))


def format_percent_ci(p, ci) -> str:
    """``"40.0 % [26.2, 55.6]"`` from a probability and its interval (fractions)."""
    return f"{100 * p:.1f} % [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"


def format_hz(v) -> str:
    """A frequency [Hz]: whole hertz from 100 Hz up, else four significant digits."""
    if v is None:
        return "–"
    return f"{v:.0f}" if abs(v) >= 100 else f"{v:.4g}"


def _hit(v) -> str:
    return {True: "hit", False: "miss"}.get(v, "–")


def has_squeal_lines(c: ReportContent) -> bool:
    """Whether the report compares the families with measured squeal lines."""
    return bool(c.families.get("squeal_lines_hz"))


def squeal_sentence(c: ReportContent) -> str:
    """The report's sentence on the squeal comparison ("no squeal lines given" when there is none)."""
    from uqbrake.analysis.occurrence import NO_SQUEAL_LINES

    if not has_squeal_lines(c):
        return f"Squeal lines: {NO_SQUEAL_LINES}; the families are not compared with measured squeal frequencies."
    text = c.families.get("squeal_comparison") or NO_SQUEAL_LINES
    lines = ", ".join(format_hz(f) for f in c.families["squeal_lines_hz"])
    return f"Squeal lines [Hz]: {lines} ({text})."


def _table_rows(c: ReportContent):
    laws = c.families["laws"]
    squeal = has_squeal_lines(c)
    head = ["family", "frequency [Hz]", "label"] + [f"P unstable, {lw}" for lw in laws] + ["robust (all laws)"]
    if squeal:
        head += ["nearest squeal [Hz]", "distance [Hz]", "squeal match"]
    body = []
    for r in c.table:
        cells = [str(r["family"]), format_hz(r["freq_hz"]), r["label"] or "–"]
        cells += [f"{format_percent_ci(r['p'][lw], r['ci'][lw])} ({r['k'][lw]}/{r['n'][lw]})" for lw in laws]
        cells.append("yes" if r["robust"] else "no")
        if squeal:
            cells += [format_hz(r["nearest_squeal_hz"]),
                      "–" if r["squeal_distance_hz"] is None else f"{r['squeal_distance_hz']:+.0f}", _hit(r["hit"])]
        body.append(cells)
    return head, body


def _surrogate_rows(c: ReportContent):
    head = ["family", "law", "training points", "PCE degree", "Q² (LOO)", "P direct MC", "P surrogate (95 %)",
            "largest total index"]
    body = []
    for s in c.surrogates:
        st = s["sobol"]["outputs"]
        (_, out), = st.items()
        name, val = max(out["ST"].items(), key=lambda kv: kv[1])
        verdict = _verdict(s)
        body.append([str(s["family"]), s["law"], f"{s['n_train']}/{s['n']}", str(s["degree"]), f"{s['q2_loo']:.3f}",
                     f"{100 * s['p_direct']:.1f} %",
                     verdict or format_percent_ci(s["p_surrogate"], s["p_surrogate_ci"]),
                     verdict or f"{name} ({val:.2f})"])
    return head, body


def _verdict(s: dict) -> str | None:
    """``"unusable (Q2 = x)"`` for a surrogate entry flagged unusable, else ``None``."""
    if s.get("surrogate_usable", True):
        return None
    return s.get("verdict") or f"unusable (Q2 = {s['q2_loo']:.2f})"


def _unusable(c: ReportContent) -> list:
    """``(family, law, verdict)`` of the surrogates flagged unusable."""
    return [(s["family"], s["law"], _verdict(s)) for s in c.surrogates if _verdict(s)]


def _unusable_sentence(c: ReportContent) -> str:
    from uqbrake.analysis.family_pce import MIN_USABLE_Q2, UNUSABLE_REASON

    q2_min = next((s.get("q2_min_usable") for s in c.surrogates if s.get("q2_min_usable") is not None),
                  MIN_USABLE_Q2)
    which = "; ".join(f"family {f} under {lw}: {v}" for f, lw, v in _unusable(c))
    return f"{UNUSABLE_REASON.format(q2_min=q2_min)} Unusable here: {which}."


def _band_text(band) -> str:
    """``"0 – 10000"``, ``"from 500"`` or ``"–"`` from ``[low, high or None]`` or ``None`` [Hz]."""
    if band is None:
        return "–"
    low, high = band
    return f"from {low:g}" if high is None else f"{low:g} – {high:g}"


def _model_rows(m: dict):
    opts = ", ".join(f"{k} = {v}" for k, v in m["oracle_options"].items())
    rows = [("study", f"{m['study']} — {m['description']}" if m["description"] else m["study"]),
            ("oracle", m["oracle"] + (f" ({opts})" if opts else "")),
            ("degrees of freedom", ", ".join(str(n) for n in m["n_dof"]) or "not recorded"),
            *([("components", m["components"])] if m.get("components") else []),
            ("realisations", str(m["n_realisations"])),
            ("modes per realisation (median)", f"{m['modes_per_realisation']:g}"),
            ("frequency band [Hz]", _band_text(m["band_hz"])),
            ("friction law", m["friction_law"] or "–"),
            ("roughness", m["roughness"] or "none"),
            ("fixed inputs", ", ".join(f"{k} = {v:g}" for k, v in m["fixed"].items()) or "–")]
    return rows


def _pct(v) -> str:
    return "–" if v is None else f"{v:.2f} %"


def _calibration_rows(cal: dict):
    sm = cal["summary"]
    rows = [("calibration report", cal["source"]), ("model / measured", f"{cal['model']} / {cal['measured']}"),
            ("paired modes", f"{cal['n_paired']} (pairing by {cal['pairing']}), {cal['holdout']} held out"),
            ("mean |frequency error|, nominal", _pct(sm.get("mean_abs_error_pct_before"))),
            ("mean |frequency error|, calibrated", _pct(sm.get("mean_abs_error_pct_calibrated"))),
            ("mean |frequency error|, held-out modes", _pct(sm.get("heldout_mean_abs_error_pct_final"))),
            ("residual diagnosis", cal["verdict"])]
    rows += [(f"calibrated {k}", f"{v['value']:.6g} ± {v['std']:.2g}") for k, v in cal["parameters"].items()]
    return rows


# ---------------------------------------------------------------------------------------- HTML
_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1.2em;color:#222;line-height:1.45}
h1{font-size:1.6em;margin-bottom:.2em}h2{font-size:1.25em;border-bottom:1px solid #ccc;padding-bottom:.2em;
margin-top:1.8em}h3{font-size:1.05em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.88em}
th,td{border:1px solid #ccc;padding:.3em .6em;text-align:left;vertical-align:top}
th{background:#f2f4f7}table.kv th{text-align:left;font-weight:600;white-space:nowrap}
.scroll{overflow-x:auto;max-width:100%}td{overflow-wrap:anywhere}tr:nth-child(even) td{background:#fafbfc}
td.num{text-align:right;font-variant-numeric:tabular-nums}
.note{background:#fff8e1;border-left:4px solid #f0b400;padding:.5em .8em;margin:.6em 0}
.muted{color:#666;font-size:.9em}
img{max-width:100%;height:auto;border:1px solid #e3e3e3;margin:.4em 0}
.grid{display:flex;flex-wrap:wrap;gap:1em}.grid figure{margin:0;flex:1 1 420px;max-width:520px}
figcaption{font-size:.85em;color:#555}
code{background:#f2f2f2;padding:0 .25em;border-radius:3px;font-size:.92em}
"""


def _e(v) -> str:
    return html.escape(str(v))


def _html_table(head, body, numeric=()) -> str:
    out = ["<div class='scroll'><table><thead><tr>", *(f"<th>{_e(h)}</th>" for h in head), "</tr></thead><tbody>"]
    for row in body:
        out.append("<tr>" + "".join(f"<td class='num'>{_e(v)}</td>" if j in numeric else f"<td>{_e(v)}</td>"
                                    for j, v in enumerate(row)) + "</tr>")
    out.append("</tbody></table></div>")
    return "".join(out)


def _kv_table(rows) -> str:
    """Two-column key/value table (keys as row headers)."""
    body = "".join(f"<tr><th>{_e(k)}</th><td>{_e(v)}</td></tr>" for k, v in rows)
    return f"<div class='scroll'><table class='kv'><tbody>{body}</tbody></table></div>"


def _provenance_rows(s: dict):
    return [("store", s["store"]), ("study", s["study"]), ("spec hash (SHA-256)", s["spec_hash"]),
            ("study hash (spec without n)", s["study_hash"]), ("seed", s["seed"]),
            ("realisations (design rows)", f"{s['n']} ({s['n_design']})"),
            ("created / updated (UTC)", f"{s['created_utc']} / {s['updated_utc']}"),
            ("oracle time [s]", f"{s['oracle_s_total']:.1f} in all, median {s['oracle_s_median']:.2f} per realisation")]


def _img(path, alt) -> str:
    data = base64.b64encode(Path(path).read_bytes()).decode("ascii")
    return f"<img alt='{_e(alt)}' src='data:image/png;base64,{data}'>"


def _html_head(c: ReportContent) -> list:
    fam = c.families
    p = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{_e(c.title)}</title>",
         f"<style>{_CSS}</style></head><body>", f"<h1>{_e(c.title)}</h1>",
         (f"<p class='muted'>spec hash {_e(c.provenance['studies'][0]['spec_hash'][:12])}… · "
          f"generated {_e(c.provenance['generated_utc'])} · uqbrake {_e(c.provenance['versions'].get('uqbrake'))}</p>")]
    p += [f"<div class='note'>{_e(n)}</div>" for n in c.notes]
    p.append("<h2>Summary</h2>")
    p.append(f"<p>{fam['n_families']} tracked mode families; {fam['n_unstable']} unstable in at least one "
             f"realisation; {fam['n_robust']} robustly unstable (occurrence above {100 * fam['threshold']:g} % under "
             f"every law: {_e(', '.join(fam['laws']))}). Intervals: {100 * fam['confidence']:g} % "
             f"{_e(fam['interval'])}. Tracker reference: <code>{_e(fam['reference'])}</code>.</p>")
    return p


def _html_model(c: ReportContent) -> list:
    p = ["<h2>Model</h2>"]
    for m in c.model:
        p.append(f"<h3>{_e(m['law'])}</h3>")
        p.append(_kv_table(_model_rows(m)))
        p.append(_html_table(["parameter", "distribution", "unit", "median"],
                             [[q["name"], q["distribution"], q["unit"] or "–", f"{q['median']:.6g}"]
                              for q in m["parameters"]], numeric=(3,)))
    if c.calibration:
        p.append("<h3>Calibration against measured modes</h3>")
        p.append(_kv_table(_calibration_rows(c.calibration)))
    return p


def _html_occurrence(c: ReportContent) -> list:
    p = ["<h2>Occurrence of instability per mode family</h2>"]
    if "occurrence" in c.figures:
        p.append(_img(c.figures["occurrence"], "occurrence chart"))
        squeal = "dashed red: measured squeal frequencies; " if has_squeal_lines(c) else ""
        p.append("<p class='muted'>Stems: direct Monte Carlo occurrence of instability per tracked family, with "
                 f"binomial intervals; markers at 100 %: unstable modes of the deterministic baselines; {squeal}"
                 "dotted: robustness threshold.</p>")
    p.append(f"<p>{_e(squeal_sentence(c))}</p>")
    if c.baselines:
        p.append(_html_table(["deterministic baseline", "unstable frequencies [Hz]"],
                             [[k, ", ".join(format_hz(x) for x in v) or "none"] for k, v in c.baselines.items()]))
    p.append("<h2>Robust and most unstable modes</h2>")
    if c.table:
        head, body = _table_rows(c)
        p.append(_html_table(head, body, numeric=(1,)))
    else:
        p.append("<p>No family is unstable in any realisation.</p>")
    if "mode_shapes" in c.figures:
        p.append("<h3>Mode shapes of the table's first families</h3>")
        p.append(_img(c.figures["mode_shapes"], "mode shapes"))
        p.append("<p class='muted'>Normal displacement (real part, phase-aligned) of each family's representative "
                 "shape around the observed rotor ring; grey: undeformed ring.</p>")
    return p


_WHY_TITLE = "Why each family squeals and what to change"

_WHY_INTRO = ("Per family of the table: its occurrence, growth rates and the energy of its unstable mode "
              "(from the stores); the surrogate whose own check passes (PCE or GP: leave-one-out Q² ≥ 0.5 "
              "of the growth rate; classifier of the CEA's unstable flag: held-out probability inside the "
              "direct-MC interval); the Sobol indices of the instability indicator from that surrogate, "
              "scaled for the classifier by the share of the indicator's variance the declared inputs "
              "explain (the rest is randomness that is not an input), shown where the classifier's held-out "
              "Brier skill is positive; and P[unstable] with each input in its lower and upper third (the "
              "others random).")


def _legend_rows(c: ReportContent):
    from uqbrake.report.why import COMPONENT_LEGEND

    used = {k for e in c.why for k, v in (e["profile"].get("energy_unstable") or {}).items() if v > 0}
    used |= {str(r["label"]).split(" ")[0] for r in c.table if r.get("label")}
    return [[k, v] for k, v in COMPONENT_LEGEND.items() if k in used] or [[k, v] for k, v in COMPONENT_LEGEND.items()]


def _design_rows(c: ReportContent):
    """Design scales differentiated in the why-section, with what each scales (none: no table)."""
    from oracle.fe.design import DESIGN_PARAMETERS

    used = {n for e in c.why for sv in (e.get("sensitivities") or {}).values() for n in sv.get("design_ranked", ())}
    return [[k, f"scale (nominal 1) of {v}"] for k, v in DESIGN_PARAMETERS.items() if k in used]


_WHY_FIGURES = (("growth_rates", "Growth rate of every realisation (filled: unstable), per law."),
                ("energy_shares", "Kinetic-energy shares of the unstable modes, per component (legend: codes)."),
                ("whole_shapes", "The whole brake's shape at its observed nodes (rotor faces, hat, pads, calliper "
                                 "and bracket), median unstable realisation of each family; colour: component, "
                                 "marker size: amplitude."),
                ("surrogate_check", "P[unstable]: direct MC (black, Clopper–Pearson) against the why-section's "
                                    "surrogate (green: its check passes, red: it fails)."))


def _html_why(c: ReportContent) -> list:
    if not c.why:
        return []
    p = [f"<h2>{_WHY_TITLE}</h2>", f"<p class='muted'>{_e(_WHY_INTRO)} Surrogate: {_e(c.surrogate)}.</p>",
         "<h3>Component codes</h3>", _html_table(["code", "component"], _legend_rows(c))]
    if _design_rows(c):
        p += ["<h3>Design parameters</h3>", _html_table(["name", "what it scales"], _design_rows(c))]
    for key, cap in _WHY_FIGURES:
        if key in c.figures:
            p.append(f"<figure>{_img(c.figures[key], key)}<figcaption>{_e(cap)}</figcaption></figure>")
    for e in c.why:
        p.append(f"<h3>family {e['family']}{', ' + _e(e['label']) if e['label'] else ''}, "
                 f"{format_hz(e['freq_hz'])} Hz</h3>")
        p.append("<ul>" + "".join(f"<li>{_e(t)}</li>" for t in e["sentences"]) + "</ul>")
        figs = [(k, v) for k, v in c.figures.items() if k.startswith(f"indicator:{e['family']}:")]
        if figs:
            p.append("<div class='grid'>")
            for k, v in figs:
                p.append(f"<figure>{_img(v, k)}<figcaption>Sobol indices of the instability indicator under "
                         f"{_e(k.split(':', 2)[2])} (intervals: SALib bootstrap)</figcaption></figure>")
            p.append("</div>")
        if e.get("vtu"):
            p.append(f"<p class='muted'>Mode shape for ParaView: <code>vtu/{_e(e['vtu'])}</code></p>")
    return p


def _html_sensitivity(c: ReportContent) -> list:
    p = ["<h2>Sensitivity (Sobol indices of the growth rate)</h2>"]
    sob = [(k, v) for k, v in c.figures.items() if k.startswith("sobol:")]
    if sob:
        p.append("<div class='grid'>")
        for k, v in sob:
            _, f, lw = k.split(":", 2)
            p.append(f"<figure>{_img(v, k)}<figcaption>family {_e(f)} under {_e(lw)}: first-order and total "
                     f"indices of Re λ from the PCE coefficients (bootstrap intervals)</figcaption></figure>")
        p.append("</div>")
    for f, lw, v in _unusable(c):
        p.append(f"<p>family {_e(f)} under {_e(lw)}: Sobol indices {_e(v)} (see the surrogate validation; "
                 f"the why-section shows the surrogate that validates).</p>")
    if not sob and not _unusable(c):
        p.append("<p>No surrogate could be fitted (see below).</p>")
    return p


def _html_surrogates(c: ReportContent) -> list:
    p = ["<h2>Surrogate validation</h2>"]
    if c.surrogates:
        head, body = _surrogate_rows(c)
        p.append(_html_table(head, body))
        if _unusable(c):
            p.append(f"<div class='note'>{_e(_unusable_sentence(c))}</div>")
        p.append("<p class='muted'>P surrogate = (fraction of realisations where the family is present) × "
                 "P[PCE growth rate &gt; 0] over fresh Monte Carlo inputs; the interval combines sampling and "
                 "bootstrap spread.</p>")
    if "validation" in c.figures:
        p.append(_img(c.figures["validation"], "surrogate validation"))
    if c.skipped_surrogates:
        p.append(_html_table(["family", "law", "no surrogate because"], c.skipped_surrogates))
    return p


def _html_provenance(c: ReportContent) -> list:
    p = ["<h2>Provenance</h2>"]
    for s in c.provenance["studies"]:
        p.append(f"<h3>{_e(s['law'])}</h3>")
        p.append(_kv_table(_provenance_rows(s)))
    p.append(_html_table(["stage", "wall time [s]"],
                         [[k, f"{v:.2f}"] for k, v in c.provenance["timings_s"].items()], numeric=(1,)))
    p.append(_html_table(["package", "version"], [[k, v] for k, v in c.provenance["versions"].items()]))
    return p


def render_html(c: ReportContent) -> str:
    """Self-contained HTML page of the report: summary, model, occurrence, why each family squeals,
    growth-rate sensitivity, surrogate validation and provenance sections, in that order."""
    p = [*_html_head(c), *_html_model(c), *_html_occurrence(c), *_html_why(c), *_html_sensitivity(c),
         *_html_surrogates(c),
         *_html_provenance(c), "</body></html>"]
    return "\n".join(p)


# ------------------------------------------------------------------------------------ Markdown
def _md_table(head, body) -> str:
    def cell(v):
        return str(v).replace("|", "\\|")

    lines = ["| " + " | ".join(cell(h) for h in head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in body]
    return "\n".join(lines)


def _md_why(c: ReportContent, rel) -> list:
    """Markdown lines of the why-section (none without entries); ``rel`` makes figure links."""
    if not c.why:
        return []
    out = [f"## {_WHY_TITLE}", "", f"{_WHY_INTRO} Surrogate: {c.surrogate}.", "", "### Component codes", "",
           _md_table(["code", "component"], _legend_rows(c)), ""]
    if _design_rows(c):
        out += ["### Design parameters", "", _md_table(["name", "what it scales"], _design_rows(c)), ""]
    for key, cap in _WHY_FIGURES:
        if key in c.figures:
            out += [f"![{key}]({rel(c.figures[key])})", "", f"*{cap}*", ""]
    for e in c.why:
        out += [f"### family {e['family']}{', ' + e['label'] if e['label'] else ''}, {format_hz(e['freq_hz'])} Hz",
                "", *[f"- {t}" for t in e["sentences"]], ""]
        out += [f"![{k}]({rel(v)})\n" for k, v in c.figures.items() if k.startswith(f"indicator:{e['family']}:")]
        if e.get("vtu"):
            out += [f"Mode shape for ParaView: `vtu/{e['vtu']}`", ""]
    return out


def render_markdown(c: ReportContent, base: Path) -> str:
    """Markdown of the report; figures are linked relative to ``base`` (the report's folder)."""
    def rel(path):
        return Path(path).resolve().relative_to(Path(base).resolve()).as_posix()

    fam = c.families
    out = [f"# {c.title}", ""]
    out += [f"> {n}\n" for n in c.notes]
    out += ["## Summary", "",
            (f"{fam['n_families']} tracked mode families; {fam['n_unstable']} unstable in at least one realisation; "
             f"{fam['n_robust']} robustly unstable (occurrence above {100 * fam['threshold']:g} % under every law: "
             f"{', '.join(fam['laws'])}). Intervals: {100 * fam['confidence']:g} % {fam['interval']}. "
             f"Tracker reference: `{fam['reference']}`."), "", "## Model", ""]
    for m in c.model:
        out += [f"### {m['law']}", "", _md_table(["", ""], _model_rows(m)), "",
                _md_table(["parameter", "distribution", "unit", "median"],
                          [[q["name"], q["distribution"], q["unit"] or "–", f"{q['median']:.6g}"]
                           for q in m["parameters"]]), ""]
    if c.calibration:
        out += ["### Calibration against measured modes", "", _md_table(["", ""], _calibration_rows(c.calibration)), ""]
    out += ["## Occurrence of instability per mode family", ""]
    if "occurrence" in c.figures:
        out += [f"![occurrence chart]({rel(c.figures['occurrence'])})", ""]
    out += [squeal_sentence(c), ""]
    if c.baselines:
        out += [_md_table(["deterministic baseline", "unstable frequencies [Hz]"],
                          [[k, ", ".join(format_hz(x) for x in v) or "none"] for k, v in c.baselines.items()]), ""]
    out += ["## Robust and most unstable modes", ""]
    if c.table:
        out += [_md_table(*_table_rows(c)), ""]
    else:
        out += ["No family is unstable in any realisation.", ""]
    if "mode_shapes" in c.figures:
        out += [f"![mode shapes]({rel(c.figures['mode_shapes'])})", ""]
    out += _md_why(c, rel)
    out += ["## Sensitivity (Sobol indices of the growth rate)", ""]
    for k, v in c.figures.items():
        if k.startswith("sobol:"):
            out += [f"![{k}]({rel(v)})", ""]
    for f, lw, v in _unusable(c):
        out += [f"family {f} under {lw}: Sobol indices {v} (see the surrogate validation; the why-section "
                "shows the surrogate that validates).", ""]
    out += ["## Surrogate validation", ""]
    if c.surrogates:
        out += [_md_table(*_surrogate_rows(c)), ""]
        if _unusable(c):
            out += [f"> {_unusable_sentence(c)}", ""]
    if "validation" in c.figures:
        out += [f"![surrogate validation]({rel(c.figures['validation'])})", ""]
    if c.skipped_surrogates:
        out += [_md_table(["family", "law", "no surrogate because"], c.skipped_surrogates), ""]
    out += ["## Provenance", "",
            *[_md_table(["", s["law"]], _provenance_rows(s)) + "\n" for s in c.provenance["studies"]],
            _md_table(["stage", "wall time [s]"], [[k, f"{v:.2f}"] for k, v in c.provenance["timings_s"].items()]),
            "", _md_table(["package", "version"], [[k, v] for k, v in c.provenance["versions"].items()]), ""]
    return "\n".join(out)

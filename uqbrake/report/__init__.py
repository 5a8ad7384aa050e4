"""The study report: ``report.html`` (self-contained), ``report.md`` and ``report.json`` from run stores.

* :mod:`.analysis` — tracking and direct MC statistics of the stores (the ``analyze`` functions);
* :mod:`.surrogate` — per-family PCE of the growth rate, Sobol indices, surrogate probability;
* :mod:`.figures` — occurrence chart, Sobol bars, surrogate validation;
* :mod:`.render` — content record and its HTML / Markdown renderings;
* :mod:`.build` — all of it from store folders (:func:`build_report`).
"""

from uqbrake.analysis.study import (
    StudyAnalysis,
    analyze_stores,
    load_store_spec,
    select_report_families,
)
from uqbrake.report.build import (
    ReportFiles,
    build_report,
    collect_report,
    package_versions,
    write_report,
)
from uqbrake.report.render import ReportContent, render_html, render_markdown
from uqbrake.analysis.family_pce import FamilySurrogate, fit_family_surrogate, fit_family_surrogates

__all__ = [
    "FamilySurrogate",
    "ReportContent",
    "ReportFiles",
    "StudyAnalysis",
    "analyze_stores",
    "build_report",
    "collect_report",
    "fit_family_surrogate",
    "fit_family_surrogates",
    "load_store_spec",
    "package_versions",
    "render_html",
    "render_markdown",
    "select_report_families",
    "write_report",
]

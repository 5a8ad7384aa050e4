"""The study report and its figures: ``report.html`` (self-contained), ``report.md`` and
``report.json`` from run stores, and the charts the CLI verbs draw.

* :mod:`.build` — the report from store folders (:func:`build_report`), its content
  (:func:`collect_report`) and files (:func:`write_report`);
* :mod:`.render` — the content record (:class:`ReportContent`) and its HTML / Markdown renderings;
* :mod:`.figures` — the report's figures: occurrence chart, Sobol bars, surrogate validation, mode shapes;
* :mod:`.occurrence_plot` — the Figure-5 style occurrence chart (:func:`plot_occurrence`);
* :mod:`.sobol_plot` — Sobol bar charts (:func:`plot_sobol_bars`);
* :mod:`.convergence_plot` — the surrogate-validation convergence chart (:func:`plot_convergence`).

What a report shows is computed in :mod:`uqbrake.analysis` (tracking and statistics of the stores:
:mod:`uqbrake.analysis.study`; surrogates: :mod:`uqbrake.analysis.family_pce`); this package only
lays it out and draws it. Every chart is a :class:`matplotlib.figure.Figure` saved with ``savefig``:
no pyplot, and the caller's matplotlib backend is left as it is.
"""

from uqbrake.report.build import (
    ReportFiles,
    build_report,
    collect_report,
    package_versions,
    write_report,
)
from uqbrake.report.convergence_plot import plot_convergence
from uqbrake.report.occurrence_plot import plot_occurrence
from uqbrake.report.render import ReportContent, render_html, render_markdown
from uqbrake.report.sobol_plot import plot_sobol_bars

__all__ = [
    "ReportContent",
    "ReportFiles",
    "build_report",
    "collect_report",
    "package_versions",
    "plot_convergence",
    "plot_occurrence",
    "plot_sobol_bars",
    "render_html",
    "render_markdown",
    "write_report",
]

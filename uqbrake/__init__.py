"""uqbrake: stochastic complex eigenvalue analysis of disc-brake squeal.

The workflow package: study specs (:mod:`uqbrake.study.spec`), input distributions
(:mod:`uqbrake.inputs.distributions`), designs (:mod:`uqbrake.inputs.design`), roughness fields
(:mod:`uqbrake.inputs.roughness`), runners and the resumable run store (:mod:`uqbrake.run.runner`,
:mod:`uqbrake.run.store`), mode tracking (:mod:`uqbrake.modes.mac`, :mod:`uqbrake.modes.tracking`,
:mod:`uqbrake.modes.labels`), instability statistics (:mod:`uqbrake.stats.mc`,
:mod:`uqbrake.stats.probability`), sensitivity (:mod:`uqbrake.stats.sensitivity`), calibration against measured
data (:mod:`uqbrake.calibration`) and the ``uqbrake`` command line (:mod:`uqbrake.cli`).
The physics lives in :mod:`oracle`, the regressors in :mod:`surrogates`. Heavy modules
(surrogates, calibration) are imported where used, not here.
"""

from uqbrake.version import __version__
from uqbrake.oracles.matrix_cea import cea_summary, matrix_cea
from uqbrake.run.runner import run_study
from uqbrake.study.spec import SpecError, StudySpec, load_spec
from uqbrake.run.store import RealisationRecord, RunStore, StoreError
from uqbrake.modes.tracking import TrackerSettings, TrackingResult, track_modes


def run_demo(*args, **kwargs):
    """:func:`uqbrake.demo.run_demo` (imported on call: it pulls in the surrogates and plots)."""
    from uqbrake.demo import run_demo as _run_demo

    return _run_demo(*args, **kwargs)


def build_report(*args, **kwargs):
    """:func:`uqbrake.report.build_report` (imported on call)."""
    from uqbrake.report import build_report as _build_report

    return _build_report(*args, **kwargs)


__all__ = [
    "__version__", "matrix_cea", "cea_summary", "load_spec", "StudySpec", "SpecError", "run_study",
    "RunStore", "RealisationRecord", "StoreError", "track_modes", "TrackerSettings", "TrackingResult",
    "run_demo", "build_report",
]

"""uqbrake: stochastic complex eigenvalue analysis of disc-brake squeal.

The workflow package: study specs (:mod:`uqbrake.spec`), input distributions
(:mod:`uqbrake.distributions`), designs (:mod:`uqbrake.design`), roughness fields
(:mod:`uqbrake.roughness`), runners and the resumable run store (:mod:`uqbrake.runner`,
:mod:`uqbrake.store`), mode tracking (:mod:`uqbrake.mac`, :mod:`uqbrake.tracking`,
:mod:`uqbrake.labels`), instability statistics (:mod:`uqbrake.mc_stats`,
:mod:`uqbrake.probability`), sensitivity (:mod:`uqbrake.sensitivity`), calibration against measured
data (:mod:`uqbrake.calibration`) and the ``uqbrake`` command line (:mod:`uqbrake.cli`).
The physics lives in :mod:`oracle`, the regressors in :mod:`surrogates`. Heavy modules
(surrogates, calibration) are imported where used, not here.
"""

from .matrix_cea import cea_summary, matrix_cea
from .runner import run_study
from .spec import SpecError, StudySpec, load_spec
from .store import RealisationRecord, RunStore, StoreError
from .tracking import TrackerSettings, TrackingResult, track_modes


def run_demo(*args, **kwargs):
    """:func:`uqbrake.demo.run_demo` (imported on call: it pulls in the surrogates and plots)."""
    from .demo import run_demo as _run_demo

    return _run_demo(*args, **kwargs)


def build_report(*args, **kwargs):
    """:func:`uqbrake.report.build_report` (imported on call)."""
    from .report import build_report as _build_report

    return _build_report(*args, **kwargs)


__version__ = "0.1.0"
__all__ = [
    "__version__", "matrix_cea", "cea_summary", "load_spec", "StudySpec", "SpecError", "run_study",
    "RunStore", "RealisationRecord", "StoreError", "track_modes", "TrackerSettings", "TrackingResult",
    "run_demo", "build_report",
]

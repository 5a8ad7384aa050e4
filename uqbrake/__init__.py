"""uqbrake: stochastic complex eigenvalue analysis of disc-brake squeal.

The workflow package, in layers that a newcomer walks through in this order: input distributions,
designs and roughness fields (:mod:`uqbrake.inputs`), the oracles (:mod:`uqbrake.oracles`), study
specs (:mod:`uqbrake.study`), the runner and the resumable run store (:mod:`uqbrake.run`), mode
tracking (:mod:`uqbrake.modes`), instability statistics and sensitivity (:mod:`uqbrake.stats`),
analyses of run stores (:mod:`uqbrake.analysis`), calibration against measured data
(:mod:`uqbrake.calibration`), reports (:mod:`uqbrake.report`), the demo (:mod:`uqbrake.demo`) and
the ``uqbrake`` command line (:mod:`uqbrake.cli`). The physics lives in :mod:`oracle`, the
regressors in :mod:`surrogates`.

``import uqbrake`` imports nothing heavy: the names below other than ``__version__`` and
``UqbrakeError`` are looked up in their modules on first use (:pep:`562`). This package sits
above every layer; no module of uqbrake imports from it.

Examples
--------
>>> import uqbrake
>>> spec = uqbrake.load_spec("experiments/hoffmann_mc.toml")  # doctest: +SKIP
>>> summary = uqbrake.run_study(spec, "runs/hoffmann")  # doctest: +SKIP
"""

from __future__ import annotations

import importlib
from types import MappingProxyType

from uqbrake.errors import UqbrakeError
from uqbrake.version import __version__

#: Public name -> the module that defines it, imported on first access.
_LAZY = MappingProxyType({
    "matrix_cea": "uqbrake.oracles.matrix_cea",
    "cea_summary": "uqbrake.oracles.matrix_cea",
    "load_spec": "uqbrake.study.spec",
    "StudySpec": "uqbrake.study.spec",
    "SpecError": "uqbrake.study.spec",
    "run_study": "uqbrake.run.runner",
    "RunSummary": "uqbrake.run.runner",
    "RunStore": "uqbrake.run.store",
    "RealisationRecord": "uqbrake.run.store",
    "StoreError": "uqbrake.run.store",
    "track_modes": "uqbrake.modes.tracking",
    "TrackerSettings": "uqbrake.modes.tracking",
    "TrackingResult": "uqbrake.modes.tracking",
    "build_report": "uqbrake.report.build",
    "demo_plan": "uqbrake.demo",
    "run_demo": "uqbrake.demo",
})

__all__ = ["__version__", "UqbrakeError", *_LAZY]


def __getattr__(name: str):
    """The public name ``name`` from its module (:pep:`562`; called only for names not found here)."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'uqbrake' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})

"""uqbrake: stochastic complex eigenvalue analysis of disc-brake squeal.

The workflow package: study specs, input distributions, designs, runners, run store, mode
tracking, probabilities, sensitivity, calibration, reports and the ``uqbrake`` command line.
The physics lives in :mod:`oracle`, the regressors in :mod:`surrogates`.
"""

from .matrix_cea import cea_summary, matrix_cea

__version__ = "0.1.0"
__all__ = ["__version__", "matrix_cea", "cea_summary"]

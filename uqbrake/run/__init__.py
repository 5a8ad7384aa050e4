"""Running a study: the runner (in-process, local processes or Dask), the resumable run store, and
the BLAS thread settings (pinned for good in processes that own themselves, scoped in library calls),
and the checks of a run's output folder and scheduler before anything starts.

* :mod:`uqbrake.run.runner`
* :mod:`uqbrake.run.store`
* :mod:`uqbrake.run.threads`
* :mod:`uqbrake.run.preflight`
"""

__all__ = ["runner", "store", "threads", "preflight"]

"""Running a study: the runner (local processes or Dask), the resumable run store, BLAS thread
pinning for worker processes.

* :mod:`uqbrake.run.runner`
* :mod:`uqbrake.run.store`
* :mod:`uqbrake.run.threads`
"""

__all__ = ["runner", "store", "threads"]

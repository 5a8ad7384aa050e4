"""Shared pytest set-up: one BLAS thread (see uqbrake/run/threads.py), headless matplotlib."""

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("MPLBACKEND", "Agg")

from uqbrake.run.threads import pin_blas_threads  # noqa: E402

pin_blas_threads(1)

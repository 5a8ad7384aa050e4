"""Shared pytest set-up: one BLAS thread (see uqbrake/run/threads.py), headless matplotlib, and the
FE brake's warm cache (uqbrake/oracles/fe_warm.py) in a temporary folder of this test session,
never the user's own: made by the first process that imports this file (the pytest-xdist
controller, whose workers inherit it), shared by the workers (entries are built under a lock), and
removed when that process exits."""

import atexit
import os
import shutil
import tempfile

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("MPLBACKEND", "Agg")
if "UQBRAKE_TEST_CACHE" not in os.environ:
    os.environ["UQBRAKE_TEST_CACHE"] = tempfile.mkdtemp(prefix="uqbrake-test-cache-")
    atexit.register(shutil.rmtree, os.environ["UQBRAKE_TEST_CACHE"], ignore_errors=True)
os.environ["UQBRAKE_CACHE"] = os.environ["UQBRAKE_TEST_CACHE"]

from uqbrake.run.threads import pin_blas_threads  # noqa: E402

pin_blas_threads(1)

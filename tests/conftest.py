"""Shared pytest set-up: one BLAS thread (see uqbrake/run/threads.py), headless matplotlib, and the
FE brake's warm cache (uqbrake/oracles/fe_warm.py) in a temporary folder of this test process
(removed at exit), never the user's own."""

import atexit
import os
import shutil
import tempfile

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"
os.environ.setdefault("MPLBACKEND", "Agg")
_WARM = tempfile.mkdtemp(prefix="uqbrake-test-cache-")
os.environ["UQBRAKE_CACHE"] = _WARM
atexit.register(shutil.rmtree, _WARM, ignore_errors=True)

from uqbrake.run.threads import pin_blas_threads  # noqa: E402

pin_blas_threads(1)

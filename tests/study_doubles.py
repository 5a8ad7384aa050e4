"""Oracle functions for runner tests (named in specs as ``oracle.name = "python"``,
``function = "study_doubles:NAME"``; this folder must be on ``sys.path``, as pytest puts it)."""

import os
import time

import numpy as np

from oracle.lumped import hoffmann_qep


def _hoffmann(params):
    return hoffmann_qep(params["mu"], k22=params.get("k22", 1.2))


def fails_above(params):
    """Hoffmann, but raises where mu > 0.3 (a stand-in for a singular pencil)."""
    if params["mu"] > 0.3:
        raise np.linalg.LinAlgError(f"singular pencil at mu = {params['mu']:.6f}")
    return _hoffmann(params)


def fails_first_attempt(params, seed=None):
    """Fails on the first attempt (spawn key of length 1) and succeeds on a retry."""
    if len(seed.spawn_key) == 1:
        raise RuntimeError("transient failure on the first attempt")
    return _hoffmann(params)


def slow(params, seed=None):
    """Hoffmann plus a few milliseconds of sleep and a seeded perturbation of k22 (so the record
    depends on the realisation's seed), for interruption tests."""
    time.sleep(0.004)
    dk = 1e-3 * np.random.default_rng(seed).standard_normal()
    return hoffmann_qep(params["mu"], k22=params.get("k22", 1.2) + dk)


#: Environment variable with the nap of :func:`paced` [s].
PACE_ENV = "STUDY_DOUBLES_PACE_S"


def paced(params, seed=None):
    """:func:`slow`'s result (without its own sleep) after a nap of ``$STUDY_DOUBLES_PACE_S``
    seconds (default 0.02): slow enough to kill a multi-worker run mid-way, and a reference run
    can set the nap to 0 (the nap is wall time only: the record is the same, bit for bit)."""
    time.sleep(float(os.environ.get(PACE_ENV, "0.02")))
    dk = 1e-3 * np.random.default_rng(seed).standard_normal()
    return hoffmann_qep(params["mu"], k22=params.get("k22", 1.2) + dk)


def dies_above(params):
    """Hoffmann, but the worker process dies (no exception, no clean-up) where mu > 0.3."""
    if params["mu"] > 0.3:
        import os

        os._exit(3)
    return _hoffmann(params)

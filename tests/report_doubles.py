"""Oracle functions for the report's surrogate-usability test (``oracle.name = "python"``,
``function = "report_doubles:NAME"``; this folder is on ``sys.path`` under pytest)."""

import numpy as np

from oracle.lumped import hoffmann_qep

#: A study of one of these functions (``fn``) under the name ``name``: 60 LHS realisations of
#: mu ~ U(0.1, 0.4) and k22 ~ U(1.1, 1.3).
SPEC = """
[study]
name = "{name}"
seed = 5
n = 60
[design]
method = "lhs"
[oracle]
name = "python"
function = "report_doubles:{fn}"
[parameters.mu]
dist = "uniform"
low = 0.1
high = 0.4
[parameters.k22]
dist = "uniform"
low = 1.1
high = 1.3
"""


def declared(params):
    """Damped Hoffmann model at the declared inputs: the growth rate is a smooth function of them."""
    return hoffmann_qep(params["mu"], k22=params["k22"], c1=0.08, c2=0.08)


def seed_driven(params, seed=None):
    """Damped Hoffmann model whose friction and stiffness are drawn from the realisation's seed,
    ignoring the declared inputs: to a surrogate of those inputs the growth rate is pure noise
    (as i.i.d. roughness that is not an input is)."""
    u = np.random.default_rng(seed).random(2)
    return hoffmann_qep(0.1 + 0.3 * u[0], k22=1.1 + 0.2 * u[1], c1=0.08, c2=0.08)


def sign_declared(params, seed=None):
    """One DOF with negative damping ``c = -(mu - 0.25) s``: the growth rate ``(mu - 0.25) s / 2`` has
    its sign from the declared ``mu`` and its size from ``s = exp(1.5 z)``, ``z`` drawn from the
    realisation's seed. A regression of the growth rate on the inputs explains little of it (Q2
    about 0.1); a classifier of the unstable flag explains all of it (onset at mu = 0.25)."""
    s = np.exp(1.5 * np.random.default_rng(seed).standard_normal())
    c = -(params["mu"] - 0.25) * s * 20.0
    return np.eye(1), np.array([[c]]), np.array([[(2 * np.pi * 50.0) ** 2 * params["k22"]]])


def velocity_hoffmann(params):
    """Hoffmann's undamped model with the kinetic level of a velocity law as its friction:
    ``mu = mu_k`` (``mu_s >= mu_k`` carried along, as the FE brake's law takes both). Scaling both
    by ``kappa`` goes unstable at ``kappa mu_k`` = the closed-form onset."""
    if params["mu_s"] < params["mu_k"]:
        raise ValueError(f"mu_s = {params['mu_s']} below mu_k = {params['mu_k']}")
    return hoffmann_qep(params["mu_k"], k22=params["k22"])

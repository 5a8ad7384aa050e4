"""The oracle a study names: a picklable callable ``oracle(params, seed=None) -> CEAResult`` per
oracle kind (lumped models, user matrices, a Python function, the FE brake, its reduced-order
model), and the one-shot CEA of user matrices behind ``uqbrake cea``.

* :mod:`uqbrake.oracles.registry`
* :mod:`uqbrake.oracles.rom`
* :mod:`uqbrake.oracles.matrix_cea`
"""

__all__ = ["registry", "rom", "matrix_cea"]

"""Statistics of tracked families: probabilities of instability with intervals, direct Monte
Carlo statistics per family, Sobol sensitivity indices.

* :mod:`uqbrake.stats.probability`
* :mod:`uqbrake.stats.mc`
* :mod:`uqbrake.stats.sensitivity`
"""

__all__ = ["probability", "mc", "sensitivity"]

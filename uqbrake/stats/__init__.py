"""Statistics of tracked families: probabilities of instability with intervals, direct Monte
Carlo statistics per family, Sobol sensitivity indices.

* :mod:`uqbrake.stats.probability` — where every probability of instability and its interval is
  computed: the binomial (Wilson, Clopper–Pearson) intervals, the direct MC occurrence ``k/n``
  (:func:`~uqbrake.stats.probability.count_probability`), a surrogate's probability over fresh
  inputs (:func:`~uqbrake.stats.probability.surrogate_probability`) and its scaling by a family's
  presence (:func:`~uqbrake.stats.probability.presence_scaled`); every other module calls these;
* :mod:`uqbrake.stats.mc` — per-family and per-law occurrence tables, robust flags, measured squeal
  frequencies;
* :mod:`uqbrake.stats.sensitivity` — Sobol indices from PCE coefficients or by SALib.
"""

__all__ = ["probability", "mc", "sensitivity"]

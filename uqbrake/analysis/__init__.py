"""From run stores to answers: tracked families and their occurrence of instability, surrogates
per family and per store, and their validation against direct Monte Carlo.

* :mod:`uqbrake.analysis.occurrence`
* :mod:`uqbrake.analysis.study`
* :mod:`uqbrake.analysis.family_pce`
* :mod:`uqbrake.analysis.family_fit`
* :mod:`uqbrake.analysis.store_fit`
* :mod:`uqbrake.analysis.validation`
"""

__all__ = ["occurrence", "study", "family_pce", "family_fit", "store_fit", "validation"]

"""Active learning: fewer oracle runs for P[unstable] (``uqbrake learn``).

``criteria.py`` (the learning function, the next batch, the estimate with its interval, the stop
rule), ``loop.py`` (AK-MCS on a fixed population, batched), ``margins.py`` (limit states of a
realisation: the coupled pair's discriminant, the raw growth rate), ``study.py`` (a study's design
as the population, run into its store, every choice recorded).
"""

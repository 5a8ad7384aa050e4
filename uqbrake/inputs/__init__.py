"""What is uncertain and how it is sampled: marginal distributions, designs on the unit
hypercube, lining roughness fields, and the safe arithmetic expressions that parameter-dependent
scale factors are written in.

* :mod:`uqbrake.inputs.distributions`
* :mod:`uqbrake.inputs.design`
* :mod:`uqbrake.inputs.roughness`
* :mod:`uqbrake.inputs.expressions`
"""

__all__ = ["distributions", "design", "roughness", "expressions"]

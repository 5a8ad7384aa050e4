"""What is uncertain and how it is sampled: marginal distributions, designs on the unit
hypercube, lining roughness fields, the safe arithmetic expressions that scale factors are
written in, and the typed reading of TOML tables that specs are validated with.

* :mod:`uqbrake.inputs.distributions`
* :mod:`uqbrake.inputs.design`
* :mod:`uqbrake.inputs.roughness`
* :mod:`uqbrake.inputs.expressions`
* :mod:`uqbrake.inputs.tables`
"""

__all__ = ["distributions", "design", "roughness", "expressions", "tables"]

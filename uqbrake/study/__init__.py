"""Study specs: the TOML file that declares oracle, parameters, design, seed and outputs,
validated completely on load.

* :mod:`uqbrake.study.spec`
"""

__all__ = ["spec"]

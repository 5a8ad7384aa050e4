"""uqbrake: stochastic complex eigenvalue analysis of disc-brake squeal."""

__version__ = "0.1.0"
__all__ = ["__version__"]

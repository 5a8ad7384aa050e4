"""Plots of study results (matplotlib, headless Agg backend)."""

from .occurrence import plot_occurrence

__all__ = ["plot_occurrence"]

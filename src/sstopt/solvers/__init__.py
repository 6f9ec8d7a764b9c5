"""Solvers of optimal-control problems: direct collocation and indirect shooting."""

from .collocation import RadauMesh, clear_cache, transcribe
from .direct import DirectCollocation, DirectOptions
from .driver import METHODS, solve

__all__ = ["METHODS", "DirectCollocation", "DirectOptions", "RadauMesh", "clear_cache", "solve",
           "transcribe"]

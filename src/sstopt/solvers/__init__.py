"""Solvers of optimal-control problems: direct collocation and (separately) indirect shooting."""

from .collocation import RadauMesh, clear_cache, transcribe
from .direct import DirectCollocation, DirectOptions

__all__ = ["DirectCollocation", "DirectOptions", "RadauMesh", "clear_cache", "transcribe"]

"""Configuration: cases, presets, TOML files and ``--set`` overrides."""

from .case import Case, Mission, SolverOptions

__all__ = ["Case", "Mission", "SolverOptions"]

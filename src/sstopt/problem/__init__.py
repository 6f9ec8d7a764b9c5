"""Optimal-control problems: the generic form and the SSTO ascent built from the model."""

from .ascent import ascent_problem, energy_state_guess
from .ocp import InitialGuess, OptimalControlProblem, ProblemInfeasible

__all__ = ["InitialGuess", "OptimalControlProblem", "ProblemInfeasible", "ascent_problem",
           "energy_state_guess"]

"""Lagrange costs for methods that handle Mayer costs only (the indirect shooting).

:meth:`OptimalControlProblem.mayer_form <sstopt.problem.ocp.OptimalControlProblem.mayer_form>`
appends the running cost as a last state ``J_L`` (``dJ_L/dt = L``,
``J_L(0) = 0``, ``J = phi + J_L(tf)``).  This module converts guesses and
solutions between a problem and its Mayer form: the extra state is the
running integral of ``L`` along the guess, and its costate is 1
(``dJ/dJ_L``) throughout.  The one definition of that conversion: the
driver and the indirect entry points (:func:`~sstopt.solvers.indirect.solve_indirect`,
:func:`~sstopt.solvers.indirect.polish`) all use it.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..problem.ocp import InitialGuess, OptimalControlProblem
from ..solution import Solution


def running_cost(problem: OptimalControlProblem, t: np.ndarray, x: np.ndarray,
                 u: np.ndarray) -> np.ndarray:
    """``integral_0^t L dt`` at every time (trapezoidal), for a numeric history."""
    L = np.broadcast_to(np.asarray(problem.lagrange(x, u, list(problem.parameter_values)),
                                   float), t.shape)
    return np.concatenate([[0.0], np.cumsum(0.5 * (L[1:] + L[:-1]) * np.diff(t))])


def to_mayer(guess: InitialGuess | Solution | None, problem: OptimalControlProblem,
             mayer: OptimalControlProblem) -> InitialGuess | Solution | None:
    """``guess`` of ``problem`` as a guess (or solution) of its Mayer form ``mayer``."""
    if guess is None or mayer is problem:
        return guess
    extra = running_cost(problem, np.asarray(guess.t, float), guess.x, guess.u)
    x = np.vstack([guess.x, extra])
    lam = None if guess.costates is None else np.vstack([guess.costates,
                                                         np.ones(guess.t.size)])
    if isinstance(guess, Solution):
        return dataclasses.replace(guess, problem=mayer, x=x, costates=lam,
                                   info=dict(guess.info), checks=dict(guess.checks))
    return dataclasses.replace(guess, x=x, costates=lam)


def from_mayer(sol: Solution, problem: OptimalControlProblem) -> Solution:
    """A solution of the Mayer form as a solution of ``problem`` (the extra state dropped)."""
    if sol.problem is problem or sol.x.shape[0] == problem.n_x:
        return dataclasses.replace(sol, problem=problem)
    n = problem.n_x
    out = dataclasses.replace(
        sol, problem=problem, x=sol.x[:n],
        costates=None if sol.costates is None else sol.costates[:n])
    out.info = {**sol.info, "mayer_form": {"cost_state": sol.problem.state_names[n],
                                           "J_L": float(sol.x[n, -1])}}
    return out

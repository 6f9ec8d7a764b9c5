"""One entry point for every solver: ``solve(case, method=...)``."""

from __future__ import annotations

from ..config.case import Case
from ..problem.ascent import ascent_problem
from ..problem.ocp import InitialGuess, OptimalControlProblem
from ..solution import Solution
from .direct import DirectCollocation, DirectOptions

#: Methods accepted by :func:`solve`.
METHODS = ("direct", "indirect", "auto")


def solve(case: Case | OptimalControlProblem, method: str = "direct",
          guess: Solution | InitialGuess | None = None, *, cold_fallback: bool = True
          ) -> Solution:
    """Solve the minimum-fuel ascent of ``case`` (or any OCP) and return a :class:`Solution`.

    Parameters
    ----------
    case : Case or OptimalControlProblem
        The case (its ascent problem is built) or a ready problem.
    method : {"direct", "indirect", "auto"}
        "direct": Radau collocation + IPOPT.  "indirect": the seed's adjoint
        shooting, started from ``guess`` (costates needed) or from its own
        continuation.  "auto": direct first; its costate estimates start the
        indirect solver, which polishes the answer; if that fails the direct
        answer stands and its message says so.
    guess : Solution or InitialGuess, optional
        A neighbouring solution for a warm start.
    cold_fallback : bool
        Whether a failed warm start is followed by a cold start (direct solver).
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    problem = ascent_problem(case) if isinstance(case, Case) else case
    options = (DirectOptions.from_case(case) if isinstance(case, Case) else DirectOptions())
    if method == "direct":
        return DirectCollocation(options).solve(problem, guess, cold_fallback=cold_fallback)
    from . import indirect  # noqa: PLC0415  (optional until the indirect solver lands)

    if method == "indirect":
        return indirect.solve_indirect(problem, guess)
    direct = DirectCollocation(options).solve(problem, guess, cold_fallback=cold_fallback)
    return indirect.polish(problem, direct)

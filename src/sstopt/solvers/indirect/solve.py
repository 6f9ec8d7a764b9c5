"""The indirect solver's entry point: from a guess (or from scratch) to a checked solution.

The unknown initial costates (and the final time, or the value of the
stopping state when it is free) are found by a damped Newton iteration on
the terminal residuals, trying the active sets of the terminal upper bounds
that the guess suggests.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ...problem.ocp import InitialGuess, OptimalControlProblem
from ...solution import Solution, unsolved_solution
from ...status import Status
from ..mayer import from_mayer, to_mayer
from .assemble import assemble_solution
from .newton import NewtonResult
from .options import IndirectOptions
from .scope import unsupported
from .setup import ShootingSetup, make_setup, refine_setup, start_from, stop_index

# The continuation from scratch, the costate estimates and the search for lambda_Q = 0 are
# imported where they are used: the polish of a direct solution (--method auto) needs none.

__all__ = ["solve_from", "solve_indirect"]


def solve_indirect(problem: OptimalControlProblem, guess: InitialGuess | Solution | None = None,
                   options: IndirectOptions | None = None, *,
                   reference: Solution | None = None, method: str = "indirect") -> Solution:
    """Solve ``problem`` by the seed's indirect method (Newton shooting on the adjoints).

    Parameters
    ----------
    problem : OptimalControlProblem
        The problem.
    guess : InitialGuess or Solution, optional
        A start with costates (``dJ/dx``): a direct solution, a neighbouring
        indirect solution; its control (interpolated in time) starts the
        control law.  Without costates (or without a guess): a problem with
        a ``stop_state`` (the ascent) is started by the seed's continuation
        from short trajectories
        (:func:`~.continuation.continuation_from_scratch`), other problems
        from :func:`~.costates.estimate_costates` on their own guess (or on
        a straight line,
        :meth:`~sstopt.problem.ocp.OptimalControlProblem.linear_guess`, without one).
    options : IndirectOptions, optional
        Options.
    reference : Solution, optional
        A solution whose objective the answer must match (``objective_tol``).
    method : str
        Label stored in the returned solution.

    Returns
    -------
    Solution
        ``status`` "optimal" only after every check (see
        :mod:`~.assemble`); ``info["shooting"]`` has the unknowns, residuals
        and the Newton log.
    """
    t_start = time.perf_counter()
    o = options or IndirectOptions()
    why = unsupported(problem)
    if why is not None:
        return unsolved_solution(problem, method, Status.NOT_CONVERGED,
                                 f"Indirect method: {why}.")
    user = problem
    problem = user.mayer_form()
    guess = to_mayer(guess, user, problem)
    if guess is None or guess.costates is None:
        from .continuation import continuation_from_scratch  # noqa: PLC0415
        from .costates import estimate_costates  # noqa: PLC0415

        if stop_index(problem, o) is not None:
            return from_mayer(continuation_from_scratch(problem, options=o), user)
        base = guess if guess is not None else (
            problem.initial_guess() if problem.initial_guess is not None
            else problem.linear_guess())
        if isinstance(base, Solution):
            base = base.as_guess()
        guess = estimate_costates(problem.with_scales(base), base)
    sol = solve_from(problem, guess, o, reference=reference, method=method)
    sol.timings["total"] = time.perf_counter() - t_start
    return from_mayer(sol, user)


def _structures(problem: OptimalControlProblem, guess, o: IndirectOptions):
    """Active-set candidates ``(stop_fixed, active_upper)`` in the order to try.

    First the active set the guess suggests (an upper bound the guess ends
    strictly inside is taken inactive), then all upper bounds active, then none.
    """
    s = stop_index(problem, o)
    g = guess.as_guess() if isinstance(guess, Solution) else guess
    uppers = tuple(problem.final_upper)

    def inside(i: int) -> bool:
        b = float(problem.final_upper[i])
        return bool(g.x[i, -1] < b - 1e-6 * max(abs(b), float(problem.x_scale[i])))

    first = tuple(i for i in uppers if not inside(i))
    out: list[tuple[bool | None, tuple[int, ...]]] = []
    for act in (first, uppers, ()):
        cand = (None if s is None else bool(s in problem.final_equalities or s in act), act)
        if cand not in out:
            out.append(cand)
    return out


def solve_from(problem: OptimalControlProblem, guess: InitialGuess | Solution,
               o: IndirectOptions, *, reference: Solution | None = None,
               method: str = "indirect") -> Solution:
    """Shoot from a guess with costates, over the candidate active sets of the terminal bounds.

    The first candidate that passes every check is returned; when none does,
    the last attempt, with ``info["active_set_attempts"]`` listing those tried.
    ``problem`` is in Mayer form (see :mod:`sstopt.solvers.mayer`).
    """
    attempts: list[Solution] = []
    s = stop_index(problem, o)
    deadline = (time.monotonic() + o.time_limit_s) if math.isfinite(o.time_limit_s) else None
    for stop_fixed, active in _structures(problem, guess, o):
        if attempts and deadline is not None and time.monotonic() > deadline:
            break                          # out of time: no other active set
        t0 = time.perf_counter()
        if s is not None and not stop_fixed and o.free_stop == "search":
            from .stop_search import search_lambda_q_zero  # noqa: PLC0415

            sol = search_lambda_q_zero(problem, guess, o, reference=reference, method=method)
        else:
            setup = make_setup(problem, o, stop_fixed=stop_fixed, active_upper=active)
            build = time.perf_counter() - t0
            setup, z0 = start_from(setup, guess)
            nr = setup.newton(z0, deadline=deadline)
            sol = assemble_solution(setup, nr, method=method, reference=reference,
                                    timings={"build": build,
                                             "solve": time.perf_counter() - t0 - build})
            sol = _finer_until_accurate(setup, nr, sol, reference=reference, method=method,
                                        deadline=deadline)
        attempts.append(sol)
        if sol.success or not _wrong_active_set(sol):
            break
        if sol.costates is not None and np.all(np.isfinite(sol.costates)):
            guess = sol
    best = next((a for a in attempts if a.success), attempts[-1])
    if len(attempts) > 1:
        best.info["active_set_attempts"] = [a.info.get("shooting", {}).get("active_upper")
                                            for a in attempts]
    return best


#: Checks that measure the integration accuracy only (more steps may pass them).
ACCURACY_CHECKS = frozenset({"hamiltonian_max_dev", "refined_change", "resim_max_rel_error"})


def _finer_until_accurate(setup: ShootingSetup, nr: NewtonResult, sol: Solution, *,
                          reference: Solution | None, method: str,
                          deadline: float | None = None) -> Solution:
    """Double the steps while only accuracy checks fail (up to ``options.max_steps``; none
    started past ``deadline``, a ``time.monotonic()``)."""
    doubled = 0
    t0 = time.perf_counter()
    while (not sol.success and nr.converged and sol.info.get("failed_checks")
           and (deadline is None or time.monotonic() <= deadline)
           and set(sol.info["failed_checks"]) <= ACCURACY_CHECKS
           and 2 * setup.layout.steps <= setup.options.max_steps):
        fine = refine_setup(setup, dataclasses.replace(setup.options,
                                                       steps=2 * setup.layout.steps), nr.z)
        nr_fine = fine.newton(nr.z, deadline=deadline)
        if not nr_fine.converged:
            break
        setup, nr, doubled = fine, nr_fine, doubled + 1
        sol = assemble_solution(setup, nr, method=method, reference=reference,
                                timings={**sol.timings, "finer": time.perf_counter() - t0})
    if doubled:
        sol.info["steps_doubled"] = doubled
        if sol.success:
            sol.message += (f" The integration steps were doubled {doubled} time(s) to pass "
                            f"the accuracy checks.")
    return sol


def _wrong_active_set(sol: Solution) -> bool:
    return bool(sol.checks.get("inequality_multiplier_sign_ok") is False
                or sol.checks.get("final_upper_violated"))

"""The direct solver: Radau collocation with mesh refinement, checks and recovery.

:class:`DirectCollocation` turns any :class:`~sstopt.problem.OptimalControlProblem`
into a :class:`~sstopt.solution.Solution`.  A cold start needs no stored
solution: it starts from the problem's generic guess on a coarse mesh with
the final time capped (long horizons on coarse meshes produce artefacts),
then refines the mesh where the estimated error of the dynamics exceeds
``refinement.tol``, with free knots on the detected switches of the control
(:mod:`sstopt.solvers.refinement`), warm-starting each level from the
previous one.  The answer is called "optimal" only with the evidence in
``checks`` (:func:`sstopt.solvers.verdict.standard_failures`): IPOPT
converged, the mesh converged (error estimate and objective change), the
minimum principle holds at every point with the costates from the NLP
multipliers (:mod:`sstopt.solvers.certificate`; a control on its bounds is
fine where the switching function holds it there), an arc-by-arc
``solve_ivp`` re-simulation reproduces the states (in state scales) and the
final time is not on a safeguard bound (``tf_upper_is_safeguard``);
otherwise the solver restarts from other guesses, and reports
"not_converged" or "infeasible" with the reason.
"""

from __future__ import annotations

import dataclasses
import time
import weakref
from typing import Any

from ..problem.ocp import InitialGuess, OptimalControlProblem, ProblemInfeasible
from ..solution import Solution, unsolved_solution
from ..status import Status
from .basins import guard_basin
from .budget import Budget, BudgetExhausted
from .direct_checks import IPOPT_INFEASIBLE, Level, WarmStart, failed
from .direct_levels import WARM_CAP_LIFTS, Levels, beyond, first_cap, screen_tol
from .options import DirectOptions
from .radau import RadauMesh

__all__ = ["DirectCollocation", "DirectOptions", "IPOPT_INFEASIBLE", "WARM_CAP_LIFTS",
           "WarmStart"]


class DirectCollocation:
    """Radau collocation + IPOPT with multi-start screening, mesh refinement and checks.

    A cold start screens several generic guesses on a moderate mesh (the
    problem's own guess at its natural duration and rescaled to
    ``tf_guess``, on two meshes) and refines a converged one until the mesh and
    the re-simulation checks pass: the first to converge (the finest screening mesh
    first), or with ``screen_all`` the best by objective; when it does not certify,
    the other candidates follow by objective, skipping those with the objective of one
    refined already.  A warm start solves on the neighbour's last two meshes (the
    first, like a screen, at ``screen_nlp_tol``) and falls back to a cold start if
    that fails.

    Parameters
    ----------
    options : DirectOptions, optional
        Numerical options.
    """

    method = "direct"

    def __init__(self, options: DirectOptions | None = None):
        self.options = options or DirectOptions()

    @staticmethod
    def options_class() -> type[DirectOptions]:
        """The options dataclass of this solver."""
        return DirectOptions

    # ------------------------------------------------------------------
    def solve(self, problem: OptimalControlProblem,
              guess: InitialGuess | Solution | None = None, *,
              cold_fallback: bool = True, diagnose: bool = True) -> Solution:
        """Solve ``problem``; from ``guess`` (warm start) or from its generic guesses (cold).

        With ``cold_fallback`` (default) a warm start that fails is followed by
        a cold start; continuation walks turn it off to halve their step instead.
        With ``diagnose`` (default) and ``cold_fallback``, an answer that is neither
        optimal nor proved infeasible gets the problem's ``diagnose`` sentence
        (:meth:`_diagnose`); an optimiser's inner solves (sizing) turn it off.
        """
        t_start = time.perf_counter()
        self._budget = Budget.from_options(self.options)
        problem = problem.with_scales(
            (guess.as_guess() if isinstance(guess, Solution) else guess)
            if problem.initial_guess is None else None)
        log: list[dict[str, Any]] = []
        results: list[Solution] = []
        sol = None
        proof = None if guess is None else _proof(problem, self.method)
        try:
            if proof is not None:
                sol = proof     # proved unreachable: no warm start can help
                results.append(sol)
            elif guess is not None:
                sol = self._warm(problem, guess, log)
                results.append(sol)
                if sol.success:   # distinct local optima: a basin jump is checked against cold
                    start = guess.as_guess() if isinstance(guess, Solution) else guess
                    sol = guard_basin(problem, start, sol,
                                      [("cold", lambda: self._cold(problem, log, results))],
                                      tie_tol=self.options.refinement.objective_tol)
            if sol is None or (not sol.success and cold_fallback and not proof
                               and not self._budget.exhausted):
                sol = self._cold(problem, log, results)
        except BudgetExhausted as exc:
            # out of time between levels: the best answer so far, else none at all
            sol = _out_of_budget(problem, self.method, results, str(exc))
        proofs = [r for r in results if r.info.get("infeasibility_proof")]
        if proofs:
            best = proofs[0]     # a proof of infeasibility outranks every failed attempt
        else:
            best = min(results, key=_rank) if not sol.success and results else sol
            diagnosed = [r for r in results if r.status == Status.INFEASIBLE and r is not best]
            if not best.success and best.status != Status.INFEASIBLE and diagnosed:
                best.message += (f" Another start was diagnosed infeasible: "
                                 f"{diagnosed[0].message}")
        # IPOPT's "infeasible" is local (it found no feasible point near its path): it is
        # diagnosed like a failure; only a proof of infeasibility is not
        if (diagnose and cold_fallback and problem.diagnose is not None
                and not best.success and not best.info.get("infeasibility_proof")
                and not self._budget.exhausted and not self._budget.expired()):
            self._diagnose(problem, best)
        return account(best, log, t_start)

    def _diagnose(self, problem: OptimalControlProblem, sol: Solution) -> None:
        """Add the problem's ``diagnose`` sentence to the unsolved ``sol`` (the hook's
        docstring in :class:`~sstopt.problem.ocp.OptimalControlProblem`).

        Only for a final answer (``cold_fallback``): a walk's failed step is halved, not
        diagnosed, and an optimiser's inner solves turn it off (``diagnose=False``: each
        diagnosis is a solve of another problem).  The hook's ``solve(other)`` is this
        solver with its options, except that it screens every start before refining the
        best (``screen_all``): a diagnosis wants the best local optimum of the other
        problem, as evidence, more than the first.
        """
        def solve(other: OptimalControlProblem) -> Solution:
            options = dataclasses.replace(self._budget.remaining_options(self.options),
                                          screen_all=True)
            return DirectCollocation(options).solve(other)

        t0 = time.perf_counter()
        note = problem.diagnose(solve)
        sol.timings["diagnosis"] = time.perf_counter() - t0
        if note:
            # the evidence first: it may overrule the solver's generic advice that follows
            sol.message = f"{note} {sol.message}"
            sol.info["diagnosis"] = note

    # ------------------------------------------------------------------
    def _cold(self, problem, log, results) -> Solution:
        o, levels = self.options, Levels(self.options, self.method, self._budget)
        try:
            base = (problem.initial_guess() if problem.initial_guess is not None
                    else problem.linear_guess())
        except ProblemInfeasible as exc:
            sol = _infeasible(problem, self.method, exc)
            results.append(sol)
            return sol
        rescaled = InitialGuess(t=base.t * (problem.tf_guess / base.tf), x=base.x, u=base.u)
        starts = [(base, o.screen_intervals[0]), (rescaled, o.screen_intervals[0])]
        starts += [(base, n) for n in o.screen_intervals[1:]]
        if not o.screen_all and len(starts) > 2:
            starts = [starts[-1], *starts[:-1]]     # the finest screening mesh first
        cap = first_cap(problem, o.coarse_tf_cap * max(problem.tf_guess, base.tf))
        tol = screen_tol(o)
        candidates: list[tuple[Level, float]] = []
        failures: list[Solution] = []
        seen: list[float] = []        # objectives of the screened candidates already refined
        for k, (g, n) in enumerate(starts):
            lv, cap_k = levels.solve(problem, g, RadauMesh.uniform(n, o.degree), cap,
                                     log, f"screen {k}", tol=tol)
            if lv.res.success:
                candidates.append((lv, cap_k))
                if not o.screen_all:
                    # Refine the first candidate at once: if it certifies, the other
                    # starts are not needed (they found the same optimum on every case of
                    # the study, benchmarks/bench_direct.py --screen-all compares).
                    seen.append(lv.J)
                    sol = levels.refine(problem, [lv], cap_k, log)
                    results.append(sol)
                    if sol.success or self._budget.exhausted:
                        return sol     # certified, or the refinement the budget ended
                    failures.append(sol)
            else:
                failures.append(failed(self.method, problem, lv))
        if not candidates:
            sol = min(failures, key=_rank)
            if all(f.status == Status.INFEASIBLE for f in failures):
                sol.status = Status.INFEASIBLE
            results.append(sol)
            return sol
        candidates.sort(key=lambda c: c[0].J)
        for lv, cap_k in candidates:
            if any(abs(lv.J - J) < 10 * o.refinement.objective_tol for J in seen):
                continue          # the same local solution from another start
            seen.append(lv.J)
            sol = levels.refine(problem, [lv], cap_k, log)
            results.append(sol)
            if sol.success or self._budget.exhausted:
                return sol
        return min(results, key=_rank)

    def _warm(self, problem, guess, log) -> Solution:
        o, levels = self.options, Levels(self.options, self.method, self._budget)
        g = guess.as_guess() if isinstance(guess, Solution) else guess
        # a direct Solution carries its WarmStart (mesh history, NLP meshes and optima); an
        # InitialGuess may carry one too (its hint, or one a study built or kept)
        ws = guess.warm_start if isinstance(guess.warm_start, WarmStart) else WarmStart()
        meshes, points, nlp_meshes = ws.meshes, ws.points, ws.nlp_meshes
        n = meshes[-2] if len(meshes) > 1 else o.screen_intervals[0]
        mesh = RadauMesh.uniform(n, o.degree)
        # on the guess's own last-but-one NLP when its optimum is known
        if points and nlp_meshes and len(nlp_meshes) > 1:
            start = nlp_meshes[-2]
            if start is not None and start.degree == o.degree:
                mesh = start
        cap = first_cap(problem, o.coarse_tf_cap * max(problem.tf_guess, float(g.t[-1])))
        cap_limit = None if cap is None else cap * 2.0**WARM_CAP_LIFTS
        # the first level plays the cold start's screen: it starts the refinement and gives
        # the objective the mesh change is measured from, at the screens' tolerance
        lv, cap = levels.solve(problem, g, mesh, cap, log, "warm", points or {},
                               tol=screen_tol(o), cap_limit=cap_limit)
        if beyond(cap, cap_limit):
            return levels.left_neighbourhood(problem, lv, cap, cap_limit)
        if not lv.res.success:
            return failed(self.method, problem, lv)
        return levels.refine(problem, [lv], cap, log, points or {}, cap_limit=cap_limit)


# ----------------------------------------------------------------------
def _rank(sol: Solution) -> tuple:
    """Order candidates: optimal first, then by objective."""
    return (not sol.success, sol.status == Status.INFEASIBLE, sol.objective)


def _out_of_budget(problem: OptimalControlProblem, method: str, results: list[Solution],
                   reason: str) -> Solution:
    """The best answer of ``results`` when the budget ended the solve (``reason``), or none.

    An optimal answer found before stays optimal; any other is ``not_converged`` with the
    reason added.
    """
    if results:
        best = min(results, key=_rank)
        if not best.success and best.status != Status.INFEASIBLE:
            best.status = Status.NOT_CONVERGED
            if reason not in best.message:
                best.message = f"{best.message} The solve then stopped: {reason}."
        return best
    return unsolved_solution(problem, method, Status.NOT_CONVERGED,
                             f"Not converged: {reason}, before any mesh level was solved.")


def _infeasible(problem: OptimalControlProblem, method: str, exc: ProblemInfeasible) -> Solution:
    """The answer to a problem proved infeasible: status "infeasible", the proof as message."""
    sol = unsolved_solution(problem, method, Status.INFEASIBLE, f"No trajectory exists: {exc}.")
    sol.info["infeasibility_proof"] = str(exc)
    return sol


#: The outcome of each problem's reachability proof (``check_reachable``), by the callable:
#: None, or the :class:`ProblemInfeasible` it raised.
_PROOFS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _proof(problem: OptimalControlProblem, method: str) -> Solution | None:
    """Run the problem's reachability proof (``check_reachable``), if it has one.

    ``check_reachable`` is a function of the problem alone (its docstring in
    :class:`~sstopt.problem.ocp.OptimalControlProblem`), so its outcome is kept with it: a
    problem solved again (a warm start from each of several neighbours, a retry, a
    benchmark) runs it once; a new problem (e.g. every case of a sweep) runs it again.
    """
    check = problem.check_reachable
    if check is None:
        return None
    try:
        exc = _PROOFS[check]
    except (KeyError, TypeError):      # TypeError: not weakly referenceable, not kept
        try:
            check()
            exc = None
        except ProblemInfeasible as e:
            exc = e.with_traceback(None)     # keep the proof, not its frames
        try:
            _PROOFS[check] = exc
        except TypeError:
            pass
    return None if exc is None else _infeasible(problem, method, exc)


def account(sol: Solution, log: list[dict], t_start: float) -> Solution:
    """``sol`` with the solve's log, timings, iterations and NLP solves (``nfev``) from ``log``
    (one entry per NLP solve) and the start time ``t_start`` (``time.perf_counter``)."""
    sol.info["log"] = log
    sol.timings["total"] = time.perf_counter() - t_start
    sol.timings["build"] = sum(e["build_s"] for e in log)
    sol.timings["solve"] = sum(e["solve_s"] for e in log)
    sol.iterations = sum(e["iterations"] for e in log)
    sol.nfev = len(log)
    return sol

"""The direct solver's mesh levels: one NLP solve per mesh, and the refinement from level to level.

:meth:`Levels.solve` solves one mesh (from the best primal-dual start it has, lifting a
final-time cap while the optimum sits on it); :meth:`Levels.refine` refines the mesh
where the error estimate asks until the checks of
:func:`sstopt.solvers.direct_checks.verify` pass.  The strategy that chooses the starts
is :mod:`sstopt.solvers.direct`.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
import math
import time

import numpy as np

from ..problem.ocp import OptimalControlProblem
from ..solution import Solution
from ..status import Status
from . import singular_mesh
from .budget import WALL_TIME_STATUS, Budget, BudgetExhausted, forecast
from .collocation import NLPResult, transcribe
from .direct_checks import IPOPT_INFEASIBLE, Level, failed, guess_from, verify
from .interpolate import INTERPOLATE_MAX_ERROR, interpolate
from .options import DirectOptions
from .radau import RadauMesh
from .refinement import assess
from .verdict import verdict

#: How many times a warm start may lift its final-time cap (``coarse_tf_cap`` times the
#: guess's duration, doubled whenever the optimum sits on it) before it gives up: an
#: optimum beyond ``2**WARM_CAP_LIFTS`` times that cap is not near the guess, and the
#: cold start (or, in a walk, a shorter step) is the way there: a warm start that keeps
#: lifting its cap is chasing a worse basin, level after level, at far more cost than the
#: cold start it falls back to (benchmarks/README.md).
WARM_CAP_LIFTS = 1

#: One line per refinement level (intervals, objective, estimated error, time) at INFO:
#: what a command-line run shows on stderr, so that a long solve is never silent.
progress = logging.getLogger("sstopt.solvers.progress")


class Levels:
    """The mesh levels of one direct solve, with the solver's options.

    Parameters
    ----------
    options : DirectOptions
        The solver's options.
    method : str
        The method name the solutions carry.
    budget : Budget, optional
        The solve's time and memory budget (:mod:`sstopt.solvers.budget`; default: from
        ``options``, starting now).  :meth:`solve` raises
        :class:`~sstopt.solvers.budget.BudgetExhausted` when it is out.
    """

    def __init__(self, options: DirectOptions, method: str, budget: Budget | None = None):
        self.options = options
        self.method = method
        self.budget = budget or Budget.from_options(options)

    def solve(self, problem, g, mesh, cap, log, label, points=None,
              tol=None, previous=None, cap_limit=None) -> tuple[Level, float | None]:
        """Solve on one mesh; lift the final-time cap while the answer sits on it.

        Under a final-time cap, an optimum on the cap, or an NLP that IPOPT finds
        infeasible with the final time on the cap (the flight needs longer than the cap
        allows: no proof that the problem is infeasible), lifts the cap twofold and solves
        again; a lift beyond
        ``cap_limit`` (a warm start's, :data:`WARM_CAP_LIFTS`) returns the level at once
        with that cap (:func:`beyond` tells).

        IPOPT starts "primal-dual" from the points of :meth:`starts`, in turn: with
        ``previous``, a solved level ``(tr, res, key)`` of another mesh, the guess's
        optimum of this NLP corrected by that level's change, then that level's optimum
        interpolated onto this mesh's NLP, multipliers included
        (:func:`~sstopt.solvers.interpolate.interpolate`; either kept only when IPOPT then
        converges fully, ``Solve_Succeeded``); then, when this mesh's NLP is one of
        ``points`` (a warm start's :attr:`~.direct_checks.WarmStart.points`, the
        primal-dual optima of the guess's NLPs), from that optimum.  When none of them
        succeeds, from ``g`` with IPOPT's default initialisation.  (The "primal"
        initialisation, a small barrier and bound push from ``g``, saves an iteration or
        two per level but let the 30-interval refinement of
        tests/solvers/test_basins.py's design 1 jump from the tf = 182 s optimum to the
        worse one at 371 s: not used.)
        """
        o = self.options
        self.budget.check_memory(mesh.intervals, mesh.intervals * mesh.degree)
        while True:
            self.budget.check_time()
            pr = problem
            if cap is not None and cap < problem.tf_upper:
                pr = dataclasses.replace(problem, tf_upper=cap)
            t0 = time.perf_counter()
            tr = transcribe(pr, mesh, tol=o.nlp_tol, max_iter=o.max_iter, graph=o.graph,
                            compile_mode=o.compile_mode)
            build = time.perf_counter() - t0
            res = None
            for start, point in self.starts(tr, points, previous):
                self.budget.check_time()
                res = tr.solve(point[0], start="primal-dual", lam_w0=point[1], lam_g0=point[2],
                               tol=tol, wall_time=self.budget.ipopt_wall_time())
                log.append(entry(label, mesh, res, build, pr, start, tol or o.nlp_tol))
                build = 0.0
                if res.return_status == WALL_TIME_STATUS:
                    self.budget.stop()
                # only a full convergence from a point carried across meshes is kept
                if res.success and (start not in ("interpolated", "corrected")
                                    or res.return_status == "Solve_Succeeded"):
                    break
                res = None
            if res is None:
                self.budget.check_time()
                g = g() if callable(g) else g
                res = tr.solve(tr.pack(g), tol=tol, wall_time=self.budget.ipopt_wall_time())
                log.append(entry(label, mesh, res, build, pr, "cold", tol or o.nlp_tol))
                if res.return_status == WALL_TIME_STATUS:
                    self.budget.stop()
            key, tr = tr.key, tr.solved(res.w)
            lv = Level(tr, res, key=key, mesh=mesh)
            if cap is None or cap >= problem.tf_upper:
                return lv, cap
            # On the cap, an optimum is not one of the free-time problem, and an infeasible
            # NLP proves nothing about the problem: the trajectory needs longer than the cap
            # allows (slower than its guess).  An infeasible problem ends IPOPT's
            # restoration far below the cap instead, and another failure is no matter of
            # the cap.
            if tr.unpack(res.w)[0] < cap * (1.0 - 1e-6) or not (
                    res.success or res.return_status in IPOPT_INFEASIBLE):
                return lv, cap
            cap = min(2.0 * cap, problem.tf_upper)      # lift it
            if beyond(cap, cap_limit):
                return lv, cap
            if res.success:                              # else again from the same start
                g = guess_from(tr, res)
            points, previous = None, None

    @staticmethod
    def starts(tr, points, previous):
        """The primal-dual points to start ``tr``'s NLP from, in the order they are tried.

        ``previous`` (a refinement level) is ``(tr, res, key)`` of the level solved before
        on another mesh; ``points`` the guess's optima by NLP key
        (:attr:`~.direct_checks.WarmStart.points`).

        1. "corrected", when ``points`` holds the optima of both this NLP and the
           previous level's (a warm start on the guess's own meshes): the guess's optimum
           of this NLP plus the change the previous level saw, both carried onto this
           mesh, ``z_guess + I(z_prev) - I(z_prev_guess)`` for the variables and the
           multipliers alike (``I``: :func:`~sstopt.solvers.interpolate.interpolate`).
           The coarse level measures what the new parameters change; this level keeps
           its own discretisation from the guess.
        2. "interpolated": the previous level's optimum interpolated onto this mesh.
        3. "primal-dual": the guess's optimum of this NLP.

        A first level has 3 only.  1 comes first because it keeps the guess's own
        discretisation, which the previous level alone cannot give (fewer iterations, the
        same optima); 2 comes before 3 because it is a point of this very problem, where 3
        is of the neighbour's (3 sometimes needs tens of iterations where 2 needs a few).
        The measurements: benchmarks/README.md.
        """
        point = points.get(tr.key) if points and tr.key is not None else None
        if previous is not None:
            src, res, key = previous
            p = interpolate(src, res, tr)
            base = points.get(key) if point is not None and key is not None else None
            if base is not None:
                q = interpolate(src, point_result(base), tr)
                yield "corrected", (point[0] + (p.w - q.w), point[1] + (p.lam_w - q.lam_w),
                                    point[2] + (p.lam_g - q.lam_g))
            yield "interpolated", (p.w, p.lam_w, p.lam_g)
        if point is not None:
            yield "primal-dual", point

    def refine(self, problem, levels: list[Level], cap, log, points=None,
               cap_limit: float | None = None) -> Solution:
        """Refine the mesh where the error estimate asks, with knots on the switches.

        Stops when every interval's estimated error is within the tolerance
        (``refinement.tol``), the objective changed by less than ``refinement.objective_tol``
        from the previous mesh and the re-simulation agrees; when it does not
        (local errors add up over a long horizon), the tolerance is divided
        by ten and refinement goes on (at most ``refinement.resim_retries`` times).
        The node guard (``max_nodes``) and ``max_refinements`` stop it too, and for a warm
        start a final-time cap lifted beyond ``cap_limit`` (:data:`WARM_CAP_LIFTS`).
        """
        o = self.options
        cert, ropt = o.certificate, o.refinement
        stop, verified, retries = "", None, ropt.resim_retries
        path_splits = PATH_SPLITS
        history: list[tuple[float, float]] = []     # (elapsed s, estimated error) per level
        hopeless = False
        for _ in range(ropt.max_refinements + 1):
            lv = levels[-1]
            a = assess(lv.tr, lv.res, ropt, cert, smooth_singular=True)
            lv.assessment = a
            change = abs(levels[-1].J - levels[-2].J) if len(levels) > 1 else math.inf
            progress.info("level %d: %d intervals, objective %.10g, estimated error %.1e, "
                          "%.1f s", len(levels), lv.tr.mesh.intervals, lv.J, a.error.worst,
                          self.budget.elapsed())
            split = None
            if (len(levels) >= 2 and lv.tr.mesh.intervals >= ropt.min_intervals
                    and a.converged(ropt.tol) and change < ropt.objective_tol):
                verified = verify(o, self.method, problem, levels)
                resim = [f for f in verified[1] if f.check.startswith("resim")]
                on_path = bool(resim) and all(f.check == "resim_path_max_violation"
                                              for f in resim)
                if not resim or not (retries or (on_path and path_splits)):
                    break
                if on_path and not retries:
                    # The flown path still leaves a limit between the collocation points,
                    # where the NLP does not see it: split the mesh there.
                    path_splits -= 1
                    split = split_at(a, verified[0].checks["resim_path_failed"])
                else:
                    # The error estimate is met but the re-simulation disagrees: local
                    # errors added up over a long horizon, or a coarse mesh misplaced a
                    # switch.  Go on against a tenfold tighter estimate.
                    retries -= 1
                    ropt = dataclasses.replace(ropt, tol=ropt.tol / 10.0)
                    a = lv.assessment = assess(lv.tr, lv.res, ropt, cert, smooth_singular=True)
                verified = None
            if a.next_mesh is None:
                stop = (f"the next mesh would exceed the node guard ({ropt.max_nodes} points; "
                        f"raise DirectOptions.refinement max_nodes)")
                break
            history.append((self.budget.elapsed(), a.error.worst))
            slow = forecast(history, ropt.tol, ropt.max_refinements + 1 - len(levels),
                            self.budget.remaining())
            if slow is not None and split is None:
                # the solve ends here, as by its budget: another start would refine as slowly
                stop, hopeless = slow, True
                self.budget.give_up()
                break
            mesh = split or a.next_mesh
            if mesh.intervals == a.tr.mesh.intervals and (
                    not mesh.free_knots or mesh.intervals < ropt.min_intervals):
                # accurate already, but too coarse or unconfirmed: a second, finer mesh
                mesh = a.tr.mesh.refined()
            g = functools.partial(guess_from, a.tr, lv.res)    # needed without a point only
            # a level accurate enough starts the next one primal-dual (INTERPOLATE_MAX_ERROR)
            previous = ((a.tr, lv.res, lv.key) if a.error.worst <= INTERPOLATE_MAX_ERROR
                        else None)
            try:
                nxt, cap = self.solve(problem, g, mesh, cap, log, "refine", points,
                                      previous=previous, cap_limit=cap_limit)
            except BudgetExhausted as exc:
                stop = (f"{exc}; the answer is the last level's, on {lv.tr.mesh.intervals} "
                        f"intervals")
                break
            if beyond(cap, cap_limit):
                return self.left_neighbourhood(problem, nxt, cap, cap_limit)
            if not nxt.res.success:
                stop = (f"IPOPT stopped with {nxt.res.return_status} on the refined mesh of "
                        f"{mesh.intervals} intervals")
                break
            levels.append(nxt)
        else:
            stop = f"{ropt.max_refinements} refinements were not enough"
        last = levels[-1]
        if last.assessment is None:
            last.assessment = assess(last.tr, last.res, ropt, cert, smooth_singular=True)
            if stop.endswith("not enough") and last.assessment.converged(ropt.tol):
                stop = ""       # the last refinement converged: only the change is left to check
        sol, failures = (verified if verified is not None and not stop
                         else verify(o, self.method, problem, levels, stop))
        v = verdict(failures, success=(
            f"Optimal: IPOPT converged on {last.tr.mesh.intervals} intervals (degree "
            f"{o.degree}); estimated mesh error {sol.checks['mesh_error']:.1e}, mesh change "
            f"{sol.checks['mesh_change']:.1e}, re-simulation error "
            f"{sol.checks['resim_max_scaled_error']:.1e} (relative, at least in state scales), "
            f"minimum principle violated by at most "
            f"{sol.checks['minimum_principle']['worst']:.1e}."))
        sol.status, sol.message = v.status, v.message
        if (self.budget.exhausted or hopeless) and stop:
            # the budget's reason first, in one sentence: it is why the solve ended; the
            # problem's own advice next; the answer's failed checks by name (their figures
            # are in checks)
            hint = f" {problem.failure_hint}" if problem.failure_hint else ""
            failed_checks = ", ".join(dict.fromkeys(f.check for f in v.failures))
            sol.message = (f"Stopped by the budget: {stop}.{hint} The last answer (on "
                           f"{last.tr.mesh.intervals} intervals) fails: {failed_checks}.")
            sol.info["budget_stop"] = stop
        sol.warm_start = dataclasses.replace(
            sol.warm_start, points={lv.key: (lv.res.w, lv.res.lam_w, lv.res.lam_g)
                                    for lv in levels if lv.key is not None})
        return sol

    def left_neighbourhood(self, problem, lv: Level, cap: float, cap_limit: float
                           ) -> Solution:
        """A warm start whose final time outgrew :data:`WARM_CAP_LIFTS`: not converged.

        ``lv`` is the last level solved, under the cap its NLP states; ``cap`` is the one
        it would need next.
        """
        sol = failed(self.method, problem, lv)
        sol.status = Status.NOT_CONVERGED      # under a cap: no proof of anything
        first = cap_limit / 2.0**WARM_CAP_LIFTS
        ran = lv.tr.problem.tf_upper
        if lv.res.success:
            tf = float(lv.tr.unpack(lv.res.w)[0])
            where = f"ran onto its cap of {ran:.4g} s (tf {tf:.4g} s)"
        else:
            where = f"made the NLP infeasible under its cap of {ran:.4g} s"
        sol.message = (f"The warm start left the guess's neighbourhood: its final time "
                       f"{where}, and a longer flight would need more than "
                       f"{2.0**WARM_CAP_LIFTS:g} times its first cap of {first:.4g} s "
                       f"(coarse_tf_cap times the longer of the guess's duration and "
                       f"tf_guess); start cold (the default fallback) or from a nearer "
                       f"solution.")
        sol.checks["warm_start_cap_s"] = cap
        return sol


#: Most splits of the mesh where the flown path leaves a limit (:func:`split_at`): each
#: divides the overshoot by about twice the degree.
PATH_SPLITS = 8


def split_at(a, failed: dict) -> RadauMesh:
    """The mesh of the assessment ``a`` with the interval where the flown path leaves a
    limit most (``failed``: the path function's name and the time of its worst excess)
    split into twice the degree's parts.

    A path limit of the control binding on an arc has a junction where the control
    leaves it with a kink; the NLP sees the limit at the collocation points only, and
    the control's polynomial across the kink overshoots it between them by an amount
    proportional to the interval's length: each split divides it by about twice the
    degree.  The other intervals, and the smoothing of singular arcs, stay.
    """
    mesh = a.tr.mesh
    tf = a.nodes.tf
    b = mesh.breakpoints
    # the flown control on [t_k, t_k+1) is interval k's: a knot belongs to the right
    k = int(np.clip(np.searchsorted(b, float(failed["t_s"]) / tf, side="right") - 1, 0,
                    mesh.intervals - 1))
    parts = 2 * mesh.degree
    new = np.concatenate([b[:k + 1], np.linspace(b[k], b[k + 1], parts + 1)[1:-1], b[k + 1:]])
    new[-1] = 1.0
    out = RadauMesh(tuple(float(v) for v in np.diff(new)), mesh.degree)
    if a.singular:
        nxt = a.next_mesh
        out = singular_mesh.mark(out, [(i, x / tf, y / tf) for i, x, y, *_ in a.singular],
                                 nxt.singular_weight if nxt is not None else 0.0)
    return out


def entry(label: str, mesh: RadauMesh, res: NLPResult, build: float, pr, start: str,
           tol: float) -> dict:
    """The log entry of one NLP solve."""
    return {"stage": label, "intervals": mesh.intervals, "status": res.return_status,
            "iterations": res.iterations, "objective": res.objective, "build_s": build,
            "solve_s": res.solve_s, "tf_cap": pr.tf_upper, "start": start, "tol": tol}


def screen_tol(o: DirectOptions) -> float | None:
    """IPOPT tolerance of the screening solves and of a warm start's first level (None:
    ``nlp_tol``): ``screen_nlp_tol``, never tighter than ``nlp_tol``."""
    return None if o.screen_nlp_tol is None else max(o.screen_nlp_tol, o.nlp_tol)


def point_result(point) -> NLPResult:
    """A stored primal-dual optimum ``(w, lam_w, lam_g)`` as an :class:`NLPResult`."""
    w, lam_w, lam_g = point
    return NLPResult(success=True, return_status="Solve_Succeeded", iterations=0,
                     objective=math.nan, w=w, lam_w=lam_w, lam_g=lam_g,
                     lam_p=np.zeros(0), solve_s=0.0)


def beyond(cap: float | None, cap_limit: float | None) -> bool:
    """True when a final-time cap has been lifted past ``cap_limit`` (None: no limit)."""
    return cap is not None and cap_limit is not None and cap > cap_limit * (1.0 + 1e-12)


def first_cap(problem: OptimalControlProblem, cap: float) -> float | None:
    """The coarse-mesh final-time cap, never below ``tf_lower`` (None for a fixed tf)."""
    if problem.fixed_time:
        return None
    return min(problem.tf_upper, max(cap, problem.tf_lower))


__all__ = ["PATH_SPLITS", "WARM_CAP_LIFTS", "Levels", "beyond", "first_cap", "screen_tol",
           "split_at"]

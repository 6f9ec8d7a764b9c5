"""The direct solver of multi-phase problems: one NLP, mesh refinement phase by phase.

A cold start packs each phase's ``initial_guess`` (default: straight lines between
the phase's boundary values, chained through the links: :func:`chained_guesses`)
onto uniform meshes sharing ``screen_intervals[0]`` intervals by the phases' typical
durations (:func:`first_meshes`) and solves the one NLP
(:mod:`sstopt.solvers.multiphase.nlp`); each refined level starts from the previous
one interpolated, multipliers included.  Each level is assessed phase by
phase with the single-phase machinery (:func:`sstopt.solvers.refinement.assess`:
error estimate, switches, next mesh), and the phases whose estimated error exceeds
``refinement.tol`` get their next mesh; when none does, every mesh is split once to
confirm.  The answer is verified phase by phase and at every junction
(:mod:`sstopt.solvers.multiphase.checks`).  A warm start from a
:class:`~sstopt.solution_phases.MultiPhaseSolution` starts on its last-but-one meshes,
IPOPT from that NLP's primal-dual optimum when it is the same NLP.  A start that does
not end optimal is followed by the next (a warm start by the cold one, the cold one on
``screen_intervals[0]`` intervals by one on ``screen_intervals[-1]``); the best answer
is kept.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import numpy as np

from ...problem.ocp import InitialGuess, ProblemInfeasible
from ...problem.phases import MultiPhaseProblem
from ...solution_phases import MultiPhaseSolution
from ...status import Status
from ..direct import account
from ..direct_checks import guess_from
from ..interpolate import INTERPOLATE_MAX_ERROR
from ..options import DirectOptions
from ..radau import RadauMesh
from ..verdict import standard_failures
from . import checks
from .nlp import MultiPhaseTranscription, transcribe

#: ``Solution.info`` key of the primal-dual optima of a multi-phase solve's levels, by
#: NLP cache key (as the single-phase :data:`sstopt.solvers.direct.NLP_POINTS`).
NLP_POINTS = "nlp_points"

#: ``Solution.info`` key of the meshes of every level: one ``{phase: RadauMesh}`` each.
NLP_MESHES = "nlp_meshes"

#: The fewest intervals of a phase's first mesh (a short phase gets no fewer: its
#: error estimate then has points to work with).
MIN_PHASE_INTERVALS = 4


class MultiPhaseDirect:
    """Radau collocation of every phase in one NLP, refined phase by phase, then verified.

    Parameters
    ----------
    options : DirectOptions, optional
        The single-phase solver's options: ``screen_intervals[0]`` intervals per phase
        to start, ``degree``, ``refinement`` (its ``min_intervals`` over all phases, its
        ``max_nodes`` per phase), ``certificate``, ``tolerances``, ``nlp_tol``,
        ``max_iter``, ``graph``, ``compile_mode``.
    """

    method = "direct"

    def __init__(self, options: DirectOptions | None = None):
        self.options = options or DirectOptions()

    def solve(self, problem: MultiPhaseProblem, guess: Any = None, **_ignored
              ) -> MultiPhaseSolution:
        """Solve ``problem`` from ``guess`` (a :class:`MultiPhaseSolution`, or a mapping of
        phase name to :class:`~sstopt.problem.ocp.InitialGuess`) or cold."""
        t_start = time.perf_counter()
        log: list[dict[str, Any]] = []
        results: list[MultiPhaseSolution] = []
        for attempt in self._attempts(problem, guess):
            if isinstance(attempt, MultiPhaseSolution):      # proved infeasible
                return account(attempt, log, t_start)
            forms, t_scale, meshes, guesses, points, label = attempt
            lv = self._level(problem, forms, meshes, t_scale, guesses, points, log, label)
            sol = self._refine(problem, forms, t_scale, [lv], log)
            results.append(sol)
            if sol.success:
                break
        best = min(results, key=lambda s: (not s.success, not math.isfinite(s.objective),
                                           s.objective))
        return account(best, log, t_start)

    def _attempts(self, problem, guess):
        """The starts in turn: a warm start's (its last-but-one NLP, primal-dual), then cold
        from the phases' guesses on the first meshes of ``screen_intervals[0]`` and of
        ``screen_intervals[-1]`` intervals (:func:`first_meshes`)."""
        o = self.options
        if isinstance(guess, MultiPhaseSolution):
            guesses = starting_guesses(guess)
            # the scales of the solution's own NLP, so that it is the same NLP
            forms = {n: _same_scales(problem.phase_problem(n), guess.phases[n].problem)
                     for n in problem.order}
            levels = guess.info.get(NLP_MESHES) or []
            meshes = dict(levels[-2]) if len(levels) > 1 else first_meshes(forms, o)
            yield (forms, _t_scale(forms), meshes, guesses, guess.info.get(NLP_POINTS) or {},
                   "warm")
            guess = None
        try:
            guesses = {**chained_guesses(problem), **dict(guess or {})}
        except ProblemInfeasible as exc:
            yield checks.unsolved(problem, self.method, Status.INFEASIBLE,
                                  f"No trajectory exists: {exc}.")
            return
        forms = {n: problem.phase_problem(n).with_scales(_local(guesses[n]))
                 for n in problem.order}
        tried = []
        for n in dict.fromkeys((o.screen_intervals[0], o.screen_intervals[-1])):
            meshes = first_meshes(forms, o, n)
            if meshes not in tried:
                tried.append(meshes)
                yield forms, _t_scale(forms), meshes, guesses, {}, "start"

    # ------------------------------------------------------------------
    def _level(self, problem, forms, meshes, t_scale, guesses, points, log, label,
               previous=None):
        """Solve the NLP on ``meshes``.

        IPOPT starts primal-dual, in turn, from ``points``' optimum of this very NLP (a
        warm start), from the ``previous`` level ``(tr, res)`` interpolated onto it
        (:meth:`MultiPhaseTranscription.interpolated`; kept only when IPOPT then
        converges fully, as the single-phase refinement), else from the guesses.
        """
        o = self.options
        t0 = time.perf_counter()
        tr = transcribe(problem, forms, meshes, t_scale, tol=o.nlp_tol, max_iter=o.max_iter,
                        graph=o.graph, compile_mode=o.compile_mode)
        build = time.perf_counter() - t0
        starts = []
        if points.get(tr.point_key) is not None:
            starts.append(("primal-dual", points[tr.point_key]))
        if previous is not None:
            p = tr.interpolated(*previous)
            starts.append(("interpolated", (p.w, p.lam_w, p.lam_g)))
        res = None
        for start, point in starts:
            res = tr.solve(point[0], start="primal-dual", lam_w0=point[1], lam_g0=point[2])
            log.append(_entry(label, tr, res, build, start))
            build = 0.0
            if res.success and (start != "interpolated"
                                or res.return_status == "Solve_Succeeded"):
                break
            res = None
        if res is None:
            res = tr.solve(tr.pack(guesses))
            log.append(_entry(label, tr, res, build, "cold"))
        return tr.point_key, tr.solved(res.w), res, meshes

    def _refine(self, problem, forms, t_scale, levels, log) -> MultiPhaseSolution:
        o = self.options
        cert, ropt = o.certificate, o.refinement
        stop, verified, retries = "", None, ropt.resim_retries
        for _ in range(ropt.max_refinements + 1):
            key, tr, res, meshes = levels[-1]
            if not res.success:
                stop = (f"IPOPT stopped with {res.return_status} on "
                        f"{_intervals(tr)} intervals")
                break
            found = checks.assess_phases(tr, res, ropt, cert)
            change = (abs(res.objective - levels[-2][2].objective) if len(levels) > 1
                      else math.inf)
            total = sum(v.mesh.intervals for v in tr.views.values())
            if (len(levels) >= 2 and total >= ropt.min_intervals and change < ropt.objective_tol
                    and all(a.converged(ropt.tol) for a in found.values())):
                verified = checks.verify(problem, levels, self.method, o, stop)
                if not retries or not resim_failed(verified, o):
                    break
                # The estimate is met but the re-simulation through the links disagrees:
                # local errors add up (a long later phase amplifies an early phase's), as
                # in the single-phase refinement: go on against a tenfold tighter estimate.
                retries -= 1
                ropt = dataclasses.replace(ropt, tol=ropt.tol / 10.0)
                found = checks.assess_phases(tr, res, ropt, cert)
                verified = None
            if any(a.next_mesh is None for a in found.values()):
                stop = ("the next mesh would exceed the node guard (DirectOptions.refinement "
                        "max_nodes)")
                break
            nxt = {n: a.next_mesh for n, a in found.items()}
            if all(nxt[n].intervals == tr.views[n].mesh.intervals and not nxt[n].free_knots
                   for n in nxt):
                nxt = {n: tr.views[n].mesh.refined() for n in nxt}   # accurate: confirm
            guesses = level_guesses(tr, res)
            accurate = max(a.error.worst for a in found.values()) <= INTERPOLATE_MAX_ERROR
            levels.append(self._level(problem, forms, nxt, t_scale, guesses, {}, log,
                                      "refine", previous=(tr, res) if accurate else None))
        else:
            stop = f"{ropt.max_refinements} refinements were not enough"
        sol = (verified if verified is not None and not stop
               else checks.verify(problem, levels, self.method, o, stop))
        sol.info[NLP_POINTS] = {k: (r.w, r.lam_w, r.lam_g) for k, _t, r, _m in levels
                                if k is not None and r.success}
        sol.info[NLP_MESHES] = [m for _k, _t, _r, m in levels]
        return sol


def resim_failed(sol: MultiPhaseSolution, o: DirectOptions) -> bool:
    """Whether ``sol`` fails a re-simulation check (and only then is a tighter mesh the
    remedy)."""
    return any(f.check.startswith("resim")
               for f in standard_failures(sol.checks, o.tolerances))


def first_meshes(forms, o: DirectOptions, intervals: int | None = None
                 ) -> dict[str, RadauMesh]:
    """The first mesh of every phase: ``intervals`` (default ``screen_intervals[0]``)
    shared among the phases by their typical durations, at least
    :data:`MIN_PHASE_INTERVALS` each."""
    n = o.screen_intervals[0] if intervals is None else intervals
    total = _t_scale(forms)
    return {k: RadauMesh.uniform(max(MIN_PHASE_INTERVALS, round(n * f.tf_guess / total)),
                                 o.degree) for k, f in forms.items()}


def _t_scale(forms) -> float:
    """The scale of the start times: the phases' typical durations added, s."""
    return float(sum(f.tf_guess for f in forms.values()))


def _entry(label: str, tr: MultiPhaseTranscription, res, build: float, start: str) -> dict:
    return {"stage": label, "intervals": _intervals(tr), "status": res.return_status,
            "iterations": res.iterations, "objective": res.objective, "build_s": build,
            "solve_s": res.solve_s, "start": start}


def _intervals(tr: MultiPhaseTranscription) -> dict[str, int]:
    return {n: v.mesh.intervals for n, v in tr.views.items()}


def _local(g: InitialGuess) -> InitialGuess:
    t = np.asarray(g.t, float)
    return InitialGuess(t=t - t[0], x=g.x, u=g.u)


def _same_scales(form, solved):
    """``form`` with the scales of the phase form ``solved`` (a warm start's NLP)."""
    return dataclasses.replace(form, x_scale=solved.x_scale, u_scale=solved.u_scale,
                               tf_guess=solved.tf_guess)


def level_guesses(tr: MultiPhaseTranscription, res) -> dict[str, InitialGuess]:
    """Each phase's solution at a solved level, as a guess on the problem's clock."""
    t0 = tr.t0(res.w)
    out = {}
    for n, v in tr.views.items():
        g = guess_from(v, res)
        out[n] = InitialGuess(t=g.t + t0[n], x=g.x, u=g.u)
    return out


def starting_guesses(sol: MultiPhaseSolution) -> dict[str, InitialGuess]:
    """Each phase of a multi-phase solution as a guess on the problem's clock."""
    return {n: InitialGuess(t=ph.t.copy(), x=ph.x.copy(), u=ph.u.copy())
            for n, ph in sol.phases.items()}


def chained_guesses(problem: MultiPhaseProblem) -> dict[str, InitialGuess]:
    """Every phase's cold-start guess on the problem's clock.

    A phase's own ``initial_guess`` when it has one; otherwise straight lines between
    its boundary values (:meth:`OptimalControlProblem.linear_guess`) over its typical
    duration, starting where and when the phase linked into it ends (its end state
    carried through the link, with the middle of a finite jump), else at its own
    initial bounds and start time.
    """
    out: dict[str, InitialGuess] = {}
    for name in problem.order:
        ph = problem.phase(name)
        if ph.initial_guess is not None:
            out[name] = ph.initial_guess()
            continue
        form = problem.phase_problem(name)
        lo, hi = ph.t0_bounds
        t0 = lo if math.isfinite(lo) else (hi if math.isfinite(hi) else 0.0)
        x0 = form.initial_point()
        for lk in problem.incoming(name):
            prev = out[lk.a]
            t0 = float(prev.t[-1])
            for i, j in problem.state_map(lk).items():
                jlo, jhi = lk.jump_bounds(ph.state_names[i])
                jump = 0.5 * (jlo + jhi) if math.isfinite(jlo + jhi) else (
                    jlo if math.isfinite(jlo) else (jhi if math.isfinite(jhi) else 0.0))
                x0[i] = float(prev.x[j, -1]) + jump
        if ph.t0 is not None:
            t0 = ph.t0
        fixed = dataclasses.replace(form, x0=tuple(x0), x0_lower=None, x0_upper=None)
        g = fixed.linear_guess()
        out[name] = InitialGuess(t=g.t + t0, x=g.x, u=g.u)
    return out


__all__ = ["MultiPhaseDirect", "chained_guesses", "level_guesses", "starting_guesses"]

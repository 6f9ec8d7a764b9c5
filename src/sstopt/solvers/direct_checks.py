"""The direct solver's answer from its solved mesh levels: the Solution, its checks, its verdict.

:func:`verify` turns the last level of a refinement into a
:class:`~sstopt.solution.Solution` with every check (mesh convergence, the
re-simulation, the minimum principle, the final-time safeguard, the flown path
bounds) and the failures among them; :func:`failed` is the answer of a level whose
NLP did not converge.  The strategy is :mod:`sstopt.solvers.direct`, the levels
:mod:`sstopt.solvers.direct_levels`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..numeric import polyfit_rows
from ..problem.ocp import InitialGuess, OptimalControlProblem
from ..solution import PiecewisePolynomialControl, Solution
from ..status import Status
from .collocation import NLPResult, Transcription
from .options import DirectOptions
from .radau import RadauMesh
from .refinement import arc_control
from .verdict import Failure, standard_failures

#: IPOPT statuses that mean the constraints could not be satisfied.
IPOPT_INFEASIBLE = ("Infeasible_Problem_Detected", "Restoration_Failed",
                    "Not_Enough_Degrees_Of_Freedom")

#: Largest accepted excess of a path function over its bound on the re-simulated
#: trajectory, in units of the path scale, for a problem that states the bounds its flown
#: path must keep (``path_check_lower``/``path_check_upper``; it backs its NLP bounds off
#: them).  Other problems get the figure in ``checks`` without a verdict.
PATH_RESIM_TOL = 1e-7


@dataclass(frozen=True)
class WarmStart:
    """What a direct solve keeps to start a neighbouring solve from it (``Solution.warm_start``).

    The direct solver's own object: problems and studies pass it along without reading
    it (a study that sends warm starts between processes may build one from the mesh
    history and the points it stored).

    Parameters
    ----------
    meshes : tuple of int
        Intervals of each mesh level of the solve.  A warm start begins on a uniform
        mesh of the last-but-one's intervals (without ``nlp_meshes``).
    points : mapping or None
        The primal-dual optima ``(w, lam_w, lam_g)`` of the NLPs of the mesh levels, by
        NLP cache key (:attr:`~sstopt.solvers.collocation.Transcription.key`): a warm
        start on one of these NLPs starts IPOPT from its optimum.
    nlp_meshes : tuple of RadauMesh or None
        The meshes of those levels (free knots where the NLP started them).  A warm start
        begins on the last-but-one of them, the very NLP whose optimum ``points`` holds,
        rather than on a uniform mesh of as many intervals: that is a different NLP,
        started from the trajectory alone (more iterations, and chains of warm starts
        climb to finer meshes; benchmarks/README.md).
    """

    meshes: tuple[int, ...] = ()
    points: Mapping[Any, tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
    nlp_meshes: tuple[RadauMesh, ...] | None = None

    def hint(self) -> WarmStart:
        """What a trajectory guess of the solution keeps (``Solution.as_guess``): the mesh
        history alone."""
        return WarmStart(meshes=self.meshes)

    def on_mesh(self, intervals: int) -> WarmStart:
        """A warm start that begins on ``intervals`` uniform intervals, with this solve's
        NLP optima (IPOPT starts from one where this solve had a level on that mesh)."""
        return WarmStart(meshes=(intervals, intervals), points=self.points)


@dataclass
class Level:
    """One mesh level of a solve."""

    tr: Transcription
    res: NLPResult
    assessment: Any = None
    key: Any = None            # cache key of the NLP solved (see WarmStart.points)
    mesh: RadauMesh | None = None   # the mesh of that NLP, knots where it started them

    @property
    def J(self) -> float:
        return self.res.objective


def verify(o: DirectOptions, method: str, problem: OptimalControlProblem, levels: list[Level],
           stop: str = "") -> tuple[Solution, list[Failure]]:
    """The solution of the last level with its checks, and the failures among them.

    ``stop`` says why the refinement stopped early (empty: it did not).
    """
    last = levels[-1]
    a = last.assessment
    # Re-express on the original problem: a final-time cap that is not active
    # does not change the optimality conditions.
    tr = dataclasses.replace(a.tr, problem=problem)
    sol = solution(tr, last.res, method)
    sol.control = arc_control(sol.control, a)
    change = abs(levels[-1].J - levels[-2].J) if len(levels) > 1 else math.inf
    sol.info["meshes"] = [lv.tr.mesh.intervals for lv in levels]
    sol.warm_start = WarmStart(meshes=tuple(sol.info["meshes"]),
                               nlp_meshes=tuple(lv.mesh for lv in levels))
    sol.info["switch_times"] = list(a.switches)
    sol.info["mesh_errors"] = a.error.errors.tolist()
    t0 = time.perf_counter()
    sol.check()
    sol.timings["check"] = time.perf_counter() - t0
    ropt = o.refinement
    converged = (change < ropt.objective_tol and a.error.worst <= ropt.tol and not stop)
    reason = ""
    if not converged:
        reason = (f"the mesh did not converge ({stop + ', ' if stop else ''}estimated "
                  f"error {a.error.worst:.1e}, tolerance {ropt.tol:.0e}; last "
                  f"objective change {change:.1e}, tolerance {ropt.objective_tol:.0e}; "
                  f"{last.tr.mesh.intervals} intervals)")
    sol.checks.update(mesh_change=change, mesh_error=a.error.worst,
                      mesh_converged=converged, mesh_reason=reason,
                      nlp_status=last.res.return_status,
                      minimum_principle=a.certificate,
                      tf_at_safeguard=bool(problem.tf_upper_is_safeguard and sol.tf
                                           >= problem.tf_upper * (1.0 - 1e-6)))
    return sol, (standard_failures(sol.checks, o.tolerances) + path_failures(problem, sol.checks)
                 + smoothing_failures(last, sol, ropt.objective_tol))


def smoothing_failures(last: Level, sol: Solution, objective_tol: float) -> list[Failure]:
    """``checks["singular_smoothing"]`` of a level with smoothed singular arcs, and a failure
    when its penalty ``P`` (which bounds what the smoothing costs the objective, to first
    order: :mod:`sstopt.solvers.singular_mesh`) exceeds ``objective_tol``."""
    mesh = last.tr.mesh
    if not mesh.singular:
        return []
    pen = float(last.res.penalty)
    sol.checks["singular_smoothing"] = {**smoothing_record(mesh, 0.0, sol.tf), "penalty": pen}
    return penalty_failures(pen, objective_tol)


def smoothing_record(mesh, t0: float, duration: float) -> dict[str, Any]:
    """``{"arcs": [[control, t_start, t_end]], "weight"}`` of a mesh's smoothed singular
    arcs, on a clock where the mesh starts at ``t0`` and lasts ``duration`` (s)."""
    b = t0 + mesh.breakpoints * duration
    return {"arcs": [[i, float(b[ka]), float(b[kb])] for i, ka, kb in mesh.singular],
            "weight": float(mesh.singular_weight)}


def penalty_failures(penalty: float, objective_tol: float) -> list[Failure]:
    """The failure of a smoothing penalty above ``objective_tol`` (none at or below it)."""
    if penalty <= objective_tol:
        return []
    return [Failure("singular_smoothing",
                    f"the smoothing of the singular arcs adds {penalty:.1e} to the objective, "
                    f"above refinement.objective_tol ({objective_tol:.0e})",
                    "raise refinement.max_refinements (each level lowers its weight)")]


def failed(method: str, problem: OptimalControlProblem, lv: Level) -> Solution:
    """The answer of a level whose NLP did not converge: infeasible or not converged."""
    res, tr = lv.res, lv.tr
    sol = solution(dataclasses.replace(tr, problem=problem), res, method)
    infeasible = res.return_status in IPOPT_INFEASIBLE
    sol.status = Status.INFEASIBLE if infeasible else Status.NOT_CONVERGED
    if infeasible:
        sol.message = (f"No trajectory satisfies the constraints: IPOPT reported "
                       f"{res.return_status} on {tr.mesh.intervals} intervals from every "
                       f"start; loosen the bounds, the path or boundary limits or the "
                       f"final-time bounds.")
    else:
        sol.message = (f"IPOPT stopped with {res.return_status} on {tr.mesh.intervals} "
                       f"intervals after {res.iterations} iterations; try a warm start from "
                       f"a neighbouring solution or raise max_iter (DirectOptions).")
    if problem.failure_hint:
        sol.message += f" {problem.failure_hint}"
    sol.checks["nlp_status"] = res.return_status
    return sol


def control_polynomials(tr: Transcription, u: np.ndarray, tf: float):
    """Per-interval Lagrange polynomials through the Radau control values: ``u(t)``.

    Coefficients highest power first in ``t - t_k``; ``control.at_times`` evaluates it at many
    times at once.  The coefficients are ``numpy.polyfit``'s bit for bit
    (:func:`sstopt.numeric.polyfit_rows`, all fits in one call).  They must be: the next
    mesh level starts from them and a re-simulation integrates across the control's jumps
    with them, so a change in their last bits moves both.
    """
    d = tr.mesh.degree
    tb = tr.mesh.breakpoints * tf
    tc = tr.layout.colloc_by_interval(tr.tau_colloc) * tf
    uc = tr.layout.colloc_by_interval(u)
    fits = polyfit_rows((tc - tb[:-1, None])[None], uc, d - 1)     # (n_u, K, d)
    coefs = tuple(tuple(map(tuple, fi)) for fi in fits.tolist())
    pr = tr.problem
    return PiecewisePolynomialControl(tuple(tb[:-1].tolist()), coefs,
                                      tuple(map(float, pr.u_lower)),
                                      tuple(map(float, pr.u_upper)))


def guess_from(tr: Transcription, res: NLPResult) -> InitialGuess:
    """The solved level as a guess: the unique nodes, the controls of its polynomials."""
    tf, x, u = tr.unpack(res.w)
    keep = tr.layout.unique_nodes()
    control = control_polynomials(tr, u, tf)
    t = tr.tau_nodes[keep] * tf
    return InitialGuess(t=t, x=x[:, keep], u=control.at_times(t))


def solution(tr: Transcription, res: NLPResult, method: str) -> Solution:
    """The Solution of one solved NLP, status not_converged until its checks are read."""
    pr = tr.problem
    tf, x, u = tr.unpack(res.w)
    keep = tr.layout.unique_nodes()
    control = control_polynomials(tr, u, tf)
    t = tr.tau_nodes[keep] * tf
    uu = control.at_times(t)
    lam = tr.costates(res)[:, keep]
    sens = dict(zip(pr.parameter_names, (float(v) for v in -res.lam_p), strict=True))
    sol = Solution(problem=pr, method=method, status=Status.NOT_CONVERGED, message="", t=t,
                   x=x[:, keep], u=uu, control=control, objective=res.objective, costates=lam,
                   parameter_sensitivity=sens, constraint_multipliers=multipliers(tr, res),
                   timings={"build": tr.build_s, "solve": res.solve_s},
                   info={"mesh_intervals": tr.mesh.intervals, "degree": tr.mesh.degree,
                         "nlp_status": res.return_status})
    if pr.integrals:
        sol.info["integrals"] = {name: tr.integral(res, rate)[keep]
                                 for name, rate in pr.integrals.items()}
    return sol


def multipliers(tr: Transcription, res: NLPResult) -> dict[str, float]:
    """``dJ*/d(target)`` of each terminal and boundary constraint, physical units.

    Minus the bound (or constraint-row) multiplier, CasADi's sign convention,
    divided by the scale; keyed by state name (terminal bounds) and by
    boundary-function name.
    """
    pr = tr.problem
    xs = np.asarray(pr.x_scale, float)
    mult = {pr.state_names[i]: float(-res.lam_w[tr.layout.idx_x[i, -1]] / xs[i])
            for i in (*pr.final_equalities, *pr.final_upper, *pr.final_lower)}
    for k, name in enumerate(pr.boundary_names):
        mult[name] = float(-res.lam_g[tr.g_boundary[k]] / pr.boundary_scale[k])
    return mult


def path_failures(problem: OptimalControlProblem, checks) -> list[Failure]:
    """A failure when the re-simulated path leaves the bounds the problem says it keeps.

    Each path function's largest excess (``checks["resim_path_rows"]``) is compared with
    its ``path_check_tol`` (default :data:`PATH_RESIM_TOL`); the failure names the worst,
    relative to its tolerance, and ``checks["resim_path_failed"]`` its name and time.
    """
    holds = problem.path_check_lower is not None or problem.path_check_upper is not None
    if not holds:
        return []
    tol = problem.path_check_tol or (PATH_RESIM_TOL,) * problem.n_path
    rows = checks.get("resim_path_rows")
    w = checks.get("resim_path_worst", {})
    if rows is None:        # the re-simulation failed: its worst figure only
        if not checks.get("resim_path_max_violation", 0.0) > min(tol, default=PATH_RESIM_TOL):
            return []
        what = (f"{w.get('name')} = {w.get('value', math.nan):.6g} at t = "
                f"{w.get('t_s', math.nan):.4g} s (allowed {w.get('lower', math.nan):.6g} to "
                f"{w.get('upper', math.nan):.6g})")
    else:
        over = [(r["excess"] / t, name, r, t)
                for (name, r), t in zip(rows.items(), tol, strict=True) if r["excess"] > t]
        if not over:
            return []
        _ratio, name, r, t = max(over, key=lambda o: o[0])
        checks["resim_path_failed"] = {"name": name, "t_s": r["t_s"]}
        what = (f"{name} exceeds its bound by {r['excess']:.2e} of its scale at t = "
                f"{r['t_s']:.4g} s (tolerance {t:.0e})")
    return [Failure("resim_path_max_violation",
                    f"the re-simulated trajectory leaves a path bound: {what}",
                    "refine the mesh (a tighter DirectOptions.refinement tol) or widen the "
                    "bound")]


__all__ = ["IPOPT_INFEASIBLE", "PATH_RESIM_TOL", "Level", "WarmStart", "failed", "guess_from",
           "solution", "verify"]

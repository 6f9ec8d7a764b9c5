"""The seed's continuation ("bootstrapping", appendix B.1), automated.

Single shooting of the full ascent needs initial adjoints accurate to many
digits, and adjoints are not physical quantities one can guess.  The seed
therefore solved a short "intermediate" trajectory first (a guessed
``lambda(t0)`` integrated forward a little; its end point becomes the
terminal condition, so only the transversality conditions are wrong), then
extended the terminal energy, altitude and ``C_Q`` step by step to the
orbit-injection values, each solution starting the next.

:func:`march` walks a solved shooting problem to another one of the same
structure with the shared step controller (:mod:`sstopt.solvers.stepping`:
a failed step is halved, a quick success lets the next step grow) and a log
of the path taken.  Every intermediate problem is the same compiled shooter
with other numeric inputs (terminal values, heat load, vehicle constants),
so the walk costs integrations only.  Each step is predicted along the
tangent of the solution path, ``dz/ds = -J^-1 dr/ds`` (first-order
continuation); the seed's zero-order guess, the current ``lambda*(t0)``, is
the fallback when Newton fails from there.  :func:`continuation_from_scratch`
is B.1; the parameter walk B.2 is :mod:`.walk`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...problem.ocp import InitialGuess, OptimalControlProblem
from ...solution import Solution, numeric_dynamics
from ...status import Status
from ..stepping import StepControl, Trial, walk_path
from .assemble import assemble_solution
from .costates import estimate_costates
from .newton import NewtonResult
from .options import IndirectOptions
from .setup import ShootingSetup, make_setup, refine_setup, start_from, stop_index

__all__ = ["ContinuationOptions", "MarchResult", "continuation_from_scratch", "march"]


@dataclass(frozen=True)
class ContinuationOptions:
    """Step control of the continuation.

    Parameters
    ----------
    first_fraction : float
        Length of the first intermediate trajectory as a fraction of the
        typical stopping value (``Q`` scale for the ascent: 0.01 x 100 = a
        heat load of 1, about 13 s of flight) or of the typical final time.
    min_first_fraction : float
        Give up the start when the first trajectory would be shorter.
    first_step : float
        First step of the homotopy parameter (0 to 1) of a march.
    min_step : float
        Smallest step before a march gives up.
    max_step : float
        Largest step.
    grow : float
        Step growth after a quick success (at most ``quick`` Newton iterations).
    quick : int
        Newton iterations that count as a quick success.
    newton_max_iter : int
        Newton iterations allowed per continuation step.
    steps : int or None
        Runge-Kutta steps of the intermediate problems (their accuracy does
        not matter, only the last problem's; it is re-solved with the
        solver's own ``steps``).  None: the solver's.
    tol : float
        Shooting tolerance of the intermediate problems.
    reuse_jacobian : bool
        Start each step's Newton from the previous point's Jacobian (Broyden-updated
        from there, an exact one only when that fails or converges slowly) instead of a
        new one at the predicted point.
    """

    first_fraction: float = 0.01
    min_first_fraction: float = 1e-4
    first_step: float = 0.02
    min_step: float = 1e-5
    max_step: float = 0.25
    grow: float = 2.0
    quick: int = 7
    newton_max_iter: int = 15
    steps: int | None = 300
    tol: float = 1e-8
    reuse_jacobian: bool = True

    def step_control(self) -> StepControl:
        """The shared step controller with these settings."""
        return StepControl(first_step=self.first_step, min_step=self.min_step,
                           max_step=self.max_step, grow=self.grow, quick=self.quick)


@dataclass
class MarchResult:
    """Outcome of :func:`march`."""

    setup: ShootingSetup
    newton: NewtonResult
    reached: float
    ok: bool
    steps: int = 0
    failures: int = 0
    iterations: int = 0
    nfev: int = 0
    log: list[dict[str, Any]] = field(default_factory=list)


def _interpolate(a: ShootingSetup, b: ShootingSetup, s: float) -> ShootingSetup:
    """The problem a fraction ``s`` of the way from ``a``'s numeric inputs to ``b``'s.

    The problem data (``p``, ``x0``, ``target``, ``L``) move linearly; the
    control guess is ``a``'s (the solved start's control).
    """
    changes: dict[str, Any] = {}
    for k in ("p", "x0", "target", "L"):
        va, vb = np.asarray(a.arg(k), float), np.asarray(b.arg(k), float)
        changes[k] = va + s * (vb - va)
    changes["a_guess"], changes["u_ref"] = a.arg("a_guess"), a.arg("u_ref")
    return b.with_inputs(**changes)


@dataclass
class _Point:
    """A solved point of a march: its setup, Newton result and (lazily) the path tangent."""

    setup: ShootingSetup
    newton: NewtonResult
    tangent: np.ndarray | None = None
    tangent_done: bool = False


def _norm(r: np.ndarray) -> float:
    """2-norm of residuals, infinite when an integration failed."""
    return float(np.linalg.norm(r)) if np.all(np.isfinite(r)) else math.inf


def march(start: ShootingSetup, z0: np.ndarray, end: ShootingSetup,
          options: ContinuationOptions | None = None, *, label: str = "march",
          log: list[dict[str, Any]] | None = None,
          describe=None) -> MarchResult:
    """Walk the solution of ``start`` (unknowns ``z0``) to the problem ``end``.

    The two setups must share their layout (one compiled shooter); the
    intermediate problems interpolate the numeric inputs (vehicle
    parameters, initial state, terminal targets, stopping value) linearly in
    a homotopy parameter ``s`` from 0 to 1, with the step control of
    :func:`~sstopt.solvers.stepping.walk_path`.  Each accepted or rejected
    step is appended to ``log``.

    Parameters
    ----------
    start, end : ShootingSetup
        The solved problem and the target problem.
    z0 : ndarray
        Converged unknowns of ``start``.
    options : ContinuationOptions, optional
        Step control.
    label : str
        Name of this march in the log.
    log : list, optional
        Log to append to.
    describe : callable, optional
        ``describe(setup, z) -> dict`` of extra figures for each log entry.
    """
    co = options or ContinuationOptions()
    if start.layout != end.layout:
        raise ValueError("march: the two problems must share one shooting layout")
    log = log if log is not None else []
    nr0 = start.newton(np.asarray(z0, float), max_iter=co.newton_max_iter)
    res = MarchResult(setup=start, newton=nr0, reached=0.0, ok=nr0.converged,
                      iterations=nr0.iterations, nfev=nr0.nfev, log=log)
    if not nr0.converged:
        log.append({"phase": label, "s": 0.0, "converged": False, "message": nr0.message})
        return res

    def tangent(pt: _Point, s: float) -> np.ndarray | None:
        # dz/ds = -J^-1 dr/ds (implicit-function theorem), dr/ds by a tiny difference in s.
        if not pt.tangent_done and pt.newton.last_jacobian is not None:
            eps = 1e-6
            r_eps = _interpolate(start, end, s + eps).residual(pt.newton.z)
            res.nfev += 1
            if np.all(np.isfinite(r_eps)):
                try:
                    pt.tangent = -np.linalg.solve(pt.newton.last_jacobian,
                                                  (r_eps - pt.newton.r) / eps)
                except np.linalg.LinAlgError:
                    pt.tangent = None
        pt.tangent_done = True
        return pt.tangent

    def attempt(tr: Trial, pt: _Point) -> tuple[bool, float, _Point]:
        trial = _interpolate(start, end, tr.s_try)
        z = pt.newton.z
        dzds = tangent(pt, tr.s)
        # The predicted start and the zero-order one (the seed's): Newton from the one
        # whose residuals are smaller, then from the other if that fails; each starts
        # from the residuals computed here (with the previous Jacobian, nothing more).
        starts = [(z, None)]
        if dzds is not None:
            starts = [(zs, trial.residual(zs)) for zs in (z + (tr.s_try - tr.s) * dzds, z)]
            res.nfev += 2
            if _norm(starts[1][1]) < _norm(starts[0][1]):
                starts.reverse()
        J0 = pt.newton.last_jacobian if co.reuse_jacobian else None
        (za, ra), *other = starts
        nr = trial.newton(za, max_iter=co.newton_max_iter, jacobian=J0, residual=ra)
        if not nr.converged and other:
            (zb, rb), = other
            nr_b = trial.newton(zb, max_iter=co.newton_max_iter, jacobian=J0, residual=rb)
            nr = nr_b if nr_b.converged else nr
        res.iterations += nr.iterations
        res.nfev += nr.nfev
        entry = {"phase": label, "s": tr.s_try, "step": tr.h, "converged": bool(nr.converged),
                 "iterations": nr.iterations,
                 "sigma_min": min([e["sigma"] for e in nr.log], default=1.0)}
        if describe is not None and nr.converged:
            entry.update(describe(trial, nr.z))
        if not nr.converged and tr.last_chance:
            entry["message"] = (f"step below {co.min_step:.0e}: giving up at s = {tr.s:.6g}")
        log.append(entry)
        return bool(nr.converged), nr.iterations, _Point(trial, nr)

    path = walk_path(attempt, _Point(start, nr0), co.step_control())
    res.setup, res.newton, res.reached = path.state.setup, path.state.newton, path.reached
    res.steps, res.failures, res.ok = path.steps, path.failures, path.ok
    return res


# ----------------------------------------------------------------------
# B.1: from scratch, through short intermediate trajectories
# ----------------------------------------------------------------------
def _forward_guess(problem: OptimalControlProblem, u: np.ndarray, stop: int | None,
                   length: float) -> InitialGuess | None:
    """Fly the fixed control ``u`` from ``x0`` until the stopping state reaches ``length``
    (or for ``length`` seconds without one); None if the flight breaks down first."""
    f = numeric_dynamics(problem)
    x0 = np.asarray(problem.x0, float)

    def rhs(_t, x):
        return f(x, u)

    events = None
    t_end = length
    if stop is not None:
        def hit(_t, x):
            return x[stop] - length

        hit.terminal = True
        events = [hit]
        t_end = problem.tf_upper
    from scipy.integrate import solve_ivp  # noqa: PLC0415  (0.1-0.3 s; not on the polish path)

    sol = solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-9, atol=1e-9,
                    events=events, dense_output=True)
    if stop is not None and (sol.t_events[0].size == 0):
        return None
    tf = float(sol.t_events[0][0]) if stop is not None else t_end
    if not np.all(np.isfinite(sol.y)):
        return None
    t = np.linspace(0.0, tf, 41)
    return InitialGuess(t=t, x=sol.sol(t), u=np.tile(u[:, None], (1, t.size)))


def _short_start(problem, o: IndirectOptions, co: ContinuationOptions, log):
    """B.1 step 1: a first short trajectory solved by shooting.

    Fly the start control for a short while; estimate costates along that
    flight (:func:`~.costates.estimate_costates`); integrate states and
    adjoints from those initial adjoints over the same length; the end point
    reached becomes the terminal condition of the short problem, whose
    transversality conditions Newton then satisfies.
    """
    s = stop_index(problem, o)
    lo = np.asarray(problem.u_lower, float)
    hi = np.asarray(problem.u_upper, float)
    u0 = np.clip(np.full(problem.n_u, math.radians(1.0)) if o.u_start is None
                 else np.asarray(o.u_start, float), lo, hi)
    typical = float(problem.x_scale[s]) if s is not None else float(problem.tf_guess)
    x0s = float(problem.x0[s]) if s is not None else 0.0
    frac = co.first_fraction
    while frac >= co.min_first_fraction:
        length = x0s + frac * typical if s is not None else frac * typical
        g = _forward_guess(problem, u0, s, length)
        entry: dict[str, Any] = {"phase": "start", "length": length, "converged": False}
        frac *= 0.5
        if g is None:
            entry["message"] = "the start control does not reach this length"
            log.append(entry)
            continue
        g = estimate_costates(problem, g)
        setup, z = start_from(make_setup(problem, o, stop_fixed=False, active_upper=()), g)
        # The natural end point of the guessed extremal becomes the terminal condition.
        tr = setup.trajectory(z)
        if not np.all(np.isfinite(tr["x"])):
            entry["message"] = "the guessed adjoints' trajectory breaks down"
            log.append(entry)
            continue
        target = np.asarray(setup.arg("target"), float).copy()
        for i in setup.layout.fixed:
            target[i] = tr["x"][i, -1]
        short = setup.with_inputs(target=target)
        nr = short.newton(z, max_iter=4 * co.newton_max_iter)
        entry.update(converged=bool(nr.converged), iterations=nr.iterations,
                     targets={problem.state_names[i]: float(target[i])
                              for i in setup.layout.fixed},
                     message=nr.message)
        log.append(entry)
        if nr.converged:
            return short, nr
    return None, None


def continuation_from_scratch(problem: OptimalControlProblem,
                              options: IndirectOptions | None = None,
                              continuation: ContinuationOptions | None = None) -> Solution:
    """Solve by the indirect method from nothing but the problem (seed appendix B.1).

    1. A first short trajectory (see :func:`_short_start`): a tiny heat load
       (or time) flown with the start control, adjoints estimated on it, and
       the extremal's own end point as its terminal condition.
    2. A march of the terminal conditions (``E_f``, ``h_f`` for the ascent)
       along a straight line from that end point to the mission's values,
       with the stopping value free (``lambda_Q = 0``: intermediate
       trajectories of unconstrained heating), by :func:`march`.
    3. With an upper bound on the stopping state below its free value: a
       march of that bound (``C_Q``) from the free value down to the limit.

    No direct solution is used.  The path taken is in
    ``info["continuation"]``.

    Parameters
    ----------
    problem : OptimalControlProblem
        The problem (e.g. :func:`~sstopt.ascent.problem.ascent_problem` of a case).
    options : IndirectOptions, optional
        Shooting options.
    continuation : ContinuationOptions, optional
        Step control.
    """
    t_start = time.perf_counter()
    o_final = options or IndirectOptions()
    co = continuation or ContinuationOptions()
    o = _coarse(o_final, co)
    log: list[dict[str, Any]] = []
    names = problem.state_names
    short, nr = _short_start(problem, o, co, log)
    if short is None:
        return _failed(problem, "could not solve a first short trajectory from guessed "
                       "adjoints; start from a direct solution instead (method 'auto')",
                       log, t_start)
    iters, nfev = nr.iterations, nr.nfev
    final = make_setup(problem, o, stop_fixed=False, active_upper=())

    def describe(st: ShootingSetup, z: np.ndarray) -> dict[str, Any]:
        d = {f"{names[i]}_target": float(st.arg("target")[i]) for i in st.layout.fixed}
        d["L"] = st.L_of(z)
        return d

    m = march(short, nr.z, final, co, label="extend", log=log, describe=describe)
    iters, nfev = iters + m.iterations, nfev + m.nfev
    if not m.ok:
        sol = assemble_solution(m.setup, m.newton, method="indirect",
                                timings={"solve": time.perf_counter() - t_start})
        return _mark(sol, f"the continuation stopped at s = {m.reached:.4g} of the way to "
                     f"the terminal conditions", log, iters, nfev, t_start)
    setup, nr_end = m.setup, m.newton
    s = stop_index(problem, o)
    if s is not None and s in problem.final_upper and setup.L_of(nr_end.z) > \
            problem.final_upper[s]:
        m2 = _march_to_stop_bound(problem, o, co, s, setup.L_of(nr_end.z), nr_end.z, log)
        iters, nfev = iters + m2.iterations, nfev + m2.nfev
        if not m2.ok:
            sol = assemble_solution(m2.setup, m2.newton, method="indirect",
                                    timings={"solve": time.perf_counter() - t_start})
            return _mark(sol, f"the heat-load continuation stopped at s = {m2.reached:.4g}",
                         log, iters, nfev, t_start)
        setup, nr_end = m2.setup, m2.newton
    # The last problem again with the solver's own integration steps and tolerance.
    setup = refine_setup(setup, o_final, nr_end.z)
    nr_fin = setup.newton(nr_end.z)
    sol = assemble_solution(setup, nr_fin, method="indirect",
                            timings={"solve": time.perf_counter() - t_start})
    sol.iterations, sol.nfev = iters + nr_fin.iterations, nfev + nr_fin.nfev
    sol.info["continuation"] = log
    n_ok = sum(1 for e in log if e.get("converged"))
    if sol.success:
        sol.message += (f" Reached by continuation from scratch: {n_ok} converged steps, "
                        f"{len(log) - n_ok} halved.")
    sol.timings["total"] = time.perf_counter() - t_start
    return sol


def _march_to_stop_bound(problem, o: IndirectOptions, co: ContinuationOptions, s: int,
                         L_free_end: float, z: np.ndarray, log) -> MarchResult:
    """An upper bound on the stopping state below its free value (a heat limit below the
    unconstrained heat load): march the stopping value from the free one down to it."""
    a = make_setup(problem, o, stop_fixed=True, L=L_free_end, active_upper=(s,))
    a = a.with_inputs(target=_with(a.arg("target"), s, L_free_end))
    b = make_setup(problem, o, stop_fixed=True, active_upper=(s,))
    return march(a, z[:-1], b, co, label="heat limit", log=log,
                 describe=lambda st, zz: {"C_Q": st.L_given})


def _coarse(o: IndirectOptions, co: ContinuationOptions) -> IndirectOptions:
    """Options of the intermediate problems: fewer steps, looser tolerance."""
    steps = o.steps if co.steps is None else co.steps
    steps = max(o.segments, steps - steps % o.segments)
    return dataclasses.replace(o, steps=steps, tol=max(o.tol, co.tol))


def _with(v, i, value):
    v = np.asarray(v, float).copy()
    v[i] = value
    return v


def _mark(sol: Solution, why: str, log, iters, nfev, t_start) -> Solution:
    sol.status = Status.NOT_CONVERGED
    sol.message = f"Continuation failed: {why}. " + sol.message
    sol.info["continuation"] = log
    sol.iterations, sol.nfev = iters, nfev
    sol.timings["total"] = time.perf_counter() - t_start
    return sol


def _failed(problem, why, log, t_start) -> Solution:
    x0 = np.asarray(problem.x0, float)[:, None]
    sol = Solution(problem=problem, method="indirect", status=Status.NOT_CONVERGED,
                   message=f"Continuation failed: {why}.", t=np.zeros(1), x=x0,
                   u=np.zeros((problem.n_u, 1)), control=lambda _t: np.zeros(problem.n_u),
                   objective=math.inf, info={"continuation": log})
    sol.timings["total"] = time.perf_counter() - t_start
    return sol

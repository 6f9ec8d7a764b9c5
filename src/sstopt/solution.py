"""Solutions of optimal-control problems: histories, status, checks, re-simulation.

A :class:`Solution` is what every solver returns, optimal or not.  It holds
the time histories (physical units), the solver's status and message in the
manner of scipy's ``OptimizeResult``, counters and timings, and the
``checks`` that back the word "optimal" (re-simulation, mesh convergence,
bounds touched).  The module is generic: problem-specific outputs (for the
ascent: forces, Mach, dynamic pressure, range, the CLI summary) come from the
problem's hooks (:class:`~sstopt.problem.ocp.OptimalControlProblem`,
``derived_outputs``, ``integrals``, ``summary``, ``terminal_outputs``).
"""

from __future__ import annotations

import bisect
import math
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from .io import json_safe
from .problem.functions import shared_functions
from .problem.ocp import InitialGuess, OptimalControlProblem
from .problem.simulate import integrate_piecewise
from .problem.simulate_spline import integrate_spline
from .status import Status

#: Relative tolerance of the re-simulation in :meth:`Solution.check`.  Its own
#: error (about 1e-8 of the final state) is a hundredth of the discretisation
#: errors it measures and a ten-thousandth of the 1e-4 acceptance tolerance.
CHECK_RTOL = 1e-9


@dataclass
class Solution:
    """Result of a trajectory optimisation.

    Attributes
    ----------
    problem : OptimalControlProblem
        The problem solved.
    method : str
        "direct", "indirect" or "auto".
    status : Status
        :class:`~sstopt.status.Status` (optimal, not_converged, infeasible, error).
    message : str
        What happened, and what to do next when it is not optimal.
    t : ndarray
        Times, s (n_t).
    x : ndarray
        States (n_x by n_t), physical units.
    u : ndarray
        Controls (n_u by n_t), physical units (rad for the ascent).
    costates : ndarray or None
        Costate estimates ``dJ/dx`` (n_x by n_t), physical units.
    control : callable
        ``control(t) -> u`` (n_u), the continuous control used for re-simulation.
    objective : float
        Value of the objective J.
    iterations : int
        NLP (or Newton) iterations, all stages.
    nfev : int
        Number of NLP solves or shooting integrations.
    timings : dict
        Wall seconds per phase ("build", "solve", "check", "total").
    checks : dict
        Verification figures (see :meth:`check`).
    parameter_sensitivity : dict
        ``dJ*/dp`` for each problem parameter (from the NLP multipliers).
    constraint_multipliers : dict
        ``dJ*/d(target)`` of each terminal constraint (equality or bound on
        ``x_i(tf)``), keyed by state name, physical units.
    info : dict
        Solver-specific extras (mesh, stage log, ...); ``info["integrals"]``
        holds the problem's ``integrals`` computed by the solver's quadrature.
    warm_start : object or None
        What the solver that produced this solution keeps to start a neighbouring
        solve from it (e.g. the direct solver's
        :class:`~sstopt.solvers.direct_checks.WarmStart`: its mesh history and the
        primal-dual optima of its NLPs); opaque to everything but that solver.
        :meth:`as_guess` keeps its ``hint()``, what a trajectory guess may carry.
    """

    problem: OptimalControlProblem
    method: str
    status: Status
    message: str
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    control: Callable[[float], np.ndarray]
    objective: float
    costates: np.ndarray | None = None
    iterations: int = 0
    nfev: int = 0
    timings: dict[str, float] = field(default_factory=dict)
    checks: dict[str, Any] = field(default_factory=dict)
    parameter_sensitivity: dict[str, float] = field(default_factory=dict)
    constraint_multipliers: dict[str, float] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)
    warm_start: Any = None

    @property
    def success(self) -> bool:
        """True when the status is "optimal"."""
        return self.status == Status.OPTIMAL

    @property
    def tf(self) -> float:
        """Final time, s."""
        return float(self.t[-1])

    def __repr__(self) -> str:
        """One line: problem, method, status, objective, final time and sizes (no arrays)."""
        tf = f"{self.tf:.6g}" if self.t.size else "none"
        return (f"{type(self).__name__}({self.problem.name!r}, method={self.method!r}, "
                f"status={str(self.status)!r}, objective={self.objective:.10g}, tf={tf}, "
                f"points={self.t.size}, states={self.x.shape[0]}, "
                f"controls={self.u.shape[0]})")

    def as_guess(self) -> InitialGuess:
        """This solution as the starting point of another solve (the trajectory, the
        costates, and the ``hint()`` of its :attr:`warm_start`)."""
        return InitialGuess(t=self.t.copy(), x=self.x.copy(), u=self.u.copy(),
                            costates=None if self.costates is None else self.costates.copy(),
                            warm_start=None if self.warm_start is None
                            else self.warm_start.hint())

    def __reduce__(self):
        """Pickle by the problem's ``recipe``; the problem is rebuilt on loading.

        (Problems hold closures over their models; a recipe is plain data.)
        """
        recipe = self.problem.recipe
        if recipe is None:
            raise TypeError(f"{self.problem.name}: a solution can be pickled only when its "
                            f"problem has a recipe (OptimalControlProblem.recipe)")
        state = {k: v for k, v in self.__dict__.items() if k != "problem"}
        return (_rebuild_solution, (recipe[0], tuple(recipe[1]), state))

    # ------------------------------------------------------------------
    def resimulate(self, rtol: float = 1e-10, atol: float = 1e-10, t_eval=None,
                   method: str = "auto"):
        """Integrate the dynamics with scipy's ``solve_ivp`` (DOP853) under :attr:`control`.

        ``method="auto"`` integrates a piecewise control with CVODES in
        compiled code instead (:func:`sstopt.problem.simulate.integrate_piecewise`,
        10x faster, no Python per step) when ``t_eval`` sits at the same
        relative positions in every interval (the solution's own nodes do),
        and a continuous one (a spline, ``control.continuous``) in one pass
        (:func:`sstopt.problem.simulate_spline.integrate_spline`);
        ``method="DOP853"`` always uses ``solve_ivp``.

        A piecewise control (one polynomial per mesh interval, as the direct
        solver returns) is integrated interval by interval, so that the
        integrator never steps across a jump of the control; any other
        control in one pass.  Returns an object with scipy's ``success``,
        ``message``, ``t``, ``y`` and ``nfev``; states in physical units.
        ``atol`` is relative to the problem's state scales.
        """
        pr = self.problem
        f = numeric_dynamics(pr)
        scale = _state_scales(self)
        control = self.control

        def rhs(t, x):
            return f(x, control(t))

        # the solution's own initial state when it was free (the problem's when fixed)
        x0 = np.asarray(pr.x0 if pr.x0 is not None else self.x[:, 0], float)
        if method == "auto":
            if getattr(control, "continuous", False):     # a spline: in one pass
                fast = integrate_spline(pr, control, x0, self.tf, t_eval, rtol, atol, scale)
                if fast is not None:
                    return fast
            fast = integrate_piecewise(pr, control, x0, self.tf, t_eval, rtol, atol, scale)
            if fast is not None:
                return fast
        from scipy.integrate import solve_ivp  # noqa: PLC0415  (0.1-0.3 s to import)

        starts = getattr(control, "starts", None)
        if not starts or len(starts) < 2:
            return solve_ivp(rhs, (0.0, self.tf), x0, method="DOP853", rtol=rtol,
                             atol=atol * scale, t_eval=t_eval)
        edges = [*starts[1:], self.tf]
        t_eval = None if t_eval is None else np.asarray(t_eval, float)
        ts, ys, nfev, t_a, x = [], [], 0, 0.0, x0

        def first_step(span: float) -> float:
            # Skip DOP853's starting-step estimate (a dozen evaluations per interval):
            # a third of the interval, which its error control then adapts.
            return span / 3.0

        for k, t_b in enumerate(edges):
            if t_eval is None:
                sel = np.array([t_b])
                keep = np.array([True])
            else:
                last = k == len(edges) - 1
                want = t_eval[(t_eval >= t_a) & ((t_eval <= t_b) if last else (t_eval < t_b))]
                # always evaluate the interval's end, to continue from it
                sel = want if want.size and want[-1] == t_b else np.append(want, t_b)
                keep = np.arange(sel.size) < want.size
            r = solve_ivp(_piece_rhs(f, control, k, rhs), (t_a, t_b), x, method="DOP853",
                          rtol=rtol, atol=atol * scale,
                          t_eval=sel, first_step=first_step(t_b - t_a))
            nfev += r.nfev
            if not r.success or r.t.size != sel.size:
                return _IVPResult(False, str(r.message), np.concatenate([*ts, r.t]),
                                  np.hstack([*ys, r.y]), nfev)
            ts.append(r.t[keep])
            ys.append(r.y[:, keep])
            x, t_a = r.y[:, -1], t_b
        return _IVPResult(True, "The solver successfully reached the end of the integration "
                          "interval.", np.concatenate(ts), np.hstack(ys), nfev)

    def check(self) -> dict[str, Any]:
        """Re-simulate and measure; store and return the figures.

        ``resim_max_rel_error`` is the largest relative difference at ``tf``
        between the solution and the re-simulation over the terminally
        constrained states (and the problem's ``terminal_outputs``, e.g. the
        ascent's speed), relative to the magnitude of the target, and over
        the boundary functions, relative to their scales; when nothing is
        targeted at ``tf``, over every final state relative to its scale;
        ``resim_path_max_scaled_error`` is the largest difference over the
        whole path in units of the state scales.
        """
        sim = self.resimulate(rtol=CHECK_RTOL, t_eval=self.t)
        pr = self.problem
        checks: dict[str, Any] = {"resim_success": bool(sim.success)}
        if not sim.success or sim.y.shape[1] != self.t.size:
            checks["resim_max_rel_error"] = checks["resim_max_scaled_error"] = math.inf
            checks["resim_message"] = str(sim.message)
            self.checks.update(checks)
            return checks
        scale = _state_scales(self)[:, None]
        checks["resim_path_max_scaled_error"] = float(np.max(np.abs(sim.y - self.x) / scale))
        errs = {}
        for i in pr.final_equalities:
            ref = max(abs(self.x[i, -1]), float(scale[i, 0]) * 1e-3)
            errs[pr.state_names[i]] = abs(sim.y[i, -1] - self.x[i, -1]) / ref
        if pr.terminal_outputs is not None:
            out_sol = pr.terminal_outputs(self.x[:, -1])
            out_sim = pr.terminal_outputs(sim.y[:, -1])
            for name, v in out_sol.items():
                errs[name] = abs(out_sim[name] - v) / max(abs(v), 1e-300)
        errs.update(_boundary_errors(self, sim.y[:, 0], sim.y[:, -1]))
        if not errs:
            # nothing is targeted at tf: every final state, in units of its scale
            errs = {pr.state_names[i]: abs(sim.y[i, -1] - self.x[i, -1]) / float(scale[i, 0])
                    for i in range(pr.n_x)}
        checks["resim_final_rel_errors"] = {k: float(v) for k, v in errs.items()}
        # every final state's difference relative to its magnitude, but never to less than
        # its scale (as the relative error 1 + max|x| of Patterson, Hager & Rao 2015):
        # meaningful for a target of 0 too
        scaled = {pr.state_names[i]: float(abs(sim.y[i, -1] - self.x[i, -1])
                                           / max(abs(self.x[i, -1]), scale[i, 0]))
                  for i in range(pr.n_x)}
        checks["resim_final_scaled_errors"] = scaled
        checks["resim_max_scaled_error"] = float(max(scaled.values())) if scaled else 0.0
        checks["resim_max_rel_error"] = float(max(errs.values())) if errs else 0.0
        ulo = np.asarray(pr.u_lower, float)[:, None]
        uhi = np.asarray(pr.u_upper, float)[:, None]
        span = np.where(np.isfinite(uhi - ulo), uhi - ulo, 1.0)
        on_bound = (np.abs(self.u - ulo) < 1e-4 * span) | (np.abs(self.u - uhi) < 1e-4 * span)
        checks["control_on_bounds_fraction"] = float(on_bound.mean())
        checks.update(self.path_check())
        xlo = np.asarray(pr.x_lower, float)[:, None]
        xhi = np.asarray(pr.x_upper, float)[:, None]
        touched = [pr.state_names[i] for i in range(pr.n_x)
                   if np.any(np.abs(self.x[i, 1:-1] - xlo[i]) < 1e-6 * scale[i])
                   or np.any(np.abs(self.x[i, 1:-1] - xhi[i]) < 1e-6 * scale[i])]
        checks["state_bounds_touched"] = touched
        checks["tf_at_bound"] = bool(abs(self.tf - pr.tf_upper) < 1e-6 * pr.tf_upper
                                     or abs(self.tf - pr.tf_lower) < 1e-6 * max(pr.tf_lower, 1))
        self.checks.update(checks)
        return checks

    def path_check(self, rtol: float = CHECK_RTOL) -> dict[str, Any]:
        """The path functions on the re-simulated trajectory, at the solution's times and midway.

        Returns ``{}`` for a problem without path functions, else
        ``resim_path_max_violation`` (the largest excess over the bounds the path must keep,
        ``path_check_lower``/``path_check_upper`` or the path bounds, in units of
        ``path_scale``; 0 when every bound holds), ``resim_path_worst`` (name, time, value
        and bounds of the worst point) and ``resim_path_rows`` (per path function, its
        largest excess and where).
        """
        pr = self.problem
        if pr.path is None or pr.n_path == 0:
            return {}
        t = np.unique(self.t)
        t_all = np.unique(np.concatenate([t, 0.5 * (t[1:] + t[:-1])]))
        sim = self.resimulate(rtol=rtol, t_eval=t_all)
        if not sim.success or sim.y.shape[1] != t_all.size:
            return {"resim_path_max_violation": math.inf,
                    "resim_path_worst": {"message": str(sim.message)}}
        c = self.control
        u = (c.at_times(t_all) if isinstance(c, PiecewisePolynomialControl) else
             np.column_stack([np.atleast_1d(np.asarray(c(ti), float)) for ti in t_all]))
        G = _path_function(pr)
        pv = np.repeat(np.asarray(pr.parameter_values, float).reshape(-1, 1), t_all.size, 1)
        g = np.asarray(G.map(t_all.size)(sim.y, u, pv), float).reshape(pr.n_path, -1)
        lo = np.asarray(pr.path_check_lower if pr.path_check_lower is not None
                        else pr.path_lower, float)[:, None]
        hi = np.asarray(pr.path_check_upper if pr.path_check_upper is not None
                        else pr.path_upper, float)[:, None]
        scale = np.asarray(pr.path_scale, float)[:, None]
        excess = np.maximum(np.maximum(lo - g, g - hi), 0.0) / scale
        excess = np.where(np.isnan(g), math.inf, excess)
        i, k = np.unravel_index(int(np.argmax(excess)), excess.shape)
        rows = {}
        for r in range(pr.n_path):
            j = int(np.argmax(excess[r]))
            rows[pr.path_names[r]] = {"excess": float(excess[r, j]), "t_s": float(t_all[j])}
        return {"resim_path_max_violation": float(excess[i, k]),
                "resim_path_worst": {"name": pr.path_names[i], "t_s": float(t_all[k]),
                                     "value": float(g[i, k]), "lower": float(lo[i, 0]),
                                     "upper": float(hi[i, 0])},
                "resim_path_rows": rows}

    # ------------------------------------------------------------------
    def integral(self, name: str) -> np.ndarray:
        """The running integral of the problem's ``integrals[name]`` at every time of :attr:`t`.

        The solver's own quadrature when it computed one (``info["integrals"]``,
        e.g. the collocation polynomial's), otherwise the trapezoidal rule on
        the solution's points.
        """
        stored = self.info.get("integrals", {}).get(name)
        if stored is None:
            stored = self.info.get(name)     # solvers of 0.1.0 stored it at the top level
        if stored is not None:
            return np.asarray(stored, float)
        rate = self.problem.integrals.get(name)
        if rate is None:
            raise KeyError(f"{self.problem.name} has no integral {name!r} "
                           f"(it has: {', '.join(self.problem.integrals) or 'none'})")
        r = np.asarray(rate(self.x, self.u), float)
        return np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(self.t))])

    def outputs(self) -> dict[str, Any]:
        """Every output the problem derives from a solution (its ``derived_outputs`` hook)."""
        hook = self.problem.derived_outputs
        return {} if hook is None else dict(hook(self))

    def output(self, name: str) -> Any:
        """One derived output by name (see :meth:`outputs`); ``KeyError`` names the others."""
        out = self.outputs()
        if name not in out:
            raise KeyError(f"{self.problem.name} derives no output {name!r} "
                           f"(it has: {', '.join(out) or 'none'})")
        return out[name]

    def summary(self) -> dict[str, Any]:
        """The figures a CLI prints and writes (JSON-safe): the problem's ``summary`` hook,
        else status, objective, final time, final state and checks."""
        if self.problem.summary is not None:
            return self.problem.summary(self)
        return generic_summary(self, final={n: float(self.x[i, -1])
                                            for i, n in enumerate(self.problem.state_names)})


def generic_summary(sol, **trajectory: Any) -> dict[str, Any]:
    """The summary of a solution whose problem has no ``summary`` hook (JSON-safe): status,
    message, method, objective, final time, checks, solve time and iterations, with
    ``trajectory`` (e.g. the final state, or each phase's record) after the final time."""
    return json_safe({
        "status": sol.status, "message": sol.message, "method": sol.method,
        "objective": sol.objective, "tf_s": sol.tf, **trajectory,
        "checks": {"resim_max_rel_error": math.nan, **sol.checks},
        "solve_s": float(sol.timings.get("total", 0.0)),
        "iterations": int(sol.iterations),
    })


def _piece_rhs(f, control, piece: int, default):
    """The right-hand side on one piece of a piecewise control.

    A control with an ``at(t, piece)`` method (:class:`sstopt.solvers.arcs.ArcControl`)
    is evaluated as defined on that piece even at its end, where the
    integrator's last stage sits and the plain call would give the next
    piece's value.
    """
    at = getattr(control, "at", None)
    if at is None:
        return default

    def rhs(t, x):
        return f(x, at(t, piece))

    return rhs


@dataclass
class _IVPResult:
    """The parts of scipy's ``OdeResult`` that :meth:`Solution.resimulate` returns."""

    success: bool
    message: str
    t: np.ndarray
    y: np.ndarray
    nfev: int


def _rebuild_solution(builder, args: tuple, state: dict) -> Solution:
    sol = Solution.__new__(Solution)
    sol.__dict__.update(state)
    sol.problem = builder(*args)
    return sol


@dataclass(frozen=True)
class PiecewisePolynomialControl:
    """A control made of one polynomial per mesh interval (picklable).

    Parameters
    ----------
    starts : tuple of float
        Start time of each interval, s (increasing).
    coefficients : tuple
        ``coefficients[i][k]``: polynomial coefficients of control ``i`` on
        interval ``k``, highest power first, in ``t - starts[k]``.
    lower, upper : tuple of float, optional
        Bounds of each control.  The polynomials through the collocation
        values can overshoot between the points where a control rides a
        bound; the control the vehicle can fly is clipped to them.
    continuous : bool
        The pieces join continuously (a spline through many nodes, as the
        indirect solution's): the re-simulation integrates across them in
        one pass instead of restarting at every piece.
    """

    starts: tuple[float, ...]
    coefficients: tuple[tuple[tuple[float, ...], ...], ...]
    lower: tuple[float, ...] | None = None
    upper: tuple[float, ...] | None = None
    continuous: bool = False

    def __call__(self, t: float) -> np.ndarray:
        """Control values at time ``t`` (s); extrapolates outside the intervals."""
        starts = self.starts
        k = min(max(bisect.bisect_right(starts, t) - 1, 0), len(starts) - 1)
        s = t - starts[k]
        out = np.empty(len(self.coefficients))
        for i, ci in enumerate(self.coefficients):
            acc = 0.0
            for c in ci[k]:          # Horner
                acc = acc * s + c
            out[i] = acc
        if self.lower is not None:
            np.maximum(out, self.lower, out=out)
        if self.upper is not None:
            np.minimum(out, self.upper, out=out)
        return out

    def at_times(self, t: np.ndarray) -> np.ndarray:
        """Control values at every time of ``t`` (n_u by t.size): the same interval
        choice, Horner sums and clipping as a call at each time, bit for bit."""
        t = np.asarray(t, float)
        starts = np.asarray(self.starts, float)
        k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, starts.size - 1)
        s = t - starts[k]
        n = max(len(c) for ci in self.coefficients for c in ci)
        C = np.zeros((len(self.coefficients), starts.size, n))   # leading zeros: same sums
        for i, ci in enumerate(self.coefficients):
            for j, c in enumerate(ci):
                C[i, j, n - len(c):] = c
        acc = np.zeros((C.shape[0], t.size))
        for j in range(n):
            acc = acc * s + C[:, k, j]
        if self.lower is not None:
            acc = np.maximum(acc, np.asarray(self.lower, float)[:, None])
        if self.upper is not None:
            acc = np.minimum(acc, np.asarray(self.upper, float)[:, None])
        return acc


def _path_function(pr: OptimalControlProblem) -> ca.Function:
    """``(x, u, p) -> path functions`` (SX), kept per problem structure.

    Without a ``structure_key`` it is kept with the dynamics and used again only for
    the same ``path`` object.
    """
    store = shared_functions(pr)
    hit = store.get("path")
    if hit is not None and (pr.structure_key is not None or hit[0] is pr.path):
        return hit[1]
    xs, us = ca.SX.sym("x", pr.n_x), ca.SX.sym("u", pr.n_u)
    ps = ca.SX.sym("p", pr.n_p)
    fn = ca.Function("g", [xs, us, ps], [ca.vertcat(pr.path(xs, us, ps))])
    store["path"] = (pr.path, fn)
    return fn


def _boundary_errors(sol: Solution, x0: np.ndarray, xf: np.ndarray) -> dict[str, float]:
    """Change of each boundary function from the solution to the re-simulation, in its scale."""
    pr = sol.problem
    if pr.boundary is None:
        return {}
    p = ca.DM(np.asarray(pr.parameter_values, float))

    def values(a, b):
        out = pr.boundary(ca.DM(a), ca.DM(b), sol.tf, p)
        return np.asarray(ca.evalf(ca.vertcat(out)), float).ravel()

    here, there = values(sol.x[:, 0], sol.x[:, -1]), values(x0, xf)
    return {name: float(abs(there[k] - here[k]) / pr.boundary_scale[k])
            for k, name in enumerate(pr.boundary_names)}


def unsolved_solution(problem: OptimalControlProblem, method: str, status: Status,
                      message: str) -> Solution:
    """A solution object for a problem no solver answered: the initial point only."""
    x0 = problem.initial_point()[:, None]
    u0 = np.array([[min(max(0.0, lo), hi)] for lo, hi in
                   zip(problem.u_lower, problem.u_upper, strict=True)])
    control = PiecewisePolynomialControl((0.0,), tuple(((float(v),),) for v in u0[:, 0]))
    return Solution(problem=problem, method=method, status=status, message=message,
                    t=np.zeros(1), x=x0, u=u0, control=control, objective=math.nan)


def _state_scales(sol: Solution) -> np.ndarray:
    """The problem's state scales (derived from the solution itself when the problem has none)."""
    pr = sol.problem
    if pr.x_scale is not None:
        return np.asarray(pr.x_scale, float)
    return np.asarray(pr.with_scales(sol.as_guess()).x_scale, float)


_DYN_CACHE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def numeric_dynamics(pr: OptimalControlProblem) -> Callable:
    """A fast numeric ``f(x, u)`` at the problem's parameter values.

    The problem's own ``numeric_dynamics`` when it has one (plain-float
    evaluation of the model), otherwise a CasADi function compiled once from
    ``dynamics``.
    """
    if pr.numeric_dynamics is not None:
        nd = pr.numeric_dynamics

        def f(xv, uv):
            return nd([float(v) for v in xv], [float(v) for v in uv])

        return f
    key = pr.dynamics
    f = _DYN_CACHE.get(key)
    if f is None:
        x = ca.SX.sym("x", pr.n_x)
        u = ca.SX.sym("u", pr.n_u)
        p = ca.SX.sym("p", pr.n_p)
        F = ca.Function("f", [x, u, p], [pr.dynamics(x, u, p)])
        pv = np.asarray(pr.parameter_values, float)

        def f(xv, uv, F=F, pv=pv):
            return np.asarray(F(xv, uv, pv)).ravel()

        _DYN_CACHE[key] = f
    return f

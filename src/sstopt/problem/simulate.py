"""Re-simulation in compiled code: CVODES through CasADi under a piecewise-polynomial control.

:func:`integrate_piecewise` integrates a problem's dynamics interval by
interval (never across a jump of the control) with the control polynomial of
each interval evaluated inside the integrator, clipped to the control bounds,
and returns the states at the requested times.  All intervals run in one call
(``mapaccum`` over a single-interval integrator): no Python per step, where
``scipy.integrate.solve_ivp`` evaluates the model in Python a thousand times
per trajectory.  The integrator is CVODES (Adams, functional iteration: the
flight dynamics are not stiff) with relative tolerance ``rtol`` and absolute
tolerance ``atol`` on states scaled by the problem's ``x_scale``; it is an
integrator independent of the collocation, so the check keeps its meaning.

It applies where the requested times sit at the same relative positions in
every interval (the solution's own nodes always do); otherwise it returns
None and the caller falls back to ``solve_ivp``.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from types import SimpleNamespace

import casadi as ca
import numpy as np

from .. import interrupt
from ..io import captured_stderr
from .functions import shared_functions
from .ocp import OptimalControlProblem

_ACCUM: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

#: Factor on the requested tolerances of every CVODES re-simulation (this module's and
#: :mod:`sstopt.problem.simulate_spline`'s).  CVODES bounds the local error of each
#: step, and on the ascent its global error is a thousand to a hundred thousand times
#: that, where DOP853's is about a hundred times.  Against DOP853 at
#: rtol = atol = 1e-13, in the state scales (max over the nodes): the indirect
#: baseline (one pass, 600 steps) misses by 2.9e-6 at rtol 1e-9, atol 1e-10, by 3e-9 at
#: 1e-12 / 1e-13; the direct baseline (interval by interval) by 2.4e-6 at 1e-9 and
#: 8.2e-9 at 1e-12; the minimum-heat-load ascent (bound arcs, piece by piece) by 3.2e-4
#: at 1e-9 and 4.5e-7 at 1e-12 (DOP853 itself at 1e-10: 1.2e-8 and 9.1e-9).  A thousand
#: times tighter keeps the integrator's own error within a few hundredths of the
#: collocation's (1e-6 to 1e-5) and below 1 % of the re-simulation tolerance (1e-4),
#: at a modest cost (benchmarks/README.md).
TIGHTER = 1e-3


@dataclass
class IntegrationResult:
    """Like scipy's ``OdeResult``: ``success``, ``message``, ``t``, ``y`` (n_x by n_t), ``nfev``."""

    success: bool
    message: str
    t: np.ndarray
    y: np.ndarray
    nfev: int = 0
    #: What CVODES printed meanwhile (captured, :func:`run_quietly`), for diagnosis.
    notes: tuple[str, ...] = ()


def run_quietly(call):
    """``call()`` with what CVODES prints on stderr captured: ``(value or None, message,
    notes)``.

    CVODES writes its diagnostics ("t + h = t on the next step", "repeated recoverable
    right-hand side function errors", CasADi's dump of the failing call's inputs)
    straight to file descriptor 2, past Python: they are captured
    (:func:`sstopt.io.captured_stderr`) and never reach the user.  A failure
    (``RuntimeError``) gives ``None`` and a one-line message: CVODES's last line naming
    a time (e.g. "At t = 0.14 repeated recoverable right-hand side function errors."),
    else the exception's first line.
    """
    sink: list[str] = []
    try:
        with captured_stderr(sink):
            value = call()
    except RuntimeError as exc:
        interrupt.check()      # CasADi turned an interrupt into this error
        lines = [ln.strip() for text in sink for ln in text.splitlines()
                 if "t =" in ln and not ln.lstrip().startswith("Input")]
        why = lines[-1] if lines else str(exc).splitlines()[0]
        return None, f"CVODES failed: {why}", tuple(sink)
    return value, "", tuple(sink)


def _relative_grid(edges: np.ndarray, t_eval: np.ndarray) -> np.ndarray | None:
    """The common relative positions of ``t_eval`` in every interval, or None."""
    K = edges.size - 1
    h = np.diff(edges)
    k = np.clip(np.searchsorted(edges, t_eval, side="left") - 1, 0, K - 1)
    if t_eval.size % K or np.any(np.diff(t_eval) <= 0) or np.any(h <= 0):
        return None
    rel = ((t_eval - edges[k]) / h[k]).reshape(K, -1)
    counts = np.bincount(k, minlength=K)
    if np.any(counts != t_eval.size // K):
        return None
    if np.max(np.abs(rel - rel[0])) > 1e-9 or rel[0, 0] <= 1e-12 or abs(rel[0, -1] - 1) > 1e-9:
        return None
    return rel[0]


def _interval_function(pr: OptimalControlProblem, n_coef: int, grid: tuple[float, ...],
                       rtol: float, atol: float, bounded: tuple[bool, bool]) -> ca.Function:
    """One interval: ``(x0 scaled, [h, coefficients, bounds, scales, p]) -> (x_end, x at grid)``."""
    key = ("interval", n_coef, grid, rtol, atol, bounded, pr.n_x, pr.n_u, pr.n_p)
    # Problems of one structure (the ascent of every design) share the integrator: the
    # parameter values and the scales are its inputs.
    per_problem = shared_functions(pr)
    fn = per_problem.get(key)
    if fn is not None:
        return fn
    nx, nu = pr.n_x, pr.n_u
    x = ca.SX.sym("x", nx)
    xs = ca.SX.sym("xs", nx)                             # state scales
    s = ca.SX.sym("s")                                   # relative time in the interval
    h = ca.SX.sym("h")
    coef = ca.SX.sym("c", nu, n_coef)                    # highest power first, in t - t_k
    lo = ca.SX.sym("lo", nu)
    hi = ca.SX.sym("hi", nu)
    p = ca.SX.sym("p", pr.n_p)
    tau = h * s
    u = []
    for i in range(nu):
        acc = 0
        for j in range(n_coef):
            acc = acc * tau + coef[i, j]
        if bounded[0]:
            acc = ca.fmax(acc, lo[i])
        if bounded[1]:
            acc = ca.fmin(acc, hi[i])
        u.append(acc)
    prm = ca.vertcat(h, ca.vec(coef), lo, hi, xs, p)
    ode = h * pr.dynamics(x * xs, ca.vertcat(*u), p) / xs
    opts = {"reltol": rtol * TIGHTER, "abstol": atol * TIGHTER,
            "linear_multistep_method": "adams",
            "nonlinear_solver_iteration": "functional", "max_num_steps": 100000,
            "print_stats": False, "show_eval_warnings": False}
    F = ca.integrator("interval", "cvodes", {"x": x, "t": s, "p": prm, "ode": ode}, 0.0,
                      list(grid), opts)
    x0 = ca.MX.sym("x0", nx)
    P = ca.MX.sym("P", prm.shape[0])
    xg = F(x0=x0, p=P)["xf"]
    fn = ca.Function("step", [x0, P], [xg[:, -1], ca.vec(xg)])
    per_problem[key] = fn
    return fn


def _accumulated(step: ca.Function, K: int) -> ca.Function:
    """``step.mapaccum`` over ``K`` intervals, built once per (integrator, K)."""
    per_step = _ACCUM.setdefault(step, {})
    fn = per_step.get(K)
    if fn is None:
        if len(per_step) > 32:
            per_step.pop(next(iter(per_step)))
        fn = per_step[K] = step.mapaccum("traj", K)
    return fn


def _polynomial_view(control):
    """An arc control (:class:`sstopt.solvers.arcs.ArcControl`) without bound arcs is its
    base polynomials clipped to the bounds: return that view; any other control as it is."""
    arcs = getattr(control, "arcs", None)
    base = getattr(control, "base", None)
    if (arcs is None or not hasattr(base, "coefficients")
            or any(a.kind != "interior" for a in arcs)
            or tuple(control.starts) != tuple(base.starts)):
        return control
    return SimpleNamespace(starts=base.starts, coefficients=base.coefficients,
                           lower=control.lower, upper=control.upper)


def _coefficient_array(coefficients, K: int) -> np.ndarray:
    """``coefficients[i][k]`` (highest power first, any lengths) as a (K, n_u, n_coef) array."""
    n_coef = max(len(c) for ci in coefficients for c in ci)
    C = np.zeros((K, len(coefficients), n_coef))
    for i, ci in enumerate(coefficients):
        for k, c in enumerate(ci):
            C[k, i, n_coef - len(c):] = c
    return C


def _shift(coefs: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Coefficients (highest power first, last axis) of ``p(d + s)`` in ``s``, for each row."""
    out = np.zeros_like(coefs)
    for j in range(coefs.shape[-1]):          # Horner on polynomials: out = out * (s + d) + c
        nxt = np.zeros_like(out)
        nxt[..., :-1] = out[..., 1:]
        nxt += out * d[..., None]
        nxt[..., -1] += coefs[..., j]
        out = nxt
    return out


def _pieces(control, edges: np.ndarray, t_in: np.ndarray):
    """The control as one polynomial per stretch between its jumps and the times ``t_in``.

    Returns ``(C, stretch_edges, keep)``: ``C[k, i]`` are the coefficients of
    control ``i`` on stretch ``k`` (highest power first, in time from the stretch's
    start, as :func:`_coefficient_array` lays them out); ``keep`` selects, among the
    ends of the stretches, those at ``t_in``.  On a
    bound arc of an :class:`~sstopt.solvers.arcs.ArcControl` the control is what the
    arc holds on that mesh interval (the bound, a constant, or the base polynomial:
    ``ArcControl.bound_values``); elsewhere
    the base polynomial of the mesh interval, clipped to the bounds.  None for a control
    without polynomials.
    """
    arcs = getattr(control, "arcs", None)
    base = control.base if arcs is not None else control
    if not hasattr(base, "coefficients") or not hasattr(base, "starts"):
        return None
    tf = edges[-1]
    if t_in.size and (np.any(np.diff(t_in) <= 0) or t_in[-1] > tf * (1 + 1e-12)):
        return None
    tol = 1e-12 * max(abs(tf), 1.0)
    cuts = np.unique(np.concatenate([edges, t_in]))
    cuts = cuts[np.concatenate([[True], np.diff(cuts) > tol])]
    cuts[-1] = max(cuts[-1], tf)
    if cuts.size < 2:
        return None
    mid = 0.5 * (cuts[:-1] + cuts[1:])
    b_starts = np.asarray(base.starts, float)
    k = np.clip(np.searchsorted(b_starts, mid, side="right") - 1, 0, b_starts.size - 1)
    C = _coefficient_array(base.coefficients, b_starts.size)
    n_u = C.shape[1]
    P = _shift(C[k], np.repeat((cuts[:-1] - b_starts[k])[:, None], n_u, axis=1))
    for j, arc in enumerate(arcs or ()):
        if arc.kind == "interior":
            continue
        on = (mid >= arc.t0) & (mid <= arc.t1)
        value = control.bound_values(j, b_starts.size)[k]
        on &= ~np.isnan(value)          # NaN: the base polynomial is flown there
        P[on, arc.control, :] = 0.0
        P[on, arc.control, -1] = value[on]
    ends = cuts[1:]
    keep = np.zeros(ends.size, bool)
    if t_in.size:
        at = np.clip(np.searchsorted(ends, t_in - tol, side="left"), 0, ends.size - 1)
        if np.any(np.abs(ends[at] - t_in) > tol) or np.unique(at).size != at.size:
            return None
        keep[at] = True
    return P, cuts, keep


def integrate_piecewise(pr: OptimalControlProblem, control, x0, tf: float, t_eval,
                        rtol: float, atol: float, scale) -> IntegrationResult | None:
    """Integrate ``pr`` from ``x0`` under the piecewise ``control`` to ``tf``; states at ``t_eval``.

    ``control`` is a :class:`~sstopt.solution.PiecewisePolynomialControl`
    (``starts``, ``coefficients[i][k]``, optional ``lower``/``upper``) or an
    :class:`~sstopt.solvers.arcs.ArcControl` over one (bound arcs held constant);
    ``atol`` applies to the states divided by ``scale``.  When ``t_eval`` sits
    at the same relative positions in every interval (the solution's nodes on
    its own mesh), each interval is one integrator call with those outputs;
    otherwise (bound arcs split the intervals, other times) every stretch
    between consecutive control jumps and requested times is one call
    (:func:`_pieces`).  Returns None where this path does not apply (then use
    ``solve_ivp``).
    """
    control = _polynomial_view(control)
    starts = np.asarray(getattr(control, "starts", ()), float)
    if t_eval is None or starts.size < 2:
        return None
    edges = np.append(starts, tf)
    t_eval = np.asarray(t_eval, float)
    t_in = t_eval[t_eval > 0.0]
    grid = _relative_grid(edges, t_in) if hasattr(control, "coefficients") else None
    if grid is None:                   # times elsewhere, or bound arcs: one piece per step
        pieces = _pieces(control, edges, t_in)
        if pieces is None:
            return None
        C, edges, keep = pieces
        grid = np.array([1.0])
    else:
        C, keep = _coefficient_array(control.coefficients, starts.size), None
    K, n_coef = C.shape[0], C.shape[2]
    lower, upper = getattr(control, "lower", None), getattr(control, "upper", None)
    bounded = (lower is not None, upper is not None)
    lower = lower if lower is not None else [-np.inf] * pr.n_u
    upper = upper if upper is not None else [np.inf] * pr.n_u
    lo = np.nan_to_num(np.asarray(lower, float), neginf=-1e300)
    hi = np.nan_to_num(np.asarray(upper, float), posinf=1e300)
    pv = np.asarray(pr.parameter_values, float)
    scale = np.asarray(scale, float)
    # column k: [h_k, vec(C_k) (column-major, as ca.vec), lo, hi, scales, p]
    P = np.column_stack([np.concatenate([[edges[k + 1] - edges[k]], C[k].ravel(order="F"),
                                         lo, hi, scale, pv]) for k in range(K)])
    step = _interval_function(pr, n_coef, tuple(float(g) for g in grid), rtol, atol, bounded)
    out, why, notes = run_quietly(lambda: _accumulated(step, K)(np.asarray(x0, float) / scale,
                                                                 P))
    if out is None:
        return IntegrationResult(False, why, np.zeros(0), np.zeros((pr.n_x, 0)), notes=notes)
    _xend, xg = out
    # column k of xg is vec(x at the grid) of interval k: grid point major, state minor
    Y = np.asarray(xg).T.reshape(K, grid.size, pr.n_x)
    y = Y.reshape(K * grid.size, pr.n_x).T * scale[:, None]
    if keep is not None:
        y = y[:, keep]
    if t_eval.size > t_in.size:                          # t = 0 requested: the initial state
        y = np.hstack([np.asarray(x0, float)[:, None], y])
    return IntegrationResult(True, "CVODES reached the end of every interval.", t_eval, y,
                             notes=notes)

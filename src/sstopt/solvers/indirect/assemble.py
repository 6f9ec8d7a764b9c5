"""Turning a shooting result into a checked :class:`~sstopt.solution.Solution`.

A solution is called "optimal" only when the shooting residual is below
tolerance, the Hamiltonian is constant, the minimum principle holds along
the whole trajectory (``dH/du = 0`` with ``d2H/du2 > 0`` where the control
is inside its bounds; on a bound, the switching function ``dH/du`` of the
sign that keeps it there: ``>= 0`` on a lower bound, ``<= 0`` on an upper
bound), the transversality conditions and the sign of any active
inequality multiplier hold, the residual survives halving the integration
step, a ``solve_ivp`` re-simulation of the control reproduces the final
state, and, when started from a direct solution, the objective agrees with
it.  Otherwise the status is ``not_converged`` and the message names every
condition that failed and what to try.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from ...numeric import median
from ...solution import PiecewisePolynomialControl, Solution
from ...status import Status
from ..verdict import Failure, verdict
from .newton import NewtonResult
from .setup import ShootingSetup
from .spline import antiderivative_at_knots, cubic_coefficients, integral

__all__ = ["assemble_solution"]

#: What to try when the shooting does not converge (appended to the message).
SHOOTING_ADVICE = ("start from a direct solution (method 'auto'), use multiple shooting "
                   "(IndirectOptions(segments=4)) or allow more Newton iterations (max_iter)")


def assemble_solution(setup: ShootingSetup, nr: NewtonResult, *, method: str = "indirect",
                      reference: Solution | None = None, timings: dict | None = None,
                      check: bool = True) -> Solution:
    """Turn a shooting result into a checked :class:`Solution` (see the module docstring).

    Parameters
    ----------
    setup : ShootingSetup
        The shooting problem solved.
    nr : NewtonResult
        Its Newton result.
    method : str
        Label of the solution.
    reference : Solution, optional
        A solution whose objective the answer must match (``objective_tol``).
    timings : dict, optional
        Timings so far (s).
    check : bool
        Run the step-halving and re-simulation checks.
    """
    t0 = time.perf_counter()
    pr = setup.problem
    tr = setup.trajectory(nr.z)
    checks: dict[str, Any] = {"shooting_residual": nr.residual_norm,
                              "shooting_converged": bool(nr.converged)}
    info: dict[str, Any] = {"shooting": _shooting_info(setup, nr, tr)}
    if setup.shooter.canonical.control_affine:
        # bang-bang: where the shooting split its steps at a sign change of dH/du
        info["switching_times"] = np.sort(tr["t_switch"]).tolist()
    problems: list[Failure] = []
    if not nr.converged:
        problems.append(_not_converged(setup, nr))
    t, x, lam, u = tr["t"], tr["x"], tr["lam"], tr["u"]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(lam)) and np.all(np.isfinite(u))
            and np.all(np.diff(t) > 0)):
        return Solution(problem=pr, method=method, status=Status.NOT_CONVERGED,
                        message="The indirect method failed: the integration of states and "
                        f"adjoints broke down ({nr.message}); {SHOOTING_ADVICE}.", t=t, x=x,
                        u=u, control=lambda _t: np.full(pr.n_u, np.nan), objective=math.inf,
                        costates=lam, iterations=nr.iterations, nfev=nr.nfev,
                        timings=dict(timings or {}), checks=checks, info=info)
    d = _Diagnostics.of(setup, tr)
    problems += _control_conditions(setup, d, t, checks, info)
    mult, more = _terminal_conditions(setup, tr, d, checks)
    problems += more
    problems += _bounds_and_paths(setup, tr, checks)
    if (problems and checks["hamiltonian_linear_in_control"]
            and "hamiltonian_linear_in_control" not in {f.check for f in problems}
            and len(checks["bound_arcs"]) > 1):
        # Several bound arcs of a linear H: a switch between them, at step resolution only.
        problems.insert(0, _linear_failure(checks["control_eq_max"]))
    sol = Solution(problem=pr, method=method, status=Status.NOT_CONVERGED, message="", t=t,
                   x=x, u=u, control=_control_spline(setup, tr, d), objective=float(d.phi[0]),
                   costates=lam, iterations=nr.iterations, nfev=nr.nfev,
                   timings=dict(timings or {}), checks=checks, constraint_multipliers=mult,
                   info=info)
    _outputs(sol, setup, tr, d)
    sol.timings["assemble"] = time.perf_counter() - t0
    if check and nr.converged:
        tc = time.perf_counter()
        problems += _verify(sol, setup, nr, tr)
        sol.timings["check"] = time.perf_counter() - tc
    elif check:
        checks["resim_max_rel_error"] = math.inf
    if reference is not None:
        dJ = abs(sol.objective - reference.objective)
        checks["objective_vs_reference"] = float(sol.objective - reference.objective)
        if reference.success and not dJ <= setup.options.objective_tol:
            problems.append(Failure(
                "objective_vs_reference",
                f"the objective differs from the reference (direct) solution by {dJ:.1e} "
                f"(> {setup.options.objective_tol:.0e})",
                "the two methods found different extremals; compare both with the direct "
                "solver's certificate"))
    _verdict(sol, setup, nr, d, problems)
    return sol


def _shooting_info(setup: ShootingSetup, nr: NewtonResult, tr: dict) -> dict[str, Any]:
    lay, names = setup.layout, setup.problem.state_names
    return {
        "mode": lay.mode,
        "stop_state": None if lay.stop is None else names[lay.stop],
        "stop_value": None if lay.stop is None else tr["L"],
        "active_upper": [names[i] for i in setup.active_upper],
        "unknowns": dict(zip(lay.unknown_names(names), (float(v) for v in nr.z), strict=True)),
        "residuals": dict(zip(lay.residual_names(names), (float(v) for v in nr.r),
                              strict=True)),
        "z": nr.z.copy(),
        "scales": setup.scales.tolist(),
        "lambda0_scaled": (nr.z[:setup.problem.n_x]).tolist(),
        "steps": lay.steps,
        "segments": lay.segments,
        "newton_log": nr.log,
        "newton_message": nr.message,
        "sigma": [e["sigma"] for e in nr.log],
    }


def _not_converged(setup: ShootingSetup, nr: NewtonResult) -> Failure:
    """Why the shooting stopped, its largest residual, and what to try."""
    names = setup.layout.residual_names(setup.problem.state_names)
    worst = ""
    if nr.r.size and np.all(np.isfinite(nr.r)):
        k = int(np.argmax(np.abs(nr.r)))
        worst = f"; the largest residual is {names[k]} = {nr.r[k]:.2e}"
    return Failure("shooting_converged", f"the shooting did not converge ({nr.message}{worst})",
                   SHOOTING_ADVICE)


@dataclass
class _Diagnostics:
    """The necessary-condition figures along a trajectory (physical units)."""

    H: np.ndarray
    Hu: np.ndarray
    Huu: np.ndarray
    Hp: np.ndarray
    phi: np.ndarray
    dphi_dx: np.ndarray
    dphi_dt: np.ndarray
    at_lo: np.ndarray
    at_hi: np.ndarray

    @classmethod
    def of(cls, setup: ShootingSetup, tr: dict) -> _Diagnostics:
        pr = setup.problem
        can = setup.shooter.canonical
        pv = np.asarray(pr.parameter_values, float)
        x, lam, u = tr["x"], tr["lam"], tr["u"]
        H, Hu, Huu, Hp = (np.asarray(v) for v in can.diagnostics.map(x.shape[1])(x, lam, u, pv))
        phi, dphi_dx, dphi_dt = (np.asarray(v).ravel()
                                 for v in can.terminal(x[:, -1], float(tr["t"][-1])))
        lo = np.asarray(pr.u_lower, float)[:, None]
        hi = np.asarray(pr.u_upper, float)[:, None]
        span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
        return cls(H=H.ravel(), Hu=Hu, Huu=Huu, Hp=Hp, phi=phi, dphi_dx=dphi_dx,
                   dphi_dt=dphi_dt, at_lo=np.abs(u - lo) <= 1e-9 * span,
                   at_hi=np.abs(u - hi) <= 1e-9 * span)

    @property
    def clamped(self) -> np.ndarray:
        """Where a control is on one of its bounds (n_u by n_t)."""
        return self.at_lo | self.at_hi


def _control_conditions(setup: ShootingSetup, d: _Diagnostics, t: np.ndarray,
                        checks: dict, info: dict) -> list[Failure]:
    """The minimum principle along the trajectory: H constant, dH/du = 0 inside the
    bounds with d2H/du2 > 0, the switching function's sign on the bounds."""
    pr, o = setup.problem, setup.options
    T = setup.layout.time_scale
    nu = pr.n_u
    interior = ~d.clamped
    # Autonomous: H is constant, and equal to -dphi/dtf when tf is free.
    H_ref = -d.dphi_dt[0] if setup.layout.free_time else median(d.H)
    H_dev = float(np.max(np.abs(d.H - H_ref))) * T
    Hu_max = float(np.max(np.abs(d.Hu[interior]))) * T if np.any(interior) else 0.0
    n_t = d.H.size
    huu = (np.array([np.linalg.eigvalsh(np.atleast_2d(d.Huu[:, k * nu:(k + 1) * nu])).min()
                     for k in range(n_t)]) if nu > 1 else d.Huu.ravel())
    inside = interior.all(axis=0)
    lc_min = float(np.min(huu[inside])) * T if np.any(inside) else math.nan
    tol = o.hamiltonian_tol / T
    # At a bound, minimising H needs dH/du >= 0 on the lower and <= 0 on the upper bound.
    sign_ok = bool(np.all(d.Hu[d.at_lo] >= -tol) and np.all(d.Hu[d.at_hi] <= tol))
    checks.update(hamiltonian_max_dev=H_dev, control_eq_max=Hu_max,
                  legendre_clebsch_min=lc_min, control_clamped_fraction=float(d.clamped.mean()),
                  clamped_control_minimises_H=sign_ok, switching_function_sign_ok=sign_ok,
                  switching_function=_switching_report(pr.control_names, d, T))
    if d.clamped.any():
        info["clamped_times"] = t[d.clamped.any(axis=0)].tolist()
    checks["bound_arcs"] = _bound_arcs(pr.control_names, d, t)
    linear = bool(np.all(d.Huu == 0.0))
    checks["hamiltonian_linear_in_control"] = linear
    problems = []
    if H_dev > o.hamiltonian_tol:
        ref = "-dphi/dtf" if setup.layout.free_time else "its median"
        problems.append(Failure("hamiltonian_max_dev",
                                f"H is not constant along the trajectory (max |H - H_ref| T = "
                                f"{H_dev:.1e} > {o.hamiltonian_tol:.0e}, H_ref = {ref})",
                                "raise the number of steps"))
    if linear and (Hu_max > o.hamiltonian_tol or not sign_ok):
        problems.append(_linear_failure(Hu_max))
        return problems
    if Hu_max > o.hamiltonian_tol:
        problems.append(Failure("control_eq_max",
                                f"dH/du is not zero where the control is inside its bounds "
                                f"(max |dH/du| T = {Hu_max:.1e} > {o.hamiltonian_tol:.0e})",
                                "raise newton_per_stage or the number of steps"))
    if not (lc_min > 0.0) and math.isfinite(lc_min):
        problems.append(Failure("legendre_clebsch_min",
                                f"the Legendre-Clebsch condition fails (min d2H/du2 T = "
                                f"{lc_min:.2e} <= 0: not a minimum of H)",
                                "the control may be singular there: use the direct method "
                                "(method='direct')"))
    if not sign_ok:
        sw = checks["switching_function"]
        problems.append(Failure(
            "switching_function_sign_ok",
            "the control is clamped on a bound where the switching function dH/du has the "
            "wrong sign, so H would decrease inside the bounds ("
            + ", ".join(f"{n}: min dH/du T on the lower bound {v['min_on_lower']:.1e}, max "
                        f"on the upper {v['max_on_upper']:.1e}" for n, v in sw.items()) + ")",
            "start from a guess whose control leaves the bound there"))
    return problems


def _linear_failure(Hu_max: float) -> Failure:
    return Failure("hamiltonian_linear_in_control",
                   f"H is linear in the control (d2H/du2 = 0): the optimal control is "
                   f"bang-bang or singular, and this fixed-step shooting cannot place its "
                   f"switching times (max |dH/du| T off the bounds = {Hu_max:.1e})",
                   "use the direct method and its minimum-principle certificate "
                   "(method='direct')")


def _bound_arcs(names, d: _Diagnostics, t: np.ndarray) -> list[dict[str, Any]]:
    """The arcs on which each control rides a bound: control, bound, first and last time (s)."""
    arcs = []
    for k, name in enumerate(names):
        for bound, mask in (("lower", d.at_lo[k]), ("upper", d.at_hi[k])):
            edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                arcs.append({"control": name, "bound": bound, "t_start": float(t[a]),
                             "t_end": float(t[b - 1]), "points": int(b - a)})
    return sorted(arcs, key=lambda arc: arc["t_start"])


def _switching_report(names, d: _Diagnostics, T: float) -> dict[str, dict[str, Any]]:
    """Per control: points on each bound and the extreme switching function ``dH/du T``
    there (``min_on_lower`` must be >= 0, ``max_on_upper`` <= 0; NaN without points)."""
    out = {}
    for k, name in enumerate(names):
        lo, hi = d.at_lo[k], d.at_hi[k]
        out[name] = {"points_on_lower": int(lo.sum()), "points_on_upper": int(hi.sum()),
                     "min_on_lower": float(d.Hu[k, lo].min() * T) if lo.any() else math.nan,
                     "max_on_upper": float(d.Hu[k, hi].max() * T) if hi.any() else math.nan}
    return out


def _terminal_conditions(setup: ShootingSetup, tr: dict, d: _Diagnostics, checks: dict
                         ) -> tuple[dict[str, float], list[Failure]]:
    """Transversality, terminal multipliers and their signs; ``(multipliers, problems)``."""
    pr, lay = setup.problem, setup.layout
    names, S, T = pr.state_names, setup.scales, lay.time_scale
    lam, x = tr["lam"], tr["x"]
    lamf_s = lam[:, -1] * S
    trans = {f"lambda_{names[i]}(tf)": float(lamf_s[i] - d.dphi_dx[i] * S[i]) for i in lay.free}
    if lay.free_time:
        trans["H(tf)+dphi/dtf"] = float((d.H[-1] + d.dphi_dt[0]) * T)
    checks["transversality"] = trans
    checks["transversality_max"] = float(max((abs(v) for v in trans.values()), default=0.0))
    # Multipliers of the terminal constraints, nu_i = lambda_i(tf) - dphi/dx_i; the
    # Solution reports dJ*/d(target_i) = -nu_i.  An active upper bound needs nu_i >= 0.
    nu = {names[i]: float(lam[i, -1] - d.dphi_dx[i])
          for i in (*pr.final_equalities, *setup.active_upper)}
    sign_ok = all(nu[names[i]] >= -1e-9 * abs(d.dphi_dx).max() - 1e-14
                  for i in setup.active_upper)
    checks["inequality_multiplier_sign_ok"] = sign_ok
    problems = []
    if not sign_ok:
        problems.append(Failure(
            "inequality_multiplier_sign_ok",
            "an inequality treated as active has a multiplier of the wrong sign ("
            + ", ".join(f"{names[i]}: {nu[names[i]]:.2e}" for i in setup.active_upper) + ")",
            "the bound is not active"))
    violated = [names[i] for i, v in pr.final_upper.items() if i not in setup.active_upper
                and x[i, -1] > v * (1 + 1e-9) + 1e-12]
    checks["final_upper_violated"] = violated
    if violated:
        problems.append(Failure("final_upper_violated",
                                f"final upper bounds violated: {', '.join(violated)}",
                                "treat them as active"))
    return {k: -v for k, v in nu.items()}, problems


def _bounds_and_paths(setup: ShootingSetup, tr: dict, checks: dict) -> list[Failure]:
    """State bounds, final-time bounds and path constraints, which shooting does not enforce."""
    pr = setup.problem
    names = pr.state_names
    x, u, tf = tr["x"], tr["u"], float(tr["t"][-1])
    problems = []
    xlo = np.asarray(pr.x_lower, float)[:, None]
    xhi = np.asarray(pr.x_upper, float)[:, None]
    out = [names[i] for i in range(pr.n_x) if np.any(x[i] < xlo[i]) or np.any(x[i] > xhi[i])]
    checks["state_bounds_violated"] = out
    if out:
        problems.append(Failure("state_bounds_violated",
                                f"the trajectory leaves the state bounds ({', '.join(out)}): "
                                f"the indirect method does not handle state constraints",
                                "use the direct method (method='direct')"))
    if not (pr.tf_lower <= tf <= pr.tf_upper):
        problems.append(Failure("tf_bounds", f"tf = {tf:.4g} s is outside [{pr.tf_lower:.4g}, "
                                f"{pr.tf_upper:.4g}]", "use the direct method (method='direct')"))
    if pr.n_path:
        xs_, us_, ps_ = ca.SX.sym("x", pr.n_x), ca.SX.sym("u", pr.n_u), ca.SX.sym("p", pr.n_p)
        gfun = ca.Function("path", [xs_, us_, ps_], [ca.vertcat(pr.path(xs_, us_, ps_))])
        gv = np.asarray(gfun.map(x.shape[1])(x, u, np.asarray(pr.parameter_values, float)))
        up = np.asarray(pr.path_upper, float)[:, None]
        worst = float(np.max((gv - up) / np.asarray(pr.path_scale, float)[:, None]))
        checks["path_max_violation"] = worst
        if worst > 1e-9:
            problems.append(Failure("path_max_violation",
                                    f"a path constraint is violated (by {worst:.1e} scaled): "
                                    f"the indirect method does not handle path constraints",
                                    "use the direct method (method='direct')"))
    return problems


def arc_spline_control(t: np.ndarray, u: np.ndarray, labels: np.ndarray, lower, upper
                       ) -> PiecewisePolynomialControl:
    """The control between the integration nodes: a cubic spline on each arc, clipped.

    An arc is a maximal run of nodes on which a control is on its lower
    bound, on its upper bound, or inside.  Each arc gets its own not-a-knot
    cubic spline (:mod:`.spline`; constant on a bound), and the interval
    between two arcs (the junction, where the control has a kink) is
    interpolated linearly, so that no spline overshoots across a kink.  A
    control inside its bounds all along is one cubic spline.  The result is
    one cubic per node interval (a :class:`~sstopt.solution.PiecewisePolynomialControl`
    clipped to the bounds, marked ``continuous``), which the re-simulation
    integrates in compiled code in one pass
    (:func:`~sstopt.problem.simulate_spline.integrate_spline`).

    Parameters
    ----------
    t : ndarray
        Node times, s (increasing).
    u : ndarray
        Control values at the nodes (n_u by n_t).
    labels : ndarray of int
        -1 (on the lower bound), 0 (inside), +1 (on the upper bound) per node.
    lower, upper : ndarray
        Control bounds (n_u).
    """
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    coefficients = []
    for row, lab in zip(u, np.asarray(labels), strict=True):
        c = np.zeros((4, t.size - 1))
        # the junctions (and single-node arcs): linear between the node values
        c[2] = np.diff(row) / np.diff(t)
        c[3] = row[:-1]
        edges = np.flatnonzero(np.diff(lab)) + 1
        for a, b in zip(np.concatenate([[0], edges]), np.concatenate([edges, [lab.size]]),
                        strict=True):
            if b - a >= 2:
                c[:, a:b - 1] = cubic_coefficients(t[a:b], row[a:b])
        coefficients.append(tuple(tuple(float(v) for v in col) for col in c.T))
    return PiecewisePolynomialControl(tuple(float(v) for v in t[:-1]), tuple(coefficients),
                                      tuple(float(v) for v in lower),
                                      tuple(float(v) for v in upper), continuous=True)


def _control_spline(setup: ShootingSetup, tr: dict, d: _Diagnostics):
    """The solution's control: bang-bang arcs between the switching times the shooting
    located (re-simulated arc by arc), else :func:`arc_spline_control` through the nodes."""
    pr = setup.problem
    t, u = tr["t"], tr["u"]
    if setup.shooter.canonical.control_affine:
        edges = np.concatenate([[0.0], np.sort(tr["t_switch"]), [t[-1]]])
        values = []
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            inside = (t > a) & (t < b)
            values.append(median(u[0, inside]) if inside.any()
                          else float(u[0, np.argmin(np.abs(t - 0.5 * (a + b)))]))
        return PiecewisePolynomialControl(tuple(float(v) for v in edges[:-1]),
                                          (tuple((v,) for v in values),),
                                          tuple(pr.u_lower), tuple(pr.u_upper))
    labels = d.at_hi.astype(int) - d.at_lo.astype(int)
    return arc_spline_control(t, u, labels, pr.u_lower, pr.u_upper)


def _outputs(sol: Solution, setup: ShootingSetup, tr: dict, d: _Diagnostics) -> None:
    """Sensitivities ``dJ*/dp``, the stopping state's adjoint, H histories, and the
    problem's integrated outputs, into ``sol``."""
    pr = setup.problem
    t, x, u, lam = tr["t"], tr["x"], tr["u"], tr["lam"]
    if pr.n_p:
        Hp_int = integral(t, np.asarray(d.Hp, float).T)
        sol.parameter_sensitivity = dict(zip(pr.parameter_names,
                                             (float(v) for v in np.atleast_1d(Hp_int)),
                                             strict=True))
    if pr.stop_state is not None:
        # lambda of the stopping state (problem's adjoint scaling): constant when the
        # dynamics do not depend on it; zero when its final value is free.
        i = pr.state_names.index(pr.stop_state)
        sol.info[f"lambda_{pr.stop_state}"] = median(lam[i] * setup.scales[i])
    sol.info["H"] = d.H
    sol.info["H_u"] = d.Hu
    sol.info["H_uu"] = d.Huu
    if pr.integrals:
        sol.info["integrals"] = {
            name: antiderivative_at_knots(t, np.asarray(rate(x, u), float))
            for name, rate in pr.integrals.items()}


def _verify(sol: Solution, setup: ShootingSetup, nr: NewtonResult, tr: dict
            ) -> list[Failure]:
    """Step halving (the integration error of the answer) and re-simulation."""
    o, lay, checks = setup.options, setup.layout, sol.checks
    problems = []
    if o.refine_tol is not None:
        # Halve the step: the residual there, through the Jacobian, estimates how much
        # the solution (the unknowns) would move: the integration error of the answer.
        try:
            r2 = setup.refined(2, u_nodes=tr["u"]).residual(nr.z)
            Jr = nr.jacobian if nr.jacobian is not None else nr.last_jacobian
            dz = -np.linalg.lstsq(Jr, r2, rcond=None)[0]
            # The answer is defined by the initial adjoints (and L); the node values
            # of multiple shooting follow from them.
            keep = list(range(setup.problem.n_x)) + ([lay.n_z - 1] if lay.L_free else [])
            checks["refined_residual"] = float(np.max(np.abs(r2)))
            checks["refined_change"] = float(np.max(np.abs(dz[keep])))
        except (RuntimeError, np.linalg.LinAlgError, TypeError) as exc:
            checks["refined_change"] = math.inf
            checks["refined_error"] = str(exc)
        if not checks["refined_change"] <= o.refine_tol:
            problems.append(Failure("refined_change",
                                    f"halving the integration step moves the unknowns by "
                                    f"{checks['refined_change']:.1e} (> {o.refine_tol:.0e})",
                                    "raise the number of steps"))
    rc = sol.check()
    # In state scales along the whole path: a relative error at a zero target (a final
    # speed of 0) would compare with a tolerance of 1e-3 of its scale only.
    err = rc.get("resim_path_max_scaled_error", math.inf)
    checks["resim_indirect_error"] = err
    if not err <= o.resim_tol:
        problems.append(Failure("resim_max_rel_error",
                                f"re-simulating the control with solve_ivp misses the states "
                                f"by {err:.1e} of their scales (> {o.resim_tol:.0e})",
                                "raise the number of steps"))
    return problems


def _verdict(sol: Solution, setup: ShootingSetup, nr: NewtonResult, d: _Diagnostics,
             problems: list[Failure]) -> None:
    """Status and message from the failed conditions (:func:`~sstopt.solvers.verdict.verdict`);
    the keys of the failed checks go to ``info["failed_checks"]``."""
    lay, c = setup.layout, sol.checks
    success = (f"Optimal (indirect shooting, {lay.segments} segment(s), {lay.steps} RK4 "
               f"steps): max residual {nr.residual_norm:.1e} after {nr.iterations} "
               f"Newton iterations, max |H - H_ref| T {c['hamiltonian_max_dev']:.1e}, "
               f"max |dH/du| T {c['control_eq_max']:.1e}, min d2H/du2 T "
               f"{c['legendre_clebsch_min']:.2e}, re-simulation error "
               f"{c.get('resim_indirect_error', math.nan):.1e} of the state scales.")
    arcs = c.get("bound_arcs") or []
    switches = sol.info.get("switching_times")
    if switches is not None:
        success += (" Bang-bang (H affine in the control): switching at t = "
                    + (", ".join(f"{v:.10g}" for v in switches) or "none") + " s, located "
                    "inside the integration steps where dH/du changes sign.")
    elif arcs:
        success += (" The control rides its bounds on " + ", ".join(
            f"[{a['t_start']:.4g}, {a['t_end']:.4g}] s ({a['control']} {a['bound']})"
            for a in arcs[:6]) + (" ..." if len(arcs) > 6 else "")
            + ", where the switching function dH/du has the sign that keeps it there.")
    v = verdict(problems, success=success, prefix="Indirect method")
    sol.status, sol.message = v.status, v.message
    sol.info["failed_checks"] = [f.check for f in problems]

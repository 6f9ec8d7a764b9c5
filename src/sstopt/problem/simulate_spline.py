"""Re-simulation in one pass under a continuous piecewise-polynomial control (a spline).

The indirect solution's control is a cubic on each of its hundreds of
integration steps, continuous across them
(:func:`~sstopt.solvers.indirect.assemble.arc_spline_control`).
Integrating it interval by interval (:func:`~sstopt.problem.simulate.integrate_piecewise`)
restarts the integrator at every node, and the local errors of those
thousands of short restarts add up (1e-4 of the state scales over 4800
steps at ``rtol = 1e-9``).  :func:`integrate_spline` integrates it in one
pass instead, as ``solve_ivp`` did, in compiled code: CVODES (Adams,
functional iteration: the flight dynamics are not stiff) over ``[0, tf]``,
the control evaluated inside the right-hand side by a binary search of the
piece (``casadi.low``) and Horner's rule, clipped to the control bounds,
with the states reported at the requested times.  The dynamics are the
problem's one ``dynamics``; the integrator is independent of the shooting's
fixed-step RK4, so the check keeps its meaning.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .functions import dynamics_function
from .ocp import OptimalControlProblem
from .simulate import TIGHTER, IntegrationResult, run_quietly

__all__ = ["TIGHTER", "integrate_spline"]



def integrate_spline(pr: OptimalControlProblem, control, x0, tf: float, t_eval,
                     rtol: float, atol: float, scale) -> IntegrationResult | None:
    """Integrate ``pr`` from ``x0`` to ``tf`` under ``control`` in one pass; states at ``t_eval``.

    ``control`` is a :class:`~sstopt.solution.PiecewisePolynomialControl`
    (``starts``, ``coefficients[i][k]`` highest power first in ``t -
    starts[k]``, optional ``lower``/``upper``) whose pieces join
    continuously.  ``atol`` applies to the states divided by ``scale``; both tolerances
    are tightened by :data:`TIGHTER`.
    Returns None where this path does not apply (no requested times, or a
    control of another kind).
    """
    starts = np.asarray(getattr(control, "starts", ()), float)
    coefs = getattr(control, "coefficients", None)
    if t_eval is None or coefs is None or starts.size < 1:
        return None
    t_eval = np.asarray(t_eval, float)
    if t_eval.size == 0 or np.any(np.diff(t_eval) <= 0) or t_eval[0] < 0 or t_eval[-1] > tf:
        return None
    nx, nu = pr.n_x, pr.n_u
    K = starts.size
    n_coef = max(len(c) for ci in coefs for c in ci)
    C = np.zeros((K, nu, n_coef))
    for i, ci in enumerate(coefs):
        for k, c in enumerate(ci):
            C[k, i, n_coef - len(c):] = c
    edges = np.append(starts, max(float(tf), float(starts[-1])))
    lower = control.lower if getattr(control, "lower", None) is not None else None
    upper = control.upper if getattr(control, "upper", None) is not None else None
    scale = np.asarray(scale, float)
    pv = np.asarray(pr.parameter_values, float)

    dyn = dynamics_function(pr)
    x = ca.MX.sym("x", nx)
    t = ca.MX.sym("t")
    E = ca.MX.sym("E", K + 1)
    Cf = ca.MX.sym("C", K * nu * n_coef)          # interval major, then control, then power
    P = ca.MX.sym("P", pr.n_p)
    S = ca.MX.sym("S", nx)
    k = ca.low(E, t)
    tau = t - E[k]
    base = k * (nu * n_coef)
    u = []
    for i in range(nu):
        acc = 0
        for j in range(n_coef):
            acc = acc * tau + Cf[base + (i * n_coef + j)]
        if lower is not None:
            acc = ca.fmax(acc, float(lower[i]))
        if upper is not None:
            acc = ca.fmin(acc, float(upper[i]))
        u.append(acc)
    ode = dyn(x * S, ca.vertcat(*u), P) / S
    prm = ca.vertcat(E, Cf, P, S)
    t_out = t_eval[t_eval > 0.0]
    opts = {"reltol": rtol * TIGHTER, "abstol": atol * TIGHTER, "linear_multistep_method": "adams",
            "nonlinear_solver_iteration": "functional", "max_num_steps": 1000000,
            "print_stats": False, "show_eval_warnings": False}
    F = ca.integrator("spline_resim", "cvodes", {"x": x, "t": t, "p": prm, "ode": ode},
                      0.0, list(t_out), opts)
    pval = np.concatenate([edges, C.ravel(), pv, scale])
    out, why, notes = run_quietly(lambda: F(x0=np.asarray(x0, float) / scale, p=pval)["xf"])
    if out is None:
        return IntegrationResult(False, why, np.zeros(0), np.zeros((nx, 0)), notes=notes)
    xg = np.asarray(out)
    y = xg.reshape(nx, -1) * scale[:, None]
    if t_eval.size > t_out.size:                         # t = 0 requested: the initial state
        y = np.hstack([np.asarray(x0, float)[:, None], y])
    return IntegrationResult(True, "CVODES reached tf in one pass.", t_eval, y, notes=notes)

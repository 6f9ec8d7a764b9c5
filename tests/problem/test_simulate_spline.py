"""One-pass CVODES re-simulation under a spline control (sstopt.problem.simulate_spline).

References: the integral of a polynomial control (analytic) and an explicit scipy
``solve_ivp`` (DOP853) re-integration of a nonlinear problem under the same control.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

from sstopt.problem.library import lq_free_start
from sstopt.problem.ocp import OptimalControlProblem
from sstopt.problem.simulate_spline import integrate_spline
from sstopt.solvers.indirect.assemble import arc_spline_control


def test_exact_for_a_spline_of_a_cubic():
    """x' = u with u = t^3 - t: x(t) = x0 + t^4/4 - t^2/2 (the spline of a cubic is exact)."""
    pr = lq_free_start()
    t = np.linspace(0.0, 2.0, 41)
    c = arc_spline_control(t, (t**3 - t)[None, :], np.zeros((1, t.size), int), [-99.0],
                           [99.0])
    r = integrate_spline(pr, c, [1.5], 2.0, t, 1e-9, 1e-9, [1.0])
    assert r is not None and r.success
    np.testing.assert_allclose(r.y[0], 1.5 + t**4 / 4 - t**2 / 2, atol=1e-10)
    np.testing.assert_array_equal(r.t, t)


def _pendulum() -> OptimalControlProblem:
    import casadi as ca

    def dynamics(x, u, p):
        return ca.vertcat(x[1], -p[0] * ca.sin(x[0]) + u[0])

    return OptimalControlProblem(
        name="forced pendulum", state_names=("theta", "omega"), control_names=("u",),
        dynamics=dynamics, objective=lambda xf, tf: xf[0], x0=(0.3, 0.0),
        x_lower=(-10.0, -10.0), x_upper=(10.0, 10.0), u_lower=(-0.5,), u_upper=(0.5,),
        tf_lower=6.0, tf_upper=6.0, parameter_names=("g_over_l",), parameter_values=(2.0,))


def test_matches_solve_ivp_under_a_clipped_spline():
    pr = _pendulum()
    t = np.linspace(0.0, 6.0, 301)
    u = 0.8 * np.cos(1.3 * t)
    labels = np.where(u > 0.5, 1, np.where(u < -0.5, -1, 0))
    c = arc_spline_control(t, np.clip(u, -0.5, 0.5)[None, :], labels[None, :], [-0.5],
                           [0.5])
    r = integrate_spline(pr, c, [0.3, 0.0], 6.0, t, 1e-9, 1e-10, [1.0, 1.0])
    ref = solve_ivp(lambda tt, x: [x[1], -2.0 * np.sin(x[0]) + c(tt)[0]], (0.0, 6.0),
                    [0.3, 0.0], method="DOP853", rtol=1e-12, atol=1e-12, t_eval=t)
    assert r.success and ref.success
    np.testing.assert_allclose(r.y, ref.y, atol=1e-9)


def test_not_applicable_returns_none():
    pr = lq_free_start()
    c = arc_spline_control(np.array([0.0, 1.0, 2.0]), np.zeros((1, 3)), np.zeros((1, 3), int),
                           [-1.0], [1.0])
    assert integrate_spline(pr, c, [0.0], 2.0, None, 1e-9, 1e-9, [1.0]) is None
    assert integrate_spline(pr, c, [0.0], 2.0, [0.0, 2.5], 1e-9, 1e-9, [1.0]) is None
    assert integrate_spline(pr, lambda _t: 0.0, [0.0], 2.0, [1.0], 1e-9, 1e-9, [1.0]) is None

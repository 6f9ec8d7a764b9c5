"""CVODES re-simulation under a piecewise-polynomial control (sstopt.problem.simulate)."""

from __future__ import annotations

import numpy as np

from sstopt.problem.library import lq_free_start
from sstopt.problem.simulate import integrate_piecewise
from sstopt.solution import CHECK_RTOL, PiecewisePolynomialControl


def test_exact_for_a_polynomial_control():
    """x' = u with u = t - 1 on [0, 1) and 2 (t - 1) + 3 on [1, 2]: x is the integral."""
    pr = lq_free_start()
    c = PiecewisePolynomialControl((0.0, 1.0), (((1.0, -1.0), (2.0, 3.0)),))
    t = np.array([0.0, 0.25, 1.0, 1.25, 2.0])          # the same relative nodes per interval
    r = integrate_piecewise(pr, c, [1.5], 2.0, t, 1e-12, 1e-12, [1.0])
    assert r is not None and r.success
    exact = np.array([1.5, 1.5 + 0.25**2 / 2 - 0.25, 1.0, 1.0 + 0.25**2 + 0.75, 1.0 + 1 + 3])
    np.testing.assert_allclose(r.y[0], exact, atol=1e-10)
    np.testing.assert_array_equal(r.t, t)


def test_clips_the_control_to_its_bounds():
    """u = t^2 clipped at 0.5: x is the integral of min(t^2, 0.5)."""
    pr = lq_free_start()
    c = PiecewisePolynomialControl((0.0, 1.0), (((1.0, 0.0, 0.0), (1.0, 2.0, 1.0)),),
                                   (-1.0,), (0.5,))
    r = integrate_piecewise(pr, c, [0.0], 2.0, [0.5, 1.0, 1.5, 2.0], 1e-12, 1e-12, [1.0])
    ts = np.sqrt(0.5)
    x1 = ts**3 / 3 + 0.5 * (1 - ts)
    np.testing.assert_allclose(r.y[0], [0.5**3 / 3, x1, x1 + 0.25, x1 + 0.5], atol=1e-9)


def test_not_applicable_returns_none():
    pr = lq_free_start()
    c = PiecewisePolynomialControl((0.0, 1.0), (((1.0,), (2.0,)),))
    assert integrate_piecewise(pr, c, [0.0], 2.0, None, 1e-9, 1e-9, [1.0]) is None
    # a control without polynomials
    assert integrate_piecewise(pr, lambda t: np.ones(1), [0.0], 2.0, [1.0, 2.0], 1e-9, 1e-9,
                               [1.0]) is None


def test_times_at_other_relative_positions_in_each_interval():
    """u = 1 then 2: x = t, then 1 + 2 (t - 1), at times that no common grid holds."""
    pr = lq_free_start()
    c = PiecewisePolynomialControl((0.0, 1.0), (((1.0,), (2.0,)),))
    t = [0.0, 0.5, 1.0, 1.7, 2.0]
    r = integrate_piecewise(pr, c, [0.0], 2.0, t, 1e-12, 1e-12, [1.0])
    assert r is not None and r.success
    np.testing.assert_allclose(r.y[0], [0.0, 0.5, 1.0, 2.4, 3.0], atol=1e-10)


def test_bound_arcs_hold_the_bound_exactly():
    """An arc control: u = t - 1 clipped to [-1, 0.5], held at -1 on [0.2, 0.6] (a lower arc
    the polynomial itself does not reach); x is the integral, in closed form."""
    from sstopt.solvers.arcs import Arc, ArcControl

    pr = lq_free_start()
    base = PiecewisePolynomialControl((0.0,), (((1.0, -1.0),),), (-1.0,), (0.5,))
    arcs = [Arc(0, 0.0, 0.2, "interior"), Arc(0, 0.2, 0.6, "lower"), Arc(0, 0.6, 2.0, "interior")]
    c = ArcControl.build(base, arcs, (-1.0,), (0.5,))

    def exact(t: float) -> float:
        f = lambda s: s * s / 2 - s  # noqa: E731  (the integral of s - 1)
        if t <= 0.2:
            return f(t)
        if t <= 0.6:
            return f(0.2) - (t - 0.2)
        if t <= 1.5:
            return f(0.2) - 0.4 + f(t) - f(0.6)
        return f(0.2) - 0.4 + f(1.5) - f(0.6) + 0.5 * (t - 1.5)

    t = [0.1, 0.4, 0.9, 1.7, 2.0]
    r = integrate_piecewise(pr, c, [0.0], 2.0, t, 1e-12, 1e-12, [1.0])
    assert r is not None and r.success
    np.testing.assert_allclose(r.y[0], [exact(v) for v in t], atol=1e-9)



def test_a_bound_arc_flies_the_solutions_control_inside_whole_intervals():
    """u = 1 - 1e-3 t (a weakly active upper bound 1, the values a little inside it, as an
    interior-point NLP leaves them) on three intervals, an upper arc over [0, 3) ending
    inside the third: the two whole intervals fly the polynomial, the third holds the bound
    up to the arc's end and flies the polynomial after; x is the integral in closed form,
    and the bound held everywhere misses it by the 1e-3 t the solution's control differs."""
    from sstopt.solvers.arcs import Arc, ArcControl

    pr = lq_free_start()
    poly = ((-1e-3, 1.0), (-1e-3, 1.0 - 1e-3), (-1e-3, 1.0 - 2e-3))
    base = PiecewisePolynomialControl((0.0, 1.0, 2.0), (poly,), (0.0,), (1.0,))
    arcs = [Arc(0, 0.0, 2.5, "upper"), Arc(0, 2.5, 3.0, "interior")]
    c = ArcControl.build(base, arcs, (0.0,), (1.0,), tf=3.0)
    values = c.bound_values(0, 3)
    assert np.isnan(values[0]) and np.isnan(values[1])
    assert values[2] == 1.0
    r = integrate_piecewise(pr, c, [0.0], 3.0, [1.0, 2.0, 2.5, 3.0], 1e-12, 1e-12, [1.0])
    assert r is not None and r.success

    def f(t):   # the integral of 1 - 1e-3 s
        return t - 5e-4 * t * t

    exact = [f(1.0), f(2.0), f(2.0) + 0.5, f(2.0) + 0.5 + f(3.0) - f(2.5)]
    np.testing.assert_allclose(r.y[0], exact, atol=1e-10)
    # the same values at the same times through solve_ivp's path (ArcControl.__call__)
    np.testing.assert_allclose([c(0.5)[0], c(2.2)[0], c(2.7)[0]],
                               [1.0 - 5e-4, 1.0, 1.0 - 2.7e-3], atol=1e-15)
    held = ArcControl.build(base, arcs, (0.0,), (1.0,))          # no tf: the bound
    r2 = integrate_piecewise(pr, held, [0.0], 3.0, [2.0], 1e-12, 1e-12, [1.0])
    assert abs(r2.y[0][0] - 2.0) < 1e-10

def test_ascent_matches_solve_ivp(baseline_solution):
    """The check's re-simulation: CVODES against scipy's DOP853 at tight tolerances."""
    s = baseline_solution
    fast = s.resimulate(rtol=CHECK_RTOL, t_eval=s.t)
    assert fast.message.startswith("CVODES")
    ref = s.resimulate(rtol=1e-12, atol=1e-12, t_eval=s.t, method="DOP853")
    scale = np.asarray(s.problem.x_scale)[:, None]
    # CVODES at TIGHTER times the requested tolerances: measured 8.9e-9 (2.4e-6 untightened)
    assert np.max(np.abs(fast.y - ref.y) / scale) < 5e-8
    assert s.checks["resim_max_rel_error"] < 1e-4


def test_ascent_with_a_bound_arc_matches_solve_ivp():
    """A heat load of 1.6e5 BTU/ft^2 holds alpha on its lower bound over an arc: the check's
    CVODES re-simulation, stretch by stretch, against DOP853 at tight tolerances."""
    from sstopt.config.loader import load_case
    from sstopt.solvers import solve

    s = solve(load_case("baseline", ["mission.heat_load_max_BTU_ft2=1.6e5"]))
    assert s.success and "lower" in {a.kind for a in s.control.arcs}
    fast = s.resimulate(rtol=CHECK_RTOL, t_eval=s.t)
    assert fast.message.startswith("CVODES")
    ref = s.resimulate(rtol=1e-12, atol=1e-12, t_eval=s.t, method="DOP853")
    scale = np.asarray(s.problem.x_scale)[:, None]
    # measured 1.3e-7 (the minimum-heat-load ascent: 3.2e-4 with CVODES at the requested
    # tolerances themselves, 4.5e-7 tightened)
    assert np.max(np.abs(fast.y - ref.y) / scale) < 2e-6


def test_a_failing_integration_says_why_in_one_line_and_prints_nothing(capfd):
    """x' = x^2 from 1 blows up at t = 1: CVODES stops there; its diagnostics (written by
    the C library on file descriptor 2) are captured, never shown, and the message names
    the time."""
    import dataclasses

    from sstopt.models.backend import stack

    pr = dataclasses.replace(lq_free_start(), structure_key=None,
                             dynamics=lambda x, u, p: stack(x[0] ** 2 + 0.0 * u[0]))
    c = PiecewisePolynomialControl((0.0, 1.0), (((1.0,), (2.0,)),))
    r = integrate_piecewise(pr, c, [1.0], 2.0, [0.5, 1.0, 1.5, 2.0], 1e-9, 1e-9, [1.0])
    assert r is not None and not r.success
    assert r.message.startswith("CVODES failed: At t = 1") and "\n" not in r.message
    assert r.notes and "t = 1" in r.notes[0]
    out, err = capfd.readouterr()
    assert err == "" and out == ""

"""The numpy not-a-knot cubic spline (sstopt.solvers.indirect.spline) against scipy's.

The reference is ``scipy.interpolate.CubicSpline`` (default ``bc_type="not-a-knot"``),
which the module replaces on the solve path; the spline of a cubic is the cubic itself
(an analytic reference).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from sstopt.solvers.indirect.assemble import arc_spline_control
from sstopt.solvers.indirect.spline import (
    antiderivative_at_knots,
    cubic_coefficients,
    integral,
    knot_slopes,
)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 9, 601])
def test_matches_scipy_cubic_spline(n):
    rng = np.random.default_rng(n)
    x = 300.0 * (np.arange(n) / (n - 1)) ** 2.5 if n > 9 else np.sort(rng.uniform(0, 9, n))
    y = rng.normal(size=(n, 3))
    ref = CubicSpline(x, y)
    c = cubic_coefficients(x, y)
    assert c.shape == ref.c.shape
    np.testing.assert_allclose(c, ref.c, rtol=0, atol=1e-12 * np.max(np.abs(ref.c)))
    np.testing.assert_allclose(integral(x, y), ref.integrate(x[0], x[-1]), rtol=1e-13,
                               atol=1e-12)
    np.testing.assert_allclose(antiderivative_at_knots(x, y[:, 1]),
                               ref.antiderivative()(x)[:, 1], rtol=1e-13, atol=1e-12)


def test_reproduces_a_cubic():
    """Not-a-knot: the spline through the points of one cubic is that cubic."""
    x = np.array([0.0, 0.3, 1.1, 1.7, 2.0, 3.5])
    y = 2.0 * x**3 - x**2 + 0.5 * x - 4.0
    np.testing.assert_allclose(knot_slopes(x, y), 6.0 * x**2 - 2.0 * x + 0.5, atol=1e-11)
    exact = 0.5 * x**4 - x**3 / 3 + 0.25 * x**2 - 4.0 * x
    np.testing.assert_allclose(antiderivative_at_knots(x, y), exact, atol=1e-11)


def test_refuses_bad_knots():
    with pytest.raises(ValueError, match="increasing"):
        knot_slopes(np.array([0.0, 1.0, 1.0]), np.zeros(3))
    with pytest.raises(ValueError, match="at least 2"):
        knot_slopes(np.array([0.0]), np.zeros(1))


def test_arc_control_splines_each_arc_and_joins_them_linearly():
    """Inside: scipy's spline through the arc's nodes; on a bound: the bound; between: a line."""
    t = np.linspace(0.0, 10.0, 21)
    u = np.sin(t)
    labels = np.where(u >= 0.9, 1, 0)
    u = np.minimum(u, 0.9)
    c = arc_spline_control(t, u[None, :], labels[None, :], [-2.0], [0.9])
    assert c.continuous
    inside = np.flatnonzero(labels == 0)
    first = inside[:np.flatnonzero(np.diff(inside) > 1)[0] + 1]      # the first free arc
    ref = CubicSpline(t[first], u[first])
    tq = np.linspace(t[first[0]], t[first[-1]], 37)
    np.testing.assert_allclose([c(v)[0] for v in tq], ref(tq), atol=1e-12)
    on = np.flatnonzero(labels == 1)
    on = on[:np.flatnonzero(np.diff(on) > 1)[0] + 1] if np.any(np.diff(on) > 1) else on
    assert on.size >= 2
    np.testing.assert_allclose([c(v)[0] for v in np.linspace(t[on[0]], t[on[-1]], 9)], 0.9)
    a, b = first[-1], first[-1] + 1                                   # the junction
    mid = 0.5 * (t[a] + t[b])
    assert c(mid)[0] == pytest.approx(0.5 * (u[a] + u[b]), abs=1e-12)

"""Not-a-knot cubic splines in numpy: the indirect solution's control and quadratures.

The same spline as ``scipy.interpolate.CubicSpline(x, y)`` (its default
``bc_type="not-a-knot"``), equal to rounding, without importing scipy (0.5 s
of import for three calls per solve).  The slopes at the knots solve the
tridiagonal system of C2 continuity; the two not-a-knot rows are eliminated
into their neighbours first (``s_0`` and ``s_{n-1}`` are then recovered),
which leaves a diagonally dominant system that the Thomas algorithm solves
stably without pivoting.  Two points give the line, three the parabola
through them (as scipy).

Coefficients follow ``scipy.interpolate.PPoly`` and
:class:`~sstopt.solution.PiecewisePolynomialControl`: ``c[j, k]`` multiplies
``(t - x_k) ** (3 - j)`` on ``[x_k, x_{k+1}]`` (highest power first).
"""

from __future__ import annotations

import numpy as np

__all__ = ["antiderivative_at_knots", "cubic_coefficients", "integral", "knot_slopes"]


def knot_slopes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """First derivatives at the knots of the not-a-knot cubic spline through ``(x, y)``.

    Parameters
    ----------
    x : ndarray
        Knots (n >= 2, strictly increasing), any unit.
    y : ndarray
        Values (n, or n by m for m splines at once).

    Returns
    -------
    ndarray
        Slopes, the shape of ``y`` (unit of y per unit of x).
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    n = x.size
    if n < 2 or y.shape[0] != n:
        raise ValueError(f"need at least 2 knots and one value per knot (got {n} knots, "
                         f"values of shape {y.shape})")
    dx = np.diff(x)
    if np.any(dx <= 0):
        raise ValueError("the knots must be strictly increasing")
    dxr = dx.reshape((-1,) + (1,) * (y.ndim - 1))
    slope = np.diff(y, axis=0) / dxr
    if n == 2:
        return np.broadcast_to(slope[0], y.shape).copy()
    if n == 3:
        # The two not-a-knot conditions coincide: the parabola through the points.
        A = np.array([[1.0, 1.0, 0.0],
                      [dx[1], 2.0 * (dx[0] + dx[1]), dx[0]],
                      [0.0, 1.0, 1.0]])
        b = np.stack([2.0 * slope[0], 3.0 * (dxr[0] * slope[1] + dxr[1] * slope[0]),
                      2.0 * slope[1]])
        return np.linalg.solve(A, b.reshape(3, -1)).reshape(y.shape)
    # Rows 1..n-2: dx[i] s[i-1] + 2 (dx[i-1] + dx[i]) s[i] + dx[i-1] s[i+1] = b[i].
    sub = dx[1:].copy()                  # coefficient of s[i-1] in row i (i = 1..n-2)
    diag = 2.0 * (dx[:-1] + dx[1:])
    sup = dx[:-1].copy()                 # coefficient of s[i+1] in row i
    rhs = 3.0 * (dxr[1:] * slope[:-1] + dxr[:-1] * slope[1:])
    # Not-a-knot at the start: dx[1] s[0] + d0 s[1] = b0 (the third derivative is
    # continuous at x[1]); row 1 minus it loses s[0].
    d0 = x[2] - x[0]
    b0 = ((dxr[0] + 2.0 * d0) * dxr[1] * slope[0] + dxr[0] ** 2 * slope[1]) / d0
    diag[0] -= d0
    rhs[0] = rhs[0] - b0
    # ... and at the end: d1 s[n-2] + dx[-2] s[n-1] = b1; row n-2 minus it loses s[n-1].
    d1 = x[-1] - x[-3]
    b1 = (dxr[-1] ** 2 * slope[-2] + (2.0 * d1 + dxr[-1]) * dxr[-2] * slope[-1]) / d1
    diag[-1] -= d1
    rhs[-1] = rhs[-1] - b1
    inner = _thomas(sub, diag, sup, rhs)     # s[1..n-2]
    s = np.empty_like(y)
    s[1:-1] = inner
    s[0] = (b0 - d0 * inner[0]) / dx[1]
    s[-1] = (b1 - d1 * inner[-1]) / dx[-2]
    return s


def _thomas(sub: np.ndarray, diag: np.ndarray, sup: np.ndarray, rhs: np.ndarray
            ) -> np.ndarray:
    """Solve a tridiagonal system (``sub[0]`` and ``sup[-1]`` unused); diagonally dominant."""
    m = diag.size
    c = np.empty(m)
    d = np.empty_like(rhs)
    c[0] = sup[0] / diag[0]
    d[0] = rhs[0] / diag[0]
    for i in range(1, m):
        den = diag[i] - sub[i] * c[i - 1]
        c[i] = sup[i] / den
        d[i] = (rhs[i] - sub[i] * d[i - 1]) / den
    out = np.empty_like(rhs)
    out[-1] = d[-1]
    for i in range(m - 2, -1, -1):
        out[i] = d[i] - c[i] * out[i + 1]
    return out


def cubic_coefficients(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Coefficients of the not-a-knot spline: ``(4, n - 1) + y.shape[1:]``, highest power first.

    On ``[x_k, x_{k+1}]`` the spline is ``sum_j c[j, k] (t - x_k) ** (3 - j)``.
    """
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    s = knot_slopes(x, y)
    dx = np.diff(x).reshape((-1,) + (1,) * (y.ndim - 1))
    slope = np.diff(y, axis=0) / dx
    t = (s[:-1] + s[1:] - 2.0 * slope) / dx
    return np.stack([t / dx, (slope - s[:-1]) / dx - t, s[:-1], y[:-1]])


def _interval_integrals(x: np.ndarray, c: np.ndarray) -> np.ndarray:
    h = np.diff(np.asarray(x, float)).reshape((-1,) + (1,) * (c.ndim - 2))
    return h * (c[3] + h * (c[2] / 2.0 + h * (c[1] / 3.0 + h * c[0] / 4.0)))


def integral(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Integral of the not-a-knot spline through ``(x, y)`` from ``x[0]`` to ``x[-1]``."""
    return np.sum(_interval_integrals(x, cubic_coefficients(x, y)), axis=0)


def antiderivative_at_knots(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The running integral of the spline from ``x[0]``, at every knot (0 at the first)."""
    parts = _interval_integrals(x, cubic_coefficients(x, y))
    zero = np.zeros((1,) + parts.shape[1:])
    return np.concatenate([zero, np.cumsum(parts, axis=0)])

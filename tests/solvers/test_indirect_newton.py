"""The damped Newton's start from a supplied Jacobian, and the march's choice of start."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sstopt.problem.brachistochrone import brachistochrone_problem
from sstopt.solvers.indirect import IndirectOptions, solve_indirect
from sstopt.solvers.indirect.continuation import ContinuationOptions, march
from sstopt.solvers.indirect.newton import damped_newton
from sstopt.solvers.indirect.setup import make_setup


def _system():
    """r(z) = (z0^2 + z1 - 3, z0 - z1^3 + 7) with its root at (1, 2); calls counted."""
    calls = {"r": 0, "rJ": 0}

    def r(z):
        calls["r"] += 1
        return np.array([z[0] ** 2 + z[1] - 3.0, z[0] - z[1] ** 3 + 7.0])

    def rj(z):
        calls["rJ"] += 1
        return r(z), np.array([[2.0 * z[0], 1.0], [1.0, -3.0 * z[1] ** 2]])

    return r, rj, calls


def test_newton_from_a_nearby_jacobian_needs_no_new_one_at_the_start():
    r, rj, calls = _system()
    z0 = np.array([1.05, 1.98])
    J_near = rj(np.array([1.0, 2.0]))[1]          # the Jacobian at a nearby point
    calls.update(r=0, rJ=0)
    nr = damped_newton(rj, r, z0, tol=1e-12, jacobian=J_near)
    assert nr.converged
    np.testing.assert_allclose(nr.z, [1.0, 2.0], atol=1e-10)
    assert calls["rJ"] == 0 and nr.njev == 0       # Broyden updates from the supplied one
    fresh = damped_newton(rj, r, z0, tol=1e-12)
    assert fresh.njev >= 1
    np.testing.assert_allclose(fresh.z, nr.z, atol=1e-10)


def test_newton_takes_the_start_residuals_the_caller_has():
    r, rj, calls = _system()
    z0 = np.array([1.05, 1.98])
    J_near, r0 = rj(np.array([1.0, 2.0]))[1], r(z0)
    calls.update(r=0, rJ=0)
    plain = damped_newton(rj, r, z0, tol=1e-12, jacobian=J_near)
    n_plain = calls["r"]
    calls.update(r=0, rJ=0)
    given = damped_newton(rj, r, z0, tol=1e-12, jacobian=J_near, residual=r0)
    assert calls["r"] == n_plain - 1 and given.nfev == plain.nfev - 1
    np.testing.assert_array_equal(given.z, plain.z)      # the same iterates


def test_newton_replaces_a_useless_supplied_jacobian():
    r, rj, calls = _system()
    z0 = np.array([1.3, 1.7])
    wrong = -np.eye(2) * 1e-3                      # points uphill
    nr = damped_newton(rj, r, z0, tol=1e-12, jacobian=wrong)
    assert nr.converged and nr.njev >= 1
    np.testing.assert_allclose(nr.z, [1.0, 2.0], atol=1e-10)
    # one of the wrong shape or not finite is not used at all
    for bad in (np.eye(3), np.full((2, 2), np.nan)):
        calls.update(rJ=0)
        out = damped_newton(rj, r, z0, tol=1e-12, jacobian=bad)
        assert out.converged and calls["rJ"] >= 1


@pytest.mark.parametrize("reuse", [True, False])
def test_march_arrives_with_or_without_the_reused_jacobian(reuse):
    o = IndirectOptions(scales=(10.0, 10.0, 10.0))
    a_pr, b_pr = brachistochrone_problem(), brachistochrone_problem(x_f=30.0, drop=8.0)
    start = make_setup(a_pr, o)
    s0 = solve_indirect(a_pr, options=o)
    end = dataclasses.replace(make_setup(b_pr, o), shooter=start.shooter, layout=start.layout)
    m = march(start, s0.info["shooting"]["z"], end,
              ContinuationOptions(first_step=0.25, reuse_jacobian=reuse))
    assert m.ok and m.reached == 1.0
    assert m.setup.L_of(m.newton.z) == pytest.approx(b_pr.meta["analytic_tf"], abs=1e-7)


def test_march_starts_newton_from_the_start_with_the_smaller_residuals(monkeypatch):
    """A predictor that lands further from the solution than the previous point does is
    not used first: the zero-order start (the seed's) is."""
    from sstopt.solvers.indirect import continuation

    o = IndirectOptions(scales=(10.0, 10.0, 10.0))
    a_pr, b_pr = brachistochrone_problem(), brachistochrone_problem(x_f=12.0, drop=5.5)
    start = make_setup(a_pr, o)
    z0 = solve_indirect(a_pr, options=o).info["shooting"]["z"]
    end = dataclasses.replace(make_setup(b_pr, o), shooter=start.shooter, layout=start.layout)
    first_starts = []
    real = continuation.ShootingSetup.newton

    def spy(self, z, **kw):
        first_starts.append(np.array(z, float))
        return real(self, z, **kw)

    monkeypatch.setattr(continuation.ShootingSetup, "newton", spy)
    spoiled = {"done": False}
    real_solve = np.linalg.solve

    def bad_tangent(a, b):          # the first tangent points far off
        out = real_solve(a, b)
        if not spoiled["done"] and b.ndim == 1:
            spoiled["done"] = True
            return out + 1e3
        return out

    monkeypatch.setattr(continuation.np.linalg, "solve", bad_tangent)
    m = march(start, z0, end, ContinuationOptions(first_step=1.0, max_step=1.0))
    monkeypatch.undo()
    assert m.ok and m.reached == 1.0
    assert spoiled["done"]
    # calls: the march's own start at z0, then the step's first Newton: from z0 itself
    np.testing.assert_allclose(first_starts[1], z0)

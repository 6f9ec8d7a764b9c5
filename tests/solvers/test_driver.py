"""The driver: one ``solve`` over a registry of solvers, options, and no escaping exceptions.

This module imports nothing of the ascent or the configuration except in the
tests of the case mapping (marked by name).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from sstopt.problem.library import (
    brachistochrone,
    bryson_denham,
    circle_transfer,
    time_energy_transfer,
)
from sstopt.problem.ocp import OptimalControlProblem
from sstopt.solvers import SOLVERS, DirectOptions, register, solve
from sstopt.solvers.driver import AutoOptions
from sstopt.solvers.indirect.scope import unsupported_features
from sstopt.status import Status


@pytest.mark.parametrize("method", ["direct", "indirect", "auto"])
def test_every_solver_on_a_generic_problem(method):
    """The brachistochrone (no ascent import): the cycloid's time by every method."""
    pr = brachistochrone()
    s = solve(pr, method)
    assert s.status is Status.OPTIMAL, s.message
    assert s.tf == pytest.approx(pr.meta["analytic_tf"], rel=1e-9)


@pytest.mark.parametrize("method", ["direct", "indirect", "auto"])
def test_every_solver_on_a_lagrange_cost(method):
    """Time-energy transfer (analytic: J* = sqrt 2, tf = 1/sqrt 2, lambda = -sqrt 2);
    the indirect method solves it through the Mayer form, from a cold start."""
    pr = time_energy_transfer()
    s = solve(pr, method)
    assert s.status is Status.OPTIMAL, s.message
    assert s.problem.state_names == ("x",)            # the cost state is not exposed
    assert s.objective == pytest.approx(pr.meta["reference_objective"], rel=1e-9)
    assert s.tf == pytest.approx(pr.meta["reference_tf"], rel=1e-8)
    np.testing.assert_allclose(s.costates[0], pr.meta["reference_costate"], rtol=1e-6)


@pytest.mark.parametrize("build", [circle_transfer, bryson_denham])
def test_indirect_refuses_what_it_cannot_handle_with_the_reason(build):
    pr = build()
    s = solve(pr, "indirect")
    assert s.status is Status.NOT_CONVERGED
    assert "does not handle" in s.message
    assert "method='direct'" in s.message
    auto = solve(pr, "auto")
    assert auto.status is Status.OPTIMAL, auto.message
    assert auto.method == "auto" and "Not polished" in auto.message
    assert auto.objective == pytest.approx(pr.meta["reference_objective"], rel=1e-6)
    assert unsupported_features(brachistochrone()) is None
    # a fixed final time is stated by the shooting (one check of what it handles)
    assert unsupported_features(dataclasses.replace(brachistochrone(), tf_lower=2.0,
                                                    tf_upper=2.0)) is None


def _raising_problem() -> OptimalControlProblem:
    def dynamics(x, u, p):
        raise ZeroDivisionError("the model divided by zero\n(second line)")

    return OptimalControlProblem(name="broken", state_names=("x",), control_names=("u",),
                                 dynamics=dynamics, x0=(0.0,), final_equalities={0: 1.0},
                                 tf_lower=1.0, tf_upper=1.0)


@pytest.mark.parametrize("method", ["direct", "auto"])
def test_an_exception_in_the_numerics_becomes_an_error_status(method):
    s = solve(_raising_problem(), method)
    assert s.status is Status.ERROR and not s.success
    assert "ZeroDivisionError: the model divided by zero (second line)" in s.message
    assert "\n" not in s.message and "Traceback" not in s.message
    assert np.isnan(s.objective)
    assert s.summary()["status"] == "error"          # still reportable


def test_numerical_warnings_are_collected_not_printed():
    class Noisy:
        method = "noisy"

        def __init__(self, options=None):
            self.options = options

        @staticmethod
        def options_class():
            return DirectOptions

        def solve(self, problem, guess=None, **kw):
            seen.append(kw)
            np.log(np.zeros(1))                        # RuntimeWarning
            warnings.warn("something odd", UserWarning, stacklevel=1)
            return SOLVERS["direct"](self.options).solve(problem, guess, **kw)

    seen = []
    register("noisy", Noisy)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")             # any escaping warning fails the test
            s = solve(brachistochrone(), "noisy")
    finally:
        SOLVERS.pop("noisy")
    assert s.success
    assert any("UserWarning: something odd" in w for w in s.info["warnings"])
    assert seen == [{"cold_fallback": True, "diagnose": True}]   # the built-ins' keywords


def test_options_of_the_wrong_class_and_unknown_methods_are_refused():
    with pytest.raises(ValueError, match="unknown method 'newton'"):
        solve(brachistochrone(), "newton")
    with pytest.raises(TypeError, match="must be DirectOptions"):
        solve(brachistochrone(), "direct", options=AutoOptions())
    with pytest.raises(TypeError, match="to_problem"):
        solve("baseline")


def test_options_reach_the_solver():
    s = solve(brachistochrone(), "direct", options=DirectOptions(screen_intervals=(6,),
                                                                 degree=3))
    assert s.success and s.info["degree"] == 3 and s.info["meshes"][0] == 6
    auto = solve(brachistochrone(), "auto",
                 options=AutoOptions(direct=DirectOptions(degree=4)))
    assert auto.success and auto.method == "auto"


def test_an_object_that_builds_its_problem_may_set_the_default_options():
    """``solve(obj)`` takes ``obj.to_problem()`` and, by default, ``obj.solver_options(cls)``;
    options given explicitly win, and an object without ``solver_options`` gets the defaults."""
    asked = []

    class Builder:
        def to_problem(self):
            return brachistochrone()

        def solver_options(self, cls):
            asked.append(cls)
            return DirectOptions(degree=3, screen_intervals=(6,)) if cls is DirectOptions else None

    s = solve(Builder(), "direct")
    assert asked == [DirectOptions]
    assert s.success and s.info["degree"] == 3 and s.info["meshes"][0] == 6
    s = solve(Builder(), "direct", options=DirectOptions(degree=4))
    assert s.success and s.info["degree"] == 4 and asked == [DirectOptions]
    auto = solve(Builder(), "auto")                 # None: the class defaults
    assert asked[-1] is AutoOptions and auto.success

    class Bare:
        def to_problem(self):
            return brachistochrone()

    assert solve(Bare(), "direct").info["degree"] == DirectOptions().degree


def test_the_polish_gets_what_the_direct_solve_left_of_the_time_budget():
    """The auto method's polish runs within the one time_limit_s: none when the direct
    solve used it, and a shooting out of time stops at once, not converged, saying so."""
    import time

    from sstopt.solvers.driver import POLISH_MIN_S, AutoSolver
    from sstopt.solvers.indirect import IndirectOptions
    from sstopt.solvers.indirect.newton import damped_newton

    pr = brachistochrone()
    direct = solve(pr, "direct")
    assert direct.success
    auto = AutoSolver(AutoOptions(direct=DirectOptions(time_limit_s=10.0)))
    used = dataclasses.replace(direct, timings={**direct.timings,
                                                "total": 10.0 - 0.5 * POLISH_MIN_S})
    out = auto.polish(used)
    assert out.success and out.method == "auto"          # the direct answer stands
    assert "used the time budget" in out.info["polish"]["reason"]
    # a Newton solve past its deadline starts no iteration
    nr = damped_newton(lambda z: (z - 1.0, np.eye(1)), lambda z: z - 1.0, np.zeros(1),
                       deadline=time.monotonic() - 1.0)
    assert not nr.converged and "time budget" in nr.message
    short = AutoSolver(AutoOptions(indirect=IndirectOptions(time_limit_s=1e-9))).polish(direct)
    assert short.success and short.info["polish"]["used"] is False
    assert "time budget" in short.info["polish"]["reason"]

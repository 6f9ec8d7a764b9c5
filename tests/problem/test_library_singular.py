"""The catalogue's mixed control-state constraint and free-final-time singular problems.

References: the closed form of ``mixed_constraint_growth_solution`` (derived in its
docstring; the problem is convex, so the first-order conditions suffice) and the
COPS 3.0 optima of the Goddard rocket (``GODDARD_ROCKET_OPTIMUM``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sstopt.problem.library import CATALOGUE, mixed_constraint
from sstopt.problem.library.singular import (
    GODDARD_ROCKET_OPTIMUM,
    goddard_rocket_problem,
    mixed_constraint_growth_solution,
)
from sstopt.solvers import DirectCollocation, feasible_set
from sstopt.solvers.direct_checks import PATH_RESIM_TOL
from sstopt.status import Status


def test_closed_form_of_the_mixed_constraint_problem():
    ref = mixed_constraint_growth_solution(2.0)
    assert ref["t1"] == pytest.approx(math.log(2.0), rel=1e-15)
    assert ref["xf"] == pytest.approx(2.0 * (2.0 - math.log(2.0)), rel=1e-15)
    # J = -k x(1) + int_0^t1 e^{2t}/2 dt + int_t1^1 k^2/2 dt, each term by quadrature
    t = np.linspace(0.0, ref["t1"], 20001)
    arc = np.trapezoid(np.exp(2 * t) / 2, t)
    assert ref["objective"] == pytest.approx(-2.0 * ref["xf"] + arc + 2.0 * (1 - ref["t1"]),
                                             rel=1e-8)
    with pytest.raises(ValueError, match="1 < k < e"):
        mixed_constraint_growth_solution(3.0)


def test_mixed_constraint_certified_over_the_feasible_control_set():
    """Optimal, at the closed form; the control minimises H over U(x), not over the box."""
    pr = mixed_constraint()
    assert CATALOGUE["mixed_constraint"] is mixed_constraint
    s = DirectCollocation().solve(pr)
    assert s.status is Status.OPTIMAL, s.message
    ref = mixed_constraint_growth_solution(2.0)
    assert s.objective == pytest.approx(ref["objective"], rel=1e-7)
    assert s.x[0, -1] == pytest.approx(ref["xf"], rel=1e-6)
    # the flown path keeps the limit between the points too (path_check_upper): the mesh
    # was split where the control's polynomial overshot it across the junction at ln 2
    assert s.checks["resim_path_max_violation"] <= PATH_RESIM_TOL
    mp = s.checks["minimum_principle"]
    assert mp["feasible_set"] == feasible_set.BOX_AND_PATH
    assert mp["worst"] < 1e-5
    # On the binding arc (t < ln 2) the costate is -e^t/2 - 2 e^-t: the box's minimiser of
    # H = u^2/2 + lambda u would be -lambda > x, which the limit u <= x forbids.
    t, lam = s.t, s.costates[0]
    arc = t < ref["t1"] - 0.05
    np.testing.assert_allclose(lam[arc], -np.exp(t[arc]) / 2 - 2 * np.exp(-t[arc]), atol=2e-3)
    assert np.all(-lam[arc] > s.x[0, arc] + 0.1)
    np.testing.assert_allclose(s.u[0, arc], s.x[0, arc], atol=1e-6)


def test_a_path_tolerance_per_limit_is_kept_and_no_more():
    """A looser ``path_check_tol`` accepts the overshoot it allows, and no refinement is
    spent on it; the default one (1e-7) needs the splits at the junction."""
    import dataclasses

    loose = dataclasses.replace(mixed_constraint(), path_check_tol=(1e-2,))
    a = DirectCollocation().solve(loose)
    b = DirectCollocation().solve(mixed_constraint())
    assert a.status is Status.OPTIMAL and b.status is Status.OPTIMAL
    assert PATH_RESIM_TOL < a.checks["resim_path_max_violation"] <= 1e-2
    assert b.checks["resim_path_max_violation"] <= PATH_RESIM_TOL
    assert a.info["mesh_intervals"] < b.info["mesh_intervals"]
    with pytest.raises(ValueError, match="path_check_tol"):
        dataclasses.replace(mixed_constraint(), path_check_tol=(0.0,))
    with pytest.raises(ValueError, match="path_check_tol has 2 entries"):
        dataclasses.replace(mixed_constraint(), path_check_tol=(1e-3, 1e-3))


def test_goddard_rocket_statement():
    """The COPS rocket's data: the coast has the mass on its lower bound, tf is free."""
    pr = goddard_rocket_problem()
    assert pr.meta["reference_objective"] == -GODDARD_ROCKET_OPTIMUM
    assert pr.x_lower[2] == pr.final_equalities[2] == 0.6
    assert pr.tf_lower < pr.tf_guess < pr.tf_upper
    # the model at the start: full thrust accelerates against gravity, no drag at rest
    f = pr.numeric_dynamics((1.0, 0.0, 1.0), (3.5,))
    np.testing.assert_allclose(f, (0.0, 2.5, -7.0), rtol=1e-15)


def test_goddard_rocket_certified_on_tens_of_intervals():
    """The singular arc smoothed (sstopt.solvers.singular_mesh): optimal on a mesh of tens
    of intervals (2,201 before), at the COPS 3.0 optimum; the certificate finds the arc,
    its switching function zero and the Legendre-Clebsch condition holding on it."""
    s = DirectCollocation().solve(goddard_rocket_problem())
    assert s.status is Status.OPTIMAL, s.message
    assert s.info["mesh_intervals"] <= 100
    assert -s.objective == pytest.approx(GODDARD_ROCKET_OPTIMUM, abs=1e-6)
    sm = s.checks["singular_smoothing"]
    assert sm["penalty"] < 1e-8                           # what it may cost the objective
    (i, ta, tb), = sm["arcs"]
    mp = s.checks["minimum_principle"]
    arc = mp["singular_arc"]
    (j, t0, t1), = arc["arcs"]
    # full thrust to about t = 0.022, the singular arc to about 0.074, then the coast
    assert i == j == 0 and 0.018 < ta < 0.026 and 0.07 < tb < 0.08
    assert abs(t0 - ta) < 2e-3 and abs(t1 - tb) < 2e-3
    assert arc["switching"] < 1e-3 and arc["legendre_clebsch"] > 0.0
    assert mp["worst"] < 1e-3
    u = s.u[0]
    assert np.all(u[s.t < 0.8 * ta] > 3.5 * (1 - 1e-4)) and np.all(u[s.t > 1.2 * tb] < 3.5e-4)
    # inside the arc (a tenth of it off each junction) the thrust is smooth, no chatter:
    # it moves by less than 2 % of its range from one point to the next
    on = (s.t > ta + 0.1 * (tb - ta)) & (s.t < tb - 0.1 * (tb - ta))
    assert np.max(np.abs(np.diff(u[on]))) < 0.02 * 3.5
    assert s.checks["resim_max_scaled_error"] < 1e-5

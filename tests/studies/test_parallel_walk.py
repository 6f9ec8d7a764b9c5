"""Study plumbing: parallel tasks keep their order; parameter walks reach their target."""

from __future__ import annotations

import io

import pytest

from sstopt.config.loader import load_case
from sstopt.studies.parallel import Progress, run_tasks
from sstopt.studies.walk import walk


def _square(x: int) -> int:
    return x * x


@pytest.mark.parametrize("jobs", [1, 2])
def test_run_tasks_returns_results_in_task_order(jobs):
    stream = io.StringIO()
    bar = Progress(5, "squares", stream=stream)
    assert run_tasks([(_square, (i,)) for i in range(5)], jobs, bar) == [0, 1, 4, 9, 16]
    assert bar.done == 5 and "5/5" in stream.getvalue()


def test_walk_reaches_the_high_ld_configuration(baseline_solution):
    target = load_case("high-ld")
    res = walk(baseline_solution, target)
    assert res.success, res.solution.message
    assert res.solution.case.vehicle.aero.CD0 == 0.0
    assert res.log[-1]["fraction"] == 1.0
    # the walk lands where a cold start does
    from sstopt.solvers import solve

    cold = solve(target)
    assert res.solution.objective == pytest.approx(cold.objective, abs=2e-6)

"""The solve's budget: wall time, the memory estimate of each NLP, one progress line a level."""

from __future__ import annotations

import dataclasses
import logging
import math
import time

import pytest

from sstopt.problem.library import goddard_rocket
from sstopt.solvers import DirectCollocation, DirectOptions, RefinementOptions
from sstopt.solvers import budget as bud
from sstopt.status import Status


def test_wall_time_buckets_are_what_is_left_within_9_percent():
    for left in (0.1, 0.7, 1.0, 3.0, 299.0, 300.0, 1e5):
        w = bud.wall_bucket(left)
        assert w <= max(left, bud.MIN_WALL_S)
        assert w >= min(left, 1e300) * 2.0 ** (-1.0 / bud.WALL_STEPS) * (1 - 1e-12) or (
            w == bud.MIN_WALL_S)
        k = bud.WALL_STEPS * math.log2(w)
        assert abs(k - round(k)) < 1e-9 or w == bud.MIN_WALL_S   # few variants per NLP
    assert bud.wall_bucket(299.0) == bud.wall_bucket(298.0)
    assert bud.wall_bucket(math.inf) is None


def test_the_forecast_stops_a_refinement_that_cannot_end_within_its_budget():
    slow = [(3.0, 7.8e-2), (7.0, 4.6e-2), (12.0, 5.9e-2)]      # gammaf 89 deg, measured
    why = bud.forecast(slow, 1e-6, 10, 288.0)
    assert why is not None and "cannot end within its budget" in why
    fast = [(1.0, 1e-2), (2.0, 1e-4), (3.0, 1e-6 * 50)]          # near the tolerance
    assert bud.forecast(fast, 1e-6, 10, 288.0) is None
    steady = [(1.0, 3.6e-2), (2.0, 1.7e-2), (3.0, 5.2e-3)]      # 2.6x per level: 8 levels
    assert bud.forecast(steady, 1e-6, 10, 288.0) is None
    assert bud.forecast(steady[:2], 1e-6, 10, 288.0) is None    # too early to judge
    assert bud.forecast(steady, 1e-6, 10, 2.0) is not None      # but not in 2 s


def test_memory_estimate_grows_with_the_square_of_the_points():
    assert bud.nlp_memory_mb(2000) == pytest.approx(4 * bud.nlp_memory_mb(1000))
    b = bud.Budget(memory_limit_mb=bud.nlp_memory_mb(500))
    b.check_memory(100, 500)
    with pytest.raises(bud.BudgetExhausted, match="memory_limit_mb"):
        b.check_memory(101, 505)
    assert b.exhausted


#: A refinement that cannot end: tolerances below what double precision reaches.
ENDLESS = RefinementOptions(tol=1e-15, objective_tol=1e-15, max_refinements=1000)


def test_an_out_of_time_solve_ends_not_converged_with_its_best_answer(caplog, monkeypatch):
    """The Goddard rocket against unreachable tolerances keeps refining (the forecast of
    its pace turned off): a 4 s budget ends it, with the refinement's last answer, the
    reason first, and a progress line per level."""
    from sstopt.solvers import direct_levels

    monkeypatch.setattr(direct_levels, "forecast", lambda *a, **k: None)
    t0 = time.perf_counter()
    with caplog.at_level(logging.INFO, logger="sstopt.solvers.progress"):
        s = DirectCollocation(DirectOptions(time_limit_s=4.0, refinement=ENDLESS)).solve(
            goddard_rocket())
    wall = time.perf_counter() - t0
    assert s.status is Status.NOT_CONVERGED
    assert s.message.startswith("Stopped by the budget: the time budget of 4 s")
    assert "raise time_limit_s" in s.message
    assert s.objective == pytest.approx(-1.012837, rel=1e-3)      # an answer, near the optimum
    assert wall < 4.0 + 30.0                                       # IPOPT stopped at the limit
    levels = [r.getMessage() for r in caplog.records]
    assert levels and all(m.startswith("level ") and "intervals, objective" in m
                          for m in levels)


def test_a_refinement_that_cannot_reach_its_tolerance_ends_at_once():
    """Against unreachable tolerances and three refinements the forecast of the
    refinement's pace ends the solve after its third level, not at max_refinements,
    saying why in one sentence."""
    t0 = time.perf_counter()
    few = dataclasses.replace(ENDLESS, max_refinements=3)
    s = DirectCollocation(DirectOptions(time_limit_s=300.0, refinement=few)).solve(
        goddard_rocket())
    assert s.status is Status.NOT_CONVERGED
    assert s.message.startswith("Stopped by the budget: the mesh refinement cannot end "
                                "within its budget at its pace")
    assert "fails: " in s.message and "\n" not in s.message
    assert s.objective == pytest.approx(-1.012837, rel=1e-5)      # the best answer so far
    assert "budget_stop" in s.info and len(s.info["meshes"]) == 3
    assert time.perf_counter() - t0 < 120.0


def test_no_mesh_beyond_the_memory_estimate_is_built(monkeypatch):
    from sstopt.solvers import direct_levels

    monkeypatch.setattr(direct_levels, "forecast", lambda *a, **k: None)
    o = DirectOptions(memory_limit_mb=bud.nlp_memory_mb(200), time_limit_s=120.0,
                      refinement=ENDLESS)
    s = DirectCollocation(o).solve(goddard_rocket())
    assert s.status is Status.NOT_CONVERGED
    assert "memory_limit_mb" in s.message
    assert all(e["intervals"] * 5 <= 200 for e in s.info["log"])

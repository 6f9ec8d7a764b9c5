"""The payload / heat-load trade's frontier (sstopt.studies.trade)."""

from __future__ import annotations

import pytest

from sstopt.config.loader import load_case
from sstopt.solvers import solve
from sstopt.studies import trade


def test_the_frontier_screens_every_start_and_reaches_the_first_screens_optimum():
    """FRONTIER_SCREEN_ALL: the same minimum heat load as refining the first screen."""
    case = load_case("baseline")
    low = trade.frontier_solve(case)
    assert low.success, low.message
    screens = [e for e in low.info["log"] if e["stage"].startswith("screen")]
    assert len(screens) >= 3
    first = solve(trade.frontier_case(case))         # the default cold start
    assert first.success, first.message
    assert low.objective == pytest.approx(first.objective, rel=1e-8)
    W0 = case.vehicle.W0_lb
    assert abs(low.x[3, -1] - first.x[3, -1]) / W0 < 1e-8
    assert low.iterations < first.iterations + 50 and len(low.info["meshes"]) < len(
        first.info["meshes"])

"""The outer loop: KKT certificate, steering back from designs that cannot reach orbit,
and `sstopt size` end to end on the two-variable example."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from sstopt.cli import main
from sstopt.status import Status
from sstopt.studies.sizing import optimizer
from sstopt.studies.sizing.model import DesignEvaluation
from sstopt.studies.sizing.spec import parse_sizing

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "size_engine_heat.toml"


def test_kkt_residual_projects_the_gradient_at_the_bounds():
    u = np.array([0.0, 0.5, 1.0])
    # at the lower bound a positive gradient (of the minimised f) is optimal, at the upper
    # bound a negative one; an interior component must vanish
    assert optimizer.kkt_residual(u, np.array([2.0, 0.0, -3.0]))[0] == 0.0
    res, sides = optimizer.kkt_residual(u, np.array([-2.0, 0.1, 3.0]))
    assert res == 3.0 and sides == ["min", "", "max"]
    assert optimizer.kkt_residual(u, np.array([1.0, 0.25, -1.0]))[0] == 0.25


class _Cliff:
    """A stand-in for the trajectory: payload -(x - 900)^2 / 10, no orbit above x = 880.

    (The real unreachable region is exercised by test_size_steers_back_from_unreachable.)
    """

    def __init__(self, base, keys, guess=None):
        self.keys = tuple(keys)
        self.inner_solves = 0

    def evaluate(self, design):
        self.inner_solves += 1
        x = design[self.keys[0]]
        if x > 880.0:
            return DesignEvaluation(design=dict(design), status=Status.INFEASIBLE,
                                    message="No trajectory exists: thrust below drag.")
        return DesignEvaluation(design=dict(design), status=Status.OPTIMAL, message="ok",
                                payload_lb=-(x - 900.0) ** 2 / 10.0, W_ratio=0.5,
                                gradient={self.keys[0]: -(x - 900.0) / 5.0})


def test_failed_inner_solves_steer_the_optimizer_back(monkeypatch):
    spec = parse_sizing('[base.set]\n"vehicle.structure.tps_lb_per_BTU" = 0.0\n[design]\n'
                        '"vehicle.propulsion.Ae0_ft2" = { min = 600, max = 1000, start = 700 }\n')
    monkeypatch.setattr(optimizer, "SizingModel", _Cliff)
    lines = []
    res = optimizer.size(spec, progress=lines.append)
    assert res.failures >= 1
    assert any("steering back" in line for line in lines)
    # the best design is a certified one, next to the cliff, and is not called optimal
    # (its gradient does not vanish: the edge of the reachable region is no KKT point)
    assert res.design["vehicle.propulsion.Ae0_ft2"] <= 880.0
    assert res.design["vehicle.propulsion.Ae0_ft2"] > 850.0
    assert res.status == Status.NOT_CONVERGED and "KKT residual" in res.message
    assert math.isfinite(res.payload_lb)


def test_size_cli_two_variables_interior_optimum(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["size", str(EXAMPLE), "--json", "--out", str(out)]) == 0
    cap = capsys.readouterr()
    s = json.loads(cap.out)
    for k in ("status", "design", "payload_lb", "W_ratio", "iterations", "inner_solves"):
        assert k in s
    assert s["status"] == "optimal"
    assert s["kkt_residual"] <= s["kkt_tol"]
    # an interior optimum (no bound active) of both design variables
    assert s["active_bounds"] == {}
    assert 650.0 < s["design"]["vehicle.propulsion.Ae0_ft2"] < 1000.0
    assert 2.1e5 < s["design"]["mission.heat_load_max_BTU_ft2"] < 2.8e5
    assert cap.err.count("size: iteration") == s["iterations"]
    # no progress line repeats another (SLSQP's last iteration re-checks the same point)
    lines = [ln.split(": ", 2)[-1] for ln in cap.err.splitlines() if "size: iteration" in ln]
    assert len(set(lines)) == len(lines)
    report = json.loads((out / "size.json").read_text())
    # the history numbers each evaluation by the iteration of the progress lines
    its = [h["iteration"] for h in report["history"]]
    assert its[0] == 0 and its == sorted(its) and its[-1] <= s["iterations"]
    assert its[1] == 1
    assert report["payload_lb"] == s["payload_lb"]
    # the optimum beats every design it evaluated (the start is the base vehicle)
    assert all(h["payload_lb"] <= s["payload_lb"] + 1e-6 for h in report["history"]
               if h["status"] == "optimal")
    md = (out / "size_report.md").read_text()
    assert "## Sensitivities at the optimum" in md and "size_history.png" in md
    assert "*size_history.png*: The sizing loop of" in md       # every figure has a caption
    assert md.count("![") == md.count("*: ")
    page = (out / "size_report.html").read_text()         # the same, self-contained
    assert page.count("<figcaption>") == md.count("![") and "data:image/png;base64" in page
    assert "The sizing loop of" in page
    for name in ("size_history.png", "trajectory.csv", "fig05_states.png"):
        assert (out / name).stat().st_size > 0


def test_inner_solves_are_not_diagnosed(monkeypatch):
    """An inner solve that fails only steers the optimizer: the sizer asks the solver for no
    diagnosis (a heat-limited ascent would solve its minimum-heat-load problem each time)."""
    import sstopt.solvers.driver as driver
    from sstopt.config.loader import load_case
    from sstopt.studies.sizing.model import SizingModel

    seen = []

    def fake_solve(case, **kwargs):
        seen.append(kwargs)
        return driver.unsolved_solution(case.to_problem(), "direct", Status.NOT_CONVERGED,
                                        "stub: not converged")

    monkeypatch.setattr(driver, "solve", fake_solve)
    model = SizingModel(load_case("baseline"), ["vehicle.propulsion.Ae0_ft2"])
    ev = model.evaluate({"vehicle.propulsion.Ae0_ft2": 800.0})
    assert ev.status == Status.NOT_CONVERGED
    assert seen and seen[0]["diagnose"] is False

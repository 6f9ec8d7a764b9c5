"""`sstopt size` of the to-orbit mission: the payload in orbit, its gradient from the
multipliers against central differences of certified re-solves, the command end to end."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import sstopt
from sstopt.cli import main
from sstopt.config.loader import case_with, load_case
from sstopt.dotted import get_dotted
from sstopt.status import Status
from sstopt.studies.sizing.model import DesignEvaluation, fill_evaluation
from sstopt.studies.sizing.spec import (
    HEAT_SPAN,
    SizingError,
    default_sizing,
    parse_sizing,
    sizing_case,
)

#: The base point of the gradient checks: the to-orbit preset with an active heat-load
#: limit (below the 7.47e5 BTU/ft^2 its payload optimum flies).
BASE = ["mission.heat_load_max_BTU_ft2=7e5"]

#: Relative central-difference steps of each key.
FAST_KEYS = {"vehicle.W0_lb": 0.005, "mission.heat_load_max_BTU_ft2": 0.01}
SLOW_KEYS = {"vehicle.rocket.isp_vac_s": 0.005, "vehicle.rocket.thrust_vac_lb": 0.01,
             "vehicle.rocket.exit_area_ft2": 0.05,
             "vehicle.propulsion.Ae0_ft2": 0.01, "vehicle.aero.CD0": 0.02}


def _payload(sol, keys=()):
    assert sol.status == "optimal", sol.message
    return fill_evaluation(DesignEvaluation({}, Status.OPTIMAL, ""), sol, list(keys))


@pytest.fixture(scope="module")
def base_point():
    base = sizing_case(load_case("to-orbit", BASE))
    return base, sstopt.solve(base, method="direct")


def _check_gradients(base_point, keys):
    base, sol = base_point
    ev = _payload(sol, keys)
    for key, rel in keys.items():
        p0 = float(get_dotted(base, key))
        h = rel * p0
        P = [_payload(sstopt.solve(case_with(base, {key: p0 + s * h}), method="direct",
                                   guess=sol)).payload_lb for s in (1, -1)]
        fd = (P[0] - P[1]) / (2 * h)
        # measured: within 3e-5 (isp, W0, CD0, thrust), 4e-4 (heat, Ae0), 1.7e-3 (exit area)
        assert ev.gradient[key] == pytest.approx(fd, rel=5e-3), key


def test_the_trajectory_maximises_the_payload_in_orbit(base_point):
    base, sol = base_point
    assert base.mission.objective == "max-payload"
    ev = _payload(sol)
    s = sol.summary()
    # the payload of the sizing is the solve's payload in orbit, the objective's
    assert ev.payload_lb == pytest.approx(s["payload_orbit_lb"], rel=1e-12)
    assert ev.payload_lb == pytest.approx(-sol.objective * base.vehicle.W0_lb, rel=1e-9)
    parts = ev.breakdown
    assert parts["rocket_engine"] == pytest.approx(
        base.vehicle.structure.rocket_engine_lb_per_lb * base.vehicle.rocket.thrust_vac_lb)
    W_orbit = ev.W_ratio * base.vehicle.W0_lb
    assert ev.payload_lb == pytest.approx(W_orbit - parts["total"], rel=1e-12)


def test_payload_gradient_matches_central_differences(base_point):
    _check_gradients(base_point, FAST_KEYS)


@pytest.mark.slow
def test_payload_gradient_matches_central_differences_every_kind_of_key(base_point):
    _check_gradients(base_point, SLOW_KEYS)


def test_default_design_of_the_to_orbit_mission():
    case = load_case("to-orbit")
    with pytest.raises(ValueError, match="heat load its optimum flies"):
        default_sizing(case, "x")
    spec = default_sizing(case, "x", 7.5e5)
    assert spec.keys == ["vehicle.rocket.thrust_vac_lb", "vehicle.propulsion.Ae0_ft2",
                         "mission.heat_load_max_BTU_ft2"]
    heat = spec.variables[-1]
    assert (heat.lo, heat.start, heat.hi) == pytest.approx(
        (HEAT_SPAN[0] * 7.5e5, 7.5e5, HEAT_SPAN[1] * 7.5e5))
    assert spec.base.mission.objective == "max-payload"
    assert spec.base.mission.heat_load_max_BTU_ft2 == 7.5e5


def test_rocket_keys_are_design_keys_of_the_orbit_mission_only():
    design = '[design]\n"vehicle.rocket.isp_vac_s" = { min = 440, max = 460 }\n'
    with pytest.raises(SizingError, match="design key of the to-orbit mission only"):
        parse_sizing('[base.set]\n"vehicle.structure.tps_lb_per_BTU" = 0.0\n' + design)
    spec = parse_sizing('[base]\nconfig = "to-orbit"\n[base.set]\n'
                        '"vehicle.structure.tps_lb_per_BTU" = 0.0\n' + design)
    assert spec.base.mission.objective == "max-payload"       # set for the orbit
    spec = parse_sizing('[base]\nconfig = "to-orbit"\n' + design,
                        overrides=["vehicle.structure.tps_lb_per_BTU=0"])
    assert spec.base.vehicle.structure.tps_lb_per_BTU == 0.0


def test_cli_spec_or_config_not_both_nor_neither(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text('[base]\nconfig = "to-orbit"\n[design]\n'
                    '"vehicle.rocket.isp_vac_s" = { min = 440, max = 460 }\n')
    for argv in (["size"], ["size", str(spec), "--config", "to-orbit"]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "SPEC.toml or --config" in err[0]
    assert main(["size", "--config", "to-orbit", "--set", "vehicle.rocket.isp_vac_s=-1"]) == 2
    assert "isp_vac_s" in capsys.readouterr().err


@pytest.mark.slow
def test_size_config_to_orbit_end_to_end(tmp_path):
    """`sstopt size --config to-orbit`: certified, its payload that of an independent
    `sstopt solve` of the design found, the report with the to-orbit figure."""
    out = tmp_path / "out"
    env = {"PYTHONPATH": str(Path(__file__).resolve().parents[3] / "src")}
    proc = subprocess.run([sys.executable, "-m", "sstopt", "size", "--config", "to-orbit",
                           "--json", "--out", str(out)], capture_output=True, text=True,
                          timeout=900, env={**__import__("os").environ, **env})
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["status"] == "optimal" and s["kkt_residual"] <= s["kkt_tol"]
    assert set(s["design"]) >= {"vehicle.rocket.thrust_vac_lb", "vehicle.propulsion.Ae0_ft2"}
    assert {"rocket_engine", "rocket_tanks"} <= set(s["breakdown_lb"])
    sets = [f"{k}={v!r}" for k, v in s["design"].items()]
    again = subprocess.run([sys.executable, "-m", "sstopt", "solve", "--config", "to-orbit",
                            "--set", 'mission.objective="max-payload"', "--json",
                            *[a for kv in sets for a in ("--set", kv)]],
                           capture_output=True, text=True, timeout=900,
                           env={**__import__("os").environ, **env})
    assert again.returncode == 0, again.stderr
    solved = json.loads(again.stdout)
    assert solved["payload_orbit_lb"] == pytest.approx(s["payload_lb"], rel=1e-6)
    for name in ("size.json", "size_report.md", "size_history.png", "trajectory.csv",
                 "fig05_states.png", "fig14_altitude_velocity.png"):
        assert (out / name).stat().st_size > 0, name
    md = (out / "size_report.md").read_text()
    assert "vehicle.rocket.thrust_vac_lb" in md and md.count("![") == md.count("*: ")

"""The switch trade: its rows, report blocks and figure, its chains of warm starts, the
free optimum's sensitivities against central differences, the points option."""

import json
import subprocess
import sys

import pytest

import sstopt
from sstopt.cli import main
from sstopt.config.loader import case_with, load_case
from sstopt.orbit.mission import ORBIT_PARAMETERS
from sstopt.report.orbit import fig_switch_trade, trade_blocks
from sstopt.studies.switch_trade import (
    TRADE_MACHS,
    TRADE_NODE,
    chains,
    free_point,
    parse_points,
    point_node,
    trade_nodes,
)

ROW = {"mach_forced": 10.0, "status": "optimal", "certified": True, "W_orbit_ratio": 0.34,
       "payload_orbit_lb": -5e4, "switch_mach": 10.0, "switch_h_ft": 2e5, "switch_t_s": 90.0,
       "switch_q_psf": 23.0, "switch_W_lb": 2.5e5, "rocket_ideal_dv_fps": 14_700.0}


def test_blocks_and_figure_from_rows(tmp_path):
    free = {**ROW, "mach_forced": None, "switch_mach": 24.4, "W_orbit_ratio": 0.594,
            "dW_orbit_dp": {"vehicle.aero.CD0": -1.2e5},
            "dlnW_orbit_dlnp": {"vehicle.aero.CD0": -0.016},
            "S_lb_per_percent": {"vehicle.aero.CD0": -28.8}, "S4_Q_local_lb_per_percent": -2e-4}
    trade = {"points": [ROW, {**ROW, "mach_forced": 12.0, "certified": False}], "free": free}
    blocks = trade_blocks(trade)
    kinds = [k for k, _ in blocks]
    assert kinds == ["h", "p", "table", "p", "table", "p", "p"]
    assert blocks[6][1].startswith("Not certified: forced switch at Mach 12: optimal")
    header, rows = blocks[2][1]
    assert len(rows) == 3 and rows[-1][0] == "free: 24.40"
    assert blocks[4][1][1] == [["vehicle.aero.CD0", "-1.2e+05", "-0.016", "-28.8"]]
    assert "no heat-load limit is active" in blocks[3][1]
    sanity = blocks[5][1]
    # the seed's end point in both atmospheres (docs/model.md 10.6: 142.3 and 166.5 psf)
    assert "q = 142.3 psf" in sanity and "166.5 psf" in sanity and "23 psf" in sanity
    path = fig_switch_trade(trade, tmp_path / "trade.png")
    assert path.stat().st_size > 10_000


@pytest.fixture(scope="module")
def free():
    """The trade's free optimum (its row as `sstopt reproduce --switch-trade` writes it, and
    its solution)."""
    row, sol = free_point()
    assert row["certified"] and sol is not None
    return row, sol


@pytest.mark.parametrize("key, step", [
    pytest.param("vehicle.aero.CD0", 1e-3, marks=pytest.mark.slow),
    ("vehicle.rocket.isp_vac_s", 2.0)])
def test_trade_sensitivities_match_central_differences(free, key, step):
    """The free optimum's dW_orbit/dp from the multipliers (the trade's output) against
    central differences of certified re-solves (the seed's drag and the rocket's Isp)."""
    row, sol = free
    base = load_case("to-orbit")
    W0 = base.vehicle.W0_lb
    assert set(row["dW_orbit_dp"]) == set(ORBIT_PARAMETERS)
    p0 = dict(zip(sol.problem.parameter_names, sol.problem.parameter_values, strict=True))[key]
    W = []
    for sign in (1, -1):
        s = sstopt.solve(case_with(base, {key: p0 + sign * step}), method="direct", guess=sol)
        assert s.status == "optimal", s.message
        W.append(-s.objective * W0)
    fd = (W[0] - W[1]) / (2 * step)
    # measured: 1.5e-5 (CD0), 3e-5 (Isp)
    assert row["dW_orbit_dp"][key] == pytest.approx(fd, rel=2e-3)
    assert row["S_lb_per_percent"][key] == pytest.approx(fd * p0 / 100.0, rel=2e-3)
    # no heat-load limit in the preset: lambda_Q is zero up to the NLP's tolerance
    assert abs(row["S4_Q_local_lb_per_percent"]) < 1e-2


def test_trade_chains():
    down, up = chains(TRADE_MACHS)
    assert down == [24.0, 22.0, 20.0, 18.0] and up == [8.0, 10.0, 12.0, 14.0, 16.0]
    assert chains([22.0]) == ([22.0], [])
    nodes = trade_nodes((10.0, 22.0))
    assert set(nodes) == {TRADE_NODE, f"{TRADE_NODE}:free", point_node(10.0),
                          point_node(22.0)}
    assert nodes[point_node(22.0)].deps == (f"{TRADE_NODE}:free",)
    assert nodes[point_node(10.0)].deps == ()          # the lower chain starts cold


@pytest.mark.parametrize("text, match", [("abc", "not a comma-separated list"),
                                         ("", "no Mach number"),
                                         ("8,60", "Mach 60")])
def test_bad_trade_points_are_one_line(text, match):
    with pytest.raises(ValueError, match=match) as err:
        parse_points(text)
    assert "\n" not in str(err.value)


def test_cli_bad_trade_points_exit_2_before_any_work(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["reproduce", "--out", str(out), "--switch-trade-points", "8,x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--switch-trade-points" in err[0]
    assert not out.exists()


@pytest.mark.slow
def test_solve_json_has_the_to_orbit_fields():
    proc = subprocess.run([sys.executable, "-m", "sstopt", "solve", "--config", "to-orbit",
                           "--json"], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    s = json.loads(proc.stdout)
    assert s["status"] == "optimal"
    for key in ("phases", "switch", "orbit", "W_orbit_ratio", "payload_orbit_lb",
                "delta_v_fps", "orbit_resimulated"):
        assert key in s, key
    assert [p["name"] for p in s["phases"]] == ["air", "burn", "coast", "circularise"]
    assert set(s["switch"]) >= {"mach", "h_ft", "t_s"}
    assert set(s["orbit"]) >= {"perigee_ft", "apogee_ft", "inclination_deg"}
    assert set(s["delta_v_fps"]) >= {"ideal", "gravity_loss", "drag_loss", "steering_loss"}
    assert s["W_orbit_ratio"] == s["W_ratio"]
    assert s["checks"]["minimum_principle"]["junctions"]


@pytest.mark.slow
def test_reproduce_switch_trade_end_to_end(tmp_path, capsys):
    """`sstopt reproduce --switch-trade`: at least 8 certified forced points between Mach 8
    and 25 beside the certified free optimum, each below it and falling with the switch
    Mach number, the table and fig15 in the report; an uncertified point is named on stderr
    and makes the exit status 1."""
    out = tmp_path / "out"
    code = main(["reproduce", "--out", str(out), "--jobs", "2", "--quiet", "--switch-trade"])
    err = capsys.readouterr().err
    trade = json.loads((out / "results.json").read_text())["switch_trade"]
    pts, free = trade["points"], trade["free"]
    ok = [p for p in pts if p["certified"]]
    assert [p["mach_forced"] for p in pts] == list(TRADE_MACHS)
    assert len(ok) >= 8 and all(8.0 <= p["mach_forced"] <= 25.0 for p in ok)
    assert free["certified"]
    W = [p["W_orbit_ratio"] for p in ok]
    assert W == sorted(W) and W[-1] < free["W_orbit_ratio"]
    assert code == (0 if len(ok) == len(pts) else 1)
    assert (len(ok) == len(pts)) == ("switch-trade solves were not certified" not in err)
    assert (out / "fig15_switch_trade.png").stat().st_size > 10_000
    assert "To orbit: the switch trade" in (out / "report.md").read_text()


def test_trade_caption_takes_its_numbers_from_the_preset_and_the_points():
    """Fig 15's caption: the orbit, the switch altitude and the rocket's Isp are the preset's,
    the span of one point is that point, and 'less in orbit' is said only when it holds."""
    from sstopt.config.loader import load_case
    from sstopt.report.orbit import trade_caption

    case = load_case("to-orbit")
    one = trade_caption({"points": [{"mach_forced": 22.0, "certified": True,
                                     "W_orbit_ratio": 0.55}], "free": {"W_orbit_ratio": 0.59}})
    assert "(Mach 22, 1 of 1 forced points certified" in one
    assert f"{case.mission.orbit.altitude_ft:,.0f} ft" in one
    assert f"{case.mission.switch.h_max_ft:,.0f} ft" in one
    assert f"{case.vehicle.rocket.isp_vac_s:g} s rocket" in one
    assert "every forced switch puts less in orbit" in one
    above = trade_caption({"points": [{"mach_forced": 8.0, "certified": False,
                                       "W_orbit_ratio": 0.6}], "free": {"W_orbit_ratio": 0.59}})
    assert "every forced switch" not in above and "local optimum" in above

"""``sstopt solve``: the JSON contract, exit codes, --out files, refusal of bad input."""

import contextlib
import csv
import dataclasses
import io
import json
import math
import os
import subprocess
import sys

import pytest

import sstopt.solvers
from sstopt.cli import build_parser, main
from sstopt.cli.solve import DEFAULT_METHOD, SOLVE_METHODS
from sstopt.report.export import SUMMARY_KEYS, TRAJECTORY_COLUMNS, format_summary
from sstopt.report.trajectory import TRAJECTORY_FIGURES
from sstopt.solvers.driver import METHODS

PNG = b"\x89PNG\r\n\x1a\n"
W0_LB = 300_000.0
FLOAT_KEYS = ("W_ratio", "fuel_lb", "tf_s", "range_ft", "Q", "heat_load_BTU_ft2", "peak_q_psf",
              "peak_fuel_flow_lb_s", "peak_thrust_lb", "solve_s")


def run_main(*argv):
    """``main(argv)`` in-process; returns (exit status, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("baseline") / "out"
    rc, out, err = run_main("solve", "--json", "--out", str(out_dir))
    return rc, out, err, out_dir


@pytest.fixture(scope="module")
def unreachable(tmp_path_factory):
    out_dir = tmp_path_factory.mktemp("unreachable") / "out"
    rc, out, err = run_main("solve", "--json", "--set", "mission.heat_load_max_BTU_ft2=1000",
                            "--out", str(out_dir))
    return rc, out, err, out_dir


def check_schema(data):
    assert list(data)[:len(SUMMARY_KEYS)] == list(SUMMARY_KEYS)
    for key in ("status", "message", "method"):
        assert isinstance(data[key], str) and data[key]
    assert set(data["final"]) >= {"h_ft", "mach", "gamma_deg"}
    assert isinstance(data["checks"], dict) and "resim_max_rel_error" in data["checks"]
    assert isinstance(data["solve_s"], float) and data["solve_s"] > 0


# ---------------------------------------------------------------------------
# baseline: exit 0, the JSON contract, the files of --out
# ---------------------------------------------------------------------------

def test_baseline_json_is_the_interface_contract(baseline):
    rc, out, err, _ = baseline
    assert rc == 0
    assert out.count("\n") == 1  # exactly one JSON object, on one line
    data = json.loads(out)
    check_schema(data)
    assert data["status"] == "optimal" and data["method"] == DEFAULT_METHOD
    for key in FLOAT_KEYS:
        assert isinstance(data[key], float) and math.isfinite(data[key]), key
    for key in ("h_ft", "mach", "gamma_deg"):
        assert isinstance(data["final"][key], float)
    assert isinstance(data["checks"]["resim_max_rel_error"], float)
    assert data["W_ratio"] == pytest.approx(0.58865, abs=1e-3)
    assert data["fuel_lb"] == pytest.approx(W0_LB * (1 - data["W_ratio"]))
    assert data["heat_load_BTU_ft2"] == pytest.approx(3726.0 * data["Q"])
    assert data["final"]["h_ft"] == pytest.approx(200_000.0, rel=1e-6)
    assert data["final"]["mach"] == pytest.approx(25.0, rel=1e-6)
    assert 5000 < data["peak_q_psf"] < 15000
    assert "solving" in err and "Traceback" not in err


def test_out_writes_csv_json_and_six_pngs(baseline):
    _, out, _, out_dir = baseline
    names = sorted(os.listdir(out_dir))
    assert names == sorted(["trajectory.csv", "solution.json", "report.md", "report.html",
                            *TRAJECTORY_FIGURES])
    md = (out_dir / "report.md").read_text()
    assert all(f"*{name}*: " in md for name in TRAJECTORY_FIGURES)     # each with a caption
    for name in TRAJECTORY_FIGURES:
        data = (out_dir / name).read_bytes()
        assert data[:8] == PNG and len(data) > 5000, name
    assert json.loads((out_dir / "solution.json").read_text()) == json.loads(out)


def test_csv_has_units_in_header_and_matches_the_summary(baseline):
    _, out, _, out_dir = baseline
    summary = json.loads(out)
    with open(out_dir / "trajectory.csv", newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = [[float(v) for v in row] for row in reader]
    assert header == list(TRAJECTORY_COLUMNS)
    for name in ("t_s", "E_ft", "h_ft", "gamma_deg", "W_lb", "alpha_deg", "V_fps", "q_psf",
                 "T_lb", "Wf_lb_s", "heat_rate_BTU_ft2_s", "range_ft", "lambda_E_per_ft"):
        assert name in header
    col = {name: [r[i] for r in rows] for i, name in enumerate(header)}
    assert len(rows) > 50 and all(len(r) == len(header) for r in rows)
    t = col["t_s"]
    assert t[0] == 0.0 and all(b > a for a, b in zip(t, t[1:], strict=False))
    assert t[-1] == pytest.approx(summary["tf_s"], rel=1e-12)
    assert col["W_lb"][-1] == pytest.approx(summary["W_ratio"] * W0_LB, rel=1e-12)
    assert col["W_lb"][0] == W0_LB
    assert max(col["q_psf"]) == pytest.approx(summary["peak_q_psf"], rel=1e-12)
    assert max(col["Wf_lb_s"]) == pytest.approx(summary["peak_fuel_flow_lb_s"], rel=1e-12)
    assert max(col["T_lb"]) == pytest.approx(summary["peak_thrust_lb"], rel=1e-12)
    assert col["range_ft"][-1] == pytest.approx(summary["range_ft"], rel=1e-12)
    assert col["heat_load_BTU_ft2"][-1] == pytest.approx(summary["heat_load_BTU_ft2"],
                                                         rel=1e-12)
    assert col["mach"][-1] == pytest.approx(summary["final"]["mach"], rel=1e-12)
    assert col["gamma_deg"][-1] == pytest.approx(summary["final"]["gamma_deg"], rel=1e-12)
    assert all(math.isfinite(v) for v in col["lambda_W_per_lb"])


def test_human_summary_lists_the_figures(baseline):
    text = format_summary(json.loads(baseline[1]))
    for word in ("status", "optimal", "message", "W(tf)/W0", "0.588", "fuel", "lb",
                 "final time tf", "range", "ft", "heat load", "BTU/ft^2", "peak dynamic pressure",
                 "psf", "peak fuel flow", "lb/s", "peak thrust", "final state", "Mach", "gamma",
                 "re-simulation error", "solve time"):
        assert word in text, word
    assert "n/a" not in text


# ---------------------------------------------------------------------------
# a solver that runs but reaches no optimum: exit 1, the JSON says why
# ---------------------------------------------------------------------------

def test_unreachable_mission_exits_1_with_a_reason(unreachable):
    rc, out, err, out_dir = unreachable
    assert rc == 1
    data = json.loads(out)
    check_schema(data)
    assert data["status"] in ("infeasible", "not_converged")
    assert len(data["message"]) > 20
    assert "Traceback" not in err
    assert f"sstopt: {data['status']}:" in err
    # the attempt is still written, for diagnosis
    assert (out_dir / "trajectory.csv").is_file() and (out_dir / "solution.json").is_file()


def test_hopeless_engine_human_summary_exits_1():
    rc, out, err = run_main("solve", "--set", "vehicle.propulsion.C1=0.01")
    assert rc == 1
    assert out.startswith("status")
    assert "infeasible" in out or "not_converged" in out
    assert "Traceback" not in err and "sstopt: " in err


def test_solver_exception_is_reported_not_raised(monkeypatch, tmp_path):
    def broken(case, method="direct", guess=None):
        raise RuntimeError("boom")

    monkeypatch.setattr(sstopt.solvers, "solve", broken)
    monkeypatch.delenv("SSTOPT_DEBUG", raising=False)
    rc, out, err = run_main("solve", "--json", "--out", str(tmp_path / "o"))
    assert rc == 1
    data = json.loads(out)
    check_schema(data)
    assert data["status"] == "error" and "boom" in data["message"]
    assert data["W_ratio"] is None
    assert "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_write_failure_still_prints_the_json(monkeypatch, tmp_path):
    import sstopt.report.solve as export
    from sstopt.config.loader import load_case

    fake = dataclasses.replace(
        sstopt.solvers.solve(load_case("baseline", ["vehicle.propulsion.C1=0.01"])),
        status="optimal", message="pretend")
    monkeypatch.setattr(sstopt.solvers, "solve", lambda case, method="direct", guess=None: fake)

    def disk_full(solution, path):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(export, "write_trajectory_csv", disk_full)
    monkeypatch.delenv("SSTOPT_DEBUG", raising=False)
    rc, out, err = run_main("solve", "--json", "--out", str(tmp_path / "o"))
    assert rc == 1
    assert json.loads(out)["status"] == "optimal"
    assert "No space left on device" in err and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []            # no folder, not even an empty one


@pytest.mark.parametrize("command", ["solve", "size"])
def test_an_interrupted_out_folder_is_published_complete_or_not_at_all(command, monkeypatch,
                                                                       tmp_path):
    """Ctrl-C while the files of --out are written leaves no folder (like reproduce)."""
    import sstopt.report.sizing as sizing
    import sstopt.report.solve as solve_report
    from sstopt.config.loader import load_case

    if command == "solve":
        sol = sstopt.solvers.solve(load_case("baseline"), method="direct")
        monkeypatch.setattr(sstopt.solvers, "solve", lambda case, method="direct": sol)
    written = []

    def interrupted(solution, out):
        written.append(out)
        (out / "fig05_states.png").write_bytes(PNG)    # a figure is there, then Ctrl-C
        raise KeyboardInterrupt

    monkeypatch.setattr(solve_report if command == "solve" else sizing,
                        "trajectory_figures", interrupted)
    example = os.path.join(os.path.dirname(__file__), "..", "examples", "size_engine_heat.toml")
    argv = (["solve", "--out", str(tmp_path / "o")] if command == "solve"
            else ["size", example, "--quiet", "--out", str(tmp_path / "o")])
    rc, _, err = run_main(*argv)
    assert rc == 130 and written and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []            # neither the folder nor its staging


# ---------------------------------------------------------------------------
# bad input: exit 2, one stderr line, nothing written
# ---------------------------------------------------------------------------

BAD_INPUT = [
    (["--set", "mission.nope=1"], "mission.nope"),
    (["--set", "mission.q_max_psf=2000"], "mission.q_max_psf"),
    (["--set", "vehicle.aero.S_ft2=-1"], "vehicle.aero.S_ft2"),
    (["--set", "mission.mach0=fast"], "mission.mach0"),
    (["--method", "shooting"], "--method"),
    (["--config", "no-such-preset"], "no-such-preset"),
]


@pytest.mark.parametrize(("argv", "word"), BAD_INPUT)
def test_bad_input_exits_2_and_writes_nothing(tmp_path, argv, word):
    out_dir = tmp_path / "out"
    rc, out, err = run_main("solve", "--json", "--out", str(out_dir), *argv)
    assert rc == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("sstopt: error:") and word in lines[0]
    assert not out_dir.exists()


def test_out_that_is_a_file_is_refused(tmp_path):
    target = tmp_path / "file.txt"
    target.write_text("x")
    rc, out, err = run_main("solve", "--out", str(target))
    assert rc == 2 and out == "" and len(err.splitlines()) == 1
    assert target.read_text() == "x"


@pytest.mark.parametrize("method", ["indirect", "auto"])
def test_missing_indirect_solver_is_a_clear_error(monkeypatch, tmp_path, method):
    monkeypatch.setitem(sys.modules, "sstopt.solvers.indirect", None)  # import fails
    monkeypatch.delattr(sstopt.solvers, "indirect", raising=False)
    out_dir = tmp_path / "out"
    rc, out, err = run_main("solve", "--method", method, "--json", "--out", str(out_dir))
    assert rc == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith(f"sstopt: error: method {method} is not available in this build")
    assert not out_dir.exists()


def test_method_choices_and_default():
    assert SOLVE_METHODS == METHODS
    assert DEFAULT_METHOD in METHODS
    args = build_parser().parse_args(["solve"])
    assert args.method == DEFAULT_METHOD and args.json is False and args.out is None


def test_help_lists_solve():
    rc, out, _ = run_main("--help")
    assert rc == 0 and "solve" in out


# ---------------------------------------------------------------------------
# the real command line
# ---------------------------------------------------------------------------

def test_python_m_sstopt_solve_json():
    proc = subprocess.run([sys.executable, "-m", "sstopt", "solve", "--json"],
                          capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.count("\n") == 1
    data = json.loads(proc.stdout)
    check_schema(data)
    assert data["status"] == "optimal"
    assert data["W_ratio"] == pytest.approx(0.58865, abs=1e-3)
    assert "Traceback" not in proc.stderr


@pytest.mark.slow      # about 60 s: eight mesh levels before the forecast stops it
def test_a_steep_final_flight_path_angle_ends_fast_with_one_line():
    """gammaf = 89 deg (a valid value): the refinement cannot converge at its pace, so the
    solve ends early (not at the 300 s budget) with a definite status, one line saying why
    and the ascent's own advice (its failure_hint); CVODES's diagnostics never show."""
    import time

    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "sstopt", "solve", "--set",
                           "mission.gammaf_deg=89"], capture_output=True, text=True,
                          timeout=300, check=False)
    wall = time.perf_counter() - t0
    assert proc.returncode == 1, proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if not ln.startswith("sstopt: level ")]
    assert lines[0].startswith("sstopt: solving")
    verdict = [ln for ln in lines[1:] if ln.strip()]
    assert len(verdict) == 1, proc.stderr                   # one line, nothing from CVODES
    assert verdict[0].startswith("sstopt: not_converged: Stopped by the budget: the mesh "
                                 "refinement cannot end within its budget")
    assert "final flight-path angle of 89 deg" in verdict[0]
    assert wall < 150.0                                      # the budget is 300 s

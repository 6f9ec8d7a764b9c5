"""The command line: config show, table1, figures, and refusal of bad input (exit 2)."""

import json
import os
import subprocess
import sys
import tomllib

import pytest

from sstopt.cli import build_parser, main
from sstopt.config.loader import case_to_toml, load_case


def run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def test_help_lists_the_commands(capsys):
    rc, out, _ = run(capsys, "--help")
    assert rc == 0
    for cmd in ("config", "table1", "figures"):
        assert cmd in out


def test_config_show_prints_the_resolved_case(capsys, tmp_path):
    rc, out, err = run(capsys, "config", "show", "--config", "high-tw",
                       "--set", "mission.q_max_psf=3000")
    assert rc == 0 and err == ""
    expected = load_case("high-tw", ["mission.q_max_psf=3000"])
    assert out == case_to_toml(expected)
    assert tomllib.loads(out)["mission"]["q_max_psf"] == 3000.0
    path = tmp_path / "start.toml"
    path.write_text(out)
    assert load_case(path) == expected


def test_config_keys(capsys):
    rc, out, _ = run(capsys, "config", "keys")
    assert rc == 0
    assert "vehicle.aero.S_ft2 [ft^2]" in out and "mission.q_max_psf [psf] = (absent)" in out


def test_table1_json_is_exactly_the_contract(capsys):
    rc, out, _ = run(capsys, "table1", "--json")
    assert rc == 0
    data = json.loads(out)
    assert list(data) == ["baseline", "high_LD", "high_TW", "low_SFC"]
    for row in data.values():
        assert set(row) == {"LD0", "TW0", "SFC0"}
    assert round(data["high_LD"]["LD0"], 3) == 3.732
    assert round(data["low_SFC"]["SFC0"], 3) == 0.177


def test_table1_text_shows_seed_difference_and_residual(capsys):
    rc, out, _ = run(capsys, "table1")
    assert rc == 0
    assert "seed" in out and "diff" in out
    assert "Known residual" in out and "0.490" in out and "0.472" in out and "3.7 %" in out


def test_figures_writes_the_three_pngs(capsys, tmp_path):
    out_dir = tmp_path / "figs"
    rc, out, _ = run(capsys, "figures", "--out", str(out_dir))
    assert rc == 0
    names = sorted(os.listdir(out_dir))
    assert names == ["fig02_drag_polar.png", "fig03_thrust.png", "fig04_sfc.png"]
    for n in names:
        assert (out_dir / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


BAD_ARGV = [
    (["config", "show", "--set", "vehicle.aero.S_ft2=-5"], "vehicle.aero.S_ft2"),
    (["config", "show", "--set", "mission.mach0=0"], "mission.mach0"),
    (["config", "show", "--set", "mission.hf_ft=-1"], "mission.hf_ft"),
    (["config", "show", "--set", "mission.q_max_psf=100"], "mission.q_max_psf"),
    (["config", "show", "--set", "mission.mach_0=3"], "mission.mach0"),
    (["config", "show", "--config", "nope"], "nope"),
    (["config", "show", "--bogus"], "--bogus"),
    (["frobnicate"], "frobnicate"),
    ([], "COMMAND"),
    (["figures"], "--out"),
    (["table1", "--json", "extra"], "extra"),
]


@pytest.mark.parametrize(("argv", "named"), BAD_ARGV)
def test_bad_input_exits_2_with_one_stderr_line(capsys, argv, named):
    rc, out, err = run(capsys, *argv)
    assert rc == 2
    assert out == ""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("sstopt: error: ") and named in lines[0]


def test_bad_figures_input_writes_nothing(capsys, tmp_path):
    out_dir = tmp_path / "never"
    rc, _, err = run(capsys, "figures", "--out", str(out_dir), "--set", "vehicle.aero.CD0=-1")
    assert rc == 2 and "vehicle.aero.CD0" in err
    assert not out_dir.exists()
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    rc, _, err = run(capsys, "figures", "--out", str(blocker / "sub"))
    assert rc == 2 and len(err.splitlines()) == 1
    rc, _, err = run(capsys, "figures", "--out", str(blocker))
    assert rc == 2 and "not a directory" in err
    assert sorted(os.listdir(tmp_path)) == ["a_file"]


def test_subcommands_register_from_functions():
    parser = build_parser()
    choices = next(a for a in parser._actions if a.dest == "command").choices
    assert {"config", "table1", "figures"} <= set(choices)


def test_python_dash_m_refuses_bad_input(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "sstopt", "figures", "--out", str(tmp_path / "o"),
         "--set", "mission.machf=1"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("sstopt: error: ")
    assert "mission.machf" in proc.stderr
    assert os.listdir(tmp_path) == []

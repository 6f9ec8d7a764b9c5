"""Every output path and input file is checked before any work (issue 12)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from sstopt.cli import main


def _one_line(capsys) -> str:
    cap = capsys.readouterr()
    lines = [ln for ln in cap.err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("sstopt: error: "), cap.err
    assert cap.out == ""
    return lines[0]


EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SWEEP = str(EXAMPLES / "sweep_baseline.toml")
SIZE = str(EXAMPLES / "size_engine_heat.toml")
PLOT = ["--x", "vehicle.aero.CD0", "--y", "vehicle.propulsion.C3_per_ft"]


@pytest.mark.parametrize("argv", [
    ["solve", "--out", "/proc/x"],
    ["solve", "--out", "/proc/x/y", "--json"],
    ["figures", "--out", "/proc/x"],
    ["reproduce", "--out", "/proc/x"],
    ["tabulate", "--out", "/proc/x"],
    ["size", SIZE, "--out", "/proc/x"],
    # every command that writes goes through the same check (sstopt.io.output_path_problem)
    ["sweep", "run", SWEEP, "--db", "/proc/x.sqlite"],
    ["sweep", "run", SWEEP, "--db", "/sys/s.sqlite"],
    ["sweep", "export", "any.db", "--out", "/proc/x.parquet"],
    ["sweep", "export", "any.db", "--out", "/sys/x.csv", "--format", "csv"],
    ["sweep", "plot", "any.db", *PLOT, "--out", "/proc/c.png"],
])
def test_unwritable_out_refused_before_solving(argv, capsys):
    assert main(argv) == 2
    line = _one_line(capsys)
    assert "nothing can be created in '/proc'" in line or "in '/sys'" in line


def test_sweep_database_that_is_a_directory_is_named(tmp_path, capsys):
    for command in (["status"], ["sensitivity"], ["plot", *PLOT, "--out",
                                                   str(tmp_path / "c.png")]):
        argv = ["sweep", command[0], str(tmp_path), *command[1:]]
        assert main(argv) == 2
        assert f"database '{tmp_path}': is a directory" in _one_line(capsys)
    assert main(["sweep", "status", str(tmp_path / "none.db")]) == 2
    assert "none.db': no such file" in _one_line(capsys)
    # refused before the solve: no "solving" progress line was printed (one line only)


@pytest.mark.parametrize("command", ["solve", "reproduce", "figures"])
def test_empty_out_refused(command, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main([command, "--out", ""]) == 2
    assert "--out '' is empty" in _one_line(capsys)
    assert list(tmp_path.iterdir()) == []


def test_out_that_is_a_file_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["solve", "--out", str(f / "sub")]) == 2
    assert "is not a directory" in _one_line(capsys)
    assert main(["reproduce", "--out", str(f)]) == 2
    assert "exists and is not a directory" in _one_line(capsys)


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere")
def test_read_only_directory_refused(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert main(["solve", "--out", str(ro / "o")]) == 2
        assert "nothing can be created" in _one_line(capsys)
    finally:
        ro.chmod(0o700)


@pytest.mark.parametrize("config,what", [
    ("/dev/null", "is not a regular file"),
    ("/tmp", "is a directory"),
    ("missing.toml", "no such file"),
])
def test_config_that_is_not_a_file_is_named_correctly(config, what, capsys):
    assert main(["config", "show", "--config", config]) == 2
    line = _one_line(capsys)
    assert what in line and "no such file" not in line.replace(what, "")


def test_probe_leaves_nothing_behind(tmp_path, capsys):
    # a refused solve (bad key) after the path check: the probe directory is gone
    assert main(["solve", "--out", str(tmp_path / "o"), "--set", "vehicle.W0_lb=1e-300"]) == 2
    _one_line(capsys)
    assert list(tmp_path.iterdir()) == []


#: Every command that writes, with ``{p}`` where its output path goes, and that path's kind.
WRITERS = [
    (["solve", "--out", "{p}"], "directory"),
    (["size", SIZE, "--out", "{p}"], "directory"),
    (["reproduce", "--out", "{p}"], "directory"),
    (["figures", "--out", "{p}"], "directory"),
    (["tabulate", "--out", "{p}"], "directory"),
    (["sweep", "run", SWEEP, "--db", "{p}"], "file"),
    (["sweep", "export", "{db}", "--out", "{p}"], "file"),
    (["sweep", "export", "{db}", "--out", "{p}", "--format", "csv"], "file"),
    (["sweep", "plot", "{db}", *PLOT, "--out", "{p}"], "file"),
]

#: Unusable paths by class: (class, path with {d} for the test's folder, what the line says).
UNUSABLE = [
    ("proc", "/proc/x", "nothing can be created in '/proc'"),
    ("sys", "/sys/x", "nothing can be created in '/sys'"),
    ("wrong kind", None, None),            # a directory for a file, a file for a directory
    ("name too long", "{d}/" + "n" * 300, "bytes per name"),
    ("path too long", "{d}/" + "/".join(["d" * 200] * 25), "longer than 4095 bytes"),
    ("NUL", "{d}/a\0b", "NUL character"),
]


@pytest.mark.parametrize(("argv", "kind"), WRITERS,
                         ids=[" ".join(a[:2]) + ("-csv" if "csv" in a else "")
                              for a, _ in WRITERS])
@pytest.mark.parametrize(("what", "path", "said"), UNUSABLE, ids=[u[0] for u in UNUSABLE])
def test_every_writer_refuses_every_unusable_path(argv, kind, what, path, said, tmp_path,
                                                  capsys):
    """/proc, /sys, the wrong kind of entry, too long a name or path, a NUL: one line
    naming the path's problem, exit 2, nothing written."""
    (tmp_path / "a.db").write_bytes(b"")
    suffix = ("" if kind == "directory" else ".csv" if "csv" in argv else ".png"
              if "plot" in argv else ".parquet" if "export" in argv else ".sqlite")
    if path is None:
        if kind == "file":
            (tmp_path / f"adir{suffix}").mkdir()
            path, said = str(tmp_path / f"adir{suffix}"), "is a directory"
        else:
            (tmp_path / "afile").write_text("x")
            path, said = str(tmp_path / "afile"), "exists and is not a directory"
    else:
        path = path.format(d=tmp_path) + suffix
    before = sorted(p.name for p in tmp_path.iterdir())
    rc = main([a.format(p=path, db=tmp_path / "a.db") for a in argv])
    line = _one_line(capsys)
    assert rc == 2, line
    assert said in line, line
    assert "Traceback" not in line
    assert sorted(p.name for p in tmp_path.iterdir()) == before

"""Outputs of a multi-phase solution: summary, JSON, CSV per phase, phase marks on figures."""

from __future__ import annotations

import csv
import json

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import sstopt  # noqa: E402
from sstopt.problem.library.phased import two_stage_burn  # noqa: E402
from sstopt.report.export import write_phases_csv, write_summary_json  # noqa: E402
from sstopt.report.trajectory import _phase_marks  # noqa: E402


@pytest.fixture(scope="module")
def solved():
    sol = sstopt.solve(two_stage_burn())
    assert sol.success, sol.message
    return sol


def test_summary_and_json_list_the_phases(solved, tmp_path):
    summary = solved.summary()
    assert [p["name"] for p in summary["phases"]] == ["stage1", "stage2"]
    s1, s2 = summary["phases"]
    assert s1["t0_s"] == 0.0 and s2["t0_s"] == s1["tf_s"] and s2["tf_s"] == solved.tf
    # the structure dropped at staging shows as the mass jump between the records
    dropped = s1["final"]["m"] - s2["initial"]["m"]
    burned = s1["initial"]["m"] - s1["final"]["m"]
    assert abs(dropped - 0.1 * burned) < 1e-9
    path = write_summary_json(summary, tmp_path / "summary.json")
    back = json.loads(path.read_text())
    assert back["phases"][1]["initial"]["m"] == pytest.approx(s2["initial"]["m"], rel=1e-15)


def test_repr_is_one_concise_line(solved):
    text = repr(solved)
    assert "\n" not in text and len(text) < 200, text
    assert text.startswith("MultiPhaseSolution(") and "status='optimal'" in text


def test_csv_per_phase_and_whole(solved, tmp_path):
    paths = write_phases_csv(solved, tmp_path, stem="burn")
    assert [p.name for p in paths] == ["burn.csv", "burn_stage1.csv", "burn_stage2.csv"]
    with open(paths[0]) as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == ["t_s", "phase", "v", "m", "u", "lambda_v", "lambda_m"]
    assert len(rows) == solved.t.size
    with open(paths[2]) as fh:
        stage2 = list(csv.DictReader(fh))
    ph = solved.phases["stage2"]
    assert float(stage2[0]["t_s"]) == ph.t[0] and float(stage2[-1]["m"]) == ph.x[1, -1]


def test_figures_mark_the_phase_boundaries(solved):
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    ax.plot(solved.t, solved.x[0])
    _phase_marks(ax, solved, 0)
    lines = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
    assert len(lines) == 1 and lines[0].get_xdata()[0] == solved.phases["stage2"].t0
    _phase_marks(ax, solved, 0, solved.x[1], solved.x[0])
    k = int(np.searchsorted(solved.t, solved.phases["stage2"].t0))
    assert ax.get_lines()[-1].get_xdata()[0] == solved.x[1, k]

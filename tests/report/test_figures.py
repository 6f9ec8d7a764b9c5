"""Model figures 2-4 (drag polar, thrust coefficient, SFC) written as PNG."""

import os

from sstopt.config.loader import load_case
from sstopt.report.figures import (
    MODEL_FIGURES,
    fig02_drag_polar,
    fig03_thrust,
    fig04_sfc,
    model_figures,
)

PNG = b"\x89PNG\r\n\x1a\n"


def test_each_figure_function_writes_a_png(tmp_path):
    case = load_case()
    paths = [
        fig02_drag_polar(case.vehicle.aero, tmp_path / "a.png"),
        fig03_thrust({"baseline": case.vehicle.propulsion,
                      "high-tw": load_case("high-tw").vehicle.propulsion}, tmp_path / "b.png"),
        fig04_sfc(case.vehicle.propulsion, tmp_path / "c.png", mach=(2.5, 25.0)),
    ]
    for p in paths:
        assert p.read_bytes()[:8] == PNG
    assert sorted(os.listdir(tmp_path)) == ["a.png", "b.png", "c.png"]  # no temp files left


def test_model_figures_writes_the_seed_names(tmp_path):
    cases = {n: load_case(n) for n in ("baseline", "high-ld")}
    written = model_figures(cases, tmp_path / "out")
    assert tuple(written) == MODEL_FIGURES
    assert sorted(os.listdir(tmp_path / "out")) == sorted(MODEL_FIGURES)
    for p in written.values():
        assert p.stat().st_size > 1000

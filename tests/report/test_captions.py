"""Every figure has a caption that names its case and explains h - h0 where it is shown."""

from __future__ import annotations

import numpy as np

from sstopt.ascent import case_of
from sstopt.report.adjoints import ADJOINT_FIGURES
from sstopt.report.captions import altitude_note, study_captions, trajectory_captions
from sstopt.report.export import complete_summary
from sstopt.report.figures import MODEL_FIGURES
from sstopt.report.solve import SOLVE_FILES, write_solve_outputs
from sstopt.report.study import render_html, render_markdown
from sstopt.report.summary import CFG_LABELS, HEAT_LABELS
from sstopt.report.text import Block
from sstopt.report.trajectory import TRAJECTORY_FIGURES, default_label

#: Every figure file of ``sstopt reproduce`` (its report lists them).
REPRODUCE_FIGURES = (*MODEL_FIGURES, *TRAJECTORY_FIGURES, *ADJOINT_FIGURES,
                     "fig12_carpet.png", "fig13_heat_trade.png")


def test_every_reproduce_figure_has_a_caption(baseline_solution, heat_limited_solution):
    base = {"unconstrained": baseline_solution, "constrained": heat_limited_solution}
    results = {"heat_frontier": {"status": "optimal", "heat_load_BTU_ft2": 1.551e5},
               "heat_trade": [{"status": "optimal"}, {"status": "not_converged"}]}
    caps = study_captions(base, results, HEAT_LABELS, CFG_LABELS)
    assert set(REPRODUCE_FIGURES) <= set(caps)
    for name in REPRODUCE_FIGURES:
        assert len(caps[name]) > 120 and "read" in caps[name].lower(), name
    for name in (*TRAJECTORY_FIGURES, *ADJOINT_FIGURES):   # the cases shown, by name
        assert "unconstrained heat load" in caps[name], name
        assert HEAT_LABELS["constrained"] in caps[name], name
        assert "The phases" not in caps[name]            # one phase: no phase marks
    assert "155,100 BTU/ft^2" in caps["fig13_heat_trade.png"]
    assert "1 dotted vertical line" in caps["fig13_heat_trade.png"]
    assert "2.48e5 BTU/ft^2" in caps["fig12_carpet.png"]


def test_altitude_note_states_h0_and_the_dive(baseline_solution):
    note = altitude_note({"b": baseline_solution})
    depth = -(np.min(baseline_solution.x[1]) - case_of(baseline_solution).mission.h0_ft)
    assert depth > 1000.0
    assert f"{depth:,.0f} ft below the start" in note
    assert "not from sea level" in note
    caps = trajectory_captions({"b": baseline_solution})
    for name in ("fig05_states.png", "fig10_altitude_mach.png", "fig11_altitude_range.png"):
        assert note in caps[name]


def test_renderers_print_the_caption_under_each_figure(tmp_path):
    (tmp_path / "a.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    blocks = [Block("figure", "a.png", caption="What a shows <and> why.")]
    md = render_markdown(blocks)
    assert "![a.png](a.png)\n\n*a.png*: What a shows <and> why." in md
    page = render_html(blocks, tmp_path)
    assert "<figcaption><b>a.png</b>: What a shows &lt;and&gt; why.</figcaption>" in page


def test_solve_out_report_captions_every_figure(baseline_solution, tmp_path):
    written = write_solve_outputs(baseline_solution,
                                  complete_summary(baseline_solution.summary()), tmp_path)
    names = {p.name for p in written}
    assert set(SOLVE_FILES) | set(TRAJECTORY_FIGURES) == names
    md = (tmp_path / "report.md").read_text()
    assert md.startswith(f"# sstopt solve: {default_label(baseline_solution)}")
    caps = trajectory_captions({default_label(baseline_solution): baseline_solution})
    for name in TRAJECTORY_FIGURES:
        assert f"![{name}]({name})\n\n*{name}*: {caps[name]}" in md
    page = (tmp_path / "report.html").read_text()
    assert page.count("<figcaption>") == len(TRAJECTORY_FIGURES)

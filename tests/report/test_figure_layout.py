"""Figure layout fixes of issue 12, checked on the rendered artists (not by eye only).

* Fig 10: the legend lies outside the axes (it covered contour labels), and no
  two time labels overlap (the two "t = 50 s" did).
* Figs 2-4: identical curves are drawn once and the legend names the others.
* Fig 12: the SFC0 labels carry their unit.
* Sweep carpet: axes labelled with the key's description and unit from the schema.
"""

from __future__ import annotations

import pytest

from sstopt.ascent import case_of, flight, range_ft
from sstopt.config.loader import load_case
from sstopt.report import adjoints, figures, study, trajectory


@pytest.fixture
def captured(monkeypatch):
    """The Figure objects that the report functions save."""
    figs = []

    def keep(fig, path):
        fig.canvas.draw()
        figs.append(fig)
        return path

    monkeypatch.setattr(trajectory, "save_figure", keep)
    monkeypatch.setattr(figures, "save_figure", keep)
    monkeypatch.setattr(study, "save_figure", keep)
    monkeypatch.setattr(adjoints, "save_figure", keep)
    return figs


def _texts(ax, renderer):
    return [(t.get_text(), t.get_window_extent(renderer)) for t in ax.texts
            if t.get_visible() and t.get_text()]


def test_fig10_legend_outside_and_time_labels_apart(captured, baseline_solution,
                                                    heat_limited_solution, tmp_path):
    trajectory.fig10_altitude_mach({"unconstrained": baseline_solution,
                                    "limited": heat_limited_solution}, tmp_path / "f.png")
    fig = captured[0]
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    assert ax.get_legend() is None and len(fig.legends) == 1
    legend_box = fig.legends[0].get_window_extent(renderer)
    assert not legend_box.overlaps(ax.get_window_extent(renderer))
    labels = [(s, b) for s, b in _texts(ax, renderer) if s.startswith("t = ")
              or s.replace(".", "").isdigit()]
    fifty = [b for s, b in labels if s == "t = 50 s"]
    assert len(fifty) == 2                          # one per trajectory
    time_labels = [b for s, b in labels if s.startswith("t = ")]
    for i, a in enumerate(time_labels):
        for b in time_labels[i + 1:]:
            assert not a.overlaps(b)


def test_identical_model_curves_drawn_once_and_named(captured, tmp_path):
    cases = {"Baseline": load_case("baseline"), "High L/D": load_case("high-ld"),
             "High T/W": load_case("high-tw"), "Low SFC": load_case("low-sfc")}
    figures.model_figures(cases, tmp_path)
    polar, thrust, sfc = captured
    entries = [t.get_text() for t in polar.axes[0].get_legend().get_texts()]
    assert len(entries) == 2                        # baseline's polar is high T/W's, low SFC's
    assert "coincides with High T/W, Low SFC" in entries[0]
    entries = [t.get_text() for t in thrust.axes[0].get_legend().get_texts()]
    assert any("coincides with High L/D, Low SFC" in e for e in entries)
    assert sum("T/(p Ae0)" in e for e in entries) == 2
    entries = [t.get_text() for t in sfc.axes[0].get_legend().get_texts()]
    # high T/W scales C1, C2 and C3 alike: the same SFC (3600 Wf / T) as the baseline
    assert len(entries) == 2 and "coincides with High L/D, High T/W" in entries[0]


def test_fig12_sfc_labels_have_a_unit(captured, tmp_path):
    rows = [{"heat": "unconstrained", "CD0": cd0, "C3_factor": f, "SFC0": 0.196 * f,
             "TW0": 0.49, "LD0": 2.2 + 10 * (0.024 - cd0), "TWxLD0": 0.49 * (2.2 + 10 * (
                 0.024 - cd0)), "W_ratio": 0.58 + 0.1 * (1 - f) + cd0, "status": "optimal"}
            for cd0 in (0.024, 0.0) for f in (1.0, 0.9)]
    study.fig12_carpet({"unconstrained": rows}, tmp_path / "c.png")
    texts = [t.get_text() for t in captured[0].axes[0].texts]
    sfc = [t for t in texts if t.startswith("SFC0")]
    assert sfc and all(t.endswith(" lb/hr/lb") for t in sfc)


def test_sweep_axes_name_the_quantity_and_unit():
    from sstopt.studies.sweep.analysis import key_label, output_label

    assert key_label("vehicle.aero.CD0") == "profile drag coefficient (-) [vehicle.aero.CD0]"
    assert key_label("vehicle.propulsion.C3_per_ft") == (
        "scramjet fuel-flow constant (1/ft) [vehicle.propulsion.C3_per_ft]")
    assert output_label("W_ratio") == "orbital mass fraction W(tf)/W0 (-)"


# ---------------------------------------------------------------------------
# issue 24: labels off the curves and inside the axes, limits drawn, legends exact
# ---------------------------------------------------------------------------

def _path_pixels(ax, x, y, n=4000):
    """Display points of the polyline (x, y), densely resampled (an independent sampling)."""
    import numpy as np

    x, y = np.asarray(x, float), np.asarray(y, float)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x) / np.ptp(x), np.diff(y)
                                                   / np.ptp(y)))])
    u = np.linspace(0.0, s[-1], n)
    return ax.transData.transform(np.column_stack([np.interp(u, s, x), np.interp(u, s, y)]))


def _inside(outer, inner):
    return (inner.x0 >= outer.x0 - 0.5 and inner.x1 <= outer.x1 + 0.5
            and inner.y0 >= outer.y0 - 0.5 and inner.y1 <= outer.y1 + 0.5)


def _hits(box, pts):
    return int(((pts[:, 0] > box.x0 + 1) & (pts[:, 0] < box.x1 - 1)
                & (pts[:, 1] > box.y0 + 1) & (pts[:, 1] < box.y1 - 1)).sum())


@pytest.mark.parametrize("which", ["fig10", "fig11"])
def test_time_labels_inside_the_axes_and_off_the_paths(captured, baseline_solution,
                                                       heat_limited_solution, tmp_path, which):
    import numpy as np

    sols = {"unconstrained": baseline_solution, "limited": heat_limited_solution}
    if which == "fig10":
        trajectory.fig10_altitude_mach(sols, tmp_path / "f.png")
    else:
        trajectory.fig11_altitude_range(sols, tmp_path / "f.png")
    fig = captured[0]
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    frame = ax.get_window_extent(renderer)
    paths = []
    for s in sols.values():
        h = np.asarray(s.x[1]) - case_of(s).mission.h0_ft
        x = np.asarray(flight(s).mach) if which == "fig10" else np.asarray(range_ft(s))
        paths.append((x, h))
    pts = np.vstack([_path_pixels(ax, x, h) for x, h in paths])
    texts = _texts(ax, renderer)
    time_labels = [(t, b) for t, b in texts if t.startswith("t = ") or t.isdigit()]
    assert len(time_labels) >= 8
    for text, box in time_labels:
        assert _inside(frame, box), text
        assert _hits(box, pts) == 0, text
    # "t = 0 s" is beside the common start (within the 20-point reach of the first
    # offsets tried), not by the dive (its mark, t = 50 s, is 1.5 times as far at least)
    from sstopt.report.labels import _box_distance

    first = next(iter(sols.values()))
    start, dive = ax.transData.transform([[np.interp(t, first.t, paths[0][0]),
                                           np.interp(t, first.t, paths[0][1])]
                                          for t in (0.0, 50.0)])
    (zero,) = [b for t, b in time_labels if t == "t = 0 s"]
    gap = _box_distance(zero, start[None, :])[0]
    assert gap < 20.0 * fig.dpi / 72.0
    assert _box_distance(zero, dive[None, :])[0] > 1.5 * gap
    if which == "fig10":           # contour labels cover neither a path nor a time label
        contour = [(t, b) for t, b in texts if (t, b) not in time_labels]
        assert len(contour) >= 6
        for text, box in contour:
            assert _hits(box, pts) == 0, text
            assert not any(box.overlaps(b) for _, b in time_labels), text


@pytest.mark.parametrize("which", ["seed", "to-orbit"])
def test_fig10_time_labels_off_the_contours(captured, baseline_solution,
                                            heat_limited_solution, to_orbit_solution,
                                            tmp_path, which):
    """Issue 24, item 5: no time label on a contour line or a contour label ("t = 0 s"
    sat on the heating-rate and dynamic-pressure lines by the start), and each still
    beside its own mark."""
    import numpy as np
    from matplotlib.contour import ContourSet
    from matplotlib.path import Path
    from matplotlib.text import Annotation

    sols = ({"unconstrained": baseline_solution, "limited": heat_limited_solution}
            if which == "seed" else to_orbit_solution)
    trajectory.fig10_altitude_mach(sols, tmp_path / "f.png")
    fig = captured[0]
    renderer = fig.canvas.get_renderer()
    ax = fig.axes[0]
    sets = [c for c in ax.collections if isinstance(c, ContourSet)]
    assert len(sets) >= 3                           # energy, dynamic pressure, heating rate
    # the drawn contour lines in pixels, as matplotlib's own polylines (inline labels cut)
    lines = [Path(c.get_transform().transform(p.vertices), p.codes)
             for c in sets for p in c.get_paths() if len(p.vertices)]
    contour_labels = [t.get_window_extent(renderer) for c in sets for t in c.labelTexts]
    assert contour_labels
    marks = np.vstack([ax.transData.transform(np.column_stack([ln.get_xdata(),
                                                               ln.get_ydata()]))
                       for ln in ax.get_lines() if ln.get_linestyle() in ("None", "none")])
    labels = [a for a in ax.texts if isinstance(a, Annotation)]
    assert any(a.get_text() == "t = 0 s" for a in labels) and len(labels) >= 5
    near_px = 30.0 * fig.dpi / 72.0 + 1.0           # the farthest offset tried, 30 points
    for ann in labels:
        box = ann.get_window_extent(renderer)
        inner = box.padded(-1.0)                    # a pixel of antialiasing is no overlap
        assert not any(line.intersects_bbox(inner, filled=False) for line in lines), (
            ann.get_text())
        assert not any(box.overlaps(b) for b in contour_labels), ann.get_text()
        own = ax.transData.transform(np.asarray(ann.xy, float)[None, :])[0]
        assert np.any(np.all(np.isclose(marks, own, atol=0.5), axis=1))    # labels a mark
        gap = np.hypot(max(box.x0 - own[0], 0.0, own[0] - box.x1),
                       max(box.y0 - own[1], 0.0, own[1] - box.y1))
        assert gap <= near_px, ann.get_text()


def _labels_read_as_their_own(fig) -> None:
    """Every time label is nearer to its own mark than to any other mark of its series."""
    import numpy as np
    from matplotlib.text import Annotation

    from sstopt.report.labels import _box_distance

    ax = fig.axes[0]
    renderer = fig.canvas.get_renderer()
    marks = [ln for ln in ax.get_lines() if ln.get_linestyle() in ("None", "none")
             and ln.get_marker() not in (None, "None", "none", "")]
    assert marks
    for ann in (t for t in ax.texts if isinstance(t, Annotation)):
        own = ax.transData.transform(np.asarray(ann.xy, float)[None, :])
        box = ann.get_window_extent(renderer)
        for ln in marks:
            pts = ax.transData.transform(np.column_stack([ln.get_xdata(), ln.get_ydata()]))
            if not np.any(np.all(np.isclose(pts, own, atol=0.5), axis=1)):
                continue                                # another series
            others = pts[~np.all(np.isclose(pts, own, atol=0.5), axis=1)]
            d_own = _box_distance(box, own)[0]
            assert np.min(_box_distance(box, others)) > d_own, ann.get_text()


def test_q_limited_case_names_and_draws_its_limit(captured, tmp_path):
    from sstopt.solvers import solve

    sol = solve(load_case("high-ld", ["mission.q_max_psf=3000"]), method="direct")
    trajectory.fig10_altitude_mach(sol, tmp_path / "10.png")
    trajectory.fig11_altitude_range(sol, tmp_path / "11.png")
    for fig in captured:            # "t = 0 s" and "t = 50 s" a few pixels apart here
        _labels_read_as_their_own(fig)
    captured.clear()
    sol = solve(load_case("baseline", ["mission.q_max_psf=3000"]), method="direct")
    assert trajectory.default_label(sol) == "baseline, q <= 3000 psf"
    trajectory.fig07_velocity_q(sol, tmp_path / "7.png")
    trajectory.fig10_altitude_mach(sol, tmp_path / "10.png")
    fig7, fig10 = captured
    q_ax = fig7.axes[1]
    limit = [ln for ln in q_ax.get_lines() if list(ln.get_ydata()) == [3000.0, 3000.0]]
    assert limit and limit[0].get_label() == "limit q <= 3000 psf"
    entries = [t.get_text() for t in q_ax.get_legend().get_texts()]
    assert entries[0].startswith("baseline, q <= 3000 psf") and "unconstrained" not in entries[0]
    assert "limit q <= 3000 psf" in [t.get_text() for t in fig10.legends[0].get_texts()]


def test_fig06_prints_an_inactive_multiplier_as_zero(captured, baseline_solution,
                                                     heat_limited_solution, tmp_path):
    adjoints.fig06_adjoints({"u": baseline_solution, "c": heat_limited_solution},
                            tmp_path / "6.png")
    fig = captured[0]
    entries = [t.get_text() for t in fig.legends[0].get_texts()]
    # below the panels, covering no curve
    box = fig.legends[0].get_window_extent(fig.canvas.get_renderer())
    assert not any(box.overlaps(ax.bbox) for ax in fig.axes)
    assert entries[0].endswith("= 0 (no heat-load limit)")
    value = float(entries[1].rsplit("= ", 1)[1])
    assert value > 1e-8                      # the active limit's multiplier, printed as such


def test_fig03_axis_names_both_curves(captured, tmp_path):
    figures.fig03_thrust(load_case("baseline").vehicle.propulsion, tmp_path / "3.png")
    label = captured[0].axes[0].get_ylabel()
    assert "T / (p Ae0) solid" in label and "T / (p Ae) dashed" in label


def test_fig12_no_empty_axis_stretch_and_legend_line_styles(captured, tmp_path):
    rows = {heat: [{"CD0": cd0, "C3_factor": f, "SFC0": 0.196 * f, "TWxLD0": 1.0 + 10 * (
        0.024 - cd0), "W_ratio": 0.58 + 0.1 * (1 - f) + cd0 - 0.001 * (heat == "constrained"),
        "status": "optimal"} for cd0 in (0.024, 0.012, 0.0) for f in (1.0, 0.9)]
        for heat in ("unconstrained", "constrained")}
    study.fig12_carpet(rows, tmp_path / "c.png")
    fig = captured[0]
    ax = fig.axes[0]
    x0, x1 = ax.get_xlim()
    assert x1 - 1.24 <= 0.1 * (x1 - x0)                       # data end at 1.24
    styles = [h.get_linestyle() for h in ax.get_legend().legend_handles]
    assert styles == ["-", "--"]
    renderer = fig.canvas.get_renderer()
    sfc = [t for t in ax.texts if t.get_text().startswith("SFC0")]
    assert sfc and all(t.get_window_extent(renderer).x1 <= fig.bbox.x1 + 0.5 for t in sfc)


def test_sweep_carpet_has_no_colliding_labels_and_a_caption(monkeypatch):
    import numpy as np
    from matplotlib.figure import Figure

    from sstopt.studies.sweep import analysis
    from sstopt.studies.sweep.spec import Parameter

    kept = []
    real = Figure.savefig

    def keep(self, *a, **k):
        kept.append(self)
        return real(self, *a, **k)

    monkeypatch.setattr(Figure, "savefig", keep)
    xs, ys = np.linspace(0.0228, 0.0252, 5), np.linspace(7.6e-10, 8.4e-10, 5)
    X, Y = (a.ravel() for a in np.meshgrid(xs, ys))
    Z = 0.59 - 2.0 * (X - 0.024) - 2e8 * (Y - 8e-10)
    px = Parameter(key="vehicle.aero.CD0", lo=0.0228, hi=0.0252, levels=5)
    py = Parameter(key="vehicle.propulsion.C3_per_ft", lo=7.6e-10, hi=8.4e-10, levels=5)
    analysis._draw(X, Y, Z, px, py, "W_ratio", "title", caption="what is plotted")
    fig = kept[0]
    renderer = fig.canvas.get_renderer()
    ax, cbar_ax, cx = fig.axes[0], fig.axes[2], fig.axes[1]
    assert cbar_ax.get_ylabel() == ""                      # beside the carpet's own label
    assert ax.yaxis.get_offset_text().get_text() == ""     # no "1e-10" over the top tick
    assert ax.get_ylabel().endswith("x 1e-10")
    frame = cx.get_window_extent(renderer)
    for t in cx.texts:
        assert _inside(frame, t.get_window_extent(renderer)), t.get_text()
    assert fig._supxlabel.get_text() == "what is plotted"

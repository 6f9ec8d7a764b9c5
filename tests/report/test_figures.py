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


def _layout_figure():
    """A constrained-layout figure with shared axes, a suptitle and an outside legend."""
    import numpy as np

    from sstopt.report.figures import _new_figure

    fig = _new_figure(figsize=(6.0, 4.5))
    axs = fig.subplots(2, 2, sharex=True).ravel()
    t = np.linspace(0.0, 300.0, 200)
    for k, ax in enumerate(axs):
        ax.plot(t, 10.0 ** (k + 2) * np.sin(t / 50.0 + k), label=f"curve {k}")
        ax.set_ylabel(f"quantity {k} (units^{k})")
    axs[2].set_xlabel("time (s)")
    fig.legend(loc="outside lower center", ncol=4, fontsize=7)
    fig.suptitle("a title", fontsize=10)
    return fig


def test_save_figure_lays_out_once_with_savefigs_pixels(tmp_path):
    """save_figure runs the constrained layout once and draws once (savefig draws twice):
    the PNG has exactly the pixels of matplotlib's own constrained-layout savefig."""
    import io

    import numpy as np
    from PIL import Image

    from sstopt.report.figures import save_figure

    ours = save_figure(_layout_figure(), tmp_path / "ours.png")
    ref = io.BytesIO()
    _layout_figure().savefig(ref, format="png")
    a = np.asarray(Image.open(ours).convert("RGBA"))
    b = np.asarray(Image.open(io.BytesIO(ref.getvalue())).convert("RGBA"))
    assert a.shape == b.shape and np.array_equal(a, b)
    # without any layout the same figure differs (the check can fail)
    plain = _layout_figure()
    plain.set_layout_engine("none")
    c = io.BytesIO()
    plain.savefig(c, format="png")
    assert not np.array_equal(a, np.asarray(Image.open(io.BytesIO(c.getvalue())).convert("RGBA")))

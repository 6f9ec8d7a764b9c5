"""The report of ``sstopt size``: design history, final trajectory, sensitivities at the optimum.

:func:`write_size_report` writes into a directory (every file atomically):

- ``size.json``: the summary of ``sstopt size --json`` plus the history;
- ``size_history.png``: payload and the scaled design variables per evaluation;
- the seed's trajectory Figures 5 and 7-11 of the optimum and ``trajectory.csv``;
- ``size_report.md`` and ``size_report.html`` (self-contained): the tables
  (design history, optimum, empty-weight breakdown, payload sensitivities to
  every design key and vehicle constant) and every figure with its caption.

Plotting and the report only read the result objects.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ..ascent import case_of
from ..io import atomic_write_text, json_safe
from ..studies.sizing.model import DesignEvaluation, fill_evaluation
from ..studies.sizing.optimizer import SizingResult
from ..studies.sizing.spec import DESIGN_KEYS, HEAT_KEY, ROCKET_DESIGN_KEYS
from .export import write_trajectory_csv
from .figures import _new_figure, save_figure
from .study import render_html, render_markdown
from .text import Block
from .trajectory import trajectory_figures

__all__ = ["SIZE_FILES", "sensitivities_at_optimum", "write_size_report"]

#: Files written besides the trajectory figures.
SIZE_FILES = ("size.json", "size_history.png", "trajectory.csv", "size_report.md",
              "size_report.html")


def sensitivities_at_optimum(result: SizingResult) -> dict[str, dict[str, float]]:
    """``{key: {"dW_tf": dW(tf)/dkey, "dpayload": dpayload/dkey}}`` for every design key.

    All from the optimum's multipliers (no re-solve); the heat-load key only
    when the case has a limit.
    """
    best = result.best
    if best is None or best.solution is None:
        return {}
    case = case_of(best.solution)
    keys = [k for k in DESIGN_KEYS if (k != HEAT_KEY or case.mission.heat_load_max_BTU_ft2)
            and (k not in ROCKET_DESIGN_KEYS or case.mission.target == "orbit")]
    ev = fill_evaluation(DesignEvaluation(design={}, status=best.status, message=""),
                         best.solution, keys)
    # the to-orbit trajectory maximises the payload: W(tf)'s derivative is not an optimum's
    return {k: {"dW_tf": ev.weight_gradient.get(k, math.nan), "dpayload": ev.gradient[k]}
            for k in keys}


def _history_figure(result: SizingResult, path: Path) -> Path:
    fig = _new_figure((6.4, 6.0))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    hist = result.history
    n = np.arange(1, len(hist) + 1)
    ok = np.array([h["status"] == "optimal" for h in hist])
    pay = np.array([h["payload_lb"] if h["status"] == "optimal" else np.nan for h in hist], float)
    ax1.plot(n[ok], pay[ok], "o-", color="C0")
    if (~ok).any():
        ax1.plot(n[~ok], np.full((~ok).sum(), np.nanmin(pay) if ok.any() else 0.0), "x",
                 color="C3", label="not certified (steered back)")
        ax1.legend(fontsize=8)
    ax1.set_ylabel("payload (lb)")
    ax1.grid(alpha=0.3)
    for i, v in enumerate(result.spec.variables):
        u = [v.to_unit(h["design"][v.key]) for h in hist]
        ax2.plot(n, u, "o-", ms=3, color=f"C{i + 1}", label=v.key)
    ax2.set_ylim(-0.05, 1.05)
    ax2.set_ylabel("design, scaled to its range")
    ax2.set_xlabel("evaluation (inner trajectory solve)")
    ax2.legend(fontsize=7)
    ax2.grid(alpha=0.3)
    ax1.set_title(f"Sizing {result.spec.name}: {result.status}", fontsize=10)
    return save_figure(fig, path)


def _blocks(result: SizingResult, sens: dict, figures: list[str]) -> list[Block]:
    """The size report as blocks (:class:`~sstopt.report.text.Block`): rendered as
    ``size_report.md`` and ``size_report.html``."""
    s = result.summary()
    keys = [v.key for v in result.spec.variables]
    b = [Block("h", f"Sizing {result.spec.name}", 1),
         Block("p", f"Status: {s['status']}. {s['message']}"),
         Block("p", f"Payload {_n(s['payload_lb'], ',.1f')} lb, W(tf)/W0 "
                    f"{_n(s['W_ratio'], '.6f')}, {s['iterations']} SLSQP iterations, "
                    f"{s['inner_solves']} trajectory solves ({s['failed_inner_solves']} not "
                    f"certified), {s['elapsed_s']:.1f} s."),
         Block("h", "Design", 2)]
    rows = []
    for v in result.spec.variables:
        rows.append([v.key, f"{v.lo:g}", f"{v.hi:g}", f"{v.start:g}",
                     _n(s["design"].get(v.key), ".6g"), _n(s["gradient"].get(v.key), ".4g")])
    b.append(Block("table", (["key", "min", "max", "start", "optimum", "d payload / d key"],
                             rows)))
    active = ", ".join(f"{k} ({bd})" for k, bd in s["active_bounds"].items()) or "none"
    b += [Block("p", f"KKT residual (projected gradient, fraction of W0 per full range): "
                     f"{_n(s['kkt_residual'], '.2e')} (tolerance {s['kkt_tol']:.0e}); active "
                     f"bounds: {active}."),
          Block("h", "Empty weight at the optimum (lb)", 2),
          Block("table", (["component", "lb"],
                          [[k, _n(v, ",.1f")] for k, v in s["breakdown_lb"].items()])),
          Block("h", "Sensitivities at the optimum (from the NLP multipliers)", 2),
          Block("table", (["key", "dW(tf)/dkey", "dpayload/dkey"],
                          [[k, _n(d["dW_tf"], ".6g"), _n(d["dpayload"], ".6g")]
                           for k, d in sens.items()])),
          Block("h", "Design history", 2),
          Block("p", "One row per trajectory solve (evaluation); iteration is the SLSQP "
                     "iteration it belongs to (0: the start), as in the progress lines of "
                     "sstopt size."),
          Block("table", (["evaluation", "iteration", "status", "payload (lb)",
                           *[k.rsplit(".", 1)[-1] for k in keys]],
                          [[str(i), str(h["iteration"]), str(h["status"]),
                            _n(h["payload_lb"], ",.1f"),
                            *[f"{h['design'][k]:.6g}" for k in keys]]
                           for i, h in enumerate(result.history, 1)])),
          Block("h", "Figures", 2)]
    captions = _captions(result)
    b += [Block("figure", f, caption=captions.get(f, "")) for f in figures]
    return b


def _captions(result: SizingResult) -> dict[str, str]:
    """Captions of the size report's figures: the design history and the optimum's trajectory."""
    from .captions import trajectory_captions
    from .trajectory import default_label

    keys = ", ".join(v.key for v in result.spec.variables)
    out = {"size_history.png": (
        f"The sizing loop of {result.spec.name!r}: the payload (top) and each design key "
        f"({keys}) scaled to its allowed range (bottom), one point per trajectory solve; "
        f"crosses mark solves that were not certified (the optimiser was steered back).  Read "
        f"the convergence: at the optimum the payload levels off and the design stops "
        f"moving.")}
    sol = result.best.solution if result.best is not None else None
    if sol is not None:
        label = f"the design found ({default_label(sol)}, status {result.status})"
        out.update(trajectory_captions({label: sol}))
        if case_of(sol).mission.target == "orbit":
            from .orbit import orbit_captions  # noqa: PLC0415  (to orbit only)

            out.update(orbit_captions(sol))
    return out


def _n(v, fmt: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return format(v, fmt)


def write_size_report(result: SizingResult, out: str | Path) -> list[Path]:
    """Write the report of ``result`` into the existing directory ``out``; return the files."""
    out = Path(out)
    sens = sensitivities_at_optimum(result)
    data = {**result.summary(), "sensitivities": sens, "history": result.history}
    written = [atomic_write_text(out / "size.json",
                                 json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")]
    written.append(_history_figure(result, out / "size_history.png"))
    sol = result.best.solution if result.best is not None else None
    if sol is not None:
        written.append(write_trajectory_csv(sol, out / "trajectory.csv"))
        written += trajectory_figures(sol, out)
        if case_of(sol).mission.target == "orbit":
            from .orbit import orbit_figures  # noqa: PLC0415  (to orbit only)

            written += orbit_figures(sol, out)
    figures = [p.name for p in written if p.suffix == ".png"]
    blocks = _blocks(result, sens, figures)
    written.append(atomic_write_text(out / "size_report.md", render_markdown(blocks)))
    written.append(atomic_write_text(out / "size_report.html", render_html(blocks, out)))
    return written

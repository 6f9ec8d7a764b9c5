"""The outputs of ``sstopt solve --out DIR``: trajectory CSV, JSON summary, figures, report.

:func:`write_solve_outputs` writes into a directory that the caller
publishes (``sstopt solve`` builds it in a staging directory and renames it
into place, so that an interrupted run leaves no half-filled folder):

- ``trajectory.csv`` (:func:`~sstopt.report.export.write_trajectory_csv`);
- the seed's Figures 5 and 7-11 of the solution;
- ``solution.json``, the summary of ``sstopt solve --json``;
- ``report.md`` and ``report.html``: the summary and every figure with its
  caption (what is plotted, for which case, what to read).
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..ascent import case_of
from ..io import atomic_write_text
from ..solution import Solution
from .captions import trajectory_captions
from .export import format_summary, write_summary_json, write_trajectory_csv
from .text import Block
from .trajectory import default_label, trajectory_figures

__all__ = ["SOLVE_FILES", "write_solve_outputs", "write_solve_report"]

#: Files of ``sstopt solve --out DIR`` besides the figures, in the order written.
SOLVE_FILES: tuple[str, ...] = ("trajectory.csv", "solution.json", "report.md", "report.html")


def write_solve_outputs(solution: Solution, summary: Mapping[str, Any], out: Path
                        ) -> list[Path]:
    """Write the CSV, the figures, the JSON summary and the report into ``out``.

    A plotting failure (not an OS error) is a warning on stderr: the solution's
    CSV, summary and report are still written.  Returns the paths written.
    """
    csv_name, json_name = SOLVE_FILES[:2]
    written = [write_trajectory_csv(solution, out / csv_name)]
    figures: list[Path] = []
    try:
        figures = trajectory_figures(solution, out)
        case = case_of(solution)
        if case is not None and case.mission.target == "orbit":
            from .orbit import orbit_figures  # noqa: PLC0415  (to orbit only)

            figures += orbit_figures(solution, out)
    except OSError:
        raise
    except Exception as exc:  # a plotting failure must not lose the solution
        print(f"sstopt: warning: figures not written: {type(exc).__name__}: {exc}",
              file=sys.stderr)
    written += figures
    written.append(write_summary_json(summary, out / json_name))
    written += write_solve_report(solution, summary, out, [p.name for p in figures])
    return written


def write_solve_report(solution: Solution, summary: Mapping[str, Any], out: Path,
                       figures: list[str]) -> list[Path]:
    """``report.md`` and ``report.html`` of one solve: its summary and captioned figures."""
    from .study import render_html, render_markdown

    label = default_label(solution)
    captions = trajectory_captions({label: solution})
    case = case_of(solution)
    if case is not None and case.mission.target == "orbit":
        from .orbit import orbit_captions  # noqa: PLC0415  (to orbit only)

        captions.update(orbit_captions(solution))
    rows = [line.split("  ", 1) for line in format_summary(summary).splitlines()]
    blocks = [Block("h", f"sstopt solve: {label}", 1),
              Block("table", (["quantity", "value"],
                              [[name.strip(), value.strip()] for name, value in rows])),
              Block("p", "trajectory.csv holds every time point (units in the column names); "
                         "solution.json is the summary above as JSON (docs/interface.md)."),
              Block("h", "Figures")]
    blocks += [Block("figure", name, caption=captions.get(name, "")) for name in figures]
    md_name, html_name = SOLVE_FILES[2:]
    return [atomic_write_text(out / md_name, render_markdown(blocks)),
            atomic_write_text(out / html_name, render_html(blocks, out))]

"""``sstopt reproduce``: the seed's whole study (implemented in :mod:`sstopt.studies.reproduce`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .common import (
    EXIT_NOT_OPTIMAL,
    EXIT_OK,
    UsageError,
    add_out_argument,
    check_jobs,
    check_out_target,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Register ``sstopt reproduce``."""
    p = subparsers.add_parser(
        "reproduce", help="run the seed's whole study (Tables 1-4, sensitivities, Figures 2-13)",
        description="Run the seed's study end to end: the configuration matrix in both heat "
                    "cases, sensitivities, trajectory averages, adjoint sensitivities checked "
                    "by finite differences, the carpet grid and the payload / heat-load trade; "
                    "write results.json, the figures, report.md and report.html into DIR.")
    add_out_argument(p, default="out", help="output directory (default: out)")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="solve in N parallel processes (results do not depend on N); at "
                        "most what the machine can start; default: the number of CPUs, "
                        "as sweep run")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.add_argument("--switch-trade", action="store_true",
                   help="add the to-orbit switch trade (mass in orbit against a forced switch "
                        "Mach number, Mach 8 to 24, beside the free optimum: ten multi-phase "
                        "solves, minutes)")
    p.add_argument("--switch-trade-points", metavar="M[,M...]", default=None,
                   help="the forced switch Mach numbers of the switch trade (implies "
                        "--switch-trade; default 8,10,...,24), each within the to-orbit "
                        "preset's switch range")
    p.set_defaults(run=_run_reproduce)


def _run_reproduce(args: argparse.Namespace) -> int:
    if args.jobs is None:
        from ..studies.parallel import usable_cpus

        args.jobs = usable_cpus()
    check_jobs(args.jobs)
    points = None
    if args.switch_trade_points is not None:
        from ..studies.switch_trade import parse_points

        try:
            points = parse_points(args.switch_trade_points)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
        args.switch_trade = True
    check_out_target(args.out)
    from ..io import staged_directory
    from ..report.study import figure_nodes, headline_lines, write_study
    from ..studies.reproduce import run_study

    with staged_directory(args.out) as stage:      # nothing in --out until complete
        extra = figure_nodes(stage)
        if args.switch_trade:
            from ..report.orbit import trade_figure_node
            from ..studies.switch_trade import TRADE_MACHS, trade_nodes

            extra.update(trade_nodes(points or TRADE_MACHS))
            extra.update(trade_figure_node(stage))
        study = run_study(jobs=args.jobs, progress=not args.quiet, extra=extra)
        written = write_study(stage, study)
    results = study.results
    for line in headline_lines(results):
        print(line)
    print(f"sstopt reproduce: wrote {Path(args.out) / 'results.json'}, report.md, report.html and "
          f"{sum(p.suffix == '.png' for p in written)} figures in "
          f"{results['timing_s']['total']:.1f} s")
    statuses = [row["status"] for heat in results["table2"].values() for row in heat.values()]
    bad = [s for s in statuses if s != "optimal"]
    code = EXIT_OK
    if bad:
        print(f"sstopt: {len(bad)} of the {len(statuses)} Table 2 solves did not reach an "
              f"optimum (see report.md)", file=sys.stderr)
        code = EXIT_NOT_OPTIMAL
    trade = results.get("switch_trade")
    if trade is not None:
        rows = [*trade["points"], trade["free"]]
        uncertified = [r for r in rows if not r["certified"]]
        if uncertified:
            which = ", ".join("free" if r["mach_forced"] is None else f"Mach {r['mach_forced']:g}"
                              for r in uncertified)
            print(f"sstopt: {len(uncertified)} of the {len(rows)} switch-trade solves were not "
                  f"certified ({which}; see report.md)", file=sys.stderr)
            code = EXIT_NOT_OPTIMAL
    return code

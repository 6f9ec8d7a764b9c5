"""``sstopt size (SPEC.toml | --config X) [--set K=V] [--json] [--out DIR] [--quiet]``.

Maximise the payload (in orbit, for the to-orbit mission) over design keys.

The command of :mod:`sstopt.studies.sizing` (the CLI layer: it may use the
report).  This module builds the parser; the work is imported when the command runs,
so that ``sstopt --help`` stays fast.  A bad sizing file is one
``sstopt: error: ...`` line on stderr, exit status 2, before any solve and
before anything is written.  Exit 0 for a certified optimum, 1 when the
loop ended without one (the message says why), 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .. import interrupt
from .common import EXIT_NOT_OPTIMAL, EXIT_OK, UsageError, check_out_target

__all__ = ["register"]


def register(subparsers: argparse._SubParsersAction) -> None:
    """Register ``sstopt size`` on the top-level ``subparsers``."""
    p = subparsers.add_parser(
        "size", help="size the vehicle: maximise the payload over design keys",
        description="Maximise payload = W(tf) - W_empty (vehicle.structure.*; for the "
                    "to-orbit mission the payload in orbit, the rocket's engine and tanks "
                    "included) over the design keys of SPEC.toml ([base] case, [design] key = "
                    "{ min, max }), or with --config X over the default design of X's "
                    "mission (docs/sizing.md), with SLSQP fed by the adjoint gradients; every "
                    "trajectory is certified and warm-started from the last. Exit 0 for a "
                    "certified optimum (outer KKT conditions hold), 1 otherwise, 2 for bad "
                    "input.")
    p.add_argument("spec", metavar="SPEC.toml", nargs="?", default=None,
                   help="the sizing definition (or --config)")
    p.add_argument("--config", metavar="X", default=None,
                   help="size the preset or case TOML X over its mission's default design "
                        "(instead of SPEC.toml; e.g. --config to-orbit: rocket thrust, engine "
                        "area and heat-load limit)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   dest="overrides",
                   help="override one dotted key of the base case (after SPEC.toml's "
                        "[base.set]); repeatable")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object: status, design, payload_lb, W_ratio, "
                        "iterations, inner_solves, ...")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="write size_report.md and .html, size.json, size_history.png, "
                        "trajectory.csv and the trajectory figures of the optimum into DIR")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(run=_run_size)


def _run_size(args: argparse.Namespace) -> int:
    if (args.spec is None) == (args.config is None):
        raise UsageError("give a sizing file SPEC.toml or --config X (the default design of "
                         "X's mission), not " + ("both" if args.spec else "neither"))
    if args.spec is not None:
        from ..studies.sizing.spec import load_sizing  # noqa: PLC0415

        spec = load_sizing(args.spec, args.overrides)  # SizingError (a ConfigError): exit 2
    else:
        from ..config.loader import load_case  # noqa: PLC0415

        case = load_case(args.config, args.overrides)  # ConfigError: exit 2
    if args.out is not None:
        check_out_target(args.out)
    from ..studies.sizing.optimizer import size  # noqa: PLC0415

    def progress(line: str) -> None:
        # the worker thread keeps running for a moment after Ctrl-C: once a signal has
        # arrived, its progress lines would follow the one "interrupted" line
        if not args.quiet and interrupt.received() is None:
            print(line, file=sys.stderr, flush=True)

    def work():
        """``(SizingResult, None)``, or ``(None, the base case's uncertified solution)``."""
        guess = None
        s = spec if args.spec is not None else None
        if s is None:
            s, guess = _default_spec(case, progress)
            if s is None:                        # the base case itself has no optimum
                return None, guess
        progress(f"sstopt: sizing {s.name}: {len(s.variables)} design keys "
                 f"({', '.join(s.keys)})"
                 + (" (the trajectories maximise the payload in orbit)"
                    if s.base.mission.target == "orbit" else "") + " ...")
        return size(s, progress=progress, guess=guess), None

    result, failed = _interruptible(work)
    if result is None:
        print(f"sstopt: {failed.status}: the base case has no certified optimum, so its "
              f"heat load cannot centre the design: {' '.join(failed.message.split())}",
              file=sys.stderr)
        return EXIT_NOT_OPTIMAL
    written = []
    if args.out is not None:
        from ..io import staged_directory  # noqa: PLC0415
        from ..report.sizing import write_size_report  # noqa: PLC0415

        out = Path(args.out)
        progress(f"sstopt: writing the report in {out} ...")
        with staged_directory(out) as stage:      # published complete or not at all
            written = [out / p.name for p in write_size_report(result, stage)]
    summary = result.summary()
    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        print(_format(summary))
        for path in written:
            print(f"wrote {path}")
    if not result.success:
        print(f"sstopt: {summary['status']}: {' '.join(summary['message'].split())}",
              file=sys.stderr)
        return EXIT_NOT_OPTIMAL
    return EXIT_OK


def _default_spec(case, progress):
    """``(spec, guess)`` of ``--config``: :func:`~sstopt.studies.sizing.spec.default_sizing`,
    after a solve of the base case when the heat-load range is centred on the heat load
    its optimum flies (that solve then starts the sizing); ``(None, solution)`` when that
    solve is not certified."""
    from ..solvers.driver import solve  # noqa: PLC0415
    from ..studies.sizing.spec import default_sizing, needs_flown_heat, sizing_case  # noqa: PLC0415

    if not needs_flown_heat(case):
        return default_sizing(case, case.name), None
    progress(f"sstopt: solving {case.name} for the heat load its optimum flies (the centre "
             f"of the heat-load limit's range) ...")
    base = sizing_case(case)
    sol = solve(base, method="direct", diagnose=False)
    if not sol.success:
        return None, sol
    return default_sizing(case, case.name, float(sol.summary()["heat_load_BTU_ft2"])), sol


def _interruptible(work):
    """Run ``work()`` in a worker thread so that Ctrl-C stops the command within a second.

    CasADi catches SIGINT inside IPOPT (it ends that solve and carries on), so
    in the main thread the optimisation would never see it.  Here the main
    thread only waits; on Ctrl-C it prints the one line and ends the process
    with status 130 at once (nothing has been written: the report comes after
    the work, each file through a temporary file and a rename).
    """
    import os  # noqa: PLC0415
    import threading  # noqa: PLC0415

    box: dict = {}

    def target():
        try:
            box["result"] = work()
        except BaseException as exc:  # handed to the main thread
            box["error"] = exc

    worker = threading.Thread(target=target, name="sstopt-size", daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(0.1)
    except KeyboardInterrupt as exc:
        print(interrupt.MESSAGE, file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(interrupt.exit_status(exc))
    if "error" in box:
        raise box["error"]
    return box["result"]


def _format(s: dict) -> str:
    pay = "-" if s["payload_lb"] is None else f"{s['payload_lb']:,.1f} lb"
    ratio = "-" if s["W_ratio"] is None else f"{s['W_ratio']:.6f}"
    lines = [f"sizing {s['name']}: {s['status']}", f"  payload       {pay}",
             f"  W(tf)/W0      {ratio}"]
    for k, v in s["design"].items():
        lines.append(f"  {k} = {v:.6g}")
    kkt = "-" if s["kkt_residual"] is None else format(s["kkt_residual"], ".2e")
    lines.append(f"  {s['iterations']} iterations, {s['inner_solves']} inner solves, KKT "
                 f"residual {kkt}")
    lines.append(f"  {s['message']}")
    return "\n".join(lines)

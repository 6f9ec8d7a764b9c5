"""The ``sstopt`` command line (also ``python -m sstopt``).

Subcommands register themselves: each ``_add_<name>(subparsers)`` function
creates its parser and sets ``run=<function(args) -> int>`` with
``set_defaults``; :data:`SUBCOMMANDS` lists them in the order of ``--help``.
To add a command (``solve``, ``reproduce``, ``sweep``), write its
``_add_...`` function (in this module or in the module that implements it,
imported lazily inside ``run`` so that ``--help`` stays fast) and append it
to :data:`SUBCOMMANDS`.  Use :func:`add_case_arguments` / :func:`case_from_args`
for ``--config``/``--set`` and :func:`add_out_argument` / :func:`prepare_out_dir`
for ``--out``.

Errors in the input (argparse errors, :class:`~sstopt.config.loader.ConfigError`,
:class:`UsageError`) print one line ``sstopt: error: <message>`` on stderr and
exit with status 2 before any work is done and before any file is written.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from . import __version__, interrupt

if TYPE_CHECKING:
    from .config.case import Case

__all__ = [
    "SUBCOMMANDS", "UsageError", "add_case_arguments", "add_out_argument", "build_parser",
    "case_from_args", "check_out_target", "main", "prepare_out_dir",
]

EXIT_OK = 0
EXIT_NOT_OPTIMAL = 1
EXIT_BAD_INPUT = 2


class UsageError(Exception):
    """Bad command-line input found by a subcommand; exit status 2, one stderr line."""


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are a single ``sstopt: error: ...`` line (exit 2)."""

    def error(self, message: str) -> NoReturn:
        hint = f" (see '{self.prog} --help')"
        self.exit(EXIT_BAD_INPUT, f"sstopt: error: {' '.join(message.split())}{hint}\n")


# ---------------------------------------------------------------------------
# shared argument helpers (for every subcommand)
# ---------------------------------------------------------------------------

def add_case_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--config X`` (preset or TOML path) and repeatable ``--set KEY=VALUE``."""
    from .config.loader import preset_names

    parser.add_argument(
        "--config", metavar="X", default=None,
        help=f"preset ({', '.join(preset_names())}) or path to a TOML file; default baseline")
    parser.add_argument(
        "--set", metavar="KEY=VALUE", action="append", default=[], dest="overrides",
        help="override one dotted key, VALUE as TOML (e.g. --set mission.q_max_psf=3000); "
             "repeatable; `sstopt config keys` lists the keys")


def case_from_args(args: argparse.Namespace) -> Case:
    """The validated case of ``--config``/``--set`` (raises ConfigError)."""
    from .config.loader import load_case

    return load_case(args.config, args.overrides)


def add_out_argument(parser: argparse.ArgumentParser, *, required: bool = False,
                     default: str | None = None, help: str = "output directory") -> None:
    """Add ``--out DIR``."""
    parser.add_argument("--out", metavar="DIR", required=required, default=default, help=help)


def prepare_out_dir(out: str | Path) -> Path:
    """Check and create the output directory; call it after all other validation.

    Raises :class:`UsageError` if ``out`` exists and is not a directory or
    cannot be created.
    """
    check_out_target(out)
    path = Path(out)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {str(out)!r}: cannot create the directory ({exc.strerror})"
                         ) from exc
    return path


def check_out_target(out: str | Path, flag: str = "--out") -> None:
    """Refuse an output directory that cannot be created or written, before any work.

    Nothing is left behind: the writability of the nearest existing ancestor
    is probed by creating and removing a temporary directory in it (a
    permission check alone misses read-only and virtual file systems such as
    ``/proc``, where even root cannot create files).

    Raises
    ------
    UsageError
        Empty path, a path that exists and is not a directory, an ancestor that is
        not a directory, or a directory in which nothing can be created.
    """
    import tempfile

    text = str(out)
    if not text.strip():
        raise UsageError(f"{flag} {text!r} is empty; allowed: the path of a directory")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise UsageError(f"{flag} {text!r} exists and is not a directory")
    target = path if path.is_dir() else None
    if target is None:
        for parent in path.absolute().parents:
            if parent.exists():
                if not parent.is_dir():
                    raise UsageError(f"{flag} {text!r}: {str(parent)!r} is not a directory")
                target = parent
                break
    if target is None:  # pragma: no cover - "/" always exists
        raise UsageError(f"{flag} {text!r}: no existing ancestor directory")
    try:
        probe = tempfile.mkdtemp(prefix=".sstopt-probe-", dir=target)
    except OSError as exc:
        raise UsageError(f"{flag} {text!r}: nothing can be created in {str(target)!r} "
                         f"({exc.strerror or exc}); allowed: a writable directory") from None
    try:
        Path(probe).rmdir()
    except OSError:  # pragma: no cover - we just made it
        pass


#: The former private name (other command modules import it).
_check_out_target = check_out_target


# ---------------------------------------------------------------------------
# config
# ---------------------------------------------------------------------------

def _add_config(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("config", help="show the resolved configuration or list the keys",
                              description="Show the resolved case as TOML (start a file from "
                                          "a preset) or list every configuration key.")
    sub = p.add_subparsers(dest="config_command", required=True, metavar="{show,keys}")
    show = sub.add_parser("show", help="print the resolved case as TOML",
                          description="Print the resolved case (preset or file plus --set "
                                      "overrides) as TOML that --config reads back.")
    add_case_arguments(show)
    show.set_defaults(run=_run_config_show)
    keys = sub.add_parser("keys", help="list every key with its unit, range and meaning")
    keys.set_defaults(run=_run_config_keys)


def _run_config_show(args: argparse.Namespace) -> int:
    from .config.loader import case_to_toml

    sys.stdout.write(case_to_toml(case_from_args(args)))
    return EXIT_OK


def _run_config_keys(args: argparse.Namespace) -> int:
    from .config.case import get_dotted
    from .config.loader import CONFIG_KEYS, load_case

    defaults = load_case()
    for key, spec in CONFIG_KEYS.items():
        value = get_dotted(defaults, key)
        shown = "(absent)" if value is None else repr(value)
        unit = "" if spec.unit in ("", "1") else f" [{spec.unit}]"
        print(f"{key}{unit} = {shown}  allowed: {spec.range_text}; {spec.doc}")
    return EXIT_OK


# ---------------------------------------------------------------------------
# table1
# ---------------------------------------------------------------------------

def _add_table1(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "table1", help="efficiency parameters (L/D)0, (T/W)0, SFC0 of the four presets",
        description="Seed Table 1: (L/D)0 at alpha = 0, (T/W)0 and SFC0 at the initial "
                    "condition for the four presets, beside the seed's values.")
    p.add_argument("--json", action="store_true",
                   help='print {CFG: {"LD0", "TW0", "SFC0"}} as JSON only')
    p.set_defaults(run=_run_table1)


def _run_table1(args: argparse.Namespace) -> int:
    from .studies.table1 import format_table1, table1, table1_comparison

    values = table1()
    if args.json:
        print(json.dumps(values))
    else:
        sys.stdout.write(format_table1(table1_comparison(values)))
    return EXIT_OK


# ---------------------------------------------------------------------------
# figures
# ---------------------------------------------------------------------------

def _add_figures(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "figures", help="write the model figures 2-4 (drag polar, thrust, SFC) as PNG",
        description="Write fig02_drag_polar.png, fig03_thrust.png and fig04_sfc.png "
                    "(seed Figures 2-4) for the case into DIR.")
    add_out_argument(p, required=True, help="directory for the PNG files (created if needed)")
    add_case_arguments(p)
    p.set_defaults(run=_run_figures)


def _run_figures(args: argparse.Namespace) -> int:
    case = case_from_args(args)
    check_out_target(args.out)
    from .report.figures import model_figures

    out = prepare_out_dir(args.out)
    for path in model_figures(case, out).values():
        print(path)
    return EXIT_OK


# ---------------------------------------------------------------------------
# solve
# ---------------------------------------------------------------------------

#: Method of ``sstopt solve`` when ``--method`` is not given: "auto" = direct
#: collocation, then the seed's indirect shooting polishes it (the direct answer
#: stands, and the message says so, when the polish fails).
DEFAULT_METHOD = "auto"

#: Choices of ``--method``; the same as :data:`sstopt.solvers.driver.METHODS` (not
#: imported here so that ``--help`` does not load the solvers).
SOLVE_METHODS: tuple[str, ...] = ("direct", "indirect", "auto")

#: Files of ``sstopt solve --out DIR`` besides the figures.
SOLVE_FILES: tuple[str, ...] = ("trajectory.csv", "solution.json")


def _add_solve(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "solve", help="solve the minimum-fuel ascent of one case",
        description="Solve the minimum-fuel ascent of the case (maximise W(tf); or minimise "
                    "the heat load with --objective min-heat-load) and print a summary. "
                    "Exit status 0 when optimal, 1 when the solver ran but reached no "
                    "optimum (the output says why), 2 for bad input.")
    from .config.case import OBJECTIVES

    add_case_arguments(p)
    p.add_argument("--method", choices=SOLVE_METHODS, default=DEFAULT_METHOD,
                   help="direct: Radau collocation + IPOPT; indirect: the seed's adjoint "
                        "shooting; auto: direct, then indirect polish (default "
                        f"{DEFAULT_METHOD})")
    p.add_argument("--objective", choices=OBJECTIVES, default=None,
                   help="max-final-weight: minimum fuel (the seed's problem); min-heat-load: "
                        "the smallest total heat load that reaches the target (the frontier "
                        "of the payload-heat trade); default: the case's mission.objective, "
                        f"itself {OBJECTIVES[0]} unless set")
    p.add_argument("--json", action="store_true",
                   help="print exactly one JSON object (the summary) on stdout")
    add_out_argument(p, help="also write trajectory.csv, solution.json and the seed's "
                             "Figures 5, 7-11 (PNG) into DIR (created if needed; written "
                             "for a non-optimal answer too, for diagnosis)")
    p.set_defaults(run=_run_solve)


def _run_solve(args: argparse.Namespace) -> int:
    import os
    import time

    if args.objective is not None:
        args.overrides = [*args.overrides, f'mission.objective="{args.objective}"']
    case = case_from_args(args)
    if args.out is not None:
        check_out_target(args.out)
    from .report.export import complete_summary, failure_summary, format_summary
    from .solvers import solve

    unavailable = f"method {args.method} is not available in this build"
    if args.method != "direct":
        try:
            from .solvers import indirect  # noqa: F401
        except ImportError as exc:
            raise UsageError(f"{unavailable} ({exc}); use --method direct") from exc

    print(f"sstopt: solving {case.name} (method {args.method}) ...", file=sys.stderr,
          flush=True)
    start = time.perf_counter()
    solution = None
    try:
        solution = solve(case, method=args.method)
        summary = complete_summary(solution.summary(), solve_s=time.perf_counter() - start)
    except ImportError as exc:
        if args.method == "direct":
            raise
        raise UsageError(f"{unavailable} ({exc}); use --method direct") from exc
    except Exception as exc:  # a solver failure is reported, not a traceback
        if os.environ.get("SSTOPT_DEBUG"):
            raise
        summary = failure_summary("error", f"the solver failed: {type(exc).__name__}: {exc}",
                                  args.method, solve_s=time.perf_counter() - start)
        solution = None

    written: list[Path] = []
    write_failed = False
    if args.out is not None and solution is not None:
        try:
            written = _write_solve_outputs(solution, summary, prepare_out_dir(args.out))
        except Exception as exc:  # disk full, permissions, ...: still report the answer
            if os.environ.get("SSTOPT_DEBUG"):
                raise
            write_failed = True
            print(f"sstopt: error: writing the outputs in {str(args.out)!r} failed: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)

    if args.json:
        print(json.dumps(summary, allow_nan=False))
    else:
        sys.stdout.write(format_summary(summary))
        for path in written:
            print(f"wrote {path}")
    if summary["status"] != "optimal":
        print(f"sstopt: {summary['status']}: {' '.join(str(summary['message']).split())}",
              file=sys.stderr)
        return EXIT_NOT_OPTIMAL
    return EXIT_NOT_OPTIMAL if write_failed else EXIT_OK


def _write_solve_outputs(solution, summary: dict, out: Path) -> list[Path]:
    """Write the CSV, the JSON summary and the figures of ``sstopt solve --out``."""
    from .report.export import write_summary_json, write_trajectory_csv
    from .report.trajectory import trajectory_figures

    csv_name, json_name = SOLVE_FILES
    written = [write_trajectory_csv(solution, out / csv_name)]
    print(f"sstopt: writing the figures in {out} ...", file=sys.stderr, flush=True)
    try:
        written += trajectory_figures(solution, out)
    except OSError:
        raise
    except Exception as exc:  # a plotting failure must not lose the solution
        print(f"sstopt: warning: figures not written: {type(exc).__name__}: {exc}",
              file=sys.stderr)
    written.append(write_summary_json(summary, out / json_name))
    return written


# ---------------------------------------------------------------------------
# reproduce (implemented in sstopt.studies.reproduce)
# ---------------------------------------------------------------------------

def _add_reproduce(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "reproduce", help="run the seed's whole study (Tables 1-4, sensitivities, Figures 2-13)",
        description="Run the seed's study end to end: the configuration matrix in both heat "
                    "cases, sensitivities, trajectory averages, adjoint sensitivities checked "
                    "by finite differences, the carpet grid and the payload / heat-load trade; "
                    "write results.json, the figures, report.md and report.html into DIR.")
    add_out_argument(p, default="out", help="output directory (default: out)")
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="solve in N parallel processes (results do not depend on N); at "
                        "most what the machine can start")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=_run_reproduce)


def check_jobs(n: int, flag: str = "--jobs") -> int:
    """Refuse a worker count below 1 or above what the machine can start."""
    from .studies.parallel import max_jobs

    if n < 1:
        raise UsageError(f"{flag} = {n} must be at least 1")
    limit = max_jobs()
    if n > limit:
        raise UsageError(f"{flag} = {n} is more than this machine can start; allowed: 1 to "
                         f"{limit} (4 per CPU, about 400 MB of memory each)")
    return n


def _run_reproduce(args: argparse.Namespace) -> int:
    check_jobs(args.jobs)
    check_out_target(args.out)
    from .io import staged_directory
    from .report.study import figure_nodes, headline_lines, write_study
    from .studies.reproduce import run_study

    with staged_directory(args.out) as stage:      # nothing in --out until complete
        study = run_study(jobs=args.jobs, progress=not args.quiet, extra=figure_nodes(stage))
        written = write_study(stage, study)
    results = study.results
    for line in headline_lines(results):
        print(line)
    print(f"sstopt reproduce: wrote {args.out}/results.json, report.md, report.html and "
          f"{sum(p.suffix == '.png' for p in written)} figures in "
          f"{results['timing_s']['total']:.1f} s")
    statuses = [row["status"] for heat in results["table2"].values() for row in heat.values()]
    bad = [s for s in statuses if s != "optimal"]
    if bad:
        print(f"sstopt: {len(bad)} of the {len(statuses)} Table 2 solves did not reach an "
              f"optimum (see report.md)", file=sys.stderr)
        return EXIT_NOT_OPTIMAL
    return EXIT_OK


# ---------------------------------------------------------------------------
# sweep (implemented in sstopt.studies.sweep)
# ---------------------------------------------------------------------------

def _add_sweep(subparsers: argparse._SubParsersAction) -> None:
    from .studies.sweep.cli import add_sweep_parser  # argparse only; the work loads on run

    add_sweep_parser(subparsers)


def _add_tabulate(subparsers: argparse._SubParsersAction) -> None:
    from .studies.tabulate import add_tabulate_parser  # implemented there

    add_tabulate_parser(subparsers)


# ---------------------------------------------------------------------------
# size (sstopt.cli_size; the work in sstopt.studies.sizing)
# ---------------------------------------------------------------------------

def _add_size(subparsers: argparse._SubParsersAction) -> None:
    from .cli_size import add_size_parser  # argparse only; the work loads on run

    add_size_parser(subparsers)


# ---------------------------------------------------------------------------
# parser and entry point
# ---------------------------------------------------------------------------

SubcommandRegistrar = Callable[[argparse._SubParsersAction], None]

SUBCOMMANDS: list[SubcommandRegistrar] = [
    # _add_solve, _add_reproduce, _add_sweep: added by the modules that implement them
    _add_solve,
    _add_config,
    _add_table1,
    _add_figures,
    _add_reproduce,
    _add_sweep,
    _add_tabulate,
    _add_size,
]
"""Functions that register one subcommand each, in ``--help`` order."""


#: Subcommands registered by this module, by name: when the command line names one of
#: them, :func:`_main` builds the parser with that subcommand alone (the registrars of
#: sweep, tabulate and size import their modules, 20-40 ms ``sstopt solve`` does not need).
_REGISTRARS_BY_NAME: dict[str, SubcommandRegistrar] = {
    "solve": _add_solve, "config": _add_config, "table1": _add_table1,
    "figures": _add_figures, "reproduce": _add_reproduce,
}


def build_parser(only: SubcommandRegistrar | None = None) -> argparse.ArgumentParser:
    """The ``sstopt`` argument parser with every registered subcommand (or ``only`` one)."""
    parser = _Parser(
        prog="sstopt",
        description="Trajectory optimization for sizing an air-breathing hypersonic SSTO "
                    "lifting body (a reconstruction of the seed study). Units: ft, lb, slug, "
                    "s, deg, psf, BTU/ft^2.")
    parser.add_argument("--version", action="version", version=f"sstopt {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND",
                                       parser_class=_Parser)
    for register in SUBCOMMANDS if only is None else (only,):
        register(subparsers)
    return parser


def _error(message: str) -> int:
    print(f"sstopt: error: {' '.join(str(message).split())}", file=sys.stderr)
    return EXIT_BAD_INPUT


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status.

    0 ok, 1 not optimal (or outputs not written, or a cluster that died), 2 bad
    input, 130 interrupted by SIGINT, 143 terminated by SIGTERM
    (:mod:`sstopt.interrupt`).
    """
    restore = interrupt.install()
    interrupt.filter_stderr()
    try:
        return _main(argv)
    except KeyboardInterrupt as exc:  # also while parsing or importing
        return _interrupted(exc)
    finally:
        restore()


def _interrupted(exc: BaseException) -> int:
    interrupt.ignore_further()
    from .studies.parallel import end_progress_line

    end_progress_line()
    return interrupt.stopped(exc)


def _main(argv: Sequence[str] | None) -> int:
    from .config.loader import ConfigError

    argv = sys.argv[1:] if argv is None else list(argv)
    alone = _REGISTRARS_BY_NAME.get(argv[0]) if argv else None
    parser = build_parser(alone if alone in SUBCOMMANDS else None)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, argparse errors
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else EXIT_BAD_INPUT)
    try:
        return int(args.run(args) or 0)
    except (ConfigError, UsageError) as exc:
        return _error(str(exc))
    except BrokenPipeError:  # e.g. `sstopt config show | head`
        return EXIT_OK

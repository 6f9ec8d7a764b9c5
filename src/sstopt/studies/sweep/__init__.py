"""Design sweeps at scale: ``sstopt sweep`` on Dask with a resumable SQLite store.

* :mod:`.spec` reads and validates a sweep file (base case, parameters and
  ranges, sampling) and plans its cases;
* :mod:`.runner` runs them on a Dask cluster, each warm-started from its
  nearest finished neighbour;
* :mod:`.store` keeps the results in SQLite (WAL mode, one transaction per
  case; rerunning resumes);
* :mod:`.analysis` computes global sensitivities (Sobol' indices, standardized
  regression coefficients), carpet/contour plots and exports;
* :mod:`.cli` is the ``sstopt sweep`` command line.

Typical use::

    from sstopt.studies.sweep import load_sweep, run_sweep, SweepStore, sensitivity

    spec = load_sweep("examples/sweep_baseline.toml")
    run = run_sweep(spec, "sweep.db", workers=2)
    with SweepStore("sweep.db") as store:
        print(sensitivity(store)["src"])
"""

from .analysis import export_sweep, format_sensitivity, plot_sweep, sensitivity
from .runner import CompactGuess, SweepRun, run_sweep, solve_case
from .spec import (
    Parameter,
    PlannedCase,
    Sampling,
    SweepError,
    SweepSpec,
    case_id,
    load_sweep,
    parse_sweep,
)
from .store import SweepStore, decode_trajectory, encode_trajectory

__all__ = [
    "CompactGuess", "Parameter", "PlannedCase", "Sampling", "SweepError", "SweepRun",
    "SweepSpec", "SweepStore", "case_id", "decode_trajectory", "encode_trajectory",
    "export_sweep", "format_sensitivity", "load_sweep", "parse_sweep", "plot_sweep",
    "run_sweep", "sensitivity", "solve_case",
]

"""The catalogue's singular-arc and mixed-constraint problems: time, memory, mesh, answer.

Each problem is solved by the direct method (default options) in a fresh process
(``--runs`` times, >= 3; medians), stopped after ``--timeout`` seconds; the table
gives the wall seconds, the peak resident memory (MB), the final mesh (intervals),
the status and the objective's error against the catalogue's reference
(``meta["reference_objective"]``).  The goal of each: under 10 s and 1 GB,
certified optimal.  ``SSTOPT_COMPILE`` is passed through (default: the user's cache).

Run: ``python benchmarks/bench_singular.py [--runs 3] [--timeout 120] [--only NAME ...]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

from _common import bytecode_as_installed, finish

PROBLEMS = ("catalyst_mixing", "goddard_rocket", "mixed_constraint")

_CHILD = """
import json, resource, sys, time
from sstopt.problem.library import CATALOGUE
from sstopt.solvers import DirectCollocation
pr = CATALOGUE[sys.argv[1]]()
t0 = time.perf_counter()
s = DirectCollocation().solve(pr)
wall = time.perf_counter() - t0
ref = pr.meta["reference_objective"]
print(json.dumps({"wall_s": wall, "status": str(s.status.value),
                  "intervals": s.info.get("mesh_intervals"),
                  "error": abs(s.objective - ref) / max(abs(ref), 1e-300),
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3}))
"""


def _one(name: str, timeout: float) -> dict:
    """One solve of ``name`` in a fresh process (stopped after ``timeout`` s)."""
    t0 = time.perf_counter()
    try:
        out = subprocess.run([sys.executable, "-c", _CHILD, name], capture_output=True,
                             text=True, timeout=timeout, check=True)
    except subprocess.TimeoutExpired:
        return {"wall_s": time.perf_counter() - t0, "status": f"stopped after {timeout:g} s",
                "intervals": None, "error": float("nan"), "rss_mb": float("nan")}
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    bytecode_as_installed()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--only", nargs="*", default=list(PROBLEMS))
    ap.add_argument("--json", help="write the table to this file")
    args = ap.parse_args()
    runs = max(3, args.runs)
    print(f"direct method, default options, medians of {runs} fresh processes")
    print(f"{'problem':18s} {'wall s':>8s} {'MB':>7s} {'K':>6s} {'rel. error':>11s}  status")
    rows = {}
    for name in args.only:
        res = [_one(name, args.timeout) for _ in range(runs)]
        med = {k: statistics.median(r[k] for r in res) for k in ("wall_s", "rss_mb", "error")}
        ks = [r["intervals"] for r in res if r["intervals"] is not None]
        status = sorted({r["status"] for r in res})
        rows[name] = {"runs": res, **med}
        k = f"{statistics.median(ks):6.0f}" if ks else f"{'-':>6s}"
        print(f"{name:18s} {med['wall_s']:8.1f} {med['rss_mb']:7.0f} {k} "
              f"{med['error']:11.2e}  {', '.join(status)}", flush=True)
    finish({"runs": runs, "problems": rows, "compile": os.environ.get("SSTOPT_COMPILE", "")},
           args.json, "singular problems")


if __name__ == "__main__":
    main()

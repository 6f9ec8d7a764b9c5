"""Benchmark of ``sstopt sweep``: throughput and memory of a 100-case sweep on 2 workers.

The sweep is a 10 x 10 grid of C_D0 and C_3 within +-5 % of the baseline.
Each repetition starts a fresh LocalCluster (2 single-threaded worker
processes, so every repetition pays the NLP compilation again), runs the
sweep into a new database in a temporary directory, and reports

- throughput: cases per second from the first submission to the last
  result (``solve``), and including the cluster start (``wall``);
- warm-started cases, the median solve time per case on a worker (wall
  and CPU seconds; on a shared machine the CPU-bound rate, workers / mean
  CPU seconds per case, is what the same run gives on idle cores);
- peak resident memory of each worker process (``ru_maxrss``, MB), and
  the largest RSS reported with a result.

The median over the repetitions is printed last, as JSON on stdout.  With
``--cold`` a run without warm starts is added for comparison.  Nothing is
written outside the temporary directory.

Run: ``python benchmarks/bench_sweep.py [--repeats N] [--workers 2] [--levels 10] [--cold]
[--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

SWEEP = """
[sweep]
name = "bench"
[parameters]
"vehicle.aero.CD0" = {{ rel = 0.05, levels = {levels} }}
"vehicle.propulsion.C3_per_ft" = {{ rel = 0.05, levels = {levels} }}
"""


def _peak_rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0   # KB on Linux


def _process_cpu_s() -> float:
    """CPU seconds (user + system) of this process, all threads."""
    t = os.times()
    return t.user + t.system


def one_run(spec, db: Path, workers: int, warm: bool) -> dict:
    """Run the sweep once on a fresh local cluster; returns the figures."""
    import logging

    from distributed import Client, LocalCluster

    from sstopt.studies.sweep import SweepStore, run_sweep

    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        t_up = time.perf_counter() - t0
        cpu0 = client.run(_process_cpu_s)
        drv0 = _process_cpu_s()
        run = run_sweep(spec, db, client=client, progress=False, warm=warm)
        drv = _process_cpu_s() - drv0
        cpu = client.run(_process_cpu_s)
        peak = client.run(_peak_rss_mb)
        mem = {w: info.get("metrics", {}).get("memory", 0) / 1e6
               for w, info in client.scheduler_info()["workers"].items()}
    wall = time.perf_counter() - t0
    with SweepStore(db) as store:
        df = store.frame(run.sweep_id)
    return {
        "warm": warm, "cases": run.n_cases, "optimal": run.counts.get("optimal", 0),
        "warm_started": run.warm_started,
        "cases_per_s_solve": run.cases_per_s,
        "cases_per_s_wall": run.n_solved / wall,
        "cluster_start_s": t_up, "solve_wall_s": run.solve_wall_s, "wall_s": wall,
        "median_case_s": float(df["solve_s"].median()),
        "median_case_cpu_s": float(df["cpu_s"].median()),
        "cpu_bound_cases_per_s": workers / float(df["cpu_s"].mean()),
        # whole processes during the run: the workers' CPU beyond their cases' own is Dask's
        # (task round trips, (de)serialisation, heartbeats); the driver's holds the scheduler
        "worker_process_cpu_s": sum(cpu[w] - cpu0.get(w, 0.0) for w in cpu),
        "cases_cpu_s": float(df["cpu_s"].sum()),
        "driver_cpu_s": drv,
        "max_case_s": float(df["solve_s"].max()),
        "worker_peak_rss_mb": sorted(peak.values()),
        "worker_rss_now_mb": sorted(mem.values()),
        "worker_rss_reported_mb": sorted(run.worker_rss_mb.values()),
        "W_ratio_range": [float(df["W_ratio"].min()), float(df["W_ratio"].max())],
        "load_average_before_after": [load0, os.getloadavg()[0]],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="runs (median reported, >= 5)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--levels", type=int, default=10, help="grid levels per parameter")
    ap.add_argument("--cold", action="store_true", help="add one run without warm starts")
    ap.add_argument("--json", help="also write the summary to this file")
    args = ap.parse_args()
    args.repeats = max(5, args.repeats)

    from sstopt.studies.sweep import parse_sweep

    spec = parse_sweep(SWEEP.format(levels=args.levels))
    runs = []
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        for k in range(args.repeats):
            r = one_run(spec, Path(tmp) / f"run{k}.db", args.workers, warm=True)
            runs.append(r)
            print(f"run {k + 1}/{args.repeats}: {r['cases']} cases ({r['optimal']} optimal, "
                  f"{r['warm_started']} warm) in {r['solve_wall_s']:.1f} s: "
                  f"{r['cases_per_s_solve']:.2f} cases/s (incl. cluster start "
                  f"{r['cases_per_s_wall']:.2f}); median case {r['median_case_s']:.3f} s "
                  f"({r['median_case_cpu_s']:.3f} s CPU: {r['cpu_bound_cases_per_s']:.2f} "
                  f"cases/s if each worker had a core); CPU s: driver {r['driver_cpu_s']:.2f}, "
                  f"workers {r['worker_process_cpu_s']:.2f} (cases {r['cases_cpu_s']:.2f}); "
                  f"load {r['load_average_before_after']}; "
                  f"worker peak RSS {', '.join(f'{m:.0f}' for m in r['worker_peak_rss_mb'])} MB",
                  file=sys.stderr, flush=True)
        cold = None
        if args.cold:
            cold = one_run(spec, Path(tmp) / "cold.db", args.workers, warm=False)
            print(f"cold: {cold['cases_per_s_solve']:.2f} cases/s, median case "
                  f"{cold['median_case_s']:.3f} s", file=sys.stderr, flush=True)

    def med(key):
        return statistics.median(r[key] for r in runs)

    summary = {
        "cases": runs[0]["cases"], "workers": args.workers, "repeats": args.repeats,
        "cases_per_s_solve_median": med("cases_per_s_solve"),
        "cases_per_s_wall_median": med("cases_per_s_wall"),
        "median_case_s": med("median_case_s"),
        "median_case_cpu_s": med("median_case_cpu_s"),
        "cpu_bound_cases_per_s_median": med("cpu_bound_cases_per_s"),
        "driver_cpu_s_median": med("driver_cpu_s"),
        "worker_process_cpu_s_median": med("worker_process_cpu_s"),
        "worker_peak_rss_mb_max": max(max(r["worker_peak_rss_mb"]) for r in runs),
        "target_cases_per_s": 25.0,      # issue 13, idle 2-core machine
        "runs": runs,
    }
    if cold is not None:
        summary["cold"] = cold
    print(json.dumps(summary, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()

"""Benchmark of ``sstopt reproduce`` end to end (wall seconds, per stage).

Run: ``python benchmarks/bench_reproduce.py [--runs N] [--jobs J] [--json FILE]``.
Each run is a fresh process writing into a temporary directory; the table
gives the median over the runs (>= 5) of each stage's time from
``results.json["timing_s"]`` (wall; the stages overlap, since every task starts
as soon as what it needs is done) and ``timing_cpu_s`` (CPU seconds summed over
the processes), and of the whole process, wall and CPU (issue 13's target:
8 s with ``--jobs 2`` on an idle 2-core machine; on a shared machine the CPU
seconds are the steadier figure).  ``SSTOPT_COMPILE`` is
passed through (compiled NLP functions from the user's cache by default).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import bytecode_as_installed


def main() -> None:
    bytecode_as_installed()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args()
    args.runs = max(5, args.runs)
    stages: dict[str, list[float]] = {}
    cpus: dict[str, list[float]] = {}
    walls, proc_cpu, loads = [], [], []
    for _ in range(args.runs):
        with tempfile.TemporaryDirectory() as tmp:
            loads.append(os.getloadavg()[0])
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "sstopt", "reproduce", "--out", tmp,
                            "--jobs", str(args.jobs), "--quiet"], check=True,
                           capture_output=True)
            walls.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            proc_cpu.append(r1.ru_utime + r1.ru_stime - r0.ru_utime - r0.ru_stime)
            results = json.loads((Path(tmp) / "results.json").read_text())
        for k, v in results["timing_s"].items():
            stages.setdefault(k, []).append(v)
        for k, v in results.get("timing_cpu_s", {}).items():
            cpus.setdefault(k, []).append(v)
    print(f"sstopt reproduce --jobs {args.jobs}: {args.runs} runs")
    print(f"{'stage':12s} {'median s':>9s} {'min s':>7s} {'max s':>7s} {'CPU s':>7s}")
    for k, v in stages.items():
        c = f"{statistics.median(cpus[k]):7.2f}" if k in cpus else f"{'-':>7s}"
        print(f"{k:12s} {statistics.median(v):9.2f} {min(v):7.2f} {max(v):7.2f} {c}")
    print(f"{'process':12s} {statistics.median(walls):9.2f} {min(walls):7.2f} {max(walls):7.2f}"
          f" {statistics.median(proc_cpu):7.2f}  (including interpreter start and imports; "
          f"CPU of the process and its workers)")
    print(f"load average before the runs: {', '.join(f'{x:.1f}' for x in loads)}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"runs": args.runs, "jobs": args.jobs, "process_s": walls,
                       "process_median_s": statistics.median(walls), "stages_s": stages}, fh,
                      indent=1)


if __name__ == "__main__":
    main()

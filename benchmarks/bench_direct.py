"""Benchmark of the direct solver (median of several runs; wall seconds).

Cases:
- cold, fresh process: a new Python process solves the baseline from its
  generic guess, compiling every NLP it needs (import time excluded);
- cold, compiled: the same in a process whose NLPs are already compiled;
- warm: C_D0 changed by 5 %, started from the baseline solution.

Run: ``python benchmarks/bench_direct.py [--runs N]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

FRESH = r"""
import json, time
from sstopt.config.loader import load_case
from sstopt.solvers import solve
case = load_case("baseline")
t0 = time.perf_counter(); s = solve(case); dt = time.perf_counter() - t0
print(json.dumps({"wall": dt, "status": s.status, "W": s.summary()["W_ratio"]}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    args = ap.parse_args()

    from sstopt.config.loader import case_with, load_case
    from sstopt.solvers import solve

    fresh = []
    for _ in range(args.runs):
        out = subprocess.run([sys.executable, "-c", FRESH], capture_output=True, text=True,
                             check=True)
        fresh.append(json.loads(out.stdout.strip().splitlines()[-1]))
    case = load_case("baseline")
    base = solve(case)
    compiled = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        s = solve(case)
        compiled.append((time.perf_counter() - t0, s.status))
    neighbour = case_with(case, {"vehicle.aero.CD0": 0.024 * 1.05})
    warm = []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        s = solve(neighbour, guess=base)
        warm.append((time.perf_counter() - t0, s.status, s.timings))
    rows = [
        ("cold start, fresh process", [r["wall"] for r in fresh], {r["status"] for r in fresh}),
        ("cold start, NLPs compiled", [c[0] for c in compiled], {c[1] for c in compiled}),
        ("warm start, CD0 +5 %", [w[0] for w in warm], {w[1] for w in warm}),
    ]
    print(f"{'case':30s} {'median s':>9s} {'min s':>7s} {'max s':>7s}  status")
    for name, times, st in rows:
        print(f"{name:30s} {statistics.median(times):9.3f} {min(times):7.3f} {max(times):7.3f}"
              f"  {','.join(sorted(st))}")
    t = warm[-1][2]
    print(f"warm start split (last run): solve {t.get('solve', 0):.3f} s, "
          f"re-simulation check {t.get('check', 0):.3f} s")
    print(f"baseline W(tf)/W0 = {base.summary()['W_ratio']:.7f}, {args.runs} runs each")


if __name__ == "__main__":
    main()

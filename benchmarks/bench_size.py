"""Benchmark of `sstopt size`: the two-variable sizing of examples/size_engine_heat.toml.

Engine area Ae0 and heat-load limit, from the baseline (Ae0 = 840 ft^2, 2.48e5 BTU/ft^2),
each run in a fresh Python process (NLP compilation and the first cold start included,
import time excluded).  Reports the median wall time, the outer iterations, the inner
solves and the optimum of each run (all runs must agree).  Target: under 30 s on 2 cores.

Run: ``python benchmarks/bench_size.py [--runs N]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

from _common import bytecode_as_installed

SPEC = Path(__file__).resolve().parents[1] / "examples" / "size_engine_heat.toml"

RUN = r"""
import json, sys, time
from sstopt.studies.sizing import load_sizing, size
spec = load_sizing(sys.argv[1])
t0 = time.perf_counter(); r = size(spec); dt = time.perf_counter() - t0
s = r.summary()
print(json.dumps({"wall": dt, "status": s["status"], "payload": s["payload_lb"],
                  "design": s["design"], "iterations": s["iterations"],
                  "inner_solves": s["inner_solves"], "kkt": s["kkt_residual"]}))
"""


def main() -> None:
    bytecode_as_installed()
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    runs = []
    for _ in range(args.runs):
        out = subprocess.run([sys.executable, "-c", RUN, str(SPEC)], capture_output=True,
                             text=True, check=True)
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    walls = [r["wall"] for r in runs]
    print(f"two-variable sizing (Ae0, heat-load limit) from the baseline, {args.runs} runs")
    print(f"  median wall {statistics.median(walls):.2f} s  (min {min(walls):.2f}, "
          f"max {max(walls):.2f}; target < 30 s)")
    for r in runs:
        d = ", ".join(f"{k.rsplit('.', 1)[-1]}={v:.6g}" for k, v in r["design"].items())
        print(f"  {r['status']}: payload {r['payload']:,.2f} lb at {d}; {r['iterations']} "
              f"iterations, {r['inner_solves']} inner solves, KKT {r['kkt']:.1e}, "
              f"{r['wall']:.2f} s")
    print(json.dumps({"median_s": statistics.median(walls), "runs": runs}))


if __name__ == "__main__":
    main()
